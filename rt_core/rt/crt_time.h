/* crt_time.h: timespec arithmetic on CLOCK_MONOTONIC, in the style of cyclictest's helpers
 * (tsnorm, calcdiff). Header-only and allocation-free so the real-time thread can use it. */
#ifndef CRT_TIME_H
#define CRT_TIME_H

#include <stdint.h>
#include <time.h>

#define CRT_NSEC_PER_SEC 1000000000LL
#define CRT_NSEC_PER_USEC 1000LL

/* Bring tv_nsec back into [0, 1e9) after an addition (cyclictest's tsnorm). */
static inline void crt_ts_norm(struct timespec *ts)
{
    while (ts->tv_nsec >= CRT_NSEC_PER_SEC) {
        ts->tv_nsec -= CRT_NSEC_PER_SEC;
        ts->tv_sec++;
    }
    while (ts->tv_nsec < 0) {
        ts->tv_nsec += CRT_NSEC_PER_SEC;
        ts->tv_sec--;
    }
}

static inline int64_t crt_ts_to_ns(const struct timespec *ts)
{
    return (int64_t)ts->tv_sec * CRT_NSEC_PER_SEC + ts->tv_nsec;
}

static inline struct timespec crt_ns_to_ts(int64_t ns)
{
    struct timespec ts;
    ts.tv_sec = (time_t)(ns / CRT_NSEC_PER_SEC);
    ts.tv_nsec = (long)(ns % CRT_NSEC_PER_SEC);
    crt_ts_norm(&ts);
    return ts;
}

/* a + ns, normalised. */
static inline struct timespec crt_ts_add_ns(struct timespec a, int64_t ns)
{
    a.tv_sec += (time_t)(ns / CRT_NSEC_PER_SEC);
    a.tv_nsec += (long)(ns % CRT_NSEC_PER_SEC);
    crt_ts_norm(&a);
    return a;
}

/* a - b in nanoseconds (cyclictest's calcdiff_ns). */
static inline int64_t crt_ts_diff_ns(const struct timespec *a, const struct timespec *b)
{
    return (int64_t)(a->tv_sec - b->tv_sec) * CRT_NSEC_PER_SEC + (a->tv_nsec - b->tv_nsec);
}

/* Negative, zero or positive as a is before, equal to or after b. */
static inline int crt_ts_cmp(const struct timespec *a, const struct timespec *b)
{
    if (a->tv_sec != b->tv_sec)
        return a->tv_sec < b->tv_sec ? -1 : 1;
    if (a->tv_nsec != b->tv_nsec)
        return a->tv_nsec < b->tv_nsec ? -1 : 1;
    return 0;
}

/* CLOCK_MONOTONIC now, in nanoseconds. */
static inline int64_t crt_now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return crt_ts_to_ns(&ts);
}

#endif
