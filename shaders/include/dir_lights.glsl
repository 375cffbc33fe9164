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

// The unit axes u, v of L's map (an orthographic one's or a spot's) in world space: its
// view-projection's rows 0 and 1, along which the receiver's plane is stepped (receiver_slope here,
// direct.frag spot_shadow).
void map_axes(DirLight L, out vec3 u, out vec3 v) {
    mat4 M = L.shadow_vp;
    u = normalize(vec3(M[0][0], M[1][0], M[2][0]));
    v = normalize(vec3(M[0][1], M[1][1], M[2][1]));
}

// x, at least m from 0 on its own side (0 counts as positive): the receiver-plane bounds on n.l,
// kept on the side the receiver faces (receiver_slope, direct.frag spot_shadow)
float away_from_zero(float x, float m) { return x >= 0.0 ? max(x, m) : min(x, -m); }

// The receiver's plane in L's map (Isidoro 2006, receiver plane depth bias): a step of (a, b) m
// along the map's axes u, v moves it -(a n.u + b n.v) / n.w m along w, the axis of growing depth.
// Returns the window depth change per shadow texel along u and v; depth_m: metres of the light's
// depth per unit of window depth (an orthographic map: 2 / |row 2|). |n.w| is bounded below by
// ndl_min (the slope at most sqrt(1 - ndl_min^2) / ndl_min texels of depth per texel) on the side
// n faces: a receiver facing away from the light (n.w > 0: a normal map's geometric normal past
// its terminator, where the mapped one faces the light) is in the map itself, its own plane's
// depth rising the other way; bounded on the lit side, its slope's sign flipped and the column of
// a 3x3 PCF's taps nearer the light saw past it where the centre's found it (a third of the light
// through: tests/test_normal_maps.py). (The shading gives such a receiver nothing now before any
// lookup, dome_gather and direct.frag: the geometric terminator.)
vec2 receiver_slope(DirLight L, vec3 n, float ndl_min, out float depth_m, out vec2 exact) {
    vec3 u, v;
    map_axes(L, u, v);
    mat4 M = L.shadow_vp;
    vec3 w = vec3(M[0][2], M[1][2], M[2][2]);
    depth_m = 2.0 / length(w);
    float nw = dot(n, normalize(w));
    vec2 g = -vec2(dot(n, u), dot(n, v)) * L.params.x / depth_m;
    // exact: bounded at ndl 0.01 only (0.6 degrees), for pcss_visibility's test of the receiver's own depths
    exact = -g / away_from_zero(-nw, 0.01);  // (-nw: the lit side's n.l, 0 counted lit)
    return -g / away_from_zero(-nw, ndl_min);
}
vec2 receiver_slope(DirLight L, vec3 n, float ndl_min, out float depth_m) {
    vec2 exact;
    return receiver_slope(L, n, ndl_min, depth_m, exact);
}

#if defined(SOFT_SUN) || defined(SOFT_SPOTS) || defined(SOFT_DOME)
const float GOLDEN_ANGLE = 2.39996323;  // radians: pi (3 - sqrt 5)
// tap i of n on a Vogel disc (the golden-angle spiral: uniform over the unit disc's area), turned by a
vec2 vogel_tap(int i, int n, float a) {
    float r = sqrt((float(i) + 0.5) / float(n));
    float t = float(i) * GOLDEN_ANGLE + a;
    return r * vec2(cos(t), sin(t));
}

// an angle from interleaved gradient noise of the coordinates c
float noise_turn(vec2 c) { return 6.2831853 * fract(52.9829189 * fract(dot(c, vec2(0.06711056, 0.00583715)))); }
#ifndef COMPUTE_SHADER
// the soft shadows' taps turned per pixel: noise instead of the pattern's bands
float tap_turn() { return noise_turn(gl_FragCoord.xy); }
#endif
#endif

#if defined(SOFT_SUN) || defined(SOFT_DOME)
uniform sampler2D shadow_depth;  // the atlas without the comparison (a sampler object)

