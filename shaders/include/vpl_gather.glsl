// The VPL buffer (binding 2) and the VPL sum at GATHER_POINTS points per shader invocation.
// Needs include/vpl_transfer.glsl. Each VPL's record is loaded once per invocation and used for
// all its points: llvmpipe loads a uniform block per lane whatever the index (~13 ms per float
// at 640x360 with 256 VPLs, about 6x the arithmetic), so 8 points per invocation make the gather
// ~4x faster there; a GPU loads a dynamically uniform index once, so GATHER_POINTS is 1 on it
// (app/frame.py: Frame.gather_points).
#include "points.glsl"
#ifdef MAX_VPLS_UBO
// a uniform block where the VPL set fits: llvmpipe loads it faster than a storage buffer
layout(std140, binding = 2) uniform VplBlock { Vpl vpls[MAX_VPLS_UBO]; };
#else
layout(std430, binding = 2) readonly buffer Vpls { Vpl vpls[]; };
#endif

// e[k] += E_indirect(x[k], n[k]) (W/m^2). A point with n = 0 receives nothing.
void vpl_gather(vec3 x[GATHER_POINTS], vec3 n[GATHER_POINTS], inout vec3 e[GATHER_POINTS],
                int n_vpl, float eps, float area_clamp) {
    for (int i = 0; i < n_vpl; ++i) {
        // only the floats used: a whole-struct copy would load the unused w components too
        vec3 xp = vpls[i].position.xyz;
        vec3 np = vpls[i].normal.xyz;
        vec3 flux = vpls[i].flux.rgb;
        float clamp_eps = max(eps, area_clamp * vpls[i].position.w);  // or the VPL's own radius
        for (int k = 0; k < GATHER_POINTS; ++k)
            e[k] += flux * vpl_transfer(x[k], n[k], xp, np, clamp_eps);
    }
}
