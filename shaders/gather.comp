#version 430
#include "include/vpl_transfer.glsl"
#include "include/vpl_gather.glsl"
// Per-pixel gathering (the reference, --shading pixel): E_indirect(x) = sum over VPLs of
// flux * transfer (W/m^2), for GATHER_POINTS pixels of a row per invocation.
layout(local_size_x = 8, local_size_y = 8) in;
uniform sampler2D gbuf_position;
uniform sampler2D gbuf_normal;
uniform int n_vpl;
uniform float eps;
uniform float area_clamp;
layout(binding = 0, rgba32f) writeonly uniform image2D e_indirect;
void main() {
    ivec2 size = imageSize(e_indirect);
    ivec2 c0 = ivec2(int(gl_GlobalInvocationID.x) * GATHER_POINTS, int(gl_GlobalInvocationID.y));
    if (c0.x >= size.x || c0.y >= size.y) return;
    ivec2 c[GATHER_POINTS];
    for (int k = 0; k < GATHER_POINTS; ++k) c[k] = min(c0 + ivec2(k, 0), size - 1);
    vec3 x[GATHER_POINTS], n[GATHER_POINTS], e[GATHER_POINTS];
    gbuffer_points(gbuf_position, gbuf_normal, c, x, n);
    for (int k = 0; k < GATHER_POINTS; ++k) e[k] = vec3(0.0);
    vpl_gather(x, n, e, n_vpl, eps, area_clamp);
    for (int k = 0; k < GATHER_POINTS; ++k)
        if (c0.x + k < size.x) imageStore(e_indirect, c[k], vec4(e[k], n[k] == vec3(0.0) ? 0.0 : 1.0));
}
