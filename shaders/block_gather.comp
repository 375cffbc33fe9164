#version 430
#include "include/vpl_transfer.glsl"
// One invocation per tile with a block sample: the full VPL sum at its position and normal, and
// (BLOCK_SKY) the sky's dome lights there, shadows included.
layout(local_size_x = 8, local_size_y = 8) in;
uniform sampler2D tile_position;
uniform sampler2D tile_normal;
uniform int n_vpl;
uniform float eps;
uniform float area_clamp;
#ifdef MAX_VPLS_UBO
layout(std140, binding = 2) uniform VplBlock { Vpl vpls[MAX_VPLS_UBO]; };  // faster on llvmpipe
#else
layout(std430, binding = 2) readonly buffer Vpls { Vpl vpls[]; };
#endif
layout(binding = 0, rgba32f) writeonly uniform image2D block_irradiance;
#ifdef BLOCK_SKY
#include "include/lights.glsl"
#include "include/dir_lights.glsl"
uniform int dome_first;        // the dome lights are dir_lights[dome_first, dome_end)
uniform int dome_end;
layout(binding = 1, rgba32f) writeonly uniform image2D block_sky;
#endif
void main() {
    ivec2 t = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(t, textureSize(tile_position, 0)))) return;
    vec4 bn = texelFetch(tile_normal, t, 0);
    if (bn.w < 0.0 || bn.w > 0.75) {
        imageStore(block_irradiance, t, vec4(0.0));
#ifdef BLOCK_SKY
        imageStore(block_sky, t, vec4(0.0));
#endif
        return;
    }
    vec3 x = texelFetch(tile_position, t, 0).xyz;
    vec3 e = vec3(0.0);
    for (int i = 0; i < n_vpl; ++i)
        e += vpls[i].flux.rgb * vpl_transfer(x, bn.xyz, vpls[i].position.xyz, vpls[i].normal.xyz, vpl_eps(vpls[i], eps, area_clamp));
    imageStore(block_irradiance, t, vec4(e, 1.0));
#ifdef BLOCK_SKY
    imageStore(block_sky, t, vec4(dome_irradiance(x, bn.xyz, dome_first, dome_end), 1.0));
#endif
}
