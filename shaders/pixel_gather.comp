#version 430
#include "include/vpl_transfer.glsl"
// The listed pixels (pixel_list.comp), each with the full VPL set (the same loop as gather.frag),
// written into e_indirect beside the interpolated ones.
layout(local_size_x = 64) in;
uniform sampler2D gbuf_position;
uniform sampler2D gbuf_normal;
uniform int n_vpl;
uniform float eps;
uniform float area_clamp;
uniform int n_pixels;
#ifdef MAX_VPLS_UBO
layout(std140, binding = 2) uniform VplBlock { Vpl vpls[MAX_VPLS_UBO]; };  // faster on llvmpipe
#else
layout(std430, binding = 2) readonly buffer Vpls { Vpl vpls[]; };
#endif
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
    int k = int(gl_GlobalInvocationID.x);
    if (k >= n_pixels) return;
    uint code = pixels[k];
    ivec2 c = ivec2(int(code & 0xFFFFu), int(code >> 16));
    vec3 x = texelFetch(gbuf_position, c, 0).xyz;
    vec3 n = normalize(texelFetch(gbuf_normal, c, 0).xyz);
#ifndef SKY_ONLY  // SKY_ONLY: the second list's pixels, whose indirect light was interpolated
    vec3 e = vec3(0.0);
    for (int i = 0; i < n_vpl; ++i)
        e += vpls[i].flux.rgb * vpl_transfer(x, n, vpls[i].position.xyz, vpls[i].normal.xyz, vpl_eps(vpls[i], eps, area_clamp));
    imageStore(e_indirect, c, vec4(e, 1.0));
#endif
#ifdef BLOCK_SKY
    imageStore(e_direct, c, imageLoad(e_direct, c) + vec4(dome_irradiance(x, n, dome_first, dome_end), 0.0));
#endif
}
