/* bench_sgp4.c: the cost of one chl_sgp4() call (CPU time, ns) for a near-earth orbit (SGP4, full
 * drag), a GEO (SDP4, 24 h resonance) and a Molniya (SDP4, 12 h resonance), over N calls each at
 * times spread over three days; and of chl_sgp4_init(). Prints "sgp4_bench NAME NS" lines for
 * bench/bench_sgp4.py. Usage: bench_sgp4 [N] */
#include "chl/sgp4.h"
#include "chl/tle.h"

#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static double cpu_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static const char *CASES[][3] = {
    {"leo", "1 25544U 98067A   08264.51782528 -.00002182  00000-0 -11606-4 0  2927",
     "2 25544  51.6416 247.4627 0006703 130.5360 325.0288 15.72125391563537"},
    {"geo", "1 24208U 96044A   06177.04061740 -.00000094  00000-0  10000-3 0  1600",
     "2 24208   3.8536  80.0121 0026640 311.0977  48.3000  1.00778054 36119"},
    {"molniya", "1 08195U 75081A   06176.33215444  .00000099  00000-0  11873-3 0   813",
     "2 08195  64.1586 279.0717 6877146 264.7651  20.2257  2.00491383225656"},
};

int main(int argc, char **argv)
{
    long n = argc > 1 ? atol(argv[1]) : 1000000;
    volatile double sink = 0.0;
    for (size_t k = 0; k < sizeof CASES / sizeof CASES[0]; k++) {
        chl_tle_t tle;
        chl_sgp4_t s;
        char err[128];
        if (chl_tle_parse(CASES[k][1], CASES[k][2], &tle, err, sizeof err) != CHL_OK) {
            fprintf(stderr, "bench_sgp4: %s\n", err);
            return 1;
        }
        double t0 = cpu_s();
        for (int i = 0; i < 10000; i++)
            chl_sgp4_init(&s, &tle, 'i');
        double t_init = (cpu_s() - t0) / 10000;
        double r[3], v[3], dt = 3.0 * 1440.0 / (double)n;
        int codes = 0;
        t0 = cpu_s();
        for (long i = 0; i < n; i++) {
            codes += chl_sgp4(&s, (double)i * dt, r, v);
            sink += r[0];
        }
        double t_call = (cpu_s() - t0) / (double)n;
        if (codes != 0) {
            fprintf(stderr, "bench_sgp4: %s: unexpected SGP4 errors\n", CASES[k][0]);
            return 1;
        }
        printf("sgp4_bench %s %.1f\n", CASES[k][0], t_call * 1e9);
        printf("sgp4_bench init_%s %.1f\n", CASES[k][0], t_init * 1e9);
    }
    return sink == 12345.0; /* keeps the loop */
}
