#version 430
// Buffer view of the viewer: one of the frame's textures as a displayable sRGB colour.
// SRC_UINT / SRC_INT pick an integer sampler (tile maps and counters); otherwise float/depth.
in vec2 uv;
#if defined(SRC_UINT)
uniform usampler2D src;
#elif defined(SRC_INT)
uniform isampler2D src;
#else
uniform sampler2D src;
#endif
uniform int mode;             // 0 copy (already display-encoded), 1 unit normal, 2 linear colour,
                              // 3 HDR (exposure + tone map), 4 grey of one channel over lo..hi,
                              // 5 each channel over lo..hi, 6 raw value (statistics pass),
                              // 7 false colour of the luminance on a log scale
uniform int channel;          // mode 4: which channel
uniform vec4 lo;              // modes 4, 5: value shown black
uniform vec4 hi;              // modes 4, 5: value shown white
uniform int mask_channel;     // >= 0: texels whose value in this channel is 0 are shown black
uniform float exposure_scale; // mode 3
uniform int tone_map;         // mode 3: as tonemap.frag (include/tonemap.glsl)
uniform sampler2D lut;        // mode 7: the false-colour table (app/images.py false_colour_lut), 256 x 1
uniform float fc_scale;       // mode 7: luminance unit (683: W -> lm)
uniform vec2 fc_log_range;    // mode 7: log10 of the values shown as the table's first and last entries
out vec4 color;

#include "include/common.glsl"
#include "include/tonemap.glsl"

vec4 fetch() {
#if defined(SRC_UINT) || defined(SRC_INT)
    ivec2 size = textureSize(src, 0);
    ivec2 p = clamp(ivec2(uv * vec2(size)), ivec2(0), size - 1);
    return vec4(texelFetch(src, p, 0));
#else
    return texture(src, uv);
#endif
}

void main() {
    vec4 v = fetch();
    if (mode == 6) { color = v; return; }
    vec3 c;
    if (mode == 0) {
        c = v.rgb;
    } else if (mode == 1) {
        c = v.xyz * 0.5 + 0.5;  // as capture --buffers writes it: no sRGB step
    } else if (mode == 2) {
        c = srgb_encode(v.rgb);
    } else if (mode == 3) {
        vec3 x = max(v.rgb, vec3(0.0)) * exposure_scale;
        vec3 m = tone_mapped(x, tone_map);
        c = srgb_encode(m);
    } else if (mode == 7) {
        float y = fc_scale * luminance(v.rgb);
        if (!(y > 0.0)) { color = vec4(0.0, 0.0, 0.0, 1.0); return; }
        float t = (log(y) / log(10.0) - fc_log_range.x) / max(fc_log_range.y - fc_log_range.x, 1e-12);
        ivec2 n = textureSize(lut, 0);
        c = texelFetch(lut, ivec2(clamp(int(floor(t * float(n.x))), 0, n.x - 1), 0), 0).rgb;
    } else if (mode == 4) {
        float g = clamp((v[channel] - lo[channel]) / max(hi[channel] - lo[channel], 1e-20), 0.0, 1.0);
        c = vec3(g);
    } else {
        c = clamp((v.rgb - lo.rgb) / max(hi.rgb - lo.rgb, vec3(1e-20)), 0.0, 1.0);
    }
    if (mask_channel >= 0 && v[mask_channel] == 0.0) c = vec3(0.0);
    if (any(isnan(c))) c = vec3(1.0, 0.0, 1.0);  // magenta: a NaN in the buffer
    color = vec4(c, 1.0);
}
