/* test_igrf.c: the IGRF C API without Python: status codes and date spans, two IAGA IGRF-14 check
 * values (rt_core/data/igrf/iaga_igrf14_check_values.json; all of them are checked by
 * rt_core/tests/test_igrf_iaga.py), the ECEF path against the geocentric NED rotated to ECEF, and
 * finite fields on the polar axis. */
#include "chl/igrf.h"

#include <math.h>
#include <stdio.h>

#include "chl/status.h"

static int fails;
#define CHECK(c) do { if (!(c)) { fprintf(stderr, "%s:%d: CHECK(%s) failed\n", __FILE__, __LINE__, #c); fails++; } } while (0)
#define DEG (3.14159265358979323846 / 180.0)

static void status_codes(void)
{
    chl_igrf_coef_t c;
    CHECK(chl_igrf_coef_at(CHL_IGRF13, 1900.0, &c) == CHL_OK);
    CHECK(chl_igrf_coef_at(CHL_IGRF13, 2025.0, &c) == CHL_OK);
    CHECK(chl_igrf_coef_at(CHL_IGRF13, 2025.001, &c) == CHL_E_RANGE);
    CHECK(chl_igrf_coef_at(CHL_IGRF14, 2030.0, &c) == CHL_OK);
    CHECK(chl_igrf_coef_at(CHL_IGRF14, 2030.001, &c) == CHL_E_RANGE);
    CHECK(chl_igrf_coef_at(CHL_IGRF14, 1899.999, &c) == CHL_E_RANGE);
    CHECK(chl_igrf_coef_at(CHL_IGRF14, NAN, &c) == CHL_E_RANGE);
    CHECK(chl_igrf_coef_at((chl_igrf_model_t)12, 2000.0, &c) == CHL_E_ARG);
    CHECK(chl_igrf_coef_at(CHL_IGRF14, 2000.0, NULL) == CHL_E_ARG);
    double b[3];
    CHECK(chl_igrf_geodetic(CHL_IGRF14, 2020.0, 100 * DEG, 0.0, 0.0, b) == CHL_E_RANGE);
    CHECK(chl_igrf_geodetic(CHL_IGRF14, 2031.0, 10 * DEG, 0.0, 0.0, b) == CHL_E_RANGE);
}

static void iaga_check_values(void)
{
    static const struct { double year, colat, lon, r, xyz[3]; } cases[] = {
        {2025, 56, -3, 6375, {28927.56, 261.98, 30910.08}},
        {2030, 45, -5, 6375, {22959.82, 224.80, 40764.14}},
    };
    for (unsigned k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        chl_igrf_coef_t c;
        double b[3];
        CHECK(chl_igrf_coef_at(CHL_IGRF14, cases[k].year, &c) == CHL_OK);
        chl_igrf_eval_geocentric(&c, cases[k].r, cases[k].colat * DEG, cases[k].lon * DEG, b);
        for (int i = 0; i < 3; i++) CHECK(fabs(b[i] - cases[k].xyz[i]) <= 0.01);
    }
}

static void ecef_matches_ned(void)
{
    chl_igrf_coef_t c;
    CHECK(chl_igrf_coef_at(CHL_IGRF14, 2026.5, &c) == CHL_OK);
    unsigned s = 12345u;
    double worst = 0.0;
    for (int k = 0; k < 200; k++) {
        s = s * 1103515245u + 12345u; double th = (s >> 8) * (180.0 / 16777216.0) * DEG;
        s = s * 1103515245u + 12345u; double ph = (s >> 8) * (360.0 / 16777216.0) * DEG;
        double r = 6400.0 + 20.0 * k, ned[3], be[3];
        chl_igrf_eval_geocentric(&c, r, th, ph, ned);
        double st = sin(th), ct = cos(th), sp = sin(ph), cp = cos(ph);
        double pos[3] = {1e3 * r * st * cp, 1e3 * r * st * sp, 1e3 * r * ct};
        /* north = -e_theta, east = e_phi, down = -e_r */
        double ref[3] = {
            1e-9 * (-ned[0] * ct * cp - ned[1] * sp - ned[2] * st * cp),
            1e-9 * (-ned[0] * ct * sp + ned[1] * cp - ned[2] * st * sp),
            1e-9 * (ned[0] * st - ned[2] * ct)};
        chl_igrf_eval_ecef(&c, pos, be);
        for (int i = 0; i < 3; i++) worst = fmax(worst, fabs(be[i] - ref[i]));
    }
    CHECK(worst < 1e-15);
    for (int sgn = -1; sgn <= 1; sgn += 2) {
        double pos[3] = {0.0, 0.0, sgn * 6.9e6}, be[3];
        chl_igrf_eval_ecef(&c, pos, be);
        CHECK(isfinite(be[0]) && isfinite(be[1]) && isfinite(be[2]) && fabs(be[2]) > 1e-5);
    }
}

int main(void)
{
    status_codes();
    iaga_check_values();
    ecef_matches_ned();
    printf("test_igrf: %s\n", fails ? "FAILED" : "ok");
    return fails != 0;
}
