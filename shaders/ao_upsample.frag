#version 430
#include "include/obscurance.glsl"
// Half-resolution obscurance (r: A, gba: normal x view depth; texel i is the full-resolution
// pixel 2 i) to full resolution: bilinear weights times the blur's depth and normal weights
// against the full-resolution pixel, so A does not bleed across edges; where no neighbour
// matches, the most similar one's A.
uniform sampler2D source;
uniform sampler2D gbuf_view_depth;  // linear view depth (m), 0 off the geometry
uniform sampler2D gbuf_normal;
uniform float depth_sigma;   // relative depth difference
out vec4 upsampled;
void main() {
    ivec2 c = ivec2(gl_FragCoord.xy);
    float z = texelFetch(gbuf_view_depth, c, 0).r;
    if (z <= 0.0) { upsampled = vec4(1.0); return; }
    vec3 n = normalize(texelFetch(gbuf_normal, c, 0).xyz);
    ivec2 size = textureSize(source, 0);
    ivec2 i0 = c / 2;
    vec2 t = vec2(c - 2 * i0) * 0.5;   // 0 on a sampled pixel, 0.5 between two
    const ivec2 offs[4] = ivec2[4](ivec2(0, 0), ivec2(1, 0), ivec2(0, 1), ivec2(1, 1));
    vec4 wb = vec4((1.0 - t.x) * (1.0 - t.y), t.x * (1.0 - t.y), (1.0 - t.x) * t.y, t.x * t.y);
    float inv_dz = 1.0 / (z * depth_sigma);
    float sum = 0.0, wsum = 0.0, best = -1.0, nearest = 1.0;
    for (int k = 0; k < 4; ++k) {
        vec4 S = texelFetch(source, min(i0 + offs[k], size - 1), 0);
        vec3 ns;
        float depth;
        if (!unpack_normal_depth(S.yzw, ns, depth)) continue;
        float dz = (depth - z) * inv_dz;
        float similar = exp(-dz * dz) * normal_weight(n, ns);
        sum += wb[k] * similar * S.r;
        wsum += wb[k] * similar;
        if (similar > best) { best = similar; nearest = S.r; }
    }
    upsampled = vec4(wsum > 1e-4 ? sum / wsum : nearest);
}
