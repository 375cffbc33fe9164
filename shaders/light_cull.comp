#version 430
#include "include/lights.glsl"
// Tiled light culling: one 16x16 workgroup per screen tile. The tile's visible depth range
// [z_min, z_max] (linear view depth from the G-buffer) bounds a slice of the tile's frustum; a
// spot is kept when its cone (apex, axis, cutoff half-angle; unbounded range, the 1/r^2 falloff
// never reaches zero) touches the slice's bounding sphere. The tile's list is a bitmask of
// `words` uints, bit i = spot i, so the direct pass visits the kept spots in index order, the
// same order as the plain loop. The test is conservative: a culled spot adds exactly zero.
layout(local_size_x = 16, local_size_y = 16) in;

uniform sampler2D gbuf_view_depth;  // linear view depth (m), 0 = empty (gbuf_position's w alone)
uniform ivec2 size;                // image size in pixels
uniform int n_spot;
uniform int words;                 // mask words per tile: ceil(n_spot / 32)
uniform mat4 inv_view;             // view -> world (rigid)
uniform vec2 tan_half_fov;         // tan of the half field of view: x horizontal, y vertical
layout(std430, binding = 1) readonly buffer SpotLights { SpotLight spot_lights[]; };
layout(std430, binding = 3) writeonly buffer SpotTiles { uint spot_tiles[]; };

shared uint z_min_bits;
shared uint z_max_bits;

// Conservative sphere-vs-infinite-cone test (after Wronski, "Cull that cone"): the signed
// distance from the sphere centre to the cone's surface line, never more than the true distance.
bool cone_touches_sphere(SpotLight S, vec3 centre, float radius) {
    vec3 v = centre - S.position.xyz;
    float v_len2 = dot(v, v);
    float v_axis = dot(v, S.direction.xyz);
    float cos_a = S.cone.x;
    float sin_a = sqrt(max(1.0 - cos_a * cos_a, 0.0));
    float off_axis = sqrt(max(v_len2 - v_axis * v_axis, 0.0));
    float dist = cos_a * off_axis - v_axis * sin_a;
    return dist <= radius && v_axis >= -radius;
}

void main() {
    uint lid = gl_LocalInvocationIndex;
    if (lid == 0u) {
        z_min_bits = 0x7f7fffffu;   // FLT_MAX
        z_max_bits = 0u;
    }
    barrier();
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (all(lessThan(px, size))) {
        float z = texelFetch(gbuf_view_depth, px, 0).x;
        if (z > 0.0) {
            // positive floats order like their bit patterns
            atomicMin(z_min_bits, floatBitsToUint(z));
            atomicMax(z_max_bits, floatBitsToUint(z));
        }
    }
    barrier();

    ivec2 tiles = (size + 15) / 16;
    uint tile = gl_WorkGroupID.y * uint(tiles.x) + gl_WorkGroupID.x;
    bool empty = z_max_bits == 0u;
    float z0 = uintBitsToFloat(z_min_bits);
    float z1 = uintBitsToFloat(z_max_bits);

    // the tile's frustum slice in view space (camera looks down -z), bounded by a sphere; the
    // unjittered projection's: a sample's jitter (app.accumulate.jitter, at most half a pixel)
    // keeps every pixel centre's ray within the tile's edges, which the sphere bounds
    vec2 lo = vec2(gl_WorkGroupID.xy * 16u) / vec2(size) * 2.0 - 1.0;
    vec2 hi = vec2(min(ivec2(gl_WorkGroupID.xy * 16u) + 16, size)) / vec2(size) * 2.0 - 1.0;
    vec3 corners[8];
    vec3 centre = vec3(0.0);
    for (int k = 0; k < 8; ++k) {
        vec2 ndc = vec2((k & 1) != 0 ? hi.x : lo.x, (k & 2) != 0 ? hi.y : lo.y);
        float z = (k & 4) != 0 ? z1 : z0;
        corners[k] = vec3(ndc * tan_half_fov * z, -z);
        centre += corners[k] * 0.125;
    }
    float radius = 0.0;
    for (int k = 0; k < 8; ++k) radius = max(radius, distance(corners[k], centre));
    radius = radius * 1.001 + 1e-4 * (1.0 + z1);   // float slack: G-buffer positions vs exact rays
    vec3 centre_world = (inv_view * vec4(centre, 1.0)).xyz;

    for (int w = int(lid); w < words; w += 256) {
        uint bits = 0u;
        if (!empty) {
            int first = w * 32;
            int last = min(first + 32, n_spot);
            for (int i = first; i < last; ++i)
                if (cone_touches_sphere(spot_lights[i], centre_world, radius)) bits |= 1u << uint(i - first);
        }
        spot_tiles[tile * uint(words) + uint(w)] = bits;
    }
}
