/* test_rt_loop.c: the absolute-deadline loop and the overrun rule, on synthetic clocks (decide) and on
 * the real clock (wait). */
#include "crt_loop.h"
#include "crt_time.h"

#include <stdio.h>
#include <stdlib.h>

static int fails;
#define CHECK(c) do { if (!(c)) { fprintf(stderr, "%s:%d: CHECK(%s) failed\n", __FILE__, __LINE__, #c); fails++; } } while (0)

static void test_time_helpers(void)
{
    struct timespec a = {1, 999999999};
    struct timespec b = crt_ts_add_ns(a, 2);
    CHECK(b.tv_sec == 2 && b.tv_nsec == 1);
    CHECK(crt_ts_diff_ns(&b, &a) == 2);
    CHECK(crt_ts_cmp(&a, &b) < 0 && crt_ts_cmp(&b, &a) > 0 && crt_ts_cmp(&a, &a) == 0);
    struct timespec c = crt_ts_add_ns(a, -1000000000LL);
    CHECK(c.tv_sec == 0 && c.tv_nsec == 999999999);
    CHECK(crt_ts_to_ns(&b) == 2000000001LL);
    struct timespec d = crt_ns_to_ts(5000000123LL);
    CHECK(d.tv_sec == 5 && d.tv_nsec == 123);
}

static void test_decide_on_time(void)
{
    crt_loop_t l;
    CHECK(crt_loop_init(&l, 1000, 5000, 6000) == -1); /* deadline > period refused */
    CHECK(crt_loop_init(&l, 1000, 5000, 5000) == 0);
    crt_tick_t t;
    int64_t sl;
    CHECK(crt_loop_decide(&l, 1010, &t, &sl) == 1);
    CHECK(t.k == 0 && t.wake_latency_ns == 10 && t.abandoned == 0);
    CHECK(crt_loop_finish(&l, &t, 1500) == 0);
    CHECK(crt_loop_decide(&l, 6000, &t, &sl) == 1);
    CHECK(t.k == 1 && t.release_ns == 6000);
    /* a step finishing after its deadline is late, but the grid does not move */
    CHECK(crt_loop_finish(&l, &t, 11001) == 1);
    CHECK(l.late == 1);
    CHECK(crt_loop_decide(&l, 11002, &t, &sl) == 1);
    CHECK(t.k == 2 && t.release_ns == 11000 && t.wake_latency_ns == 2);
}

static void test_decide_abandons(void)
{
    crt_loop_t l;
    crt_loop_init(&l, 0, 5000, 5000);
    crt_tick_t t;
    int64_t sl;
    CHECK(crt_loop_decide(&l, 0, &t, &sl) == 1);
    /* woke for release 1 (5000) only at 17500: releases 1 and 2 are abandoned, 3 (15000) runs now */
    CHECK(crt_loop_decide(&l, 17500, &t, &sl) == 1);
    CHECK(t.k == 3 && t.abandoned == 2 && t.release_ns == 15000);
    CHECK(l.abandoned == 2);
    CHECK(l.next_k == 4);
    /* with a short deadline the next runnable release can be in the future */
    crt_loop_init(&l, 0, 5000, 1000);
    CHECK(crt_loop_decide(&l, 0, &t, &sl) == 1);
    CHECK(crt_loop_decide(&l, 6500, &t, &sl) == 0); /* release 1 (5000) deadline 6000 passed */
    CHECK(sl == 10000 && t.abandoned == 1);
    CHECK(crt_loop_decide(&l, 10003, &t, &sl) == 1);
    CHECK(t.k == 2 && t.abandoned == 0 && t.wake_latency_ns == 3);
    CHECK(crt_loop_index_at(&l, 24999) == 4 && crt_loop_index_at(&l, -5) == 0);
}

/* 200 real periods of 1 ms: releases on the grid, wake-ups never early, the last release where expected. */
static void test_wait_real_clock(void)
{
    crt_loop_t l;
    int64_t period = 1000000;
    int64_t t0 = crt_now_ns() + period;
    crt_loop_init(&l, t0, period, period);
    crt_tick_t t;
    uint64_t ran = 0, abandoned = 0;
    int early = 0;
    while (l.next_k < 200) {
        crt_loop_wait(&l, &t);
        ran++;
        abandoned += t.abandoned;
        if (t.wake_ns < t.release_ns)
            early++;
        CHECK(t.release_ns == t0 + (int64_t)t.k * period);
    }
    CHECK(early == 0);
    CHECK(ran + abandoned == 200);
    CHECK(crt_now_ns() >= t0 + 199 * period);
}

int main(void)
{
    test_time_helpers();
    test_decide_on_time();
    test_decide_abandons();
    test_wait_real_clock();
    printf("test_rt_loop: %s\n", fails ? "FAIL" : "ok");
    return fails ? 1 : 0;
}
