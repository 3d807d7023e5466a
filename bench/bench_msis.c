/* Cost of one NRLMSISE-00 call (CPU ns per call): chl_msis_gtd7d at thermosphere heights (GTS7
 * only) and below 72.5 km (GTS7 + the DENSM lower atmosphere), and chl_atm_density_geodetic (the
 * simulation's call, with the date conversion). Place and time change at every call, as along an
 * orbit (the reference Fortran skips work when its inputs repeat; this C has no such cache).
 * Prints "msis_bench NAME NS" lines for bench/bench_msis.py. Usage: bench_msis [N]. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "chl/atmosphere.h"
#include "chl/nrlmsise00.h"
#include "chl/time.h"

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec * 1e9 + ts.tv_nsec;
}

static volatile double sink;   /* keeps the optimiser from dropping the work */

/* point i of the sequence bench_msis.py gives pymsis: latitude, longitude and UT vary */
static void place(chl_msis_input_t *in, long i)
{
    in->lat_deg = -60.0 + (double)(i % 120);
    in->lon_deg = -180.0 + (double)(i % 360);
    in->sec = 29000.0 + (double)(i % 1000);
    in->lst_h = in->sec / 3600.0 + in->lon_deg / 15.0;
}

#define BENCH(name, n, body)                                              \
    do {                                                                  \
        double t0_ = now_ns();                                            \
        for (long i = 0; i < (n); i++) {                                  \
            place(&in, i);                                                \
            body;                                                         \
        }                                                                 \
        printf("msis_bench %s %.1f\n", name, (now_ns() - t0_) / (n));     \
    } while (0)

int main(int argc, char **argv)
{
    long n = argc > 1 ? atol(argv[1]) : 20000;
    chl_msis_input_t in = {172, 29000.0, 400.0, 60.0, -70.0, 16.0, 150.0, 150.0, 4.0, {4, 4, 4, 4, 4, 4, 4}};
    chl_msis_flags_t f;
    chl_msis_output_t out;
    chl_msis_flags_default(&f, 0);
    BENCH("gtd7d_400km", n, {
        in.alt_km = 400.0 + (double)(i % 100);
        chl_msis_gtd7d(&in, &f, &out);
        sink = out.d[5];
    });
    BENCH("gtd7d_150km", n, {   /* below 300 km the TN1 node variations are evaluated too */
        in.alt_km = 150.0 + (double)(i % 100) * 0.1;
        chl_msis_gtd7d(&in, &f, &out);
        sink = out.d[5];
    });
    BENCH("gtd7d_50km", n, {
        in.alt_km = 50.0 + (double)(i % 100) * 0.1;
        chl_msis_gtd7d(&in, &f, &out);
        sink = out.d[5];
    });
    chl_jd_t t0;
    chl_jd_from_utc_calendar(2026, 12, 14, 3, 0, 0.0, &t0);
    chl_atm_t a = {.model = CHL_ATM_NRLMSISE00, .f107 = 150.0, .f107a = 150.0, .ap = 4.0};
    BENCH("atm_density_geodetic_400km", n, {
        sink = chl_atm_density_geodetic(&a, chl_jd_add_seconds(t0, 0.005 * (double)i), 0.5, 1.0,
                                        400e3 + (double)(i % 100), NULL, NULL);
    });
    return 0;
}
