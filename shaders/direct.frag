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

// The shadowed spots' perspective maps (the spot atlas): a record per map, a spot's cone.z its
// first; an area light's sample has 5 in a row (its hemicube). params.x: the texel's angle at the
// map's centre (the normal offset grows with the distance to the spot); params.w: the emitting
// patch's size (the radius of a disc of its area, m), soft shadows when > 0 (with SOFT_SPOTS),
// and then direction and irradiance.zw its axes (patch_u, patch_v); else direction: the map's axis.
#ifdef MAX_SPOT_MAPS
layout(std140, binding = 4) uniform SpotMaps { DirLight spot_maps[MAX_SPOT_MAPS]; };
#else
layout(std430, binding = 4) readonly buffer SpotMaps { DirLight spot_maps[]; };
#endif
uniform sampler2DShadow spot_atlas;
uniform vec2 spot_texel;       // 1 / spot atlas size
#ifdef SHADOW_GLASS
uniform sampler2D spot_glass;  // the glass filters in front of each texel's depth (shadow.py)
#define SPOT_GLASS(uv) textureLod(spot_glass, uv, 0.0).rgb
#else
#define SPOT_GLASS(uv) vec3(1.0)
#endif

#ifdef SOFT_SPOTS
// Penumbrae of an area light's sample over the patch of the emitter it stands for (its stratum, a
// parallelogram in the emitter's plane: two half-extent vectors u, v in its maps' records,
// app/lights.py area_light_samples; percentage-closer soft shadows, as the sun's in
// include/dir_lights.glsl): a blocker search in the raw depths gives a blocker distance D_b along
// the map's axis, then comparison taps over the patch seen from the receiver through the blocker's
// depth: the patch's axes projected into the map at the receiver (U, V: texels across the map per
// unit of (D - D_b) / D_b, foreshortened as the receiver sees the patch) times (D - D_b) / D_b.
// Each tap compares against the receiver's own plane there (exact for a perspective map: 1 / the
// plane's distance along the axis is linear across the map), so that wide kernels do not shadow a
// tilted receiver with itself; the isotropic bound before (the distance less tan(theta) x the tap's
// reach, theta against the ray) missed blockers within that of the plane on its far side.
// D_b is the blocker nearest the receiver of those that can hide part of the patch (a blocker at
// texel offset o only can when o D_b / (D - D_b) lands in the patch). The blockers' mean let a
// box's top, far above the floor, widen the kernel at the box's base, where its wall beside the
// receiver makes the shadow hard: the taps reached the lit floor past the wall and let up to a
// tenth of the light into the contact shadow (tests/test_area_lights.py). A disc of the patch's
// area centred on the sample (the kernel until the patches were the strata) reached past the
// emitter's edge from a sample at it.
// Where every texel the search can reach is behind the receiver, or every one in front of it,
// one read of the spot atlas's depth ranges says so instead (app/passes/shadow.py DepthRanges).
#include "include/spot_range.glsl"
uniform sampler2D spot_depth;  // the spot atlas without the comparison (a sampler object)
uniform sampler2D spot_range;  // per cell of its tiles: the nearest and farthest depth a search reads
// taps of the search (+ the receiver's own texel) and of the kernel: a uniform, not a constant,
// so that the loops stay loops (llvmpipe shades blocks of pixels together and leaves a loop once
// none of the block is left in it; unrolled, the early returns saved little)
uniform int spot_taps;
// the Vogel disc's turn from one tap to the next (include/dir_lights.glsl vogel_tap): the taps'
// directions by one rotation each instead of a cos and a sin
const mat2 GOLDEN_TURN = mat2(cos(GOLDEN_ANGLE), sin(GOLDEN_ANGLE), -sin(GOLDEN_ANGLE), cos(GOLDEN_ANGLE));

