#version 430
#include "include/common.glsl"
#include "include/lights.glsl"
#include "include/dir_lights.glsl"
// The spot lights (cones, point lights' cube faces, area lights' samples) added to the sun that
// the direct pass wrote, GATHER_POINTS neighbouring pixels of a row per invocation: each spot's
// record (and its shadow map's) is loaded once for all of them, as in dome.comp. With
// LIGHT_CULLING only the spots of the points' 16x16 tiles' lists (light_cull.comp): a spot off a
// tile's list adds exactly 0 to its pixels (the cone test is conservative), so the union of the
// tiles' lists gives each point what its own list would.
layout(local_size_x = 8, local_size_y = 8) in;
uniform sampler2D gbuf_position;
uniform sampler2D gbuf_normal;
layout(std430, binding = 1) readonly buffer SpotLights { SpotLight spot_lights[]; };
#ifdef LIGHT_CULLING
// per 16x16 tile: `spot_words` uints of bitmask, bit i = spot i reaches the tile
layout(std430, binding = 3) readonly buffer SpotTiles { uint spot_tiles[]; };
uniform int tiles_x;
uniform int spot_words;
#else
uniform int n_spot;
#endif
layout(binding = 0, rgba32f) uniform image2D e_direct;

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
    // an explicit LOD: llvmpipe samples a compute shader's texture() per lane, about 1.5x slower
    return textureLod(shadow_atlas, vec3(at, s.z), 0.0) * GLASS_FILTER(at);
}

// e[k] += the irradiance (W/m^2) of spot S at x[k] with normal n[k] (n = 0: none):
// I * profile * cos / r^2 (x its shadow).
void add_spot(SpotLight S, vec3 x[GATHER_POINTS], vec3 n[GATHER_POINTS], inout vec3 e[GATHER_POINTS]) {
    bool shadowed = S.cone.z >= 0.0;
    DirLight L;
    if (shadowed) L = dir_lights[int(S.cone.z)];
    for (int k = 0; k < GATHER_POINTS; ++k) {
        vec3 d = x[k] - S.position.xyz;
        float r2 = max(dot(d, d), 1e-8);
        float ndl = dot(n[k], -d) * inversesqrt(r2);
        if (ndl <= 0.0) continue;
        vec3 ek = S.intensity.rgb * spot_profile(S, d) * ndl / r2;
        if (shadowed && ek != vec3(0.0)) ek *= spot_shadow(L, x[k], n[k], sqrt(r2), ndl);
        e[k] += ek;
    }
}

void main() {
    ivec2 size = imageSize(e_direct);
    ivec2 c0 = ivec2(int(gl_GlobalInvocationID.x) * GATHER_POINTS, int(gl_GlobalInvocationID.y));
    if (c0.x >= size.x || c0.y >= size.y) return;
    ivec2 c[GATHER_POINTS];
    bool valid[GATHER_POINTS];
    for (int k = 0; k < GATHER_POINTS; ++k) {
        valid[k] = c0.x + k < size.x;
        c[k] = min(c0 + ivec2(k, 0), size - 1);
    }
    vec3 x[GATHER_POINTS], n[GATHER_POINTS], e[GATHER_POINTS];
    gbuffer_points(gbuf_position, gbuf_normal, c, x, n);
    for (int k = 0; k < GATHER_POINTS; ++k) e[k] = vec3(0.0);
#ifdef LIGHT_CULLING
    // the points span at most two tiles (GATHER_POINTS <= 16): their lists' union, in index order
    int t0 = (c[0].y / 16) * tiles_x + c[0].x / 16;
    int t1 = (c[GATHER_POINTS - 1].y / 16) * tiles_x + c[GATHER_POINTS - 1].x / 16;
    for (int w = 0; w < spot_words; ++w) {
        uint bits = spot_tiles[t0 * spot_words + w] | spot_tiles[t1 * spot_words + w];
        while (bits != 0u) {
            int b = findLSB(bits);
            bits &= bits - 1u;
            add_spot(spot_lights[w * 32 + b], x, n, e);
        }
    }
#else
    for (int i = 0; i < n_spot; ++i) add_spot(spot_lights[i], x, n, e);
#endif
    for (int k = 0; k < GATHER_POINTS; ++k)
        if (valid[k]) imageStore(e_direct, c[k], imageLoad(e_direct, c[k]) + vec4(e[k], 0.0));
}
