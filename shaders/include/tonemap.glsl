// Tone maps and the sRGB encoding, shared by the display pass (tonemap.frag) and the viewer's
// buffer view (view_buffer.frag); app/images.py has the same in numpy (TONE_MAP_FUNCTIONS).
// Index order is app.settings.TONE_MAPS: 0 ACES (Narkowicz's fit), 1 Reinhard x / (1 + x),
// 2 linear clamp, 3 Khronos PBR Neutral.

vec3 aces(vec3 x) { return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0); }

// Khronos PBR Neutral (2024): colours under 0.76 pass unchanged (after a small toe offset),
// brighter ones are compressed toward white and desaturated.
vec3 pbr_neutral(vec3 color) {
    const float start = 0.8 - 0.04;
    const float desaturation = 0.15;
    float x = min(color.r, min(color.g, color.b));
    float offset = x < 0.08 ? x - 6.25 * x * x : 0.04;
    color -= offset;
    float peak = max(color.r, max(color.g, color.b));
    if (peak < start) return color;
    const float d = 1.0 - start;
    float new_peak = 1.0 - d * d / (peak + d - start);
    color *= new_peak / peak;
    float g = 1.0 - 1.0 / (desaturation * (peak - new_peak) + 1.0);
    return mix(color, vec3(new_peak), g);
}

vec3 tone_mapped(vec3 x, int tone_map) {
    if (tone_map == 0) return aces(x);
    if (tone_map == 1) return x / (1.0 + x);
    if (tone_map == 3) return clamp(pbr_neutral(x), 0.0, 1.0);
    return clamp(x, 0.0, 1.0);
}

vec3 srgb_encode(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}
