/* crt_loop.c: see crt_loop.h. */
#include "crt_loop.h"
#include "crt_time.h"

#include <errno.h>
#include <time.h>

int crt_loop_init(crt_loop_t *l, int64_t t0_ns, int64_t period_ns, int64_t deadline_ns)
{
    if (!l || period_ns <= 0 || deadline_ns <= 0 || deadline_ns > period_ns)
        return -1;
    l->t0_ns = t0_ns;
    l->period_ns = period_ns;
    l->deadline_ns = deadline_ns;
    l->next_k = 0;
    l->abandoned = 0;
    l->late = 0;
    return 0;
}

uint64_t crt_loop_index_at(const crt_loop_t *l, int64_t now_ns)
{
    if (now_ns <= l->t0_ns)
        return 0;
    return (uint64_t)((now_ns - l->t0_ns) / l->period_ns);
}

static int64_t release_of(const crt_loop_t *l, uint64_t k)
{
    return l->t0_ns + (int64_t)k * l->period_ns;
}

int crt_loop_decide(crt_loop_t *l, int64_t now_ns, crt_tick_t *t, int64_t *sleep_until_ns)
{
    uint64_t k = l->next_k;
    int64_t rel = release_of(l, k);
    if (now_ns > rel + l->deadline_ns) {
        /* Woke after the deadline: skip to the first release whose deadline is still ahead. */
        uint64_t j = crt_loop_index_at(l, now_ns);
        if (now_ns > release_of(l, j) + l->deadline_ns)
            j++;
        l->abandoned += j - k;
        t->abandoned = j - k;
        l->next_k = k = j;
        rel = release_of(l, k);
        if (now_ns < rel) {
            *sleep_until_ns = rel;
            return 0;
        }
    } else {
        t->abandoned = 0;
    }
    t->k = k;
    t->release_ns = rel;
    t->wake_ns = now_ns;
    t->wake_latency_ns = now_ns - rel;
    l->next_k = k + 1;
    return 1;
}

static void sleep_until(int64_t abs_ns)
{
    struct timespec ts = crt_ns_to_ts(abs_ns);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
    }
}

void crt_loop_wait(crt_loop_t *l, crt_tick_t *t)
{
    uint64_t skipped = 0;
    int64_t target = release_of(l, l->next_k);
    for (;;) {
        sleep_until(target);
        int64_t now = crt_now_ns();
        if (crt_loop_decide(l, now, t, &target)) {
            t->abandoned += skipped;
            return;
        }
        skipped += t->abandoned;
    }
}

int crt_loop_finish(crt_loop_t *l, const crt_tick_t *t, int64_t done_ns)
{
    if (done_ns > t->release_ns + l->deadline_ns) {
        l->late++;
        return 1;
    }
    return 0;
}
