// Block interpolation shared by the pixel-list and resolve passes: bilinear weights of the 4
// nearest block centres, keeping only block samples on the pixel's surface.
uniform int tile;
uniform float depth_threshold;
const float NORMAL_COS = 0.97;  // ~14 degrees: irradiance depends on the normal, so blocks must match it

// edge_ok: also accept the sample of an edge tile (taken at a real pixel, off the tile centre)
bool block_compatible(vec4 p, vec3 n, vec4 bp, vec4 bn, bool edge_ok) {
    if (bn.w < 0.0 || bn.w > (edge_ok ? 0.75 : 0.25)) return false;  // empty, edge (without a sample)
    if (dot(n, bn.xyz) < NORMAL_COS) return false;       // another surface orientation (or curved)
    return abs(dot(p.xyz - bp.xyz, bn.xyz)) < 4.0 * depth_threshold * p.w;  // off the block's plane
}

// Returns the sum of the kept weights w of the blocks b0 + (0|1, 0|1).
float block_weights(ivec2 c, vec4 p, vec3 n, sampler2D tile_position, sampler2D tile_normal, bool edge_ok,
                    out ivec2 b0, out vec4 w) {
    ivec2 tiles = textureSize(tile_position, 0);
    vec2 f = (vec2(c) + 0.5) / float(tile) - 0.5;
    // within half a tile of the image border there is no block centre beyond the pixel:
    // extrapolate linearly from the last two (when all four blocks are usable)
    b0 = clamp(ivec2(floor(f)), ivec2(0), max(tiles - 2, ivec2(0)));
    vec2 t = f - vec2(b0);
    const ivec2 offs[4] = ivec2[4](ivec2(0, 0), ivec2(1, 0), ivec2(0, 1), ivec2(1, 1));
    bool ok[4];
    bool all_ok = true;
    for (int k = 0; k < 4; ++k) {
        ivec2 b = min(b0 + offs[k], tiles - 1);
        ok[k] = block_compatible(p, n, texelFetch(tile_position, b, 0), texelFetch(tile_normal, b, 0), edge_ok);
        all_ok = all_ok && ok[k];
    }
    if (!all_ok) t = clamp(t, 0.0, 1.0);
    vec4 bw = vec4((1.0 - t.x) * (1.0 - t.y), t.x * (1.0 - t.y), (1.0 - t.x) * t.y, t.x * t.y);
    float sum = 0.0;
    for (int k = 0; k < 4; ++k) {
        w[k] = ok[k] ? bw[k] : 0.0;
        sum += w[k];
    }
    return sum;
}
