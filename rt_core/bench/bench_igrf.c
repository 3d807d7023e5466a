/* Micro-benchmark of the IGRF synthesis at degree 13: the cost of one call, measured in a C loop.
 * Prints one line per function, "igrf_bench <name> <ns per call>", read by bench/bench_igrf.py.
 * Times are CPU time of this process (the build machine is shared, so wall time would include waiting).
 * Positions are spread over a LEO shell (different every call, so nothing is cached). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "chl/igrf.h"

#define NPOS 1024

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts); /* CPU time: the machine is shared */
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv)
{
    long reps = argc > 1 ? atol(argv[1]) : 2000; /* passes over the NPOS positions */
    static double pos[NPOS][3], colat[NPOS], lon[NPOS], rkm[NPOS];
    for (int i = 0; i < NPOS; i++) {
        double u = (i + 0.5) / NPOS;
        colat[i] = acos(1.0 - 2.0 * u);         /* uniform over the sphere */
        lon[i] = fmod(i * 2.399963229728653, 2 * 3.14159265358979323846) - 3.14159265358979323846;
        rkm[i] = 6371.2 + 300.0 + 700.0 * u;
        pos[i][0] = 1e3 * rkm[i] * sin(colat[i]) * cos(lon[i]);
        pos[i][1] = 1e3 * rkm[i] * sin(colat[i]) * sin(lon[i]);
        pos[i][2] = 1e3 * rkm[i] * cos(colat[i]);
    }
    chl_igrf_coef_t c;
    if (chl_igrf_coef_at(CHL_IGRF14, 2026.3, &c) != 0) return 1;
    double sum = 0.0, b[3], t0, t;

    t0 = now_s();
    for (long k = 0; k < reps; k++)
        for (int i = 0; i < NPOS; i++) {
            chl_igrf_eval_ecef(&c, pos[i], b);
            sum += b[0] + b[1] + b[2];
        }
    t = now_s() - t0;
    printf("igrf_bench eval_ecef %.1f\n", 1e9 * t / ((double)reps * NPOS));

    t0 = now_s();
    for (long k = 0; k < reps; k++)
        for (int i = 0; i < NPOS; i++) {
            chl_igrf_eval_geocentric(&c, rkm[i], colat[i], lon[i], b);
            sum += b[0] + b[1] + b[2];
        }
    t = now_s() - t0;
    printf("igrf_bench eval_geocentric %.1f\n", 1e9 * t / ((double)reps * NPOS));

    long reps_slow = reps / 4 + 1;
    t0 = now_s();
    for (long k = 0; k < reps_slow; k++)
        for (int i = 0; i < NPOS; i++) {
            chl_igrf_coef_at(CHL_IGRF14, 1900.0 + 0.12 * i, &c);
            sum += c.g[1][0];
        }
    t = now_s() - t0;
    printf("igrf_bench coef_at %.1f\n", 1e9 * t / ((double)reps_slow * NPOS));

    t0 = now_s();
    for (long k = 0; k < reps_slow; k++)
        for (int i = 0; i < NPOS; i++) {
            chl_igrf_geodetic(CHL_IGRF14, 2026.3, 1.5707963 - colat[i], lon[i], 400.0, b);
            sum += b[0] + b[1] + b[2];
        }
    t = now_s() - t0;
    printf("igrf_bench geodetic_with_coef_at %.1f\n", 1e9 * t / ((double)reps_slow * NPOS));
    fprintf(stderr, "checksum %g\n", sum); /* keeps the loops from being optimised away */
    return 0;
}
