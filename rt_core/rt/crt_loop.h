/* crt_loop.h: absolute-deadline periodic loop on CLOCK_MONOTONIC with the paper's overrun rule.
 *
 * Release k happens at t0 + k*period; its deadline is release + deadline_ns (deadline_ns <= period).
 * The loop never computes the next wake-up from "now": it sleeps with clock_nanosleep(TIMER_ABSTIME)
 * to the next release on the fixed grid, so time never drifts however late a step was.
 * A release whose deadline had already passed when the thread woke is abandoned (counted, skipped);
 * a step that finishes after its deadline is a miss too. See rt_core/rt/DESIGN.md for what this
 * means for the simulation state. No allocation, no system call besides the clock. */
#ifndef CRT_LOOP_H
#define CRT_LOOP_H

#include <stdint.h>

typedef struct {
    int64_t t0_ns;        /* CLOCK_MONOTONIC time of release 0 */
    int64_t period_ns;
    int64_t deadline_ns;  /* relative deadline, 0 < deadline_ns <= period_ns */
    uint64_t next_k;      /* index of the next release to wait for */
    uint64_t abandoned;   /* releases skipped because their deadline passed before the wake-up */
    uint64_t late;        /* steps that finished after their deadline */
} crt_loop_t;

typedef struct {
    uint64_t k;           /* release index being run */
    int64_t release_ns;   /* absolute release time */
    int64_t wake_ns;      /* when the thread actually woke */
    int64_t wake_latency_ns; /* wake_ns - release_ns (>= 0 in practice) */
    uint64_t abandoned;   /* releases abandoned just before this one */
} crt_tick_t;

/* t0_ns: absolute time of release 0 (e.g. now + one period). Returns 0 or -1 on bad arguments. */
int crt_loop_init(crt_loop_t *l, int64_t t0_ns, int64_t period_ns, int64_t deadline_ns);

/* Sleeps to the next release on the grid and fills *t. */
void crt_loop_wait(crt_loop_t *l, crt_tick_t *t);

/* Pure part of crt_loop_wait, for tests: given the wake-up time for release l->next_k, decide which
 * release to run. Returns 1 and fills *t when that release may run now; returns 0 and sets
 * *sleep_until_ns when the first release that can still meet its deadline lies in the future. */
int crt_loop_decide(crt_loop_t *l, int64_t now_ns, crt_tick_t *t, int64_t *sleep_until_ns);

/* Call when the step of tick t is done; returns 1 when it finished after its deadline (a miss). */
int crt_loop_finish(crt_loop_t *l, const crt_tick_t *t, int64_t done_ns);

/* Release index whose period contains now_ns (floor), or 0 before t0. */
uint64_t crt_loop_index_at(const crt_loop_t *l, int64_t now_ns);

#endif