// A perspective map's depth: window depth z <-> metres along its axis, from the projection's
// P22 and P23 (irradiance.xy of a spot map's record: app/passes/direct.py)
float map_distance(vec2 pz, float z) { return pz.y / (2.0 * z - 1.0 + pz.x); }
float map_depth(vec2 pz, float dist) { return 0.5 * (pz.y / dist - pz.x) + 0.5; }

// The depth range that a search from base (in L's tile) reads: its cell's (spot_range.frag)
vec2 spot_range_at(DirLight L, vec2 base) {
    ivec2 origin = ivec2(round(L.tile.xy / spot_texel));
    int size = int(round(L.tile.z / spot_texel.x));
    int cells = (size + SPOT_RANGE_CELL - 1) / SPOT_RANGE_CELL;
    ivec2 c = ivec2(floor((base / spot_texel - vec2(origin)) / float(SPOT_RANGE_CELL)));
    return texelFetch(spot_range, origin / size * cells + clamp(c, ivec2(0), ivec2(cells - 1)), 0).rg;
}

// An area light's sample's patch: half-extent vectors (world, m) in its maps' records, where a
// plain spot map's record has its axis (app/passes/direct.py)
vec3 patch_u(DirLight L) { return L.direction.xyz; }
vec3 patch_v(DirLight L) { return vec3(L.direction.w, L.irradiance.zw); }

// The receiver's plane's distance along the map's axis at texel offset o from the receiver (at D):
// 1 / D changes by grad per texel (beyond the plane's horizon: 1000 D)
float plane_at(float D, vec2 grad, vec2 o) { return 1.0 / max(1.0 / D + dot(grad, o), 1e-3 / D); }

