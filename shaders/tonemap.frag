#version 430
#include "include/common.glsl"
// Display encoding: exposure (2^EV), a named tone map, sRGB.
in vec2 uv;
uniform sampler2D radiance;
uniform float exposure_scale;
uniform int tone_map;          // 0 ACES (Narkowicz fit), 1 Reinhard, 2 linear clamp
out vec4 color;

vec3 aces(vec3 x) { return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0); }

vec3 srgb_encode(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}

void main() {
    vec3 x = texture(radiance, uv).rgb * exposure_scale;
    vec3 m = tone_map == 0 ? aces(x) : (tone_map == 1 ? x / (1.0 + x) : clamp(x, 0.0, 1.0));
    color = vec4(srgb_encode(m), 1.0);
}
