#version 430
#include "include/common.glsl"
#include "include/block.glsl"
// Which pixels are shaded per pixel: edge pixels (weight over the threshold) and pixels that no
// compatible block covers, and pixels between blocks that differ a lot. They go to a compact list (atomic append). Interpolation prefers the
// continuous blocks' samples and takes edge tiles' samples only where those are missing. The
// mode image says per pixel: 1 per-pixel, 0 interpolated from continuous blocks, 0.25 from
// blocks including edge tiles' samples, -1 no geometry.
layout(local_size_x = 8, local_size_y = 8) in;
uniform sampler2D gbuf_position;
uniform sampler2D gbuf_normal;
uniform sampler2D edge_weight;
uniform sampler2D tile_position;
uniform sampler2D tile_normal;
uniform float min_block_weight;
uniform sampler2D block_irradiance;
uniform float refine;          // relative luminance spread of the used blocks above which a pixel is shaded itself

// Do the blocks this pixel would interpolate differ by more than `refine` (relative)? Then the
// indirect light changes faster than a block (near VPLs, in creases) and the pixel is shaded itself.
bool steep(ivec2 b0, vec4 w) {
    ivec2 tiles = textureSize(block_irradiance, 0);
    const ivec2 offs[4] = ivec2[4](ivec2(0, 0), ivec2(1, 0), ivec2(0, 1), ivec2(1, 1));
    float lo = 1e30, hi = 0.0;
    for (int k = 0; k < 4; ++k) {
        if (w[k] == 0.0) continue;
        vec3 e = texelFetch(block_irradiance, min(b0 + offs[k], tiles - 1), 0).rgb;
        float l = luminance(e);
        lo = min(lo, l);
        hi = max(hi, l);
    }
    return hi > lo * (1.0 + refine) + 1e-20;
}
layout(std430, binding = 3) buffer PixelList { uint count; uint pixels[]; };
layout(binding = 0, r32f) writeonly uniform image2D pixel_mode;
void main() {
    ivec2 size = textureSize(gbuf_position, 0);
    ivec2 c = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(c, size))) return;
    vec4 p = texelFetch(gbuf_position, c, 0);
    if (p.w <= 0.0) { imageStore(pixel_mode, c, vec4(-1.0)); return; }
    bool per_pixel = texelFetch(edge_weight, c, 0).r > 0.0;
    float mode = 1.0;
    if (!per_pixel) {
        ivec2 b0; vec4 w;
        vec3 n = texelFetch(gbuf_normal, c, 0).xyz;
        if (block_weights(c, p, n, tile_position, tile_normal, b0, w) >= min_block_weight) mode = 0.0;
        if (mode < 0.5 && refine > 0.0 && steep(b0, w)) mode = 1.0;
        per_pixel = mode > 0.5;
    }
    imageStore(pixel_mode, c, vec4(mode));
    if (per_pixel) {
        uint slot = atomicAdd(count, 1u);
        pixels[slot] = uint(c.x) | (uint(c.y) << 16);
    }
}
