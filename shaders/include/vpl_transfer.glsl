// The VPL transfer, paper formula 1 over pi, written once (mirrored by app/passes/vpl.py:transfer).
// Irradiance (W/m^2) at x with normal n per watt of flux of a diffuse VPL at xp with normal np:
//   max(0, np.(x - xp)) * max(0, n.(xp - x)) / (pi * max(|x - xp|^2, eps^2)^2)
// eps (m) clamps the 1/r^4 singularity of nearby VPLs.
float vpl_transfer(vec3 x, vec3 n, vec3 xp, vec3 np, float eps) {
    vec3 d = x - xp;
    float r2 = max(dot(d, d), eps * eps);
    return max(dot(np, d), 0.0) * max(-dot(n, d), 0.0) / (3.14159265358979 * r2 * r2);
}

struct Vpl {
    vec4 position;   // xyz world (m), w: radius (m) of the surface area the VPL stands for
    vec4 normal;     // xyz unit
    vec4 flux;       // rgb: weighted flux Phi / (N q) (W)
};

