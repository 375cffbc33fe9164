#version 430
// One direction of a separable bilateral blur: Gaussian in pixels times weights that fall with
// the relative depth difference and the normal difference, so it does not bleed across edges.
uniform sampler2D source;
uniform sampler2D gbuf_position;
uniform sampler2D gbuf_normal;
uniform ivec2 direction;     // (1, 0) or (0, 1)
uniform int kernel_radius;
uniform float depth_sigma;   // relative depth difference
uniform float normal_power;
out vec4 blurred;
void main() {
    ivec2 c = ivec2(gl_FragCoord.xy);
    ivec2 size = textureSize(source, 0);
    vec4 P = texelFetch(gbuf_position, c, 0);
    float centre = texelFetch(source, c, 0).r;
    if (P.w <= 0.0) { blurred = vec4(centre); return; }
    vec3 n = texelFetch(gbuf_normal, c, 0).xyz;
    float sum = 0.0, wsum = 0.0;
    float sigma = float(kernel_radius) * 0.5 + 0.5;
    float inv_2s2 = 0.5 / (sigma * sigma);
    float inv_dz = 1.0 / (P.w * depth_sigma);
    for (int k = -kernel_radius; k <= kernel_radius; ++k) {
        ivec2 q = c + direction * k;
        if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, size))) continue;
        vec4 Q = texelFetch(gbuf_position, q, 0);
        if (Q.w <= 0.0) continue;
        float dz = (Q.w - P.w) * inv_dz;
        float wn = pow(max(dot(n, texelFetch(gbuf_normal, q, 0).xyz), 0.0), normal_power);
        float w = exp(-float(k * k) * inv_2s2 - dz * dz) * wn;  // Gaussian in pixels x in depth
        sum += w * texelFetch(source, q, 0).r;
        wsum += w;
    }
    blurred = vec4(wsum > 0.0 ? sum / wsum : centre);
}
