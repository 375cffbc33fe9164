#version 430
#include "include/lights.glsl"
#include "include/dir_lights.glsl"
// The sky's dome lights (one shadow tap each) added to the sun + spots that the direct pass wrote,
// GATHER_POINTS pixels per invocation: every pixel (a row's neighbours per invocation), or with
// PIXEL_LIST the pixels of a list (block mode with block_sky: the pixels whose dome light the
// blocks cannot give, pixel_list.comp).
#ifdef PIXEL_LIST
layout(local_size_x = 64) in;
layout(std430, binding = 3) readonly buffer PixelList { uint count; uint pixels[]; };
uniform int n_pixels;
#else
layout(local_size_x = 8, local_size_y = 8) in;
#endif
uniform sampler2D gbuf_position;
uniform sampler2D gbuf_normal;
#ifdef NORMAL_MAP
uniform sampler2D gbuf_geo_normal;  // the shadow lookups' offset normal (scenes with normal maps)
#endif
uniform int dome_first;        // the dome lights are dir_lights[dome_first, dome_end)
uniform int dome_end;
layout(binding = 0, rgba32f) uniform image2D e_direct;
void main() {
    ivec2 c[GATHER_POINTS];
    bool valid[GATHER_POINTS];
#ifdef PIXEL_LIST
    int k0 = int(gl_GlobalInvocationID.x) * GATHER_POINTS;
    if (k0 >= n_pixels) return;
    for (int k = 0; k < GATHER_POINTS; ++k) {
        c[k] = unpack_pixel(pixels[min(k0 + k, n_pixels - 1)]);  // past the end: the last again, not stored
        valid[k] = k0 + k < n_pixels;
    }
#else
    ivec2 size = imageSize(e_direct);
    ivec2 c0 = ivec2(int(gl_GlobalInvocationID.x) * GATHER_POINTS, int(gl_GlobalInvocationID.y));
    if (c0.x >= size.x || c0.y >= size.y) return;
    for (int k = 0; k < GATHER_POINTS; ++k) {
        valid[k] = c0.x + k < size.x;
        c[k] = min(c0 + ivec2(k, 0), size - 1);
    }
#endif
    vec3 x[GATHER_POINTS], n[GATHER_POINTS], e[GATHER_POINTS];
    gbuffer_points(gbuf_position, gbuf_normal, c, x, n);
    for (int k = 0; k < GATHER_POINTS; ++k) e[k] = vec3(0.0);
#ifdef NORMAL_MAP
    vec3 ng[GATHER_POINTS];
    for (int k = 0; k < GATHER_POINTS; ++k) ng[k] = texelFetch(gbuf_geo_normal, c[k], 0).xyz;
    dome_gather(x, n, ng, e, dome_first, dome_end);
#else
    dome_gather(x, n, n, e, dome_first, dome_end);
#endif
    for (int k = 0; k < GATHER_POINTS; ++k)
        if (valid[k]) imageStore(e_direct, c[k], imageLoad(e_direct, c[k]) + vec4(e[k], 0.0));
}
