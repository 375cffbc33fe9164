#version 430
#include "include/common.glsl"
#include "include/edges.glsl"
// Per-pixel edge weight from depth and normal deviation to the 4 neighbours (paper 3.1.1, edge AA),
// thresholded: weights under edge_threshold are removed (continuous surface).
uniform sampler2D gbuf_position;
uniform sampler2D gbuf_normal;
uniform float depth_threshold;
uniform float normal_threshold;
uniform float edge_threshold;
out vec4 edge_weight;
void main() {
    ivec2 c = ivec2(gl_FragCoord.xy);
    ivec2 size = textureSize(gbuf_position, 0);
    vec4 p = texelFetch(gbuf_position, c, 0);
    if (p.w <= 0.0) { edge_weight = vec4(0.0); return; }
    vec3 n = texelFetch(gbuf_normal, c, 0).xyz;
    float w = 0.0;
    const ivec2 offs[4] = ivec2[4](ivec2(1, 0), ivec2(-1, 0), ivec2(0, 1), ivec2(0, -1));
    for (int k = 0; k < 4; ++k) {
        ivec2 q = c + offs[k];
        if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, size))) continue;
        w = max(w, edge_term(p, n, texelFetch(gbuf_position, q, 0), texelFetch(gbuf_normal, q, 0).xyz,
                             depth_threshold, normal_threshold));
    }
    edge_weight = vec4(w > edge_threshold ? w : 0.0);
}