// Percentage-closer soft shadows of a directional light that stands for a disc of sky or sun:
// a blocker search of `taps` raw depths (+ the receiver's texel) over the widest penumbra, the
// penumbra's width from the blockers' mean distance to the receiver times 2 tan(angular radius)
// (params.w), then `taps` comparison taps spread over a disc of half that width, turned by a.
// The disc of taps against a straight shadow edge gives a disc-shaped light's profile (a
// circular segment's area). Kernels stop at max_texels shadow texels. umbra: a search whose
// every tap found a blocker, at least as wide as the kernel, is the umbra (no kernel taps).
// slope: the receiver plane's window depth change per texel across the map (each tap compares
// against the receiver's own plane there, less tol, so that a wide kernel does not shadow a
// tilted receiver with itself). tol > 0 (given only where slope is bounded, dome_visibility):
// the search's taps also take a depth within tol of the receiver's exact plane (plane: its
// slope, unbounded but at ndl 0.01; own: the receiver's own place, atlas texels and window
// depth) at the texel's centre for the receiver, no blocker: where slope is bounded (the light
// grazing the receiver) the bounded plane lies behind the receiver's own depths toward the
// light, and the search took them for blockers (docs/validation.md "Shadow-map bias").
// layer (the dome lights'): each kernel tap at o stands for the ray from the receiver to o at the
// blockers' mean depth; where that ray rises over the receiver's exact plane faster than the
// blockers lie over it (their mean height over the plane, from the search's blockers and where
// they were), it reaches their layer before o, and the tap looks where it does (o scaled by the
// ratio of the heights). The parallel lines of a tap at o passed over a blocker parallel to the
// receiver: a slab 2 cm over a floor, a light 2.7 degrees up, a 9-texel kernel whose taps more
// than ~6 texels out passed over the slab's band in the map, though their rays met its underside
// within 2 (docs/validation.md "Soft dome-light shadows"). For a blocker over the receiver's
// plane at one height (a plate over a floor) a moved tap is where its ray meets the plate's
// plane; a tap whose ray meets it only past o (rise <= above) stays at o (moved out as well, at
// most max_texels: under the slab 0.0043 -> 0.0078 W/m^2, and the plate's edge darker than the
// one-tap shadows by 0.015 W/m^2 on average, tests/test_direct.py).
float pcss_visibility(DirLight L, vec2 base, vec2 lo, vec2 hi, float ref, int taps, float max_texels, float a,
                      bool umbra, vec2 slope, float tol, vec2 plane, vec3 own, bool layer) {
    float texel_m = L.params.x;
    // metres of the light's depth per unit of window depth (an orthographic map: 2 / |row 2|)
    float depth_m = 2.0 / length(vec3(L.shadow_vp[0][2], L.shadow_vp[1][2], L.shadow_vp[2][2]));
    // search as wide as the widest penumbra: a blocker at the map's near plane
    float search = clamp(0.5 * ref * depth_m * L.params.w / texel_m, 1.0, max_texels);
    float sum = 0.0, n = 0.0;
    vec2 offsets = vec2(0.0);  // the sum of the blockers' offsets in the map (the receiver's texel's: 0)
    float d0 = textureLod(shadow_depth, clamp(base, lo, hi), 0.0).r;
    if (d0 < ref) { sum += d0; n += 1.0; }
    for (int i = 0; i < taps; ++i) {
        vec2 o = vogel_tap(i, taps, a) * search;
        // the nearest texel, fetched by its index: (tol > 0) a depth on the receiver's own
        // plane at that texel's centre is the receiver
        vec2 t = floor(clamp(base + o * atlas_texel, lo, hi) / atlas_texel);
        float d = texelFetch(shadow_depth, ivec2(t), 0).r;
        bool self = tol > 0.0 && abs(d - own.z - dot(plane, t + 0.5 - own.xy)) <= tol;
        if (d < ref + dot(slope, o) - tol && !self) { sum += d; n += 1.0; offsets += o; }
    }
    if (n == 0.0) return 1.0;
    float gap = ref - sum / n;  // window depth from the blockers' mean to the receiver
    float width_m = gap * depth_m * L.params.w;
    float radius = clamp(0.5 * width_m / texel_m, 1.0, max_texels);
    // every tap of a search at least as wide as the kernel found a blocker: the umbra
    if (umbra && n == float(taps + 1) && radius <= search) return 0.0;
    float vis = 0.0;
    // heights over the receiver's exact plane, in window depth: the blockers' (mean), a tap's ray's at o
    float above = gap + dot(plane, offsets / n);
    for (int i = 0; i < taps; ++i) {
        vec2 o = vogel_tap(i, taps, a) * radius;
        float rise = gap + dot(plane, o);
        if (layer && above > 0.0 && rise > above) o *= above / rise;
        vis += textureLod(shadow_atlas, vec3(clamp(base + o * atlas_texel, lo, hi), ref + dot(slope, o) - tol), 0.0);
    }
    return vis / float(taps);
}
#endif

