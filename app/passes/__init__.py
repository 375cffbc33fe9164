"""Render passes: each says what it reads and writes, resizes its targets, and executes."""
