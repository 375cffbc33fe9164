// Shared constants and G-buffer layout. Included by every pass.
// G-buffer (all world space):
//   gbuf_position.xyz = world position (m), .w = linear view depth (m), 0 where no geometry
//   gbuf_normal.xyz   = unit world normal, facing the camera
//   gbuf_albedo.rgb   = linear Lambertian albedo in [0, 1]
const float PI = 3.14159265358979;

float luminance(vec3 c) { return dot(c, vec3(0.2126, 0.7152, 0.0722)); }