// c: the receiver's clip position in the map; grad: its plane's d(1 / distance along the axis) per
// texel across the map
float spot_soft(DirLight L, vec2 base, vec2 lo, vec2 hi, vec4 c, vec2 grad) {
    float D = c.w;
    float texel_m = D * L.params.x;  // metres across the map per texel, at the receiver
    vec2 pz = L.irradiance.xy;
    // every texel the search can read is behind the receiver's plane at the centre (where the
    // search's test is strictest): no tap finds a blocker
    vec2 range = spot_range_at(L, base);
    float nearest_d = map_distance(pz, range.x), farthest_d = map_distance(pz, range.y);
    if (nearest_d >= D - 1.5 * texel_m) return 1.0;
    // U, V: the patch's half axes across the map at the receiver, d(xy / w) of each in texels, per
    // unit of (D - D_b) / D_b
    vec4 cu = L.shadow_vp * vec4(patch_u(L), 0.0), cv = L.shadow_vp * vec4(patch_v(L), 0.0);
    vec2 ndc = c.xy / c.w, texels = 0.5 * L.tile.zw / spot_texel / c.w;
    vec2 U = (cu.xy - ndc * cu.w) * texels, V = (cv.xy - ndc * cv.w) * texels;
    float turn = tap_turn();
    // how far across the map (either axis: the depth ranges' cells are squares) the patch's
    // corners reach per unit of (D - D_b) / D_b; no tap goes past SPOT_MAX_TEXELS
    vec2 corner = abs(U) + abs(V);
    float reach = max(max(corner.x, corner.y), 1e-6);
    float widest = SPOT_MAX_TEXELS / reach;
    // blockers can be anywhere between the emitter and the receiver: search as wide as the
    // penumbra of a blocker at a quarter of the distance, (D - D/4) / (D/4) = 3, at least a texel
    float sf = clamp(3.0, 1.0 / reach, widest);
    float search = max(length(U + V), length(U - V)) * sf;  // its farthest tap (texels)
    // every texel the search can read is in front of the receiver's plane where the test is
    // loosest, and none so near the emitter that the kernel outgrows the search: every tap finds
    // one, the umbra below
    float loosest = 1.0 / (1.0 / D + length(grad) * search);  // the plane's nearest over the search
    if (farthest_d < loosest - 1.5 * texel_m && (sf >= widest || nearest_d >= 0.25 * D))
        return 0.0;
    // a texel's worth of the patch on either axis: a blocker that just misses it still counts
    vec2 margin = 1.0 + 1.0 / max(vec2(length(U), length(V)), vec2(1e-6));
    float sum = 0.0, n = 0.0, nearest = 0.0;
    // the receiver's own texel, then taps on squares of the patch's axes spread evenly out to the
    // search's (denser near the receiver than the comparison's: a wall standing on the receiver
    // shows there)
    vec2 dir = vec2(cos(turn), sin(turn));  // tap i's is GOLDEN_TURN^i of it
    for (int i = 0; i <= spot_taps; ++i, dir = GOLDEN_TURN * dir) {
        vec2 sq = dir / max(abs(dir.x), abs(dir.y)) * (max(float(i) - 0.5, 0.0) / float(spot_taps) * sf);
        vec2 o = sq.x * U + sq.y * V;
        float Db = map_distance(pz, textureLod(spot_depth, clamp(base + o * spot_texel, lo, hi), 0.0).r);
        // the receiver's own plane there, less a texel's worth
        if (Db < plane_at(D, grad, o) - 1.5 * texel_m) {
            sum += Db; n += 1.0;
            if (all(lessThanEqual(abs(sq) * Db, margin * (D - Db)))) nearest = max(nearest, Db);
        }
    }
    if (n == 0.0) return 1.0;
    float Db = nearest > 0.0 ? nearest : sum / n;
    float kf = clamp((D - Db) / Db, 0.5 / reach, widest);
    // every tap of a search at least as wide as the kernel found a blocker: the umbra
    if (n == float(spot_taps + 1) && kf <= sf) return 0.0;
    // the kernel: a rank-1 lattice over the patch (its rows (i + 1/2) / n, its columns by the
    // golden ratio), shifted per pixel
    vec2 shift = vec2(turn / 6.2831853, fract(52.9829189 * turn));
    float vis = 0.0;
    for (int i = 0; i < spot_taps; ++i) {
        vec2 g = 2.0 * fract(vec2((float(i) + 0.5) / float(spot_taps), 0.618034 * float(i)) + shift) - 1.0;
        vec2 o = (g.x * U + g.y * V) * kf;
        float ref = map_depth(pz, plane_at(D, grad, o) - 1.5 * texel_m);
        vis += textureLod(spot_atlas, vec3(clamp(base + o * spot_texel, lo, hi), ref), 0.0);  // (after early returns)
    }
    return vis / float(spot_taps);
}
#endif

