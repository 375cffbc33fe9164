#version 430
#include "include/common.glsl"
// Outgoing radiance (W/sr/m^2): L = albedo/pi * (E_direct + A * E_indirect) + the emitted
// radiance; the sky where no geometry; times the glass filters in front (view_glass, white
// without glass).
in vec2 uv;
uniform sampler2D gbuf_position;
uniform sampler2D gbuf_albedo;
uniform sampler2D e_direct;
uniform sampler2D e_indirect;
uniform sampler2D obscurance;
uniform sampler2D envmap;
uniform sampler2D view_glass;
uniform sampler2D gbuf_emission;  // emitters' radiance toward the camera (black without emitters)
uniform int sky_mode;          // 0 black, 1 uniform radiance, 2 equirectangular envmap
uniform vec3 sky_radiance;
uniform float envmap_intensity;
uniform mat4 inv_view_proj;
layout(location = 0) out vec4 radiance;   // rgb linear radiance

vec3 sky(vec3 d) {
    if (sky_mode == 1) return sky_radiance;
    if (sky_mode == 2) {
        vec2 e = vec2(0.5 + atan(d.x, -d.z) / (2.0 * PI), acos(clamp(d.y, -1.0, 1.0)) / PI);
        return texture(envmap, vec2(e.x, 1.0 - e.y)).rgb * envmap_intensity;
    }
    return vec3(0.0);
}

void main() {
    vec4 P = texture(gbuf_position, uv);
    vec3 L;
    if (P.w <= 0.0) {
        vec4 a = inv_view_proj * vec4(uv * 2.0 - 1.0, -1.0, 1.0);
        vec4 b = inv_view_proj * vec4(uv * 2.0 - 1.0, 1.0, 1.0);
        L = sky(normalize(b.xyz / b.w - a.xyz / a.w));
    } else {
        vec4 albedo = texture(gbuf_albedo, uv);  // .a: baked occlusion of the indirect light (1: none)
        vec3 ed = texture(e_direct, uv).rgb;
        vec3 ei = texture(e_indirect, uv).rgb;
        float A = texture(obscurance, uv).r;
        L = albedo.rgb / PI * (ed + A * albedo.a * ei) + texture(gbuf_emission, uv).rgb;
    }
    radiance = vec4(L * texture(view_glass, uv).rgb, 1.0);
}
