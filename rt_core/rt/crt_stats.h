/* crt_stats.h: latency statistics for the real-time loop, like cyclictest's: a histogram with
 * 1 microsecond buckets (values beyond the last bucket counted as overflow), exact maximum,
 * p50/p99 read from the histogram, and a JSON report. Fixed storage, no allocation, so the
 * real-time thread can record into it. */
#ifndef CRT_STATS_H
#define CRT_STATS_H

#include <stdint.h>
#include <stdio.h>

#define CRT_HIST_BUCKETS 2000 /* 0 .. 1999 us, as cyclictest -h 2000 */

typedef struct {
    uint64_t count;
    uint64_t overflow;     /* samples >= CRT_HIST_BUCKETS us */
    int64_t max_ns;
    int64_t min_ns;
    double sum_ns;
    uint64_t hist[CRT_HIST_BUCKETS];
} crt_hist_t;

void crt_hist_reset(crt_hist_t *h);
void crt_hist_add(crt_hist_t *h, int64_t ns);      /* negative values count as 0 */
/* Percentile in microseconds, p in [0,100]: the smallest bucket b with at least p% of the samples
 * at or below it (cyclictest convention, truncated to whole us); overflow samples count as the max. */
double crt_hist_percentile_us(const crt_hist_t *h, double p);
double crt_hist_max_us(const crt_hist_t *h);

typedef struct {
    uint64_t steps;            /* physics steps computed */
    uint64_t ticks;            /* releases run */
    uint64_t releases;         /* releases of the grid that went by: ticks + abandoned */
    uint64_t elapsed_us;       /* wall time from release 0 to the end of the last step */
    uint64_t deadline_misses;  /* abandoned releases + steps finished after their deadline */
    uint64_t abandoned;
    uint64_t late;
    crt_hist_t wake;           /* wake-up latency */
    crt_hist_t compute;        /* step compute time (wake to done) */
} crt_stats_t;

void crt_stats_reset(crt_stats_t *s);

/* Writes the JSON report; extra_json (may be NULL) is inserted verbatim as more members
 * ("\"key\": value, ..." without braces). Returns 0 or -1 on a write error. */
int crt_stats_write_json(const crt_stats_t *s, const char *sched_policy, const char *extra_json, FILE *f);

#endif
