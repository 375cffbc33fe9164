#version 430
#include "include/common.glsl"
#include "include/block.glsl"
// Block-mode indirect irradiance of every pixel that blocks can give, and the list of the rest.
// A pixel is shaded per pixel (appended to a compact list, atomic) when it is an edge pixel (weight
// over the threshold), when no compatible block covers it, or when the blocks it would
// interpolate differ a lot (refine). Every other pixel gets the interpolation of its compatible
// blocks' irradiance written here; the listed ones are written by pixel_gather.comp. Nothing else
// writes e_indirect in block mode, so a pixel both skip stays as the caller cleared it (NaN).
// The mode image says per pixel: 1 per-pixel, 0 interpolated, 0.5 interpolated but the sky per
// pixel (BLOCK_SKY), -1 no geometry.
layout(local_size_x = 8, local_size_y = 8) in;
uniform sampler2D gbuf_position;
uniform sampler2D gbuf_normal;
uniform sampler2D edge_weight;
uniform sampler2D tile_position;
uniform sampler2D tile_normal;
uniform float min_block_weight;
uniform sampler2D block_irradiance;
uniform float refine;          // relative luminance spread of the used blocks above which a pixel is shaded itself

layout(std430, binding = 3) buffer PixelList { uint count; uint pixels[]; };
layout(binding = 0, r32f) writeonly uniform image2D pixel_mode;
layout(binding = 1, rgba32f) writeonly uniform image2D e_indirect;
#ifdef BLOCK_SKY
// the blocks' dome-light irradiance, interpolated like the VPLs' and added to e_direct; pixels
// where only it changes too fast between blocks go to a second list (sky per pixel only)
uniform sampler2D block_sky;
layout(binding = 2, rgba32f) uniform image2D e_direct;
layout(std430, binding = 4) buffer SkyList { uint sky_count; uint sky_pixels[]; };
#endif

// Do the blocks a pixel would interpolate (luminances lo..hi) differ by more than `refine`
// (relative)? Then the light changes faster than a block (near VPLs, in creases, at the sky's
// shadow edges) and the pixel is shaded itself.
bool steep(float lo, float hi) { return refine > 0.0 && hi > lo * (1.0 + refine) + 1e-20; }

uint pack_pixel(ivec2 c) { return uint(c.x) | (uint(c.y) << 16); }

void main() {
    ivec2 size = textureSize(gbuf_position, 0);
    ivec2 c = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(c, size))) return;
    vec4 p = texelFetch(gbuf_position, c, 0);
    if (p.w <= 0.0) {
        imageStore(pixel_mode, c, vec4(-1.0));
        imageStore(e_indirect, c, vec4(0.0));
        return;
    }
    bool per_pixel = texelFetch(edge_weight, c, 0).r > 0.0;
    float mode = 0.0;
    if (!per_pixel) {
        ivec2 b0; vec4 w;
        vec3 n = texelFetch(gbuf_normal, c, 0).xyz;
        float sum = block_weights(c, p, n, tile_position, tile_normal, b0, w);
        per_pixel = sum < min_block_weight;
        if (!per_pixel) {
            // the blocks' irradiance, and whether they differ too much (steep)
            ivec2 tiles = textureSize(block_irradiance, 0);
            const ivec2 offs[4] = ivec2[4](ivec2(0, 0), ivec2(1, 0), ivec2(0, 1), ivec2(1, 1));
            vec3 e = vec3(0.0);
            float lo = 1e30, hi = 0.0;
#ifdef BLOCK_SKY
            vec3 es = vec3(0.0);
            float lo_s = 1e30, hi_s = 0.0;
#endif
            for (int k = 0; k < 4; ++k) {
                if (w[k] == 0.0) continue;
                ivec2 bk = min(b0 + offs[k], tiles - 1);
                vec3 b = texelFetch(block_irradiance, bk, 0).rgb;
                e += w[k] * b;
                float l = luminance(b);
                lo = min(lo, l);
                hi = max(hi, l);
#ifdef BLOCK_SKY
                vec3 bs = texelFetch(block_sky, bk, 0).rgb;
                es += w[k] * bs;
                float ls = luminance(bs);
                lo_s = min(lo_s, ls);
                hi_s = max(hi_s, ls);
#endif
            }
            per_pixel = steep(lo, hi);
            if (!per_pixel) imageStore(e_indirect, c, vec4(e / sum, 1.0));
#ifdef BLOCK_SKY
            if (!per_pixel) {
                if (steep(lo_s, hi_s)) {
                    sky_pixels[atomicAdd(sky_count, 1u)] = pack_pixel(c);
                    mode = 0.5;
                } else {
                    imageStore(e_direct, c, imageLoad(e_direct, c) + vec4(es / sum, 0.0));
                }
            }
#endif
        }
    }
    imageStore(pixel_mode, c, vec4(per_pixel ? 1.0 : mode));
    if (per_pixel) {
        pixels[atomicAdd(count, 1u)] = pack_pixel(c);
    }
}
