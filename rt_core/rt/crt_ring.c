/* crt_ring.c: see crt_ring.h. Indices grow without bound and are masked; size_t wrap-around
 * keeps head - tail correct. */
#include "crt_ring.h"

#include <string.h>

int crt_ring_init(crt_ring_t *r, void *storage, size_t capacity, size_t slot_size)
{
    if (!r || !storage || capacity == 0 || (capacity & (capacity - 1)) || slot_size == 0)
        return -1;
    r->slots = storage;
    r->slot_size = slot_size;
    r->capacity = capacity;
    atomic_init(&r->head, 0);
    atomic_init(&r->tail, 0);
    atomic_init(&r->dropped, 0);
    return 0;
}

static unsigned char *slot_at(crt_ring_t *r, size_t idx)
{
    return r->slots + (idx & (r->capacity - 1)) * (r->slot_size + sizeof(uint32_t));
}

int crt_ring_push(crt_ring_t *r, const void *data, size_t len)
{
    if (len == 0 || len > r->slot_size)
        return -2;
    size_t head = atomic_load_explicit(&r->head, memory_order_relaxed);
    size_t tail = atomic_load_explicit(&r->tail, memory_order_acquire);
    if (head - tail >= r->capacity) {
        atomic_fetch_add_explicit(&r->dropped, 1, memory_order_relaxed);
        return -1;
    }
    unsigned char *s = slot_at(r, head);
    uint32_t l32 = (uint32_t)len;
    memcpy(s, &l32, sizeof l32);
    memcpy(s + sizeof l32, data, len);
    atomic_store_explicit(&r->head, head + 1, memory_order_release);
    return 0;
}

long crt_ring_pop(crt_ring_t *r, void *out, size_t cap)
{
    size_t tail = atomic_load_explicit(&r->tail, memory_order_relaxed);
    size_t head = atomic_load_explicit(&r->head, memory_order_acquire);
    if (head == tail)
        return 0;
    unsigned char *s = slot_at(r, tail);
    uint32_t l32;
    memcpy(&l32, s, sizeof l32);
    if (l32 > cap)
        return -2;
    memcpy(out, s + sizeof l32, l32);
    atomic_store_explicit(&r->tail, tail + 1, memory_order_release);
    return (long)l32;
}

size_t crt_ring_count(const crt_ring_t *r)
{
    size_t head = atomic_load_explicit(&((crt_ring_t *)r)->head, memory_order_acquire);
    size_t tail = atomic_load_explicit(&((crt_ring_t *)r)->tail, memory_order_acquire);
    return head - tail;
}
