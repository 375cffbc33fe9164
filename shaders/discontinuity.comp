#version 430
#include "include/common.glsl"
#include "include/edges.glsl"
// Per-pixel edge weight from depth and normal deviation to the 4 neighbours (paper 3.1.1, edge AA),
// thresholded: weights under edge_threshold are removed (continuous surface). One invocation per
// TILE x TILE pixels (include/edges.glsl's window). Block mode computes the same weights in its
// tile classification's dispatch (tile_classify.comp); this pass is for edge AA without it.
layout(local_size_x = 8, local_size_y = 8) in;
uniform sampler2D gbuf_position;
uniform sampler2D gbuf_normal;
uniform float depth_threshold;
uniform float normal_threshold;
uniform float edge_threshold;
layout(binding = 0, r32f) writeonly uniform image2D edge_weight;
void main() {
    ivec2 size = textureSize(gbuf_position, 0);
    ivec2 o = ivec2(gl_GlobalInvocationID.xy) * TILE;
    if (any(greaterThanEqual(o, size))) return;
    edge_next_row(gbuf_position, gbuf_normal, size, o.x, o.y - 2);
    edge_next_row(gbuf_position, gbuf_normal, size, o.x, o.y - 1);
    for (int y = o.y; y < min(o.y + TILE, size.y); ++y) {
        edge_next_row(gbuf_position, gbuf_normal, size, o.x, y);
        float w[TILE];
        for (int x = 0; x < TILE; ++x)
            w[x] = edge_window_weight(size, ivec2(o.x + x, y), x, depth_threshold, normal_threshold, edge_threshold);
        for (int x = 0; x < TILE; ++x)
            if (o.x + x < size.x) imageStore(edge_weight, ivec2(o.x + x, y), vec4(w[x]));
    }
}
