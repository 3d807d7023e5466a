/* physics1_dump.c: prints physics-I results (SGP4/SDP4, TEME -> GCRS, GCRS -> ITRS, geodetic,
 * IGRF-13/14, Sun, eclipse, atmospheres, time scales) as "name index value..." lines with 17
 * significant digits. mk/physics1_cross.mk builds it natively and for aarch64 (the Pi 4, ERFA
 * linked statically) and rt_core/tests/physics1_cross_compare.py compares the two outputs with
 * a tolerance, never bit for bit: Debian's arm64 ERFA and gcc contract a*b+c into fused
 * multiply-adds, so the last bits differ. Not a test_*.c: it checks nothing by itself. */
#include <math.h>
#include <stdio.h>

#include "chl/atmosphere.h"
#include "chl/frames.h"
#include "chl/igrf.h"
#include "chl/sgp4.h"
#include "chl/status.h"
#include "chl/sun.h"
#include "chl/time.h"
#include "chl/tle.h"

#define DEG (3.14159265358979323846 / 180.0)

static void put(const char *name, int i, const double *x, int n)
{
    printf("%s %d", name, i);
    for (int k = 0; k < n; k++)
        printf(" %.17g", x[k]);
    printf("\n");
}

/* Near-earth, Lyddane deep space, GPS, Molniya (12 h resonance), 24 h resonance, GEO
 * (Vallado's SGP4-VER.TLE). */
static const char *TLES[][2] = {
    {"1 00005U 58002B   00179.78495062  .00000023  00000-0  28098-4 0  4753",
     "2 00005  34.2682 348.7242 1859667 331.7664  19.3264 10.82419157413667"},
    {"1 04632U 70093B   04031.91070959 -.00000084  00000-0  10000-3 0  9955",
     "2 04632  11.4628 273.1101 1450506 207.6000 143.9350  1.20231981 44145"},
    {"1 28129U 03058A   06175.57071136 -.00000104  00000-0  10000-3 0   459",
     "2 28129  54.7298 324.8098 0048506 266.2640  93.1663  2.00562768 18443"},
    {"1 09880U 77021A   06176.56157475  .00000421  00000-0  10000-3 0  9814",
     "2 09880  64.5968 349.3786 7069051 270.0229  16.3320  2.00813614112380"},
    {"1 14128U 83058A   06176.02844893 -.00000158  00000-0  10000-3 0  9627",
     "2 14128  11.4384  35.2134 0011562  26.4582 333.5652  0.98870114 46093"},
    {"1 24208U 96044A   06177.04061740 -.00000094  00000-0  10000-3 0  1600",
     "2 24208   3.8536  80.0121 0026640 311.0977  48.3000  1.00778054 36119"},
};

static int dump_sgp4(void)
{
    for (int k = 0; k < (int)(sizeof TLES / sizeof TLES[0]); k++) {
        chl_tle_t tle;
        chl_sgp4_t s;
        char err[128];
        if (chl_tle_parse(TLES[k][0], TLES[k][1], &tle, err, sizeof err) != CHL_OK) {
            fprintf(stderr, "physics1_dump: TLE %d: %s\n", k, err);
            return 1;
        }
        chl_sgp4_init(&s, &tle, 'i');
        for (int j = 0; j <= 24; j++) {
            double rv[7];
            rv[6] = chl_sgp4(&s, -1440.0 + 120.0 * j, rv, rv + 3);
            put("sgp4", 100 * k + j, rv, 7);
        }
    }
    return 0;
}

