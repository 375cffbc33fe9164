#version 430
#include "include/common.glsl"
#include "include/block.glsl"
#include "include/points.glsl"
// Block-mode indirect irradiance of every pixel that blocks can give, and the list of the rest.
// A pixel is shaded per pixel (appended to a compact list) when it is an edge pixel (weight
// over the threshold), when no compatible block covers it, or when the blocks it would
// interpolate differ a lot (refine). Every other pixel gets the interpolation of its compatible
// blocks' irradiance written here; the listed ones are written by pixel_gather.comp. Nothing else
// writes e_indirect in block mode, so a pixel both skip stays as the caller cleared it (NaN).
// With BLOCK_SKY the dome lights are interpolated from the blocks into e_direct too, except at
// the listed pixels and where the blocks' dome light differs too much; those pixels go on a
// second list (dome.comp shades them).
// The mode image says per pixel: 1 per-pixel, 0 interpolated, 0.5 interpolated but the sky per
// pixel (BLOCK_SKY), -1 no geometry.
// One invocation per `segment` pixels of a row that interpolate the same 4 blocks (segment
// divides the tile size; segments start at tile/2 + k segment), so the blocks' samples and
// irradiance are fetched once for all of them (texel fetches are per lane on llvmpipe), with what
// depends on the blocks alone (include/block.glsl: Blocks), and a segment's listed pixels take
// one atomic per list. (llvmpipe runs an if's body for all 8 lanes of a vector whatever the
// condition, so the work of a pixel is the same listed or not: only shared work saves.)
layout(local_size_x = 8, local_size_y = 8) in;
uniform int segment;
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
// where it changes too fast between blocks, or no block covers, go to a second list
uniform sampler2D block_sky;
layout(binding = 2, rgba32f) uniform image2D e_direct;
layout(std430, binding = 4) buffer SkyList { uint sky_count; uint sky_pixels[]; };
#endif

// Do the blocks a pixel would interpolate (luminances lo..hi) differ by more than `refine`
// (relative)? Then the light changes faster than a block (near VPLs, in creases, at the sky's
// shadow edges) and the pixel is shaded itself.
bool steep(float lo, float hi) { return refine > 0.0 && hi > lo * (1.0 + refine) + 1e-20; }

// The values of the blocks one segment interpolates, and their luminances.
struct BlockValues {
    vec3 irradiance[4];
    float lum[4];
#ifdef BLOCK_SKY
    vec3 sky[4];
    float lum_sky[4];
#endif
};

// Shade pixel c from the blocks B (values V); listed and sky_listed: does it go on the list
// (the indirect light and the dome lights per pixel) and on the sky's list (the dome lights).
void shade_pixel(ivec2 c, Blocks B, BlockValues V, out bool listed, out bool sky_listed) {
    vec4 p = texelFetch(gbuf_position, c, 0);
    bool geometry = p.w > 0.0;
    bool edge = texelFetch(edge_weight, c, 0).r > 0.0;
    bool per_pixel = edge;     // the indirect light (and the dome lights) per pixel: the first list
    vec4 e_interpolated = vec4(0.0);
#ifdef BLOCK_SKY
    bool sky_per_pixel = true; // the dome lights per pixel: the second list
    vec4 sky_interpolated = vec4(0.0);
#endif
    // Edge pixels take the dome lights per pixel too: creases are where the sky's visibility
    // changes within a pixel or two (contact shadows), which blocks beside them cannot see.
    if (!edge) {
        vec4 w;
        vec3 n = texelFetch(gbuf_normal, c, 0).xyz;
        float sum = block_weights(c, p, n, B, w);
        bool covered = sum >= min_block_weight;
        per_pixel = per_pixel || !covered;
        if (covered) {
            // the blocks' irradiance, and whether they differ too much (steep)
            vec3 e = vec3(0.0);
            float lo = 1e30, hi = 0.0;
#ifdef BLOCK_SKY
            vec3 es = vec3(0.0);
            float lo_s = 1e30, hi_s = 0.0;
#endif
            for (int k = 0; k < 4; ++k) {
                if (w[k] == 0.0) continue;
                e += w[k] * V.irradiance[k];
                lo = min(lo, V.lum[k]);
                hi = max(hi, V.lum[k]);
#ifdef BLOCK_SKY
                es += w[k] * V.sky[k];
                lo_s = min(lo_s, V.lum_sky[k]);
                hi_s = max(hi_s, V.lum_sky[k]);
#endif
            }
            per_pixel = steep(lo, hi);
            e_interpolated = vec4(e / sum, 1.0);
#ifdef BLOCK_SKY
            sky_per_pixel = per_pixel || steep(lo_s, hi_s);
            sky_interpolated = vec4(es / sum, 0.0);
#endif
        }
    }
    // One store per image, for sky and geometry alike: on llvmpipe a store is a loop over the
    // lanes, which costs at every store in the code, storing or not.
    if (!geometry || !per_pixel) imageStore(e_indirect, c, geometry ? e_interpolated : vec4(0.0));
    listed = geometry && per_pixel;
#ifdef BLOCK_SKY
    if (geometry && !sky_per_pixel) imageStore(e_direct, c, imageLoad(e_direct, c) + sky_interpolated);
    float mode = per_pixel ? 1.0 : (sky_per_pixel ? 0.5 : 0.0);
    sky_listed = geometry && sky_per_pixel;
#else
    float mode = per_pixel ? 1.0 : 0.0;
#endif
    imageStore(pixel_mode, c, vec4(geometry ? mode : -1.0));
}

// Append the pixels (x0 + k, y) of bit k of `bits` to a list: one atomic for all of them
// (atomics are per lane, and slow, on llvmpipe).
#define APPEND(count, list, bits, x0, y) \
    if (bits != 0u) { \
        uint at = atomicAdd(count, uint(bitCount(bits))); \
        for (uint b = bits; b != 0u; b &= b - 1u) list[at++] = pack_pixel(ivec2(x0 + findLSB(b), y)); \
    }

void main() {
    ivec2 size = textureSize(gbuf_position, 0);
    int y = int(gl_GlobalInvocationID.y);
    int x0 = int(gl_GlobalInvocationID.x) * segment - (tile / 2) % segment;
    if (y >= size.y || max(x0, 0) >= size.x) return;
    ivec2 tiles = textureSize(tile_position, 0);
    Blocks B = fetch_blocks(block_origin(ivec2(max(x0, 0), y), tiles), size, tiles, tile_position,
                            tile_normal);
    BlockValues V;
    for (int k = 0; k < 4; ++k) {
        ivec2 b = min(B.b0 + BLOCK_OFFSETS[k], tiles - 1);
        V.irradiance[k] = texelFetch(block_irradiance, b, 0).rgb;
        V.lum[k] = luminance(V.irradiance[k]);
#ifdef BLOCK_SKY
        V.sky[k] = texelFetch(block_sky, b, 0).rgb;
        V.lum_sky[k] = luminance(V.sky[k]);
#endif
    }
    uint listed = 0u, sky_listed = 0u;  // bit k: pixel x0 + k goes on the list
    for (int k = 0; k < segment; ++k) {
        int x = x0 + k;
        if (x < 0 || x >= size.x) continue;
        bool l, ls;
        shade_pixel(ivec2(x, y), B, V, l, ls);
        listed |= uint(l) << k;
        sky_listed |= uint(ls) << k;
    }
    APPEND(count, pixels, listed, x0, y)
#ifdef BLOCK_SKY
    APPEND(sky_count, sky_pixels, sky_listed, x0, y)
#endif
}