// Visibility of p (normal n, l: unit toward the spot, dist: metres to it) in the spot map L.
vec3 spot_shadow(DirLight L, vec3 p, vec3 n, float dist, vec3 l) {
    // The lookup point leaves the surface by shadow_bias x sin(a) texels along the normal, a the
    // normal's angle to the map's axis w, the texel's width taken at p's distance z along w. The map
    // compares distances along w; across (du, dv) of its tangent plane the receiver's plane changes
    // z by z (n.u du + n.v dv) / |n.(p - spot)|, and a point d off the plane is d z / |n.(p - spot)|
    // in front of it along its ray: d >= z texel (|n.u| + |n.v|) puts the bilinear comparison's
    // texels, up to a texel away in u and in v, behind it (shadow_bias 1.5 >= sqrt 2 covers it), as
    // sin(theta) does for an orthographic map (include/dir_lights.glsl shadow_lookup). Half a texel
    // toward the spot besides (moves no boundary). The tan(theta)-scaled offset before, theta
    // against the ray, moved boundaries into the shadow (docs/validation.md "Shadow-map bias").
    vec3 w = vec3(L.shadow_vp[0][3], L.shadow_vp[1][3], L.shadow_vp[2][3]);  // row 3: clip w = z
    float z = dot(w, p) + L.shadow_vp[3][3], nw = dot(n, w) / length(w);
    float ndl = dot(n, l);
    vec3 offset = (n * (shadow_bias * sqrt(max(1.0 - nw * nw, 0.0))) + l * 0.5) * L.params.x * z;
    vec3 q = p + offset;
    vec4 c = L.shadow_vp * vec4(q, 1.0);
    if (c.w <= 0.0) return vec3(1.0);
    vec3 s = c.xyz / c.w * 0.5 + 0.5;
    if (any(lessThan(s, vec3(0.0))) || any(greaterThan(s, vec3(1.0)))) return vec3(1.0);
    vec2 lo = L.tile.xy + spot_texel * 0.5;
    vec2 hi = L.tile.xy + L.tile.zw - spot_texel * 0.5;
    vec2 base = L.tile.xy + s.xy * L.tile.zw;
    vec2 at = clamp(base, lo, hi);
#ifdef SOFT_SPOTS
    if (L.params.w > 0.0) {
        // the receiver's plane through q: 1 / its z is linear across the map, d(1 / z) = (n.u du +
        // n.v dv) / n.(q - spot) (du, dv: the map's tangent; a texel is params.x); the spot's |ndl|
        // bounded at 0.05 (the plane's horizon no nearer than 1 / (0.05 dist) across the map) on
        // the side n faces, as receiver_slope's (include/dir_lights.glsl): a receiver facing away
        // is in the map itself, and bounded on the lit side its plane's slope flipped (with normal
        // maps spot_irradiance gives such a receiver nothing before this: the geometric terminator)
        vec3 u, v;
        map_axes(L, u, v);
        float plane = dot(n, offset) - away_from_zero(ndl, 0.05) * dist;
        return spot_soft(L, base, lo, hi, c, vec2(dot(n, u), dot(n, v)) * L.params.x / plane) * SPOT_GLASS(at);
    }
#endif
    return texture(spot_atlas, vec3(at, s.z)) * SPOT_GLASS(at);
}

// The map of spot S that holds direction d (unit, from the spot): its only one, or of a hemicube
// (an area light's sample, a cone over 84 degrees) the face whose axis is nearest d.
int spot_map(SpotLight S, vec3 d) {
    int first = int(S.cone.z);
    if (S.cone.w < 0.5 || (S.cone.w > 1.5 && S.cone.w < 2.5)) return first;  // (3: a cone over 84 degrees)
    return first + hemicube_face(S.direction.xyz, d);
}

// Irradiance (W/m^2) at p with normal n from one spot: I * profile * cos / r^2 (x its shadow, whose
// normal offset goes along ng: the geometric normal where a normal map tilts n).
vec3 spot_irradiance(SpotLight S, vec3 p, vec3 n, vec3 ng) {
    vec3 d = p - S.position.xyz;
    float r2 = max(dot(d, d), 1e-8);
    float ndl = dot(n, -d) * inversesqrt(r2);
    if (ndl <= 0.0) return vec3(0.0);
#ifdef NORMAL_MAP
    // a normal map moves no terminator: past the geometric one the surface itself hides the spot
    // (include/dir_lights.glsl dome_gather). Left to the soft shadows, an area light under a mapped
    // floor lit it within a metre (the lookup point only 1-2.5 texels behind the floor along the
    // map's axis, the taps' tolerance 1.5: tests/test_normal_maps.py)
    if (dot(ng, d) >= 0.0) return vec3(0.0);
#endif
    vec3 e = S.intensity.rgb * spot_profile(S, d) * ndl / r2;
    if (S.cone.z >= 0.0 && e != vec3(0.0))
        e *= spot_shadow(spot_maps[spot_map(S, d * inversesqrt(r2))], p, ng, sqrt(r2), -d * inversesqrt(r2));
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
#ifdef NORMAL_MAP
        if (dot(ng, L.direction.xyz) <= 0.0) continue;  // past the geometric terminator (spot_irradiance)
#endif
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
