#version 430
#include "include/common.glsl"
#include "include/lights.glsl"
// Reflective shadow map texel: the flux it reflects (a VPL candidate), its normal and position.
// Directional light: Phi = albedo * E * a, a = texel footprint area perpendicular to the light.
// Spot light: Phi = albedo * I * profile * omega, omega = the texel's solid angle seen from the spot.
in vec3 v_position;
in vec3 v_normal;
in vec2 v_uv;
in vec3 v_color;
#ifdef NORMAL_MAP
in vec4 v_tangent;
#include "include/normal_map.glsl"
#endif
uniform vec3 albedo;
uniform sampler2D base_color;
#ifdef ALPHA_MASK
uniform float alpha_cutoff;    // cut-outs: texels with alpha under this are holes (0: none)
#endif
uniform int light_kind;        // 0 directional, 1 spot
uniform vec3 light_dir;        // directional: toward the light; spot: cone axis
uniform vec3 light_power;      // directional: irradiance E (W/m^2); spot: intensity I (W/sr)
uniform vec3 light_position;   // spot only
uniform vec2 spot_cone;        // cos(cutoff), cos(beam)
uniform int spot_kind;         // profile: 0 the cone, 1 cosine (an area light's sample), 2 a point light's cube face,
                               // 3 the cone on one face of a hemicube (a cone over 84 degrees); kind 1 a hemicube too
uniform int map_face;          // a hemicube's face (kinds 1 and 3: 0 the axis, 1 +t, 2 -t, 3 +b, 4 -b); -1 one map
uniform vec3 map_axis;         // the map's axis (light_dir but on a hemicube's side face): omega_0 cos^3 about it
uniform float texel_measure;   // directional: texel area a (m^2); spot: solid angle of a central texel (sr)
layout(location = 0) out vec4 rsm_flux;
layout(location = 1) out vec4 rsm_normal;
layout(location = 2) out vec4 rsm_position;
void main() {
    vec3 n = normalize(v_normal);
    vec3 to_light = light_kind == 0 ? light_dir : normalize(light_position - v_position);
    bool back = seen_from_behind(n, v_position, to_light);  // two-sided, as in the G-buffer: the lit side reflects
    if (back) n = -n;
    float cos_geo = dot(n, to_light);  // the texel's footprint follows the geometric surface
#ifdef NORMAL_MAP
    // the shading normal (flipped whole on a back face, as in the G-buffer) sets the irradiance
    n = mapped_normal(normalize(v_normal), v_tangent, v_uv) * (back ? -1.0 : 1.0);
#endif
    vec4 t = texture(base_color, v_uv);
#ifdef ALPHA_MASK
    if (t.a < alpha_cutoff) discard;  // (only in scenes with cut-outs: a discard can cost early depth tests)
#endif
    vec3 a = clamp(albedo * v_color * t.rgb, 0.0, 1.0);
    vec3 phi;
    float area;  // the surface area the texel covers (m^2), for the VPL's clamp radius
    float cos_in = max(cos_geo, 0.05);
    if (light_kind == 0) {
        phi = a * light_power * texel_measure;
        area = texel_measure / cos_in;
    } else {
        vec3 d = normalize(v_position - light_position);
        float c = dot(d, light_dir);
        float profile = spot_kind == 2 ? face_profile(d, light_dir)  // the direct pass's profiles
                      : (spot_kind == 1 ? max(c, 0.0) : spot_falloff(c, spot_cone.x, spot_cone.y));
        if (map_face >= 0 && hemicube_face(light_dir, d) != map_face) profile = 0.0;  // this face's directions only
        float cm = dot(d, map_axis);  // the texel's solid angle: omega = omega_0 cos^3 off the map's axis
        phi = a * light_power * profile * texel_measure * cm * cm * cm;
        vec3 r = v_position - light_position;
        area = texel_measure * cm * cm * cm * dot(r, r) / cos_in;
    }
#ifdef NORMAL_MAP
    // the texel's surface (area / cos_geo) takes the irradiance of its tilted normal (x cos_map)
    if (normal_scale != 0.0) phi *= max(dot(n, to_light), 0.0) / cos_in;
#endif
    rsm_flux = vec4(phi, max(area, 1e-12));  // w > 0 also marks the texel as covered
    rsm_normal = vec4(n, 1.0);
    rsm_position = vec4(v_position, 1.0);
}
