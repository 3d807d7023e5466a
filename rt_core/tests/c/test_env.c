/* test_env.c: the environment C API without Python (also for the Pi cross build): one TEME -> GCRS
 * state and one geometric Sun computed by astropy 8.0 (offline, bundled IERS; the full comparisons
 * are in rt_core/tests/test_frames_teme_astropy.py and test_sun_geometry.py), the per-step fast
 * paths against the full models, eclipse end points, the exponential table and the co-rotating wind. */
#include <math.h>
#include <stdio.h>

#include "chl/atmosphere.h"
#include "chl/frames.h"
#include "chl/status.h"
#include "chl/sun.h"
#include "chl/time.h"

static int fails;
#define CHECK(c) do { if (!(c)) { fprintf(stderr, "%s:%d: CHECK(%s) failed\n", __FILE__, __LINE__, #c); fails++; } } while (0)
#define DEG (3.14159265358979323846 / 180.0)
#define MAS (DEG / 3.6e6)

static double dist3(const double a[3], const double b[3])
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

static void teme_against_astropy(void)
{
    chl_jd_t utc = {2458790.0, -0.36509375};   /* 2019-11-02T03:14:15.9 UTC */
    chl_eop_t eop = {-0.15917544131875, 8.015077241992043e-07, 1.3580311295419708e-06};
    double r[3] = {6778.137, 1000.0, -200.0}, v[3] = {-1.1, 7.2, 1.3}, rg[3], vg[3];
    const double r_ref[3] = {6782.115465558549, 969.927393844681, -212.81882733964144};
    const double v_ref[3] = {-1.0655912248748791, 7.204792056805559, 1.302108277391767};
    chl_teme_to_gcrs(utc, &eop, r, v, rg, vg);
    CHECK(dist3(rg, r_ref) < 1e-3);   /* km: 1 m */
    CHECK(dist3(vg, v_ref) < 1e-6);   /* km/s: 1 mm/s */
}

static void sun_against_astropy(void)
{
    chl_jd_t utc = {2463735.0, 0.0};             /* 2033-05-17T12:00:00 UTC */
    const double s_ref[3] = {83629807.46438822e3, 115673575.74585095e3, 50139937.056873225e3};
    double s[3];
    chl_sun_eci(utc, s);
    CHECK(dist3(s, s_ref) < 1e3);                /* 1 km, i.e. 1.4e-3 arcsec at 1 au */
}

static double rot_angle(double A[3][3], double B[3][3])
{
    double D[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            D[i][j] = A[i][0] * B[j][0] + A[i][1] * B[j][1] + A[i][2] * B[j][2];
    double w0 = D[2][1] - D[1][2], w1 = D[0][2] - D[2][0], w2 = D[1][0] - D[0][1];
    return 0.5 * sqrt(w0 * w0 + w1 * w1 + w2 * w2);
}

static void fast_paths(void)
{
    chl_jd_t t0;
    CHECK(chl_jd_from_utc_calendar(2026, 12, 14, 3, 0, 0.0, &t0) == CHL_OK);
    chl_eop_t eop = {0.05, 1e-6, -2e-6};
    chl_earth_rot_t er;
    chl_earth_rot_init(&er, t0, &eop);
    double Rf[3][3], Rs[3][3];
    for (double dt = -CHL_EARTH_ROT_REFRESH_S; dt <= CHL_EARTH_ROT_REFRESH_S; dt += 600.0) {
        chl_jd_t t = chl_jd_add_seconds(t0, dt);
        chl_gcrs_to_itrs_matrix(&er, t, Rf);
        chl_gcrs_to_itrs_matrix_full(t, &eop, Rs);
        CHECK(rot_angle(Rf, Rs) < 0.1 * MAS);
    }
    chl_sun_interp_t si;
    chl_sun_interp_init(&si, t0);
    for (double dt = -CHL_SUN_INTERP_VALID_S; dt <= CHL_SUN_INTERP_VALID_S; dt += 3600.0) {
        double a[3], b[3];
        chl_jd_t t = chl_jd_add_seconds(t0, dt);
        chl_sun_interp_eval(&si, t, a);
        chl_sun_eci(t, b);
        CHECK(dist3(a, b) < 5e3);                /* 5 km: < 0.01 arcsec */
    }
}

static void eclipse_and_atmosphere(void)
{
    double sun[3] = {CHL_AU_M, 0, 0}, lit[3] = {7e6, 0, 0}, dark[3] = {-7e6, 0, 0}, edge[3] = {-7e6, 6378137.0, 0};
    CHECK(chl_eclipse_fraction(lit, sun) == 1.0);
    CHECK(chl_eclipse_fraction(dark, sun) == 0.0);
    double f = chl_eclipse_fraction(edge, sun);
    CHECK(f > 0.0 && f < 1.0);
    CHECK(fabs(chl_atm_exponential(400e3) / 3.725e-12 - 1.0) < 1e-14);
    CHECK(fabs(chl_atm_exponential(0.0) / 1.225 - 1.0) < 1e-14);
    chl_atm_t hp = {.model = CHL_ATM_HARRIS_PRIESTER, .f107 = 0.0, .hp_n = 4};
    double apex[3] = {7e6 * cos(30 * DEG), 7e6 * sin(30 * DEG), 0};   /* the bulge apex: Sun RA + 30 deg */
    CHECK(fabs(chl_atm_density(&hp, apex, sun, 400e3) / 7.492e-12 - 1.0) < 1e-12);
    double r[3] = {7e6, 0, 0}, v[3] = {0, 7.5e3, 0}, vr[3];
    chl_atm_vrel(r, v, vr);
    CHECK(fabs(vr[1] - (7.5e3 - CHL_OMEGA_EARTH_RAD_S * 7e6)) < 1e-9 && vr[0] == 0.0 && vr[2] == 0.0);
    double R[3][3];
    CHECK(chl_lvlh_dcm(r, v, R) == CHL_OK && fabs(R[1][0] - 1.0) < 1e-15 && fabs(R[0][2] + 1.0) < 1e-15);
    CHECK(chl_lvlh_dcm(r, r, R) == CHL_E_ARG);
}

int main(void)
{
    teme_against_astropy();
    sun_against_astropy();
    fast_paths();
    eclipse_and_atmosphere();
    printf("test_env: %s (%d failed checks)\n", fails ? "FAIL" : "ok", fails);
    return fails != 0;
}
