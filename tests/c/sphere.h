/* A test model for the C ABI tests, generated (the repository holds no
 * copied models). C99. */
#ifndef MESHMARK_TEST_SPHERE_H
#define MESHMARK_TEST_SPHERE_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

/* A latitude-longitude sphere pushed out by Gaussian bumps. */
static void bumpy_sphere(int nlat, int nlon, double** out_v, size_t* nv, uint32_t** out_f, size_t* nf) {
    const double pi = 3.14159265358979323846;
    size_t n = (size_t)(nlat - 1) * nlon + 2, f = 0, i;
    double* v = malloc(n * 3 * sizeof(double));
    uint32_t* t = malloc((size_t)nlon * (nlat - 1) * 2 * 3 * sizeof(uint32_t));
    int a, b, k;
    double cx[18], cy[18], cz[18], ch[18];
    for (k = 0; k < 18; ++k) {
        double y = 1 - 2 * (k + 0.5) / 18, r = sqrt(1 - y * y), th = pi * (3 - sqrt(5.0)) * k;
        cx[k] = r * cos(th); cy[k] = y; cz[k] = r * sin(th); ch[k] = 0.12 + 0.05 * (k % 4);
    }
    v[0] = 0; v[1] = 1; v[2] = 0;
    for (a = 1; a < nlat; ++a)
        for (b = 0; b < nlon; ++b) {
            double th = pi * a / nlat, ph = 2 * pi * b / nlon;
            double* p = v + 3 * (1 + (size_t)(a - 1) * nlon + b);
            p[0] = sin(th) * cos(ph); p[1] = cos(th); p[2] = sin(th) * sin(ph);
        }
    v[3 * (n - 1)] = 0; v[3 * (n - 1) + 1] = -1; v[3 * (n - 1) + 2] = 0;
    for (i = 0; i < n; ++i) {
        double* p = v + 3 * i, rad = 1;
        for (k = 0; k < 18; ++k) {
            double d2 = (p[0] - cx[k]) * (p[0] - cx[k]) + (p[1] - cy[k]) * (p[1] - cy[k]) + (p[2] - cz[k]) * (p[2] - cz[k]);
            rad += ch[k] * exp(-d2 / 0.03);
        }
        p[0] *= rad; p[1] *= rad; p[2] *= rad;
    }
#define RING(a_, b_) ((uint32_t)(1 + (size_t)((a_) - 1) * nlon + ((b_) % nlon)))
    for (b = 0; b < nlon; ++b) {
        t[3 * f] = 0; t[3 * f + 1] = RING(1, b + 1); t[3 * f + 2] = RING(1, b); ++f;
    }
    for (a = 1; a < nlat - 1; ++a)
        for (b = 0; b < nlon; ++b) {
            t[3 * f] = RING(a, b); t[3 * f + 1] = RING(a, b + 1); t[3 * f + 2] = RING(a + 1, b); ++f;
            t[3 * f] = RING(a + 1, b); t[3 * f + 1] = RING(a, b + 1); t[3 * f + 2] = RING(a + 1, b + 1); ++f;
        }
    for (b = 0; b < nlon; ++b) {
        t[3 * f] = (uint32_t)(n - 1); t[3 * f + 1] = RING(nlat - 1, b); t[3 * f + 2] = RING(nlat - 1, b + 1); ++f;
    }
#undef RING
    *out_v = v; *nv = n; *out_f = t; *nf = f;
}

#endif
