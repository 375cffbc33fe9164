"""The README's promises: its Python block runs as it stands, and its first command's options
exist. (CI runs the second command, the tests, itself.)"""

from __future__ import annotations

import re
import subprocess
import sys

from app import ROOT


def _python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)


def test_readme_python_block_runs():
    blocks = _python_blocks()
    assert len(blocks) == 1
    r = subprocess.run([sys.executable, "-c", blocks[0]], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "(240, 320, 3)" in r.stdout


def test_readme_first_command_parses():
    from app.cli import build_parser

    text = (ROOT / "README.md").read_text()
    cmd = re.search(r"radiance (capture [^\n]+)", text).group(1).split()
    args = build_parser().parse_args(cmd)
    assert args.command == "capture" and args.out and args.hdr
