#version 430
// One direction of a separable bilateral blur: Gaussian in pixels times weights that fall with
// the relative depth difference and the normal difference, so it does not bleed across edges.
// source: r = A, gba = the unit normal x the view depth (0 off the geometry), as the obscurance
// pass writes it, so that one fetch per tap gives all three; the output passes gba on to the
// second direction.
uniform sampler2D source;
uniform ivec2 direction;     // (1, 0) or (0, 1)
uniform int kernel_radius;
uniform float depth_sigma;   // relative depth difference
out vec4 blurred;
void main() {
    ivec2 c = ivec2(gl_FragCoord.xy);
    ivec2 size = textureSize(source, 0);
    vec4 S = texelFetch(source, c, 0);
    float z2 = dot(S.yzw, S.yzw);
    if (z2 <= 0.0) { blurred = S; return; }
    float inv_z = inversesqrt(z2);
    vec3 n = S.yzw * inv_z;
    float depth = z2 * inv_z;
    float sum = 0.0, wsum = 0.0;
    float sigma = float(kernel_radius) * 0.5 + 0.5;
    float inv_2s2 = 0.5 / (sigma * sigma);
    float inv_dz = 1.0 / (depth * depth_sigma);
    for (int k = -kernel_radius; k <= kernel_radius; ++k) {
        ivec2 q = c + direction * k;
        if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, size))) continue;
        vec4 T = texelFetch(source, q, 0);
        float t2 = dot(T.yzw, T.yzw);
        if (t2 <= 0.0) continue;
        float inv_t = inversesqrt(t2);
        float dz = (t2 * inv_t - depth) * inv_dz;
        float wn = max(dot(n, T.yzw) * inv_t, 0.0);   // cos(normal difference)^32, by squaring
        wn *= wn; wn *= wn; wn *= wn; wn *= wn; wn *= wn;
        float w = exp(-float(k * k) * inv_2s2 - dz * dz) * wn;  // Gaussian in pixels x in depth
        sum += w * T.r;
        wsum += w;
    }
    blurred = vec4(wsum > 0.0 ? sum / wsum : S.r, S.yzw);
}
