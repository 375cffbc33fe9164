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

#ifdef TILE
// The weights of a TILE x TILE region of pixels at o, row by row (discontinuity.comp,
// tile_classify.comp): a window of three G-buffer rows slides up the region, so that each pixel
// and neighbour is fetched once per region (texel fetches are per lane on llvmpipe). A row of
// the window holds columns o.x - 1 .. o.x + TILE, clamped into the image; edge_next_row(.., y)
// for y = o.y - 2 and o.y - 1 fills it for the region's first row.
// The caller's loop over a row's TILE pixels must index an array of exactly TILE entries and
// store nothing (the stores in a loop after it): NIR unrolls such a loop, so that the window's
// indices are constants and its arrays stay in registers (indexed at run time they are memory,
// per lane: ~3x slower on llvmpipe).
vec4 edge_p0[TILE + 2], edge_p1[TILE + 2], edge_p2[TILE + 2];  // gbuf_position of rows y - 1, y, y + 1
vec3 edge_n0[TILE + 2], edge_n1[TILE + 2], edge_n2[TILE + 2];  // gbuf_normal

// Move the window up one row and fetch image row y + 1 (the new top row) into it.
void edge_next_row(sampler2D gbuf_position, sampler2D gbuf_normal, ivec2 size, int x0, int y) {
    for (int i = 0; i < TILE + 2; ++i) {
        edge_p0[i] = edge_p1[i];
        edge_n0[i] = edge_n1[i];
        edge_p1[i] = edge_p2[i];
        edge_n1[i] = edge_n2[i];
        ivec2 q = ivec2(clamp(x0 - 1 + i, 0, size.x - 1), clamp(y + 1, 0, size.y - 1));
        edge_p2[i] = texelFetch(gbuf_position, q, 0);
        edge_n2[i] = texelFetch(gbuf_normal, q, 0).xyz;
    }
}

// The weight of pixel c, column x of the window's middle row, from its 4 neighbours (those in
// the image): thresholded, 0 where there is no geometry.
float edge_window_weight(ivec2 size, ivec2 c, int x, float depth_threshold, float normal_threshold,
                         float edge_threshold) {
    vec4 p = edge_p1[x + 1];
    vec3 n = edge_n1[x + 1];
    float v = 0.0;
    if (c.x + 1 < size.x) v = max(v, edge_term(p, n, edge_p1[x + 2], edge_n1[x + 2], depth_threshold, normal_threshold));
    if (c.x > 0) v = max(v, edge_term(p, n, edge_p1[x], edge_n1[x], depth_threshold, normal_threshold));
    if (c.y + 1 < size.y) v = max(v, edge_term(p, n, edge_p2[x + 1], edge_n2[x + 1], depth_threshold, normal_threshold));
    if (c.y > 0) v = max(v, edge_term(p, n, edge_p0[x + 1], edge_n0[x + 1], depth_threshold, normal_threshold));
    return p.w <= 0.0 ? 0.0 : (v > edge_threshold ? v : 0.0);
}
#endif
