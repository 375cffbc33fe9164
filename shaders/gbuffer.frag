#version 430
#include "include/common.glsl"
in vec3 v_position;
in vec3 v_normal;
in vec2 v_uv;
in vec3 v_color;
in float v_depth;
#ifdef NORMAL_MAP
in vec4 v_tangent;
#include "include/normal_map.glsl"
#endif
uniform vec3 albedo;           // linear factor
uniform sampler2D base_color;  // sRGB texture, decoded by the sampler (white when absent)
uniform vec3 camera_position;
#ifdef ALPHA_MASK
uniform float alpha_cutoff;    // cut-outs: texels with alpha under this are holes (0: none)
#endif
#ifdef EMISSION
uniform vec3 emission;         // W/sr/m^2 from the front (normal) side; 0 for non-emitters
uniform sampler2D emission_map; // sRGB, multiplies it (white when the emitter has no texture)
layout(location = 4) out vec4 gbuf_emission;
#endif
layout(location = 0) out vec4 gbuf_position;
layout(location = 1) out vec4 gbuf_normal;
layout(location = 2) out vec4 gbuf_albedo;   // .a: the share of indirect light received (baked occlusion)
layout(location = 3) out float gbuf_view_depth;  // gbuf_position.w alone: the obscurance samples' one-channel fetch
#ifdef OCCLUSION
uniform sampler2D occlusion_map;    // glTF occlusionTexture (R, linear; white when absent)
uniform float occlusion_strength;   // glTF occlusionTexture.strength (0 when absent)
#endif
#ifdef NORMAL_MAP
// the geometric (interpolated) normal facing the camera: the shadow lookups' normal offset
// follows the real surface, not the map (whose tilt would leave acne)
#ifdef EMISSION
layout(location = 5) out vec4 gbuf_geo_normal;
#else
layout(location = 4) out vec4 gbuf_geo_normal;
#endif
#endif
void main() {
    vec3 n = normalize(v_normal);
    // two-sided: the normal is made to face the viewer where the facet is seen from behind
    bool back = seen_from_behind(n, v_position, camera_position - v_position);
#ifdef EMISSION
    // an emitter is seen from its front (the side its normal points to) only
    gbuf_emission = vec4(back ? vec3(0.0) : emission * texture(emission_map, v_uv).rgb, 1.0);
#endif
    // a normal map tilts the normal, and a back face's mapped normal is flipped whole (as glTF's doubleSided)
#ifdef NORMAL_MAP
    gbuf_geo_normal = vec4(back ? -n : n, 1.0);
    n = mapped_normal(n, v_tangent, v_uv);
#endif
    if (back) n = -n;
    vec4 t = texture(base_color, v_uv);
#ifdef ALPHA_MASK
    if (t.a < alpha_cutoff) discard;  // (only in scenes with cut-outs: a discard can cost early depth tests)
#endif
    vec3 a = albedo * v_color * t.rgb;
    gbuf_position = vec4(v_position, v_depth);
    gbuf_view_depth = v_depth;
    gbuf_normal = vec4(n, 1.0);
#ifdef OCCLUSION
    float occ = 1.0 + occlusion_strength * (texture(occlusion_map, v_uv).r - 1.0);
#else
    float occ = 1.0;
#endif
    gbuf_albedo = vec4(clamp(a, 0.0, 1.0), occ);
}
