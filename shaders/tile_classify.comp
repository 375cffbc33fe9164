#version 430
#include "include/common.glsl"
#include "include/edges.glsl"
// One invocation per T x T tile (no shared-memory reduction: barriers are slow on llvmpipe):
// the discontinuity weights of its pixels (the same as discontinuity.comp's, written to
// edge_weight for the list pass, edge AA and --buffers), then "edge" when any pixel's weight is
// over the threshold, else "continuous". A continuous tile's block sample is its block-averaged
// position and normal; an edge tile's is the non-edge pixel nearest the tile centre (if it has
// one), so that pixels on that surface can still interpolate instead of being shaded one by one.
// The tile's rows slide through a window of three G-buffer rows (include/edges.glsl): each
// pixel is fetched once for its weight, its neighbours' and the tile's sums.
layout(local_size_x = 8, local_size_y = 8) in;
uniform sampler2D gbuf_position;
uniform sampler2D gbuf_normal;
uniform float depth_threshold;
uniform float normal_threshold;
uniform float edge_threshold;
layout(binding = 0, rgba32f) writeonly uniform image2D tile_position;  // xyz sample position, w see block.glsl
layout(binding = 1, rgba32f) writeonly uniform image2D tile_normal;    // xyz sample normal; w: 0 continuous,
                                                                      // 0.5 edge with a sample, 1 edge, -1 empty
layout(binding = 2, r32f) writeonly uniform image2D edge_weight;
void main() {
    ivec2 size = textureSize(gbuf_position, 0);
    ivec2 t = ivec2(gl_GlobalInvocationID.xy);
    ivec2 tiles = (size + TILE - 1) / TILE;
    if (any(greaterThanEqual(t, tiles))) return;
    ivec2 o = t * TILE;
    vec4 sum_p = vec4(0.0);
    vec3 sum_n = vec3(0.0);
    float count = 0.0;
    bool edge = false;
    float best = 1e30;
    ivec2 best_q = ivec2(-1);
    edge_next_row(gbuf_position, gbuf_normal, size, o.x, o.y - 2);
    edge_next_row(gbuf_position, gbuf_normal, size, o.x, o.y - 1);
    for (int y = 0; y < min(TILE, size.y - o.y); ++y) {
        edge_next_row(gbuf_position, gbuf_normal, size, o.x, o.y + y);
        float w[TILE];
        for (int x = 0; x < TILE; ++x) {
            ivec2 q = o + ivec2(x, y);
            w[x] = edge_window_weight(size, q, x, depth_threshold, normal_threshold, edge_threshold);
            vec4 P = edge_p1[x + 1];
            if (q.x < size.x && P.w > 0.0) {
                sum_p += P;
                sum_n += edge_n1[x + 1];
                count += 1.0;
                if (w[x] > 0.0) {
                    edge = true;
                } else {
                    vec2 d = vec2(x, y) + 0.5 - 0.5 * float(TILE);
                    float key = dot(d, d);
                    if (key < best) { best = key; best_q = q; }
                }
            }
        }
        for (int x = 0; x < TILE; ++x)
            if (o.x + x < size.x) imageStore(edge_weight, o + ivec2(x, y), vec4(w[x]));
    }
    if (count < 0.5) {
        imageStore(tile_position, t, vec4(0.0));
        imageStore(tile_normal, t, vec4(0.0, 0.0, 0.0, -1.0));
    } else if (!edge) {
        float len = length(sum_n);
        imageStore(tile_position, t, vec4(sum_p.xyz / count, -1.0));  // w -1: the sample sits at the centre
        imageStore(tile_normal, t, vec4(len > 0.0 ? sum_n / len : vec3(0.0, 1.0, 0.0), 0.0));
    } else if (best_q.x >= 0) {
        ivec2 l = best_q - t * TILE;
        imageStore(tile_position, t, vec4(texelFetch(gbuf_position, best_q, 0).xyz, float(1 + l.x + 32 * l.y)));
        imageStore(tile_normal, t, vec4(normalize(texelFetch(gbuf_normal, best_q, 0).xyz), 0.5));
    } else {
        imageStore(tile_position, t, vec4(0.0));
        imageStore(tile_normal, t, vec4(0.0, 0.0, 0.0, 1.0));
    }
}
