// The obscurance targets hold A in r and, in g, b, a, the unit normal x the view depth (0 off the
// geometry), written by ambient_obscurance.frag: the bilateral blur and the half-resolution
// upsampling weigh their taps by it without fetching the G-buffer again.
vec3 pack_normal_depth(vec3 n, float depth) { return n * depth; }

// false off the geometry
bool unpack_normal_depth(vec3 nz, out vec3 n, out float depth) {
    float z2 = dot(nz, nz);
    if (z2 <= 0.0) return false;
    float inv = inversesqrt(z2);
    n = nz * inv;
    depth = z2 * inv;
    return true;
}

// The taps' normal weight: cos(normal difference)^32, by squaring.
float normal_weight(vec3 n, vec3 m) {
    float w = max(dot(n, m), 0.0);
    w *= w; w *= w; w *= w; w *= w; w *= w;
    return w;
}
