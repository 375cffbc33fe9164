#version 430
#include "include/common.glsl"
#include "include/obscurance.glsl"
// Screen-space ambient obscurance, paper formula 3:
//   O = (1/mu) sum max((p_n - p).n, 0) / (1 + |p - p_n|^alpha),  A = clamp(1 - strength * O, 0, 1)
// with lengths in units of the world-space radius R (so strength does not depend on the scene's
// scale). The mu samples lie on a Vogel spiral of radius R projected to the screen, rotated per
// pixel by a fixed hash of the pixel (a seeded pattern: the same every frame).
// The samples' points p_n come from their view depth alone (gbuf_view_depth: one channel, not
// gbuf_position's four): the view-space point of pixel q's centre at view depth z is
// z (q ray_scale + ray_offset, -1), and p_n - p and n are taken in view space (the view matrix
// is a rotation and a translation).
uniform sampler2D gbuf_view_depth;  // linear view depth (m), 0 off the geometry
uniform sampler2D gbuf_normal;
uniform int samples;
uniform float radius;        // R, metres
#ifndef ALPHA_2
uniform float alpha;
#endif
uniform float strength;
uniform float proj_scale;    // pixels per metre at view depth 1 (full resolution)
uniform int step;            // 1: full resolution; 2: this target has every second pixel and row
uniform vec2 ray_scale;      // view-space (x, y) / view depth at pixel q's centre: q ray_scale + ray_offset
uniform vec2 ray_offset;
uniform mat3 view_rotation;  // world -> view, for the normal
out vec4 obscurance;         // r: A; gba: normal x view depth (0 off the geometry), for the blur

float hash(ivec2 c) {
    uint h = uint(c.x) * 73856093u ^ uint(c.y) * 19349663u;
    h = (h ^ (h >> 13)) * 1274126177u;
    return float(h & 0xFFFFu) / 65536.0;
}

vec3 view_point(ivec2 q, float z) { return z * vec3(vec2(q) * ray_scale + ray_offset, -1.0); }

void main() {
    ivec2 c = ivec2(gl_FragCoord.xy) * step;  // the G-buffer pixel
    ivec2 size = textureSize(gbuf_view_depth, 0);
    float z = texelFetch(gbuf_view_depth, c, 0).r;
    if (z <= 0.0) { obscurance = vec4(1.0, 0.0, 0.0, 0.0); return; }
    vec3 n = normalize(texelFetch(gbuf_normal, c, 0).xyz);
    vec3 nv = view_rotation * n;
    vec3 P = view_point(c, z);
    float r_px = radius * proj_scale / z;
    float rot = hash(c) * 2.0 * PI;
    // sample i's direction is at angle i * golden angle + rot: start at rot and turn by the
    // golden angle each step (no sin/cos per sample: they are slow on a CPU rasterizer)
    vec2 dir = vec2(cos(rot), sin(rot));
    const vec2 turn = vec2(cos(2.39996323), sin(2.39996323));
    float inv_r = 1.0 / radius;
    float o = 0.0;
    for (int i = 0; i < samples; ++i) {
        float t = (float(i) + 0.5) / float(samples);
        ivec2 q = c + ivec2(round(dir * (sqrt(t) * r_px)));
        dir = vec2(dir.x * turn.x - dir.y * turn.y, dir.x * turn.y + dir.y * turn.x);
        if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, size)) || q == c) continue;
        float zq = texelFetch(gbuf_view_depth, q, 0).r;
        if (zq <= 0.0) continue;
        vec3 d = (view_point(q, zq) - P) * inv_r;
        float d2 = dot(d, d);
#ifdef ALPHA_2
        // alpha = 2 (the default) a define: llvmpipe evaluated the pow of a select on the uniform
        // for every sample (~17% of the pass); precise keeps the sum unfused, as it was then
        precise float fall = d2;  // |d|^alpha
#else
        float fall = pow(d2, 0.5 * alpha);
#endif
        o += max(dot(d, nv), 0.0) / (1.0 + fall);
    }
    o /= float(samples);
    // gba: the blur's edge-stopping data in the same texel
    obscurance = vec4(clamp(1.0 - strength * o, 0.0, 1.0), pack_normal_depth(n, z));
}
