#version 430
#include "include/block.glsl"
// Which pixels are shaded per pixel: edge pixels (weight over the threshold) and pixels that no
// compatible block covers. They go to a compact list (atomic append). Interpolation prefers the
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
        if (block_weights(c, p, n, tile_position, tile_normal, false, b0, w) >= min_block_weight) mode = 0.0;
        else if (block_weights(c, p, n, tile_position, tile_normal, true, b0, w) >= min_block_weight) mode = 0.25;
        per_pixel = mode > 0.5;
    }
    imageStore(pixel_mode, c, vec4(mode));
    if (per_pixel) {
        uint slot = atomicAdd(count, 1u);
        pixels[slot] = uint(c.x) | (uint(c.y) << 16);
    }
}
