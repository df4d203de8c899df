// Real spherical harmonics: the one GLSL definition (twin of src/sh/mod.rs, tested against it).
//
// Index i = l(l+1) + m; orthonormal; Condon-Shortley phase as in Green 2003:
//   Y_1^-1 = -sqrt(3/4pi) y,  Y_1^0 = sqrt(3/4pi) z,  Y_1^1 = -sqrt(3/4pi) x.
// Evaluated by the normalised three-term recurrence in Cartesian form, with no factorials
// and no trigonometry. With P~_l^m = K_l^m P_l^m / sin^m(theta):
//   P~_0^0 = 1/sqrt(4pi)
//   P~_m^m = -sqrt((2m+1)/(2m)) P~_{m-1}^{m-1}
//   P~_{m+1}^m = sqrt(2m+3) z P~_m^m
//   P~_l^m = a_lm (z P~_{l-1}^m - b_lm P~_{l-2}^m),
//     a_lm = sqrt((4l^2-1)/(l^2-m^2)),  b_lm = sqrt(((l-1)^2-m^2)/(4(l-1)^2-1))
// and Y_l^m = sqrt2 P~_l^m Re(x+iy)^m (m>0), sqrt2 P~_l^|m| Im(x+iy)^|m| (m<0), P~_l^0 (m=0).
#ifndef FURPRT_SH_GLSL
#define FURPRT_SH_GLSL

// Largest band count the shaders support (SH_MAX_BANDS^2 functions).
#define SH_MAX_BANDS 8
#define SH_MAX_COEFFS (SH_MAX_BANDS * SH_MAX_BANDS)

int sh_index(int l, int m) { return l * (l + 1) + m; }

// Writes Y_i(d) for i < bands^2 into y. d must be a unit vector; bands <= SH_MAX_BANDS.
void sh_eval(vec3 d, int bands, inout float y[SH_MAX_COEFFS]) {
    float c = 1.0; // Re (x + iy)^m
    float s = 0.0; // Im (x + iy)^m
    float pmm = 0.28209479177387814; // 1 / sqrt(4 pi)
    for (int m = 0; m < bands; ++m) {
        if (m > 0) {
            float c1 = c * d.x - s * d.y;
            float s1 = c * d.y + s * d.x;
            c = c1;
            s = s1;
            pmm *= -sqrt((2.0 * float(m) + 1.0) / (2.0 * float(m)));
        }
        float p2 = 0.0;  // P~_{l-2}^m
        float p1 = pmm;  // P~_{l-1}^m
        for (int l = m; l < bands; ++l) {
            float p;
            if (l == m) {
                p = pmm;
            } else if (l == m + 1) {
                p = sqrt(2.0 * float(m) + 3.0) * d.z * pmm;
            } else {
                float lf = float(l), mf = float(m), l1 = lf - 1.0;
                float a = sqrt((4.0 * lf * lf - 1.0) / (lf * lf - mf * mf));
                float b = sqrt((l1 * l1 - mf * mf) / (4.0 * l1 * l1 - 1.0));
                p = a * (d.z * p1 - b * p2);
            }
            if (l > m) {
                p2 = p1;
                p1 = p;
            }
            if (m == 0) {
                y[sh_index(l, 0)] = p;
            } else {
                y[sh_index(l, m)] = 1.4142135623730951 * p * c;
                y[sh_index(l, -m)] = 1.4142135623730951 * p * s;
            }
        }
    }
}

#endif
