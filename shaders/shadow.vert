#version 430
in vec3 in_position;
uniform mat4 light_vp;
#ifdef ALPHA_MASK
in vec2 in_uv;
out vec2 v_uv;
#endif
void main() {
#ifdef ALPHA_MASK
    v_uv = in_uv;
#endif
    gl_Position = light_vp * vec4(in_position, 1.0);
}
