/* crt_stats.c: see crt_stats.h. */
#include "crt_stats.h"

#include <string.h>

void crt_hist_reset(crt_hist_t *h)
{
    memset(h, 0, sizeof *h);
    h->min_ns = INT64_MAX;
}

void crt_hist_add(crt_hist_t *h, int64_t ns)
{
    if (ns < 0)
        ns = 0;
    int64_t us = ns / 1000;
    if (us >= CRT_HIST_BUCKETS)
        h->overflow++;
    else
        h->hist[us]++;
    h->count++;
    h->sum_ns += (double)ns;
    if (ns > h->max_ns)
        h->max_ns = ns;
    if (ns < h->min_ns)
        h->min_ns = ns;
}

double crt_hist_max_us(const crt_hist_t *h)
{
    return h->count ? (double)h->max_ns / 1000.0 : 0.0;
}

double crt_hist_percentile_us(const crt_hist_t *h, double p)
{
    if (!h->count)
        return 0.0;
    /* rank = ceil(p/100 * N), at least 1 */
    double want = p / 100.0 * (double)h->count;
    uint64_t rank = (uint64_t)want;
    if ((double)rank < want)
        rank++;
    if (rank < 1)
        rank = 1;
    uint64_t cum = 0;
    for (int b = 0; b < CRT_HIST_BUCKETS; b++) {
        cum += h->hist[b];
        if (cum >= rank)
            return (double)b;
    }
    return crt_hist_max_us(h);
}

void crt_stats_reset(crt_stats_t *s)
{
    s->steps = s->ticks = s->releases = s->elapsed_us = s->deadline_misses = s->abandoned = s->late = 0;
    crt_hist_reset(&s->wake);
    crt_hist_reset(&s->compute);
}

static void write_summary(FILE *f, const char *name, const crt_hist_t *h)
{
    fprintf(f, "  \"%s\": {\"p50\": %.1f, \"p99\": %.1f, \"max\": %.3f, \"mean\": %.3f, \"count\": %llu},\n",
            name, crt_hist_percentile_us(h, 50), crt_hist_percentile_us(h, 99), crt_hist_max_us(h),
            h->count ? h->sum_ns / 1000.0 / (double)h->count : 0.0, (unsigned long long)h->count);
}

/* Non-empty buckets only, as [us, count] pairs: a cyclictest -h histogram without the zero rows. */
static void write_buckets(FILE *f, const char *name, const crt_hist_t *h)
{
    fprintf(f, "    \"%s\": {\"overflow\": %llu, \"buckets\": [", name, (unsigned long long)h->overflow);
    int first = 1;
    for (int b = 0; b < CRT_HIST_BUCKETS; b++) {
        if (!h->hist[b])
            continue;
        fprintf(f, "%s[%d, %llu]", first ? "" : ", ", b, (unsigned long long)h->hist[b]);
        first = 0;
    }
    fprintf(f, "]}");
}

int crt_stats_write_json(const crt_stats_t *s, const char *sched_policy, const char *extra_json, FILE *f)
{
    fprintf(f, "{\n  \"steps\": %llu,\n  \"ticks\": %llu,\n  \"releases\": %llu,\n  \"elapsed_us\": %llu,\n  \"deadline_misses\": %llu,\n"
               "  \"abandoned\": %llu,\n  \"late\": %llu,\n",
            (unsigned long long)s->steps, (unsigned long long)s->ticks, (unsigned long long)s->releases, (unsigned long long)s->elapsed_us,
            (unsigned long long)s->deadline_misses, (unsigned long long)s->abandoned,
            (unsigned long long)s->late);
    write_summary(f, "wake_latency_us", &s->wake);
    write_summary(f, "step_compute_us", &s->compute);
    fprintf(f, "  \"sched_policy\": \"%s\",\n", sched_policy ? sched_policy : "unknown");
    if (extra_json && *extra_json)
        fprintf(f, "  %s,\n", extra_json);
    fprintf(f, "  \"histogram\": {\n    \"bucket_us\": 1,\n");
    write_buckets(f, "wake_latency", &s->wake);
    fprintf(f, ",\n");
    write_buckets(f, "step_compute", &s->compute);
    fprintf(f, "\n  }\n}\n");
    return ferror(f) ? -1 : 0;
}
