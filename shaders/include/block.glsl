// Block interpolation (pixel_list.comp): weights of the 4 nearest block
// samples, keeping only samples on the pixel's surface.
//   tile_position: xyz sample position, w = -1 for a block average (continuous tile, its sample
//                  sits at the tile centre), 1 + the sample pixel's offset in the tile (x + 32 y)
//                  for an edge tile's sample, 0 (xyz 0) for a tile without a sample (empty, or
//                  edge without a sample): the buffer view blanks those, and a sample at the
//                  tile's pixel (0, 0) is not one of them
//   tile_normal:   xyz sample normal, w = 0 continuous, 0.5 edge tile with a sample, 1 edge, -1 empty
uniform int tile;
uniform float depth_threshold;
const float NORMAL_COS = 0.97;  // ~14 degrees: irradiance depends on the normal, so samples must match it
const float PLANE_TOL = 1.0;    // x depth_threshold x depth: parallel surfaces behind one another differ

// Pixel coordinates (centre) of block b's sample in an image of `size` pixels. A block average
// sits at the centre of the tile's part inside the image (a partial tile at the right or top
// border averages its pixels there, not at the full tile's centre past the border); where a tile
// has no sample, the same (unused).
vec2 sample_position(ivec2 b, vec4 bp, ivec2 size) {
    if (bp.w <= 0.0) return 0.5 * vec2(b * tile + min((b + 1) * tile, size));
    float k = bp.w - 1.0;
    float ly = floor(k / 32.0);
    return vec2(b * tile) + vec2(k - 32.0 * ly, ly) + 0.5;
}

// The lower-left block of the 4 a pixel interpolates: the same for every pixel of a row from
// T/2 + k T to T/2 + (k + 1) T - 1 (and for the border pixels beside them).
ivec2 block_origin(ivec2 c, ivec2 tiles) {
    vec2 f = (vec2(c) + 0.5) / float(tile) - 0.5;
    return clamp(ivec2(floor(f)), ivec2(0), max(tiles - 2, ivec2(0)));
}

const ivec2 BLOCK_OFFSETS[4] = ivec2[4](ivec2(0, 0), ivec2(1, 0), ivec2(0, 1), ivec2(1, 1));

// The 4 blocks b0 + (0|1, 0|1) that a row segment of pixels interpolates (pixel_list.comp):
// their samples and what depends on the samples alone, found once for the segment.
struct Blocks {
    ivec2 b0;
    vec4 bp[4];         // tile_position
    vec4 bn[4];         // tile_normal
    vec2 s[4];          // the samples' pixel coordinates (centre)
    vec2 span_inv;      // 1 / (s[3] - s[0]), the bilinear weights' scale (0 across a single row or
                        // column of tiles: its blocks twice, at one position, t 0 there)
    bool usable[4];     // not empty, and not an edge tile without a sample
    bool averages;      // all four are block averages (continuous tiles)
};

Blocks fetch_blocks(ivec2 b0, ivec2 size, ivec2 tiles, sampler2D tile_position, sampler2D tile_normal) {
    Blocks B;
    B.b0 = b0;
    B.averages = true;
    for (int k = 0; k < 4; ++k) {
        ivec2 b = min(b0 + BLOCK_OFFSETS[k], tiles - 1);
        B.bp[k] = texelFetch(tile_position, b, 0);
        B.bn[k] = texelFetch(tile_normal, b, 0);
        B.s[k] = sample_position(b, B.bp[k], size);
        B.usable[k] = !(B.bn[k].w < 0.0 || B.bn[k].w > 0.75);
        B.averages = B.averages && B.bn[k].w == 0.0;
    }
    vec2 d = B.s[3] - B.s[0];
    B.span_inv = step(vec2(0.5), d) / max(d, vec2(1.0));
    return B;
}

// Is block k's sample on the surface of pixel p with normal n?
bool block_compatible(vec4 p, vec3 n, Blocks B, int k) {
    return B.usable[k]
        && dot(n, B.bn[k].xyz) >= NORMAL_COS  // not another surface orientation (or curved)
        && abs(dot(p.xyz - B.bp[k].xyz, B.bn[k].xyz)) < PLANE_TOL * depth_threshold * p.w;  // on the sample's plane
}

// Returns the sum of the kept weights w of the blocks B at pixel c. When all four samples are
// block averages compatible with the pixel the weights are bilinear between the samples'
// positions (extrapolated linearly past the outer samples, within half a tile of the image
// border); otherwise tent weights over the samples' real positions, compatible ones only.
float block_weights(ivec2 c, vec4 p, vec3 n, Blocks B, out vec4 w) {
    vec2 pc = vec2(c) + 0.5;
    bool ok[4];
    bool regular = B.averages;
    for (int k = 0; k < 4; ++k) {
        ok[k] = block_compatible(p, n, B, k);
        regular = regular && ok[k];
    }
    float sum = 0.0;
    if (regular) {
        vec2 t = (pc - B.s[0]) * B.span_inv;
        w = vec4((1.0 - t.x) * (1.0 - t.y), t.x * (1.0 - t.y), (1.0 - t.x) * t.y, t.x * t.y);
        return 1.0;
    }
    for (int k = 0; k < 4; ++k) {
        vec2 d = abs(pc - B.s[k]) / float(tile);
        w[k] = ok[k] ? max(1.0 - d.x, 0.0) * max(1.0 - d.y, 0.0) : 0.0;
        sum += w[k];
    }
    return sum;
}