static void dump_frames(void)
{
    chl_eop_t eop = {-0.159, 8.0e-7, 1.36e-6};
    double r[3] = {6778.137, 1000.0, -200.0}, v[3] = {-1.1, 7.2, 1.3};
    for (int j = 0; j < 20; j++) {
        chl_jd_t utc = {2433282.5 + 1826.25 * j, 0.123456789};   /* 1950 .. 2045 */
        double out[12], R[3][3];
        chl_teme_to_gcrs(utc, &eop, r, v, out, out + 3);
        chl_gcrs_to_itrs(utc, &eop, out, out + 3, out + 6, out + 9);
        put("teme_gcrs_itrs", j, out, 12);
        chl_gcrs_to_itrs_matrix_full(utc, &eop, R);
        put("gcrs_itrs_matrix", j, &R[0][0], 9);
        chl_earth_rot_t er;
        chl_earth_rot_init(&er, utc, &eop);
        chl_gcrs_to_itrs_matrix(&er, chl_jd_add_seconds(utc, 1800.0), R);
        put("earth_rot_fast", j, &R[0][0], 9);
        double lvlh[3][3];
        chl_lvlh_dcm(out, out + 3, lvlh);
        put("lvlh", j, &lvlh[0][0], 9);
        double r_m[3] = {1e3 * out[0], 1e3 * out[1], 1e3 * out[2]};
        chl_frame_dcm(CHL_RF_NED, CHL_RF_TEME, utc, &eop, r_m, NULL, R);
        put("frame_dcm_ned_teme", j, &R[0][0], 9);
    }
    for (int j = 0; j < 24; j++) {
        double lat = (-89.0 + 7.7 * j) * DEG, lon = (-179.0 + 15.1 * j) * DEG, h = 1e3 * (j * j * 75.0);
        double e[3], g[6];
        chl_geodetic_to_ecef(lat, lon, h, e);
        chl_ecef_to_geodetic(e, g, g + 1, g + 2);
        chl_ecef_to_spherical(e, g + 3, g + 4, g + 5);
        put("geodetic_ecef", j, e, 3);
        put("geodetic_back", j, g, 6);
    }
}

static void dump_igrf(void)
{
    for (int j = 0; j < 30; j++) {
        double year = 1900.0 + 4.3 * j, b[6], pos[3];
        chl_igrf_coef_t c;
        chl_igrf_coef_at(CHL_IGRF14, year, &c);
        chl_igrf_eval_geocentric(&c, 6371.2 + 40.0 * j, (3.0 + 5.9 * j) * DEG, (-170.0 + 11.0 * j) * DEG, b);
        chl_igrf_geodetic(year <= 2025.0 ? CHL_IGRF13 : CHL_IGRF14, year, (-80.0 + 5.5 * j) * DEG,
                          (10.0 * j) * DEG, 25.0 * j, b + 3);
        put("igrf_ned", j, b, 6);
        chl_spherical_to_ecef((60.0 - 4.0 * j) * DEG, (7.0 * j) * DEG, 1e5 * j, pos);
        chl_igrf_eval_ecef(&c, pos, b);
        put("igrf_ecef", j, b, 3);
    }
}

static void dump_sun_atm_time(void)
{
    chl_atm_t hp = {.model = CHL_ATM_HARRIS_PRIESTER, .f107 = 0.0, .hp_n = 4};
    chl_atm_t ms = {.model = CHL_ATM_NRLMSISE00, .f107 = 180.0, .f107a = 160.0, .ap = 12.0};
    for (int j = 0; j < 40; j++) {
        chl_jd_t utc = {2433282.5 + 913.125 * j, 0.37};    /* 1950 .. 2047 */
        double s[3], sat[3] = {-7e6, 6.37e6 + 1e4 * j, 1e3 * j}, out[8];
        chl_sun_eci(utc, s);
        put("sun", j, s, 3);
        double sx[3] = {CHL_AU_M, 0, 0};
        out[0] = chl_eclipse_fraction(sat, sx);
        double alt = 1e3 * (25.0 * j);
        double rsat[3] = {(6378137.0 + alt) * cos(0.1 * j), (6378137.0 + alt) * sin(0.1 * j), 1e5};
        out[1] = chl_atm_exponential(alt);
        out[2] = chl_atm_harris_priester(rsat, s, 100e3 + alt, 4, 0.0);
        out[3] = chl_atm_density(&hp, rsat, s, 100e3 + alt);
        out[4] = chl_atm_nrlmsise00(&ms, utc, (-70.0 + 3.5 * j) * DEG, (9.0 * j) * DEG, 80e3 + alt);
        chl_jd_t tt, ut1;
        chl_utc_to_tt(utc, &tt);
        chl_utc_to_ut1(utc, 0.3, &ut1);
        out[5] = tt.jd2;
        out[6] = ut1.jd2;
        out[7] = chl_decimal_year(utc);
        put("sun_atm_time", j, out, 8);
        double v[3] = {0, 7.5e3, 10.0 * j}, vr[6], R_ei[3][3];
        chl_atm_vrel(rsat, v, vr);
        chl_gcrs_to_itrs_matrix_full(utc, NULL, R_ei);
        chl_atm_vrel_axis(R_ei, rsat, v, vr + 3);
        put("vrel", j, vr, 6);
    }
}

int main(void)
{
    if (dump_sgp4())
        return 1;
    dump_frames();
    dump_igrf();
    dump_sun_atm_time();
    return 0;
}
