#version 430
#include "include/common.glsl"
// Display encoding: exposure (2^EV), a named tone map, edge anti-aliasing, sRGB.
// Edge AA (paper 3.1.1): a pixel's tone-mapped colour is blended with the mean of its 4
// neighbours by half its discontinuity weight, which smooths the deferred renderer's jaggies
// where the geometry jumps and leaves continuous surfaces untouched. The HDR output is not blended.
uniform sampler2D radiance;
uniform sampler2D edge_weight;
uniform float exposure_scale;
uniform int tone_map;          // 0 ACES (Narkowicz fit), 1 Reinhard, 2 linear clamp
uniform int edge_aa;
out vec4 color;

vec3 aces(vec3 x) { return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0); }

vec3 srgb_encode(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}

vec3 mapped(ivec2 c) {
    ivec2 size = textureSize(radiance, 0);
    vec3 x = texelFetch(radiance, clamp(c, ivec2(0), size - 1), 0).rgb * exposure_scale;
    return tone_map == 0 ? aces(x) : (tone_map == 1 ? x / (1.0 + x) : clamp(x, 0.0, 1.0));
}

void main() {
    ivec2 c = ivec2(gl_FragCoord.xy);
    vec3 m = mapped(c);
    if (edge_aa != 0) {
        float w = texelFetch(edge_weight, c, 0).r;
        if (w > 0.0) {
            vec3 nb = 0.25 * (mapped(c + ivec2(1, 0)) + mapped(c - ivec2(1, 0)) + mapped(c + ivec2(0, 1)) + mapped(c - ivec2(0, 1)));
            m = mix(m, nb, 0.5 * w);
        }
    }
    color = vec4(srgb_encode(m), 1.0);
}
