#version 430
in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv;
in vec3 in_color;
#ifdef NORMAL_MAP
in vec4 in_tangent;
out vec4 v_tangent;
#endif
uniform mat4 view_proj;
uniform mat4 view;
out vec3 v_position;
out vec3 v_normal;
out vec2 v_uv;
out vec3 v_color;
out float v_depth;
void main() {
    v_position = in_position;
    v_normal = in_normal;
    v_uv = in_uv;
    v_color = in_color;
#ifdef NORMAL_MAP
    v_tangent = in_tangent;
#endif
    v_depth = -(view * vec4(in_position, 1.0)).z;
    gl_Position = view_proj * vec4(in_position, 1.0);
}
