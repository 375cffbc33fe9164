#version 430
// Depth only: the shadow map is the depth attachment. ALPHA_MASK: cut-outs (alpha-tested
// meshes) leave holes where their texture's alpha is under alpha_cutoff.
#ifdef ALPHA_MASK
in vec2 v_uv;
uniform sampler2D base_color;
uniform float alpha_cutoff;
#endif
void main() {
#ifdef ALPHA_MASK
    if (texture(base_color, v_uv).a < alpha_cutoff) discard;
#endif
}
