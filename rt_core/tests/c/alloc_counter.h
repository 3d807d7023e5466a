/* alloc_counter.h: counts heap calls, for the "no allocation inside chl_sim_step" tests.
 * Included by exactly one file of a test executable: its definitions of malloc, calloc, realloc,
 * aligned_alloc, posix_memalign and free take precedence over libc's for every caller (ERFA and libm
 * included); glibc's __libc_* entry points do the work. Set `counting` around the code under test and
 * read `n_calls`. Calls glibc makes to its own allocator from inside libc are not interposable. */
#ifndef ALLOC_COUNTER_H
#define ALLOC_COUNTER_H

#include <stddef.h>

extern void *__libc_malloc(size_t);
extern void *__libc_calloc(size_t, size_t);
extern void *__libc_realloc(void *, size_t);
extern void *__libc_memalign(size_t, size_t);
extern void __libc_free(void *);

static volatile int counting;
static volatile unsigned long n_calls;

void *malloc(size_t n) { if (counting) n_calls++; return __libc_malloc(n); }
void *calloc(size_t a, size_t b) { if (counting) n_calls++; return __libc_calloc(a, b); }
void *realloc(void *p, size_t n) { if (counting) n_calls++; return __libc_realloc(p, n); }
void free(void *p) { if (counting && p) n_calls++; __libc_free(p); }
void *aligned_alloc(size_t al, size_t n) { if (counting) n_calls++; return __libc_memalign(al, n); }
int posix_memalign(void **p, size_t al, size_t n)
{
    if (counting) n_calls++;
    *p = __libc_memalign(al, n);
    return *p ? 0 : 12;
}

#endif
