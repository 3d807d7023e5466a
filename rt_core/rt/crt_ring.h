/* crt_ring.h: lock-free single-producer single-consumer ring of fixed-size slots.
 * One thread pushes, one other thread pops; C11 acquire/release atomics on the two indices,
 * no locks, no allocation (the caller owns the slot storage), so the real-time thread never
 * blocks on the I/O threads. Each slot carries a length so variable-size frames fit. */
#ifndef CRT_RING_H
#define CRT_RING_H

#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

typedef struct {
    unsigned char *slots;  /* capacity * (slot_size + sizeof(uint32_t)) bytes, caller-owned */
    size_t slot_size;      /* maximum payload per slot */
    size_t capacity;       /* number of slots, a power of two */
    _Atomic size_t head;   /* next slot to write (producer) */
    _Atomic size_t tail;   /* next slot to read (consumer) */
    _Atomic uint64_t dropped; /* pushes refused because the ring was full */
} crt_ring_t;

/* Bytes of storage needed for capacity slots of slot_size bytes. */
#define CRT_RING_BYTES(capacity, slot_size) ((capacity) * ((slot_size) + sizeof(uint32_t)))

/* Returns 0, or -1 when capacity is not a power of two or an argument is missing. */
int crt_ring_init(crt_ring_t *r, void *storage, size_t capacity, size_t slot_size);
/* Producer: copies len bytes in; returns 0, -1 when full (counted in dropped), -2 when len is 0 or > slot_size. */
int crt_ring_push(crt_ring_t *r, const void *data, size_t len);
/* Consumer: copies the oldest slot out; returns its length, 0 when empty, -2 when cap is too small
 * (the slot stays). */
long crt_ring_pop(crt_ring_t *r, void *out, size_t cap);
size_t crt_ring_count(const crt_ring_t *r);

#endif
