#version 430
#include "include/common.glsl"
#include "include/tonemap.glsl"
// Display encoding: exposure (2^EV), a named tone map, edge anti-aliasing, sRGB.
// Edge AA (paper 3.1.1): a pixel's tone-mapped colour is blended with the mean of its 4
// neighbours by half its discontinuity weight, which smooths the deferred renderer's jaggies
// where the geometry jumps and leaves continuous surfaces untouched. The HDR output is not blended.
uniform sampler2D radiance;
#ifdef EDGE_AA
uniform sampler2D edge_weight;
#endif
uniform float exposure_scale;
#ifndef TONE_MAP
#define TONE_MAP 0
#endif
const int tone_map = TONE_MAP;  // 0 ACES (Narkowicz fit), 1 Reinhard, 2 linear clamp, 3 PBR Neutral (a define)
// EDGE_AA (a define): the variant with edge AA; without it the neighbours' code is compiled out
// (llvmpipe ran the 4 fetches and tone maps for every pixel even with a uniform switch off)
out vec4 color;

vec3 mapped(ivec2 c) {
    ivec2 size = textureSize(radiance, 0);
    vec3 x = texelFetch(radiance, clamp(c, ivec2(0), size - 1), 0).rgb * exposure_scale;
    return tone_mapped(x, tone_map);
}

void main() {
    ivec2 c = ivec2(gl_FragCoord.xy);
    vec3 m = mapped(c);
#ifdef EDGE_AA
    float w = texelFetch(edge_weight, c, 0).r;
    if (w > 0.0) {
        vec3 nb = 0.25 * (mapped(c + ivec2(1, 0)) + mapped(c - ivec2(1, 0)) + mapped(c + ivec2(0, 1)) + mapped(c - ivec2(0, 1)));
        m = mix(m, nb, 0.5 * w);
    }
#endif
    color = vec4(srgb_encode(m), 1.0);
}
