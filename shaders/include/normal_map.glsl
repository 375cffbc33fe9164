// Tangent-space normal mapping (scenes whose meshes bring normal maps: NORMAL_MAP is defined).
// The map's texel m = rgb * 2 - 1 is (along the tangent, along the bitangent, along the normal);
// the tangent runs along increasing u and the bitangent = cross(n, t) * tangent.w along increasing
// v, as glTF defines them (app/scene.py: tangent_frames). normal_scale multiplies m.xy (glTF
// normalTexture.scale); 0 means the mesh has no map.
uniform sampler2D normal_map;
uniform float normal_scale;

// the shading normal for the geometric (interpolated) normal n, before any two-sided flip
vec3 mapped_normal(vec3 n, vec4 tangent, vec2 uv) {
    if (normal_scale == 0.0) return n;
    vec3 t = tangent.xyz - n * dot(n, tangent.xyz);
    if (dot(t, t) < 1e-12) return n;
    t = normalize(t);
    vec3 b = cross(n, t) * (tangent.w < 0.0 ? -1.0 : 1.0);
    vec3 m = texture(normal_map, uv).xyz * 2.0 - 1.0;
    m.xy *= normal_scale;
    vec3 p = t * m.x + b * m.y + n * m.z;
    return dot(p, p) > 1e-12 ? normalize(p) : n;
}
