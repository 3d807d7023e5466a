/* test_rt_stats.c: histogram percentiles against a sorted-array reference, and the JSON report. */
#include "crt_stats.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int fails;
#define CHECK(c) do { if (!(c)) { fprintf(stderr, "%s:%d: CHECK(%s) failed\n", __FILE__, __LINE__, #c); fails++; } } while (0)

static int cmp64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

static crt_stats_t S; /* large: keep off the stack */

int main(void)
{
    enum { N = 10007 };
    static int64_t v[N];
    crt_hist_t *h = &S.wake;
    crt_stats_reset(&S);
    unsigned seed = 12345;
    for (int i = 0; i < N; i++) {
        seed = seed * 1103515245u + 12345u;
        v[i] = (int64_t)((seed >> 8) % 300000); /* 0..300 us in ns */
        crt_hist_add(h, v[i]);
    }
    qsort(v, N, sizeof v[0], cmp64);
    /* reference: nearest-rank percentile, truncated to whole us (cyclictest's bucket convention) */
    for (double p = 1; p <= 100; p += 7) {
        size_t rank = (size_t)(p / 100.0 * N);
        if ((double)rank < p / 100.0 * N)
            rank++;
        double ref = (double)(v[rank - 1] / 1000);
        CHECK(crt_hist_percentile_us(h, p) == ref);
    }
    CHECK(crt_hist_max_us(h) == (double)v[N - 1] / 1000.0);
    CHECK(h->count == N);
    crt_hist_add(h, 5000000); /* 5 ms: overflow bucket, still the max */
    CHECK(h->overflow == 1 && crt_hist_max_us(h) == 5000.0);
    crt_hist_add(h, -7);
    CHECK(h->hist[0] >= 1);

    S.steps = 42;
    S.deadline_misses = 3;
    char buf[1 << 16];
    FILE *f = fmemopen(buf, sizeof buf, "w");
    CHECK(crt_stats_write_json(&S, "SCHED_FIFO", "\"mode\": \"test\"", f) == 0);
    fclose(f);
    CHECK(strstr(buf, "\"steps\": 42") != NULL);
    CHECK(strstr(buf, "\"deadline_misses\": 3") != NULL);
    CHECK(strstr(buf, "\"sched_policy\": \"SCHED_FIFO\"") != NULL);
    CHECK(strstr(buf, "\"wake_latency_us\": {\"p50\": ") != NULL);
    CHECK(strstr(buf, "\"mode\": \"test\"") != NULL);
    CHECK(strstr(buf, "\"overflow\": 1") != NULL);
    printf("test_rt_stats: %s\n", fails ? "FAIL" : "ok");
    return fails ? 1 : 0;
}
