#version 430
// Glass as a thin filter: multiplied into the target (blend ZERO, SRC_COLOR) wherever the glass
// lies in front of the nearest opaque surface (depth test on, depth write off). The target holds
// the product of the transmittances of every pane between the viewer (or light) and that surface.
uniform vec3 transmittance;
out vec4 filter_out;
void main() { filter_out = vec4(transmittance, 1.0); }
