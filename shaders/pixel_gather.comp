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
void main() {
    int k0 = int(gl_GlobalInvocationID.x) * GATHER_POINTS;
    if (k0 >= n_pixels) return;
    ivec2 c[GATHER_POINTS];
    for (int k = 0; k < GATHER_POINTS; ++k)  // past the end: the last again, not stored
        c[k] = unpack_pixel(pixels[min(k0 + k, n_pixels - 1)]);
    vec3 x[GATHER_POINTS], n[GATHER_POINTS], e[GATHER_POINTS];
    gbuffer_points(gbuf_position, gbuf_normal, c, x, n);
    for (int k = 0; k < GATHER_POINTS; ++k) e[k] = vec3(0.0);
    vpl_gather(x, n, e, n_vpl, eps, area_clamp);
    for (int k = 0; k < GATHER_POINTS; ++k)
        if (k0 + k < n_pixels) imageStore(e_indirect, c[k], vec4(e[k], 1.0));
}
