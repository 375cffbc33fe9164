#version 430
#include "include/common.glsl"
#include "include/lights.glsl"
// Direct irradiance E_direct (W/m^2) at each G-buffer pixel from the sun (shadow-mapped, 3x3 PCF)
// and the spot lights. The sky's dome lights are added after it: by dome.comp, or in block mode
// by the block passes.
in vec2 uv;
uniform sampler2D gbuf_position;
uniform sampler2D gbuf_normal;
#ifdef NORMAL_MAP
uniform sampler2D gbuf_geo_normal;  // the shadow lookups' offset normal (scenes with normal maps)
#endif
uniform int n_pcf;             // dir_lights[0, n_pcf) take 3x3 PCF (the sun)
uniform int n_spot;
#include "include/dir_lights.glsl"
layout(std430, binding = 1) readonly buffer SpotLights { SpotLight spot_lights[]; };
#ifdef LIGHT_CULLING
// per 16x16 tile: `spot_words` uints of bitmask, bit i = spot i reaches the tile (light_cull.comp)
layout(std430, binding = 3) readonly buffer SpotTiles { uint spot_tiles[]; };
uniform int tiles_x;
uniform int spot_words;
#endif
out vec4 e_direct;

// A spot's perspective shadow map (its record follows the directional lights: params.x is the
// texel's angle, so the normal offset grows with the distance to the spot). One filtered tap
// (x the glass filter in front, with SHADOW_GLASS).
vec3 spot_shadow(DirLight L, vec3 p, vec3 n, float dist, float ndl) {
    float slope = sqrt(max(1.0 - ndl * ndl, 0.0)) / max(ndl, 0.2);
    vec3 q = p + n * L.params.x * dist * shadow_bias * (0.5 + 0.5 * slope);
    vec4 c = L.shadow_vp * vec4(q, 1.0);
    if (c.w <= 0.0) return vec3(1.0);
    vec3 s = c.xyz / c.w * 0.5 + 0.5;
    if (any(lessThan(s, vec3(0.0))) || any(greaterThan(s, vec3(1.0)))) return vec3(1.0);
    vec2 lo = L.tile.xy + atlas_texel * 0.5;
    vec2 hi = L.tile.xy + L.tile.zw - atlas_texel * 0.5;
    vec2 at = clamp(L.tile.xy + s.xy * L.tile.zw, lo, hi);
    return texture(shadow_atlas, vec3(at, s.z)) * GLASS_FILTER(at);
}

// Irradiance (W/m^2) at p with normal n from one spot: I * profile * cos / r^2 (x its shadow, whose
// normal offset goes along ng: the geometric normal where a normal map tilts n).
vec3 spot_irradiance(SpotLight S, vec3 p, vec3 n, vec3 ng) {
    vec3 d = p - S.position.xyz;
    float r2 = max(dot(d, d), 1e-8);
    float ndl = dot(n, -d) * inversesqrt(r2);
    if (ndl <= 0.0) return vec3(0.0);
    vec3 e = S.intensity.rgb * spot_profile(S, d) * ndl / r2;
    if (S.cone.z >= 0.0 && e != vec3(0.0))
        e *= spot_shadow(dir_lights[int(S.cone.z)], p, ng, sqrt(r2), max(dot(ng, -d) * inversesqrt(r2), 0.0));
    return e;
}

void main() {
    vec4 P = texture(gbuf_position, uv);
    if (P.w <= 0.0) { e_direct = vec4(0.0); return; }
    vec3 p = P.xyz;
    vec3 n = normalize(texture(gbuf_normal, uv).xyz);
#ifdef NORMAL_MAP
    vec3 ng = texture(gbuf_geo_normal, uv).xyz;
#else
    vec3 ng = n;
#endif
    vec3 e = vec3(0.0);
    for (int i = 0; i < n_pcf; ++i) {
        DirLight L = dir_lights[i];
        float ndl = dot(n, L.direction.xyz);
        if (ndl <= 0.0) continue;
        e += L.irradiance.rgb * ndl * shadow_lookup(L, p, ng, true);
    }
#ifdef LIGHT_CULLING
    // the tile's spots in index order (lowest bit first), as the plain loop would add them
    ivec2 t = ivec2(gl_FragCoord.xy) / 16;
    int base = (t.y * tiles_x + t.x) * spot_words;
    for (int w = 0; w < spot_words; ++w) {
        uint bits = spot_tiles[base + w];
        while (bits != 0u) {
            int b = findLSB(bits);
            bits &= bits - 1u;
            e += spot_irradiance(spot_lights[w * 32 + b], p, n, ng);
        }
    }
#else
    for (int i = 0; i < n_spot; ++i) e += spot_irradiance(spot_lights[i], p, n, ng);
#endif
    e_direct = vec4(e, 1.0);
}
