#version 430
#include "include/common.glsl"
// Outgoing radiance (W/sr/m^2): L = albedo/pi * (E_direct + A * E_indirect) + the emitted
// radiance; the sky where no geometry; times the glass filters in front (view_glass, white
// without glass).
// What a frame does not have is compiled out (app/passes/composite.py: one program per set):
// INDIRECT (E_indirect, black without), AO (A, 1 without), EMISSION (gbuf_emission, black
// without), GLASS (view_glass, white without), SKY_MODE. On llvmpipe each texture fetch costs
// ~1.5 ms at 640x360, a 1 x 1 stand-in's as much as a target's, and both sides of a branch run.
in vec2 uv;
uniform sampler2D gbuf_position;
uniform sampler2D gbuf_albedo;
uniform sampler2D e_direct;
#ifdef INDIRECT
uniform sampler2D e_indirect;
#ifdef AO
uniform sampler2D obscurance;
#endif
#endif
#ifdef GLASS
uniform sampler2D view_glass;
#endif
#ifdef EMISSION
uniform sampler2D gbuf_emission;  // emitters' radiance toward the camera
#endif
#ifndef SKY_MODE
#define SKY_MODE 0
#endif
// 0 black, 1 uniform radiance, 2 equirectangular envmap
#if SKY_MODE == 1
uniform vec3 sky_radiance;
#elif SKY_MODE == 2
uniform sampler2D envmap;
uniform float envmap_intensity;
#endif
uniform mat4 inv_view_proj;
layout(location = 0) out vec4 radiance;   // rgb linear radiance

vec3 sky(vec3 d) {
#if SKY_MODE == 1
    return sky_radiance;
#elif SKY_MODE == 2
    vec2 e = vec2(0.5 + atan(d.x, -d.z) / (2.0 * PI), acos(clamp(d.y, -1.0, 1.0)) / PI);
    return texture(envmap, vec2(e.x, 1.0 - e.y)).rgb * envmap_intensity;
#else
    return vec3(0.0);
#endif
}

void main() {
    vec4 P = texture(gbuf_position, uv);
    vec3 L;
    if (P.w <= 0.0) {
#if SKY_MODE == 0
        L = vec3(0.0);
#else
        vec4 a = inv_view_proj * vec4(uv * 2.0 - 1.0, -1.0, 1.0);
        vec4 b = inv_view_proj * vec4(uv * 2.0 - 1.0, 1.0, 1.0);
        L = sky(normalize(b.xyz / b.w - a.xyz / a.w));
#endif
    } else {
        vec4 albedo = texture(gbuf_albedo, uv);  // .a: baked occlusion of the indirect light (1: none)
        vec3 E = texture(e_direct, uv).rgb;
#ifdef INDIRECT
#ifdef AO
        float A = texture(obscurance, uv).r;
#else
        const float A = 1.0;
#endif
        E = E + A * albedo.a * texture(e_indirect, uv).rgb;
#endif
        L = albedo.rgb / PI * E;
#ifdef EMISSION
        L = L + texture(gbuf_emission, uv).rgb;
#endif
    }
#ifdef GLASS
    L = L * texture(view_glass, uv).rgb;
#endif
    radiance = vec4(L, 1.0);
}
