#version 430
#include "include/common.glsl"
#include "include/vpl_transfer.glsl"
// Per-pixel gathering: E_indirect(x) = sum over VPLs of flux * transfer (W/m^2).
in vec2 uv;
uniform sampler2D gbuf_position;
uniform sampler2D gbuf_normal;
uniform int n_vpl;
uniform float eps;
uniform float area_clamp;
#ifdef MAX_VPLS_UBO
// a uniform block where the VPL set fits: llvmpipe loads it faster than a storage buffer
layout(std140, binding = 2) uniform VplBlock { Vpl vpls[MAX_VPLS_UBO]; };
#else
layout(std430, binding = 2) readonly buffer Vpls { Vpl vpls[]; };
#endif
out vec4 e_indirect;
void main() {
    vec4 P = texture(gbuf_position, uv);
    if (P.w <= 0.0) { e_indirect = vec4(0.0); return; }
    vec3 n = normalize(texture(gbuf_normal, uv).xyz);
    vec3 e = vec3(0.0);
    for (int i = 0; i < n_vpl; ++i)
        e += vpls[i].flux.rgb * vpl_transfer(P.xyz, n, vpls[i].position.xyz, vpls[i].normal.xyz, vpl_eps(vpls[i], eps, area_clamp));
    e_indirect = vec4(e, 1.0);
}
