#version 430
#include "include/common.glsl"
#include "include/lights.glsl"
// Direct irradiance E_direct (W/m^2) at each G-buffer pixel from the sun (shadow-mapped, 3x3 PCF).
// The spot lights are added after it by spots.comp, the sky's dome lights by dome.comp (or in
// block mode by the block passes).
in vec2 uv;
uniform sampler2D gbuf_position;
uniform sampler2D gbuf_normal;
uniform int n_pcf;             // dir_lights[0, n_pcf) take 3x3 PCF (the sun)
#include "include/dir_lights.glsl"
out vec4 e_direct;

void main() {
    vec4 P = texture(gbuf_position, uv);
    if (P.w <= 0.0) { e_direct = vec4(0.0); return; }
    vec3 p = P.xyz;
    vec3 n = normalize(texture(gbuf_normal, uv).xyz);
    vec3 e = vec3(0.0);
    for (int i = 0; i < n_pcf; ++i) {
        DirLight L = dir_lights[i];
        float ndl = dot(n, L.direction.xyz);
        if (ndl <= 0.0) continue;
        e += L.irradiance.rgb * ndl * shadow_lookup(L, p, n, true);
    }
    e_direct = vec4(e, 1.0);
}
