// SH coefficient rotation: the one GLSL implementation, twin of src/sh/rotation.rs (the
// method, the basis convention and the reflection rule are explained there), held to it to
// 1e-5 by tests/mesh_render.rs.
//
// Ivanic-Ruedenberg: band 1 is R with rows and columns in the (y, z, x) order of m = -1, 0, 1;
// band l follows from band 1 and band l - 1 by M^l_mn = u U + v V + w W (phase-free basis),
// then entry (m, n) is negated when m + n is odd (the Condon-Shortley phase of sh.glsl), and
// for a reflection (det R < 0, rotate by -R) odd bands are negated. Only two bands are kept
// (the previous and the current), so the private memory is 2 * 15 * 15 floats at 8 bands.
#ifndef FURPRT_SH_ROTATE_GLSL
#define FURPRT_SH_ROTATE_GLSL
#include "sh.glsl"

#define SHR_SIZE (2 * SH_MAX_BANDS - 1)

float shr_r1[9];
float shr_prev[SHR_SIZE * SHR_SIZE];
float shr_cur[SHR_SIZE * SHR_SIZE];

float shr_r(int i, int j) { return shr_r1[(i + 1) * 3 + (j + 1)]; }

// Entry (a, b) of band lp, stored in shr_prev.
float shr_at(int lp, int a, int b) { return shr_prev[(a + lp) * (2 * lp + 1) + (b + lp)]; }

float shr_p(int i, int l, int a, int b) {
    int lp = l - 1;
    if (b == l) {
        return shr_r(i, 1) * shr_at(lp, a, l - 1) - shr_r(i, -1) * shr_at(lp, a, -l + 1);
    } else if (b == -l) {
        return shr_r(i, 1) * shr_at(lp, a, -l + 1) + shr_r(i, -1) * shr_at(lp, a, l - 1);
    }
    return shr_r(i, 0) * shr_at(lp, a, b);
}

float shr_entry(int l, int m, int n) {
    float d = m == 0 ? 1.0 : 0.0;
    float denom = abs(n) == l ? float(2 * l * (2 * l - 1)) : float((l + n) * (l - n));
    int am = abs(m);
    float u = sqrt(float((l + m) * (l - m)) / denom);
    float v = 0.5 * sqrt((1.0 + d) * float((l + am - 1) * (l + am)) / denom) * (1.0 - 2.0 * d);
    float w = -0.5 * sqrt(float((l - am - 1) * (l - am)) / denom) * (1.0 - d);
    float sum = 0.0;
    if (u != 0.0) {
        sum += u * shr_p(0, l, m, n);
    }
    if (v != 0.0) {
        float big_v;
        if (m == 0) {
            big_v = shr_p(1, l, 1, n) + shr_p(-1, l, -1, n);
        } else if (m > 0) {
            float dm = m == 1 ? 1.0 : 0.0;
            big_v = shr_p(1, l, m - 1, n) * sqrt(1.0 + dm) - shr_p(-1, l, -m + 1, n) * (1.0 - dm);
        } else {
            float dm = m == -1 ? 1.0 : 0.0;
            big_v = shr_p(1, l, m + 1, n) * (1.0 - dm) + shr_p(-1, l, -m - 1, n) * sqrt(1.0 + dm);
        }
        sum += v * big_v;
    }
    if (w != 0.0) {
        float big_w = m > 0 ? shr_p(1, l, m + 1, n) + shr_p(-1, l, -m - 1, n)
                            : shr_p(1, l, m - 1, n) - shr_p(-1, l, -m + 1, n);
        sum += w * big_w;
    }
    return sum;
}

// Band l of c (bands^2 coefficients, furprt's basis) multiplied by the phase-free matrix in
// shr_cur, conjugated by diag((-1)^m) and, for a reflection, negated at odd l.
void shr_apply(int l, bool improper, inout float c[SH_MAX_COEFFS]) {
    int size = 2 * l + 1;
    int start = l * l;
    float band[SHR_SIZE];
    for (int k = 0; k < size; ++k) {
        band[k] = c[start + k];
    }
    float parity = (improper && (l & 1) == 1) ? -1.0 : 1.0;
    for (int m = 0; m < size; ++m) {
        float sum = 0.0;
        for (int n = 0; n < size; ++n) {
            float sign = ((m + n) & 1) == 1 ? -1.0 : 1.0; // (-1)^(m + n): the offsets of l cancel
            sum += sign * shr_cur[m * size + n] * band[n];
        }
        c[start + m] = parity * sum;
    }
}

// c := the coefficients of f o R^T (f rotated by R), for an orthogonal R; bands <= SH_MAX_BANDS.
void sh_rotate(mat3 R, int bands, inout float c[SH_MAX_COEFFS]) {
    bool improper = determinant(R) < 0.0;
    mat3 q = improper ? -R : R;
    const int axis[3] = int[](1, 2, 0);
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            shr_r1[i * 3 + j] = q[axis[j]][axis[i]]; // row axis[i], column axis[j]
        }
    }
    if (bands > 1) {
        for (int k = 0; k < 9; ++k) {
            shr_cur[k] = shr_r1[k];
        }
        shr_apply(1, improper, c);
    }
    for (int l = 2; l < bands; ++l) {
        int prev_size = 2 * l - 1;
        for (int k = 0; k < prev_size * prev_size; ++k) {
            shr_prev[k] = shr_cur[k];
        }
        int size = 2 * l + 1;
        for (int m = -l; m <= l; ++m) {
            for (int n = -l; n <= l; ++n) {
                shr_cur[(m + l) * size + (n + l)] = shr_entry(l, m, n);
            }
        }
        shr_apply(l, improper, c);
    }
}
#endif
