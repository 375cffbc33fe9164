#version 430
// Depth only: the shadow map is the depth attachment.
void main() {}
