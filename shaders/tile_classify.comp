#version 430
// One work group per T x T tile: "edge" when any pixel's weight is over the threshold, else
// "continuous"; continuous tiles get their block-averaged position and normal.
layout(local_size_x = TILE, local_size_y = TILE) in;
uniform sampler2D gbuf_position;
uniform sampler2D gbuf_normal;
uniform sampler2D edge_weight;
layout(binding = 0, rgba32f) writeonly uniform image2D tile_position;  // xyz avg position, w view depth
layout(binding = 1, rgba32f) writeonly uniform image2D tile_normal;    // xyz avg normal, w: 1 edge, 0 continuous, -1 empty
shared vec4 s_pos[TILE * TILE];
shared vec4 s_nrm[TILE * TILE];
void main() {
    ivec2 size = textureSize(gbuf_position, 0);
    ivec2 c = ivec2(gl_GlobalInvocationID.xy);
    uint i = gl_LocalInvocationIndex;
    vec4 sp = vec4(0.0), sn = vec4(0.0);
    if (all(lessThan(c, size))) {
        vec4 P = texelFetch(gbuf_position, c, 0);
        if (P.w > 0.0) {
            bool edge = texelFetch(edge_weight, c, 0).r > 0.0;
            sp = P;  // xyz position, w view depth
            sn = vec4(texelFetch(gbuf_normal, c, 0).xyz, edge ? 1025.0 : 1.0);  // w: count + 1024 x edges
        }
    }
    s_pos[i] = sp;
    s_nrm[i] = sn;
    barrier();
    for (uint stride = (TILE * TILE) / 2u; stride > 0u; stride >>= 1u) {
        if (i < stride) {
            s_pos[i] += s_pos[i + stride];
            s_nrm[i] += s_nrm[i + stride];
        }
        barrier();
    }
    if (i == 0u) {
        float total = s_nrm[0].w;
        float edges = floor(total / 1024.0);
        float count = total - edges * 1024.0;
        ivec2 t = ivec2(gl_WorkGroupID.xy);
        if (count < 0.5) {
            imageStore(tile_position, t, vec4(0.0));
            imageStore(tile_normal, t, vec4(0.0, 0.0, 0.0, -1.0));
        } else {
            vec3 nn = s_nrm[0].xyz;
            float len = length(nn);
            imageStore(tile_position, t, vec4(s_pos[0].xyz / count, s_pos[0].w / count));
            imageStore(tile_normal, t, vec4(len > 0.0 ? nn / len : vec3(0.0, 1.0, 0.0), edges > 0.5 ? 1.0 : 0.0));
        }
    }
}
