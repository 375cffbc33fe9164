// Light records shared by the direct, RSM and culling passes (std430 layouts mirror app/passes/lights.py).
struct DirLight {
    mat4 shadow_vp;     // world -> light clip of the slot's shadow map, as rendered
    vec4 direction;     // xyz: unit, from the scene toward the light
    vec4 irradiance;    // rgb: W/m^2 on a surface facing the light
    vec4 tile;          // shadow atlas rect: xy offset, zw size (uv units)
    vec4 params;        // x: texel footprint in metres, y: 1 = PCF 3x3, else 1 tap
};

struct SpotLight {
    vec4 position;      // xyz (m)
    vec4 direction;     // xyz unit, where the cone points
    vec4 intensity;     // rgb W/sr
    vec4 cone;          // x: cos(cutoff), y: cos(beam), z: shadow slot (-1 none), w: profile 0 cone,
                        // 1 cosine (an area light's sample), 2 cube face (a point light's), 3 cone
                        // (over 84 degrees: its shadow a hemicube of maps, as 1's)
};

// Spot cone profile from the cosine of the angle to the axis: 1 inside the beam, 0 outside the
// cutoff, linear in the angle between (Mitsuba 3's `spot` emitter, so the path-traced reference
// has the same cone). Shared by the direct pass and the RSMs' flux.
float spot_falloff(float c, float cos_cutoff, float cos_beam) {
    if (c <= cos_cutoff) return 0.0;
    if (c >= cos_beam) return 1.0;
    float cutoff = acos(cos_cutoff);
    float beam = acos(cos_beam);
    return clamp((cutoff - acos(c)) / max(cutoff - beam, 1e-6), 0.0, 1.0);
}

// A point light's cube face lights the directions whose major axis is the face's (axis-aligned)
// direction: the 6 faces light every direction once (ties on the edges: a set of measure zero).
float face_profile(vec3 d, vec3 axis) {
    vec3 a = abs(d);
    return dot(d, axis) >= max(a.x, max(a.y, a.z)) ? 1.0 : 0.0;
}

// Which face of the hemicube about axis n holds direction d (unit): 0 the axis, 1 +t, 2 -t, 3 +b,
// 4 -b, the one whose axis is nearest d (app/lights.py hemicube_axes: the tangent frame made here
// the same way). The shadow lookup (direct.frag spot_map) and a wide cone's RSM faces (rsm.frag)
// share it, so every direction is in one face's map and one face's RSM.
int hemicube_face(vec3 n, vec3 d) {
    vec3 t = normalize(cross(n, abs(n.x) < 0.9 ? vec3(1.0, 0.0, 0.0) : vec3(0.0, 1.0, 0.0)));
    float dn = dot(d, n), dt = dot(d, t), db = dot(d, cross(n, t));
    if (dn >= max(abs(dt), abs(db))) return 0;
    if (abs(dt) >= abs(db)) return dt >= 0.0 ? 1 : 2;
    return db >= 0.0 ? 3 : 4;
}

float spot_profile(SpotLight s, vec3 to_point) {
    vec3 d = normalize(to_point);
    float c = dot(d, s.direction.xyz);
    if (s.cone.w > 1.5 && s.cone.w < 2.5) return face_profile(d, s.direction.xyz);
    if (s.cone.w > 0.5 && s.cone.w < 1.5) return max(c, 0.0);  // an area light's sample: Lambertian, I cos(theta)
    return spot_falloff(c, s.cone.x, s.cone.y);
}
