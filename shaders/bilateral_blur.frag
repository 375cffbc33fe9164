#version 430
#include "include/obscurance.glsl"
// One direction of a separable bilateral blur: Gaussian in pixels times weights that fall with
// the relative depth difference and the normal difference, so it does not bleed across edges.
// source: r = A, gba = normal x view depth (include/obscurance.glsl), so that one fetch per tap
// gives all three; the output passes gba on to the second direction.
uniform sampler2D source;
uniform ivec2 direction;     // (1, 0) or (0, 1)
uniform int kernel_radius;
uniform float depth_sigma;   // relative depth difference
out vec4 blurred;
void main() {
    ivec2 c = ivec2(gl_FragCoord.xy);
    ivec2 size = textureSize(source, 0);
    vec4 S = texelFetch(source, c, 0);
    vec3 n;
    float depth;
    if (!unpack_normal_depth(S.yzw, n, depth)) { blurred = S; return; }
    float sum = 0.0, wsum = 0.0;
    float sigma = float(kernel_radius) * 0.5 + 0.5;
    float inv_2s2 = 0.5 / (sigma * sigma);
    float inv_dz = 1.0 / (depth * depth_sigma);
    for (int k = -kernel_radius; k <= kernel_radius; ++k) {
        ivec2 q = c + direction * k;
        if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, size))) continue;
        vec4 T = texelFetch(source, q, 0);
        vec3 nt;
        float depth_t;
        if (!unpack_normal_depth(T.yzw, nt, depth_t)) continue;
        float dz = (depth_t - depth) * inv_dz;
        float w = exp(-float(k * k) * inv_2s2 - dz * dz) * normal_weight(n, nt);  // Gaussian in pixels x in depth
        sum += w * T.r;
        wsum += w;
    }
    blurred = vec4(wsum > 0.0 ? sum / wsum : S.r, S.yzw);
}
