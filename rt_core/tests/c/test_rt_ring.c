/* test_rt_ring.c: the SPSC ring alone (order, full, sizes) and under two threads (no loss, no reorder,
 * no torn slots over 200000 variable-size messages). */
#include "crt_ring.h"

#include <pthread.h>
#include <sched.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

static int fails;
#define CHECK(c) do { if (!(c)) { fprintf(stderr, "%s:%d: CHECK(%s) failed\n", __FILE__, __LINE__, #c); fails++; } } while (0)

enum { CAP = 64, SLOT = 40, MSGS = 200000 };
static unsigned char store[CRT_RING_BYTES(CAP, SLOT)];
static crt_ring_t ring;

static void single_thread(void)
{
    unsigned char out[SLOT];
    CHECK(crt_ring_init(&ring, store, 48, SLOT) == -1); /* not a power of two */
    CHECK(crt_ring_init(&ring, store, CAP, SLOT) == 0);
    CHECK(crt_ring_pop(&ring, out, sizeof out) == 0);
    for (int i = 0; i < CAP; i++)
        CHECK(crt_ring_push(&ring, &i, sizeof i) == 0);
    int x = 99;
    CHECK(crt_ring_push(&ring, &x, sizeof x) == -1);
    CHECK(atomic_load(&ring.dropped) == 1);
    CHECK(crt_ring_push(&ring, out, SLOT + 1) == -2);
    CHECK(crt_ring_push(&ring, out, 0) == -2);
    CHECK(crt_ring_count(&ring) == CAP);
    for (int i = 0; i < CAP; i++) {
        int y = -1;
        CHECK(crt_ring_pop(&ring, &y, sizeof y) == (long)sizeof y);
        CHECK(y == i);
    }
    CHECK(crt_ring_pop(&ring, out, sizeof out) == 0);
    CHECK(crt_ring_push(&ring, out, 8) == 0);
    CHECK(crt_ring_pop(&ring, out, 4) == -2); /* too small: stays */
    CHECK(crt_ring_pop(&ring, out, 8) == 8);
}

/* message i has length 4 + i % (SLOT-3) and its bytes derived from i */
static size_t fill(unsigned char *b, uint32_t i)
{
    size_t len = 4 + i % (SLOT - 3);
    memcpy(b, &i, 4);
    for (size_t k = 4; k < len; k++)
        b[k] = (unsigned char)(i * 31 + k);
    return len;
}

static void *producer(void *arg)
{
    (void)arg;
    unsigned char b[SLOT];
    for (uint32_t i = 0; i < MSGS; i++) {
        size_t len = fill(b, i);
        while (crt_ring_push(&ring, b, len) != 0)
            sched_yield(); /* the I/O threads poll too; also lets qemu-user schedule */
    }
    return NULL;
}

static void two_threads(void)
{
    crt_ring_init(&ring, store, CAP, SLOT);
    pthread_t th;
    pthread_create(&th, NULL, producer, NULL);
    unsigned char got[SLOT], want[SLOT];
    uint32_t next = 0;
    int bad = 0;
    while (next < MSGS) {
        long n = crt_ring_pop(&ring, got, sizeof got);
        if (n <= 0) {
            sched_yield();
            continue;
        }
        size_t len = fill(want, next);
        if ((size_t)n != len || memcmp(got, want, len) != 0)
            bad++;
        next++;
    }
    pthread_join(th, NULL);
    CHECK(bad == 0);
    CHECK(crt_ring_count(&ring) == 0);
}

int main(void)
{
    single_thread();
    two_threads();
    printf("test_rt_ring: %s\n", fails ? "FAIL" : "ok");
    return fails ? 1 : 0;
}
