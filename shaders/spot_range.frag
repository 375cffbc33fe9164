#version 430
#include "include/spot_range.glsl"
// The depth range (nearest, farthest window depth) of the spot atlas's tiles per SPOT_RANGE_CELL
// texels a side, then widened by SPOT_RANGE_REACH cells each way (DILATE, once along x and once
// along y): a cell then holds every texel that direct.frag's soft-shadow search reads from a
// receiver inside it, within its tile (the search's taps are clamped to their tile). The ranges
// hold a block of `cells` x `cells` per tile of `tile_size` texels, in the atlas's layout.
uniform int cells;
out vec2 range;

ivec2 cell() { return ivec2(gl_FragCoord.xy); }
ivec2 block() { return cell() / cells; }  // its tile's column and row

#ifdef DILATE
uniform sampler2D ranges;  // the pass before's ranges (nearest filtering)
uniform ivec2 dir;

void main() {
    ivec2 origin = block() * cells;
    vec2 r = vec2(1.0, 0.0);
    for (int i = -SPOT_RANGE_REACH; i <= SPOT_RANGE_REACH; ++i) {
        vec2 v = texelFetch(ranges, origin + clamp(cell() - origin + dir * i, ivec2(0), ivec2(cells - 1)), 0).rg;
        r = vec2(min(r.x, v.x), max(r.y, v.y));
    }
    range = r;
}
#else
uniform sampler2D depth;  // the spot atlas without the comparison
uniform int tile_size;

void main() {
    ivec2 tile_origin = block() * tile_size;
    ivec2 first = tile_origin + (cell() - block() * cells) * SPOT_RANGE_CELL;
    ivec2 last = tile_origin + tile_size - 1;
    vec2 r = vec2(1.0, 0.0);
    for (int y = 0; y < SPOT_RANGE_CELL; ++y)
        for (int x = 0; x < SPOT_RANGE_CELL; ++x) {
            float d = texelFetch(depth, min(first + ivec2(x, y), last), 0).r;
            r = vec2(min(r.x, d), max(r.y, d));
        }
    range = r;
}
#endif
