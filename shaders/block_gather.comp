#version 430
#include "include/vpl_transfer.glsl"
#include "include/vpl_gather.glsl"
// The block samples, GATHER_POINTS tiles of a row per invocation: the full VPL sum at each tile's
// sample position and normal, and (BLOCK_SKY) the sky's dome lights there, shadows included.
// The invocations run along the rows one after the other (a 1D dispatch), so that every lane of
// llvmpipe's 8 is busy however few groups of tiles a row has (80 tiles at 640x360, T = 8: 10
// invocations, which an 8 x 8 work group would give 16 lanes).
layout(local_size_x = 64) in;
uniform sampler2D tile_position;
uniform sampler2D tile_normal;
uniform int n_vpl;
uniform float eps;
uniform float area_clamp;
layout(binding = 0, rgba32f) writeonly uniform image2D block_irradiance;
#ifdef BLOCK_SKY
#include "include/lights.glsl"
#include "include/dir_lights.glsl"
uniform int dome_first;        // the dome lights are dir_lights[dome_first, dome_end)
uniform int dome_end;
layout(binding = 1, rgba32f) writeonly uniform image2D block_sky;
#endif
void main() {
    ivec2 tiles = textureSize(tile_position, 0);
    int groups = (tiles.x + GATHER_POINTS - 1) / GATHER_POINTS;  // per row
    int i = int(gl_GlobalInvocationID.x);
    ivec2 t0 = ivec2(i % groups * GATHER_POINTS, i / groups);
    if (t0.y >= tiles.y) return;
    vec3 x[GATHER_POINTS], n[GATHER_POINTS], e[GATHER_POINTS];
    float sampled[GATHER_POINTS];
    for (int k = 0; k < GATHER_POINTS; ++k) {
        ivec2 t = min(t0 + ivec2(k, 0), tiles - 1);
        vec4 bn = texelFetch(tile_normal, t, 0);
        // empty tiles and edge tiles without a sample get 0 (n = 0 receives nothing)
        sampled[k] = (bn.w < 0.0 || bn.w > 0.75) ? 0.0 : 1.0;
        x[k] = sampled[k] > 0.0 ? texelFetch(tile_position, t, 0).xyz : vec3(0.0);
        n[k] = sampled[k] > 0.0 ? bn.xyz : vec3(0.0);
        e[k] = vec3(0.0);
    }
    vpl_gather(x, n, e, n_vpl, eps, area_clamp);
    for (int k = 0; k < GATHER_POINTS; ++k)
        if (t0.x + k < tiles.x) imageStore(block_irradiance, t0 + ivec2(k, 0), vec4(e[k], sampled[k]));
#ifdef BLOCK_SKY
    for (int k = 0; k < GATHER_POINTS; ++k) e[k] = vec3(0.0);
    dome_gather(x, n, n, e, dome_first, dome_end);  // a block sample's offset: its own (averaged) normal
    for (int k = 0; k < GATHER_POINTS; ++k)
        if (t0.x + k < tiles.x) imageStore(block_sky, t0 + ivec2(k, 0), vec4(e[k], sampled[k]));
#endif
}