#ifdef SOFT_SUN
// The sun's penumbrae: 16 taps each way, turned per pixel
const int SOFT_TAPS = 16;
const float SOFT_MAX_TEXELS = 24.0;  // the widest kernel radius, in shadow texels
float soft_visibility(DirLight L, vec2 base, vec2 lo, vec2 hi, float ref, vec3 n) {
    // the taps against the receiver's plane, as the 3x3 PCF's (the normal offset covers a texel's
    // footprint only: against one depth a plane lit at 20 degrees or less shadowed itself)
    float depth_m;
    vec2 slope = receiver_slope(L, n, 0.05, depth_m);
    return pcss_visibility(L, base, lo, hi, ref, SOFT_TAPS, SOFT_MAX_TEXELS, tap_turn(), false, slope, 0.0, slope,
                           vec3(0.0), false);
}
#endif

#ifdef SOFT_DOME
// A dome light's penumbra: the cone of sky its cell stands for (params.w: 2 tan of the cone's
// half angle, app/lights.py). Few taps each way (a uniform, so that the loops stay loops and
// llvmpipe leaves them once none of its block of points is left in them): the K lights' taps
// are turned independently, so their noise averages out over the sky. The turn comes from the
// point's place in the light's map (interleaved gradient noise of its texel coordinates: any
// shader stage, and each light's pattern its own).
uniform int dome_taps;
const float DOME_MAX_TEXELS = 32.0;
float dome_visibility(DirLight L, vec2 base, vec2 lo, vec2 hi, float ref, vec3 n, vec3 p) {
    float depth_m;
    vec2 plane;
    vec2 slope = receiver_slope(L, n, 0.2, depth_m, plane);
    // The taps' tolerance before the receiver's plane: only where the bound changed the plane (a
    // receiver lit at ndl under 0.2, its bounded plane off its own depths r texels out). On its
    // exact plane the normal offset already keeps a tap's bilinear texels behind the lookup point
    // (shadow_lookup: 0.5 + shadow_bias tan(theta) texels of depth before the plane against at
    // most sqrt(2) tan(theta) across a texel), and 1.5 texels more let the light through under
    // a blocker within ~2 texels: a slab 2 cm over a floor (1.1 cm texels) left it 0.075 W/sr/m^2
    // where Mitsuba gives 0.0015 (tests/test_direct.py).
    // Where the bound changed the plane (the light's ndl under 0.2) the receiver's exact plane,
    // through p's own place in the map, also tells its own depths from blockers in the search (an
    // open plane lost 0.25-1x of each light under 11.5 degrees up before). The kernel's taps keep
    // the bounded plane: exempting their texels too lit building's shadowed gallery interiors
    // (FLIP 0.0931 -> 0.0939: a tap r texels out in the map is r / ndl texels along the
    // receiver's plane, where the plane is often another surface).
    float tol = 0.0;
    vec3 own = vec3(0.0);
    if (any(notEqual(plane, slope))) {
        tol = 1.5 * L.params.x / depth_m;
        vec4 c = L.shadow_vp * vec4(p, 1.0);
        vec3 s = c.xyz / c.w * 0.5 + 0.5;
        own = vec3((L.tile.xy + s.xy * L.tile.zw) / atlas_texel, s.z);
    }
    return pcss_visibility(L, base, lo, hi, ref, dome_taps, DOME_MAX_TEXELS, noise_turn(base / atlas_texel), true,
                           slope, tol, plane, own, true);
}
#endif

