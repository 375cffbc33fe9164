#version 430
// The running mean of a still view's samples (the viewer's refinement, app/accumulate.py):
// mean_n = mean_{n-1} + (radiance - mean_{n-1}) / n, weight = 1/n (1 for the first sample).
layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = 0, rgba32f) uniform image2D mean_radiance;
uniform sampler2D radiance;
uniform float weight;
void main() {
    ivec2 c = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(c, imageSize(mean_radiance)))) return;
    vec4 m = imageLoad(mean_radiance, c);
    imageStore(mean_radiance, c, mix(m, texelFetch(radiance, c, 0), weight));
}
