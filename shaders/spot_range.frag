#version 430
#include "include/spot_range.glsl"
// The depth range (nearest, farthest window depth) of one spot-atlas tile per SPOT_RANGE_CELL
// texels a side, then widened by SPOT_RANGE_REACH cells each way (DILATE, once along x and once
// along y): a cell then holds every texel that direct.frag's soft-shadow search reads from a
// receiver inside it, within the tile (the search's taps are clamped to their tile). Drawn over
// the tile's block of cells: block_origin its first cell, cells its cells a side.
uniform ivec2 block_origin;
uniform int cells;
out vec2 range;
#ifdef DILATE
uniform sampler2D ranges;  // the pass before's ranges (nearest filtering)
uniform ivec2 dir;

void main() {
    ivec2 c = ivec2(gl_FragCoord.xy) - block_origin;
    vec2 r = vec2(1.0, 0.0);
    for (int i = -SPOT_RANGE_REACH; i <= SPOT_RANGE_REACH; ++i) {
        vec2 v = texelFetch(ranges, block_origin + clamp(c + dir * i, ivec2(0), ivec2(cells - 1)), 0).rg;
        r = vec2(min(r.x, v.x), max(r.y, v.y));
    }
    range = r;
}
#else
uniform sampler2D depth;  // the spot atlas without the comparison
uniform ivec2 tile_origin;  // the tile's first texel
uniform int tile_size;      // its texels a side

void main() {
    ivec2 first = tile_origin + (ivec2(gl_FragCoord.xy) - block_origin) * SPOT_RANGE_CELL;
    ivec2 last = ivec2(tile_origin + tile_size - 1);
    vec2 r = vec2(1.0, 0.0);
    for (int y = 0; y < SPOT_RANGE_CELL; ++y)
        for (int x = 0; x < SPOT_RANGE_CELL; ++x) {
            float d = texelFetch(depth, min(first + ivec2(x, y), last), 0).r;
            r = vec2(min(r.x, d), max(r.y, d));
        }
    range = r;
}
#endif