// Visibility (x the glass filter in front, with SHADOW_GLASS) of p with normal n from L.
vec3 shadow_lookup(DirLight L, vec3 p, vec3 n, bool pcf) {
    float ndl = clamp(dot(n, L.direction.xyz), 0.0, 1.0);
    // The lookup point leaves the surface by shadow_bias texels x sin(theta) along the normal: a
    // point d m off a plane is d / cos(theta) m in front of it along the light, d / sin(theta) m of
    // the map's plane wide, so the bilinear comparison's texels, up to a texel away in u and in v,
    // pass (the PCF and soft taps further out compare against the receiver's plane). The boundaries
    // it moves into the shadow move by d tan(theta) = shadow_bias x sin(theta) x tan(theta) texels
    // along the receiver; the tan(theta)-scaled offset this replaces moved them (0.5 + 0.5
    // tan(theta)) / sin(theta) as far: 1.4x at 45 degrees, 1.6x at 30 and 60, 2x at 20 and 70, ~3x
    // at 10 and 78 (docs/validation.md "Shadow-map bias"). Half a texel toward the light besides,
    // which moves no boundary but a contact's: for interpolated normals where the shading normal
    // faces the light but the triangle does not (the cave's floor-wall crease). No slope-scaled
    // polygon offset in the shadow pass (app/passes/shadow.py): it let light through grazing thin
    // walls.
    float sin_theta = sqrt(max(1.0 - ndl * ndl, 0.0));
    vec3 q = p + (n * (shadow_bias * sin_theta) + L.direction.xyz * 0.5) * L.params.x;
    vec4 c = L.shadow_vp * vec4(q, 1.0);
    vec3 s = c.xyz / c.w * 0.5 + 0.5;
    // the record's fields read before any branch: a batched caller's points (dome_gather) then
    // share one load of each (a load per lane on llvmpipe, repeated in every branch that uses it)
    float ref = s.z - 2e-5;
    vec2 lo = L.tile.xy + atlas_texel * 0.5;
    vec2 hi = L.tile.xy + L.tile.zw - atlas_texel * 0.5;
    vec2 base = L.tile.xy + s.xy * L.tile.zw;
    vec2 at = clamp(base, lo, hi);
    if (any(lessThan(s.xy, vec2(0.0))) || any(greaterThan(s.xy, vec2(1.0)))) return vec3(1.0);
#ifdef SOFT_DOME
    if (!pcf && L.params.w > 0.0) return dome_visibility(L, base, lo, hi, ref, n, p) * GLASS_FILTER(at);
#endif
#ifdef COMPUTE_SHADER
    // an explicit LOD: llvmpipe samples a compute shader's texture() per lane, about 1.5x slower
    if (!pcf) return textureLod(shadow_atlas, vec3(at, ref), 0.0) * GLASS_FILTER(at);
#else
    if (!pcf) return texture(shadow_atlas, vec3(at, ref)) * GLASS_FILTER(at);
#endif
#ifdef SOFT_SUN
    if (L.params.w > 0.0) return soft_visibility(L, base, lo, hi, ref, n) * GLASS_FILTER(at);
#endif
    // each tap against the receiver's plane where it looks (the light's |ndl| bounded at 0.05 on
    // the side n faces, receiver_slope: at 0.2 a plane lit at 5 degrees got acne)
    float depth_m;
    vec2 slope = receiver_slope(L, n, 0.05, depth_m);
    float sum = 0.0;
    for (int y = -1; y <= 1; ++y)
        for (int x = -1; x <= 1; ++x)
            sum += texture(shadow_atlas, vec3(clamp(base + vec2(x, y) * atlas_texel, lo, hi), ref + dot(slope, vec2(x, y))));
    return sum / 9.0 * GLASS_FILTER(at);
}

#include "points.glsl"
// e[k] += the irradiance (W/m^2) of the one-tap (dome) lights dir_lights[first, end) at p[k] with
// normal n[k] (n[k] = 0: none), for GATHER_POINTS points at once: each light's record is loaded
// once for all of them (see include/vpl_gather.glsl). ng[k] is the normal the shadow lookup
// offsets along: the geometric normal where a normal map tilts n[k], else n[k] itself.
// A normal map moves no terminator: a light behind ng's plane (a mapped normal past the
// geometric terminator, still facing it) gets nothing, the surface itself hides it, as n.l <= 0
// does without a map (direct.frag's sun and spots alike). The shadow maps alone left that to the
// lookup point's normal offset behind the surface against the taps' tolerance before the
// receiver's plane: the soft dome shadows (1.5 texels) let a floor's own depths pass for the
// lights below its horizon (tests/test_normal_maps.py: up to 1.19x the light above it).
void dome_gather(vec3 p[GATHER_POINTS], vec3 n[GATHER_POINTS], vec3 ng[GATHER_POINTS], inout vec3 e[GATHER_POINTS],
                 int first, int end) {
    for (int i = first; i < end; ++i) {
        DirLight L = dir_lights[i];
        // no branch on ndl > 0: llvmpipe runs an if's body for all 8 lanes anyway, and without
        // one the points share the loads of L's fields (max(ndl, 0) adds 0 where L is behind)
        for (int k = 0; k < GATHER_POINTS; ++k) {
            float ndl = dot(n[k], L.direction.xyz);
#ifdef NORMAL_MAP
            ndl = dot(ng[k], L.direction.xyz) > 0.0 ? ndl : 0.0;  // past ng's terminator: none
#endif
            e[k] += L.irradiance.rgb * max(ndl, 0.0) * shadow_lookup(L, p[k], ng[k], false);
        }
    }
}
