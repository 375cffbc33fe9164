#version 430
#include "include/vpl_transfer.glsl"
#include "include/vpl_gather.glsl"
// The listed pixels (pixel_list.comp), each with the full VPL set (the same sum as gather.comp),
// written into e_indirect beside the interpolated ones; GATHER_POINTS list entries per invocation.
layout(local_size_x = 64) in;
uniform sampler2D gbuf_position;
uniform sampler2D gbuf_normal;
uniform int n_vpl;
uniform float eps;
uniform float area_clamp;
uniform int n_pixels;
layout(std430, binding = 3) readonly buffer PixelList { uint count; uint pixels[]; };
layout(binding = 0, rgba32f) writeonly uniform image2D e_indirect;
#ifdef BLOCK_SKY
// the sky's dome lights of the listed pixels, added to what the direct pass wrote (sun, spots)
#include "include/lights.glsl"
#include "include/dir_lights.glsl"
uniform int dome_first;
uniform int dome_end;
layout(binding = 1, rgba32f) uniform image2D e_direct;
#endif
void main() {
    int k0 = int(gl_GlobalInvocationID.x) * GATHER_POINTS;
    if (k0 >= n_pixels) return;
    ivec2 c[GATHER_POINTS];
    vec3 x[GATHER_POINTS], n[GATHER_POINTS];
    for (int k = 0; k < GATHER_POINTS; ++k) {
        uint code = pixels[min(k0 + k, n_pixels - 1)];  // past the end: the last again, not stored
        c[k] = ivec2(int(code & 0xFFFFu), int(code >> 16));
        x[k] = texelFetch(gbuf_position, c[k], 0).xyz;
        n[k] = normalize(texelFetch(gbuf_normal, c[k], 0).xyz);
    }
#ifndef SKY_ONLY  // SKY_ONLY: the second list's pixels, whose indirect light was interpolated
    vec3 e[GATHER_POINTS];
    for (int k = 0; k < GATHER_POINTS; ++k) e[k] = vec3(0.0);
    vpl_gather(x, n, e, n_vpl, eps, area_clamp);
    for (int k = 0; k < GATHER_POINTS; ++k)
        if (k0 + k < n_pixels) imageStore(e_indirect, c[k], vec4(e[k], 1.0));
#endif
#ifdef BLOCK_SKY
    vec3 d[GATHER_POINTS];
    for (int k = 0; k < GATHER_POINTS; ++k) d[k] = vec3(0.0);
    dome_gather(x, n, d, dome_first, dome_end);
    for (int k = 0; k < GATHER_POINTS; ++k)
        if (k0 + k < n_pixels) imageStore(e_direct, c[k], imageLoad(e_direct, c[k]) + vec4(d[k], 0.0));
#endif
}
