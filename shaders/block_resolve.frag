#version 430
#include "include/block.glsl"
// Block-mode indirect irradiance per pixel: per-pixel results where the mode says so, else the
// bilinear interpolation of the compatible continuous blocks' irradiance (no block edges show).
uniform sampler2D gbuf_position;
uniform sampler2D gbuf_normal;
uniform sampler2D tile_position;
uniform sampler2D tile_normal;
uniform sampler2D block_irradiance;
uniform sampler2D pixel_mode;
uniform sampler2D e_indirect_pixel;
out vec4 e_indirect;
void main() {
    ivec2 c = ivec2(gl_FragCoord.xy);
    float mode = texelFetch(pixel_mode, c, 0).r;
    if (mode < 0.0) { e_indirect = vec4(0.0); return; }
    if (mode > 0.5) { e_indirect = texelFetch(e_indirect_pixel, c, 0); return; }
    vec4 p = texelFetch(gbuf_position, c, 0);
    vec3 n = texelFetch(gbuf_normal, c, 0).xyz;
    ivec2 b0; vec4 w;
    float sum = block_weights(c, p, n, tile_position, tile_normal, b0, w);
    ivec2 tiles = textureSize(tile_position, 0);
    const ivec2 offs[4] = ivec2[4](ivec2(0, 0), ivec2(1, 0), ivec2(0, 1), ivec2(1, 1));
    vec3 e = vec3(0.0);
    for (int k = 0; k < 4; ++k)
        if (w[k] != 0.0) e += w[k] * texelFetch(block_irradiance, min(b0 + offs[k], tiles - 1), 0).rgb;
    e_indirect = vec4(e / sum, 1.0);
}
