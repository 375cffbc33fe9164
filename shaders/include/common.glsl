// Shared constants and G-buffer layout. Included by every pass.
// G-buffer (all world space):
//   gbuf_position.xyz = world position (m), .w = linear view depth (m), 0 where no geometry
//   gbuf_normal.xyz   = unit world normal, facing the camera
//   gbuf_albedo.rgb   = linear Lambertian albedo in [0, 1], .a = share of indirect light received
//   gbuf_view_depth   = gbuf_position.w alone (r32f)
//   then, where the scene needs them, gbuf_emission and gbuf_geo_normal (locations 4, 5; 4 when alone)
const float PI = 3.14159265358979;

float luminance(vec3 c) { return dot(c, vec3(0.2126, 0.7152, 0.0722)); }

#ifdef FRAGMENT_SHADER
// Two-sided surfaces (real assets have inconsistent winding): is the point at `position` with
// interpolated normal n seen from behind by a viewer in direction `toward` (the camera, or a
// light)? Decided against the facet's own plane (the position's screen derivatives, turned to
// the viewer), not n, which turns away at a smooth mesh's silhouette while the facet faces the
// viewer. Call it in uniform control flow (before any discard).
bool seen_from_behind(vec3 n, vec3 position, vec3 toward) {
    vec3 facet = cross(dFdx(position), dFdy(position));
    vec3 side = dot(facet, facet) > 1e-30 ? facet * sign(dot(facet, toward)) : toward;
    return dot(n, side) < 0.0;
}
#endif
