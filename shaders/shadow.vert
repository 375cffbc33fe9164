#version 430
in vec3 in_position;
uniform mat4 light_vp;
void main() { gl_Position = light_vp * vec4(in_position, 1.0); }
