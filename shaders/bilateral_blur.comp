#version 430
#include "include/obscurance.glsl"
// One direction of a separable bilateral blur: Gaussian in pixels times weights that fall with
// the relative depth difference and the normal difference, so it does not bleed across edges.
// The obscurance target holds r = A, gba = normal x view depth (include/obscurance.glsl), so that
// one fetch per texel gives all three; texels off the geometry (0) take no part and keep their A.
// One invocation blurs a run of RUN consecutive pixels along the blur direction, its taps sliding
// through a window of RUN + 2 RADIUS texels: each texel is fetched and unpacked once per run
// instead of once per tap (texel fetches are per lane on llvmpipe). Every loop has a constant
// trip count, so that NIR unrolls it and the window is indexed by constants (an array indexed at
// run time would be memory, per lane). The first direction (HORIZONTAL) writes A alone (r32f);
// the second reads A from it and the normal x depth from the obscurance target again (what the
// first would only have copied; an rgba32f image store costs ~4x an r32f one here). Each pixel's
// taps are summed in the order k = -RADIUS .. RADIUS, as the fragment shader this replaced did
// (bit-identical on llvmpipe).
layout(local_size_x = 8, local_size_y = 8) in;
uniform sampler2D source;    // A in r, normal x view depth in gba (the obscurance target)
#ifndef HORIZONTAL
uniform sampler2D source_a;  // the first direction's A
#endif
uniform float depth_sigma;   // relative depth difference
#ifdef OUT_RGBA
layout(binding = 0, rgba32f) writeonly uniform image2D blurred;  // A, normal x depth passed on
#else
layout(binding = 0, r32f) writeonly uniform image2D blurred;
#endif
#ifndef RADIUS  // set by app/passes/obscurance.py (BLUR_RADIUS, BLUR_RUN)
#define RADIUS 4
#endif
#ifndef RUN
#define RUN 8
#endif
#define WIN (RUN + 2 * RADIUS)
void main() {
    ivec2 size = textureSize(source, 0);
    ivec2 g = ivec2(gl_GlobalInvocationID.xy);
#ifdef HORIZONTAL
    ivec2 dir = ivec2(1, 0);
    ivec2 c0 = ivec2(g.x * RUN, g.y);
    int len = size.x;
    if (g.y >= size.y || c0.x >= size.x) return;
#else
    ivec2 dir = ivec2(0, 1);
    ivec2 c0 = ivec2(g.x, g.y * RUN);
    int len = size.y;
    if (g.x >= size.x || c0.y >= size.y) return;
#endif
    int i0 = c0.x * dir.x + c0.y * dir.y;  // the run's first pixel along the direction
    float a[WIN];
    vec3 nz[WIN], n[WIN];
    float depth[WIN];
    bool ok[WIN];
    for (int j = 0; j < WIN; ++j) {
        int i = i0 - RADIUS + j;
        ivec2 q = c0 + dir * (clamp(i, 0, len - 1) - i0);
        vec4 T = texelFetch(source, q, 0);
#ifdef HORIZONTAL
        a[j] = T.r;
#else
        a[j] = texelFetch(source_a, q, 0).r;
#endif
        nz[j] = T.yzw;
        ok[j] = unpack_normal_depth(T.yzw, n[j], depth[j]) && i >= 0 && i < len;
    }
    float sigma = float(RADIUS) * 0.5 + 0.5;
    float inv_2s2 = 0.5 / (sigma * sigma);
    float res[RUN];
    for (int r = 0; r < RUN; ++r) {
        int c = RADIUS + r;
        float sum = 0.0, wsum = 0.0;
        float inv_dz = 1.0 / (depth[c] * depth_sigma);
        for (int k = -RADIUS; k <= RADIUS; ++k) {
            float dz = (depth[c + k] - depth[c]) * inv_dz;
            float w = exp(-float(k * k) * inv_2s2 - dz * dz) * normal_weight(n[c], n[c + k]);
            if (ok[c + k]) {
                sum += w * a[c + k];
                wsum += w;
            }
        }
        res[r] = ok[c] ? (wsum > 0.0 ? sum / wsum : a[c]) : a[c];
    }
    for (int r = 0; r < RUN; ++r) {
        if (i0 + r < len) {
#ifdef OUT_RGBA
            imageStore(blurred, c0 + dir * r, vec4(res[r], nz[RADIUS + r]));
#else
            imageStore(blurred, c0 + dir * r, vec4(res[r]));
#endif
        }
    }
}
