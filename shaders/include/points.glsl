// The points a batched gather shades per invocation (include/vpl_gather.glsl, dome_gather in
// include/dir_lights.glsl): GATHER_POINTS of them, their G-buffer data, and the packing of a
// pixel in the compact pixel lists. Included by both; the guard keeps one copy.
#ifndef POINTS_GLSL
#define POINTS_GLSL
#ifndef GATHER_POINTS
#define GATHER_POINTS 1
#endif

uint pack_pixel(ivec2 c) { return uint(c.x) | (uint(c.y) << 16); }
ivec2 unpack_pixel(uint code) { return ivec2(int(code & 0xFFFFu), int(code >> 16)); }

// Position and unit normal of pixels c[k]; off the geometry both are 0 (n = 0 receives nothing).
void gbuffer_points(sampler2D gbuf_position, sampler2D gbuf_normal, ivec2 c[GATHER_POINTS],
                    out vec3 x[GATHER_POINTS], out vec3 n[GATHER_POINTS]) {
    for (int k = 0; k < GATHER_POINTS; ++k) {
        vec4 p = texelFetch(gbuf_position, c[k], 0);
        x[k] = p.w > 0.0 ? p.xyz : vec3(0.0);
        n[k] = p.w > 0.0 ? normalize(texelFetch(gbuf_normal, c[k], 0).xyz) : vec3(0.0);
    }
}
#endif
