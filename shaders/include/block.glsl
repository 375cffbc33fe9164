// Block interpolation (pixel_list.comp): weights of the 4 nearest block
// samples, keeping only samples on the pixel's surface.
//   tile_position: xyz sample position, w = -1 for a block average (continuous tile, its sample
//                  sits at the tile centre), else the sample pixel's offset in the tile (x + 32 y)
//   tile_normal:   xyz sample normal, w = 0 continuous, 0.5 edge tile with a sample, 1 edge, -1 empty
uniform int tile;
uniform float depth_threshold;
const float NORMAL_COS = 0.97;  // ~14 degrees: irradiance depends on the normal, so samples must match it
const float PLANE_TOL = 1.0;    // x depth_threshold x depth: parallel surfaces behind one another differ

bool block_compatible(vec4 p, vec3 n, vec4 bp, vec4 bn) {
    if (bn.w < 0.0 || bn.w > 0.75) return false;        // empty, or an edge tile without a sample
    if (dot(n, bn.xyz) < NORMAL_COS) return false;       // another surface orientation (or curved)
    return abs(dot(p.xyz - bp.xyz, bn.xyz)) < PLANE_TOL * depth_threshold * p.w;  // off the sample's plane
}

// Pixel coordinates (centre) of block b's sample.
vec2 sample_position(ivec2 b, vec4 bp) {
    if (bp.w < 0.0) return (vec2(b) + 0.5) * float(tile);
    float k = bp.w;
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

// The samples of the blocks b0 + (0|1, 0|1).
void fetch_blocks(ivec2 b0, ivec2 tiles, sampler2D tile_position, sampler2D tile_normal,
                  out vec4 bp[4], out vec4 bn[4]) {
    for (int k = 0; k < 4; ++k) {
        ivec2 b = min(b0 + BLOCK_OFFSETS[k], tiles - 1);
        bp[k] = texelFetch(tile_position, b, 0);
        bn[k] = texelFetch(tile_normal, b, 0);
    }
}

// Returns the sum of the kept weights w of the blocks b0 + (0|1, 0|1) (their samples bp, bn from
// fetch_blocks). When all four samples are usable block averages the weights are bilinear
// (extrapolated linearly within half a tile of the image border); otherwise tent weights over
// the samples' real positions, compatible ones only.
float block_weights(ivec2 c, vec4 p, vec3 n, ivec2 b0, ivec2 tiles, vec4 bp[4], vec4 bn[4], out vec4 w) {
    vec2 f = (vec2(c) + 0.5) / float(tile) - 0.5;
    bool ok[4];
    vec2 s[4];
    bool regular = true;
    for (int k = 0; k < 4; ++k) {
        ok[k] = block_compatible(p, n, bp[k], bn[k]);
        s[k] = sample_position(min(b0 + BLOCK_OFFSETS[k], tiles - 1), bp[k]);
        regular = regular && ok[k] && bn[k].w == 0.0;
    }
    float sum = 0.0;
    if (regular) {
        vec2 t = f - vec2(b0);
        w = vec4((1.0 - t.x) * (1.0 - t.y), t.x * (1.0 - t.y), (1.0 - t.x) * t.y, t.x * t.y);
        return 1.0;
    }
    vec2 pc = vec2(c) + 0.5;
    for (int k = 0; k < 4; ++k) {
        vec2 d = abs(pc - s[k]) / float(tile);
        w[k] = ok[k] ? max(1.0 - d.x, 0.0) * max(1.0 - d.y, 0.0) : 0.0;
        sum += w[k];
    }
    return sum;
}
