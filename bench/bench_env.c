/* Cost of one call of the environment functions the simulation step uses (CPU ns per call),
 * printed as "env_bench NAME NS" lines for bench/bench_env.py. Usage: bench_env [N]. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "chl/atmosphere.h"
#include "chl/frames.h"
#include "chl/sun.h"
#include "chl/time.h"

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec * 1e9 + ts.tv_nsec;
}

static volatile double sink;   /* keeps the optimiser from dropping the work */

#define BENCH(name, n, body)                                   \
    do {                                                       \
        double t0_ = now_ns();                                 \
        for (long i = 0; i < (n); i++) {                       \
            body;                                              \
        }                                                      \
        printf("env_bench %s %.1f\n", name, (now_ns() - t0_) / (n)); \
    } while (0)

int main(int argc, char **argv)
{
    long n = argc > 1 ? atol(argv[1]) : 20000;
    chl_jd_t t0;
    chl_jd_from_utc_calendar(2026, 12, 14, 3, 0, 0.0, &t0);
    chl_eop_t eop = {-0.05, 1e-6, 2e-6};
    chl_earth_rot_t er;
    chl_sun_interp_t si;
    chl_earth_rot_init(&er, t0, &eop);
    chl_sun_interp_init(&si, t0);
    double R[3][3], r[3] = {6778e3, 1000e3, 200e3}, v[3] = {-100.0, 7600.0, 300.0}, ro[3], vo[3], s[3];
    double lat, lon, h;
    chl_atm_t exp_m = {.model = CHL_ATM_EXPONENTIAL}, hp_m = {.model = CHL_ATM_HARRIS_PRIESTER, .hp_n = 4};
    chl_sun_eci(t0, s);

    BENCH("gcrs_to_itrs_fast", n, { chl_gcrs_to_itrs_matrix(&er, chl_jd_add_seconds(t0, 0.005 * i), R); sink = R[0][1]; });
    BENCH("gcrs_to_itrs_full", n / 10, { chl_gcrs_to_itrs_matrix_full(chl_jd_add_seconds(t0, 0.005 * i), &eop, R); sink = R[0][1]; });
    BENCH("earth_rot_init", n / 20, { chl_earth_rot_init(&er, chl_jd_add_seconds(t0, 0.005 * i), &eop); sink = er.c2i[0][1]; });
    BENCH("teme_to_gcrs", n / 10, { chl_teme_to_gcrs(chl_jd_add_seconds(t0, 0.005 * i), &eop, r, v, ro, vo); sink = ro[0]; });
    BENCH("sun_interp_eval", n, { chl_sun_interp_eval(&si, chl_jd_add_seconds(t0, 0.005 * i), ro); sink = ro[0]; });
    BENCH("sun_eci_full", n / 10, { chl_sun_eci(chl_jd_add_seconds(t0, 0.005 * i), ro); sink = ro[0]; });
    BENCH("eclipse_fraction", n, { r[1] = 1000e3 + i; sink = chl_eclipse_fraction(r, s); });
    BENCH("density_exponential", n, { sink = chl_atm_density(&exp_m, r, s, 300e3 + i); });
    BENCH("density_harris_priester", n, { sink = chl_atm_density(&hp_m, r, s, 300e3 + i); });
    BENCH("ecef_to_geodetic", n, { r[2] = 200e3 + i; chl_ecef_to_geodetic(r, &lat, &lon, &h); sink = h; });
    BENCH("lvlh_dcm", n, { r[2] = 200e3 + i; chl_lvlh_dcm(r, v, R); sink = R[0][0]; });
    return 0;
}
