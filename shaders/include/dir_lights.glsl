// The directional lights (sun + the sky's dome lights) with their shadow-atlas lookups, shared by
// the direct pass and, in block mode, the block passes that shade the dome lights per block.
// Needs include/lights.glsl. The records come from app/passes/direct.py (binding 0).
uniform sampler2DShadow shadow_atlas;
uniform vec2 atlas_texel;      // 1 / atlas size
uniform float shadow_bias;     // in shadow texels
#ifdef SHADOW_GLASS
// per atlas texel: the product of the glass filters between the light and its depth (shadow.py)
uniform sampler2D shadow_glass;
#define GLASS_FILTER(uv) textureLod(shadow_glass, uv, 0.0).rgb
#else
#define GLASS_FILTER(uv) vec3(1.0)
#endif
#ifdef MAX_DIR_LIGHTS
// a uniform block: llvmpipe loads it about a third faster than a storage buffer
layout(std140, binding = 0) uniform DirLights { DirLight dir_lights[MAX_DIR_LIGHTS]; };
#else
layout(std430, binding = 0) readonly buffer DirLights { DirLight dir_lights[]; };
#endif

// Visibility (x the glass filter in front, with SHADOW_GLASS) of p with normal n from L.
vec3 shadow_lookup(DirLight L, vec3 p, vec3 n, bool pcf) {
    float ndl = clamp(dot(n, L.direction.xyz), 0.0, 1.0);
    // normal offset grows with the slope: tan(theta) bounded
    float slope = sqrt(max(1.0 - ndl * ndl, 0.0)) / max(ndl, 0.2);
    vec3 q = p + n * L.params.x * shadow_bias * (0.5 + 0.5 * slope);
    vec4 c = L.shadow_vp * vec4(q, 1.0);
    vec3 s = c.xyz / c.w * 0.5 + 0.5;
    if (any(lessThan(s.xy, vec2(0.0))) || any(greaterThan(s.xy, vec2(1.0)))) return vec3(1.0);
    float ref = s.z - 2e-5;
    vec2 lo = L.tile.xy + atlas_texel * 0.5;
    vec2 hi = L.tile.xy + L.tile.zw - atlas_texel * 0.5;
    vec2 base = L.tile.xy + s.xy * L.tile.zw;
    vec2 at = clamp(base, lo, hi);
#ifdef COMPUTE_SHADER
    // an explicit LOD: llvmpipe samples a compute shader's texture() per lane, about 1.5x slower
    if (!pcf) return textureLod(shadow_atlas, vec3(at, ref), 0.0) * GLASS_FILTER(at);
#else
    if (!pcf) return texture(shadow_atlas, vec3(at, ref)) * GLASS_FILTER(at);
#endif
    float sum = 0.0;
    for (int y = -1; y <= 1; ++y)
        for (int x = -1; x <= 1; ++x)
            sum += texture(shadow_atlas, vec3(clamp(base + vec2(x, y) * atlas_texel, lo, hi), ref));
    return sum / 9.0 * GLASS_FILTER(at);
}

#include "points.glsl"
// e[k] += the irradiance (W/m^2) of the one-tap (dome) lights dir_lights[first, end) at p[k] with
// normal n[k] (n[k] = 0: none), for GATHER_POINTS points at once: each light's record is loaded
// once for all of them (see include/vpl_gather.glsl). ng[k] is the normal the shadow lookup
// offsets along: the geometric normal where a normal map tilts n[k], else n[k] itself.
void dome_gather(vec3 p[GATHER_POINTS], vec3 n[GATHER_POINTS], vec3 ng[GATHER_POINTS], inout vec3 e[GATHER_POINTS],
                 int first, int end) {
    for (int i = first; i < end; ++i) {
        DirLight L = dir_lights[i];
        for (int k = 0; k < GATHER_POINTS; ++k) {
            float ndl = dot(n[k], L.direction.xyz);
            if (ndl > 0.0) e[k] += L.irradiance.rgb * ndl * shadow_lookup(L, p[k], ng[k], false);
        }
    }
}
