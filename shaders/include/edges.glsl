// Geometric discontinuity weight of a pixel against one neighbour (mirrored by
// app/passes/block.py:edge_weights). Depth deviation: the neighbour's distance from the pixel's
// tangent plane relative to the pixel's view depth, over depth_threshold; normal deviation:
// (1 - n.n') over normal_threshold. The weight is the larger, clamped to [0, 1]; a neighbour
// without geometry counts 1.
float edge_term(vec4 p, vec3 n, vec4 q, vec3 nq, float depth_threshold, float normal_threshold) {
    if (q.w <= 0.0) return 1.0;
    float plane = abs(dot(q.xyz - p.xyz, n)) / (p.w * depth_threshold);
    float bend = (1.0 - dot(n, nq)) / normal_threshold;
    return clamp(max(plane, bend), 0.0, 1.0);
}
