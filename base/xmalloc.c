/* base/xmalloc.c: see xmalloc.h. */
#include "base/xmalloc.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

static void s_die(size_t n)
{
    fprintf(stderr, "tessera: out of memory (allocating %zu bytes)\n", n);
    abort();
}

static size_t s_mul(size_t a, size_t b)
{
    if (b && a > SIZE_MAX / b)
        s_die(SIZE_MAX);
    return a * b;
}

void *xmalloc(size_t n)
{
    void *p = malloc(n ? n : 1);
    if (!p)
        s_die(n);
    return p;
}

void *xcalloc(size_t count, size_t size)
{
    void *p = calloc(count ? count : 1, size ? size : 1);
    if (!p)
        s_die(s_mul(count, size));
    return p;
}

void *xmallocarray(size_t count, size_t size) { return xmalloc(s_mul(count, size)); }

void *xreallocarray(void *p, size_t count, size_t size)
{
    size_t n = s_mul(count, size);
    void *q = realloc(p, n ? n : 1);
    if (!q)
        s_die(n);
    return q;
}

void *xaligned(size_t count, size_t size)
{
    size_t n = s_mul(count, size);
    n = (n + 63) & ~(size_t)63;
    void *p = aligned_alloc(64, n ? n : 64);
    if (!p)
        s_die(n);
    return p;
}

/* Blocks this large get huge pages (the size of one on x86-64). */
#define XMALLOC_HUGE_PAGE ((size_t)2 << 20)

void *xhuge(size_t count, size_t size)
{
    size_t n = s_mul(count, size);
    if (n < XMALLOC_HUGE_PAGE)
        return xaligned(count, size);
    n = (n + XMALLOC_HUGE_PAGE - 1) & ~(XMALLOC_HUGE_PAGE - 1);
    void *p = aligned_alloc(XMALLOC_HUGE_PAGE, n);
    if (!p)
        s_die(n);
#ifdef MADV_HUGEPAGE
    madvise(p, n, MADV_HUGEPAGE); /* advice only: failure changes nothing */
#endif
    return p;
}

char *xstrdup(const char *s)
{
    size_t n = strlen(s) + 1;
    char *p = xmalloc(n);
    memcpy(p, s, n);
    return p;
}

/* xbig's own mappings: a madvise on memory of malloc's heap would mark the
 * heap's mapping for huge pages, and every later 4 KiB the heap grows by
 * would then be zeroed 2 MiB at a time. */
static size_t s_big_bytes(size_t n)
{
    return (n + XMALLOC_HUGE_PAGE - 1) & ~(XMALLOC_HUGE_PAGE - 1);
}

void *xbig(size_t count, size_t size)
{
    size_t n = s_mul(count, size);
    if (n < XMALLOC_HUGE_PAGE / 8)
        return xcalloc(count, size);
    size_t len = s_big_bytes(n); /* a fresh mapping: zero */
    if (len < n || len + XMALLOC_HUGE_PAGE < len)
        s_die(n);
    uint8_t *m = mmap(NULL, len + XMALLOC_HUGE_PAGE, PROT_READ | PROT_WRITE,
                      MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (m == MAP_FAILED)
        s_die(n);
    /* keep the 2 MiB-aligned len bytes inside, give back the rest */
    uint8_t *p =
        (uint8_t *)(((uintptr_t)m + XMALLOC_HUGE_PAGE - 1) & ~(uintptr_t)(XMALLOC_HUGE_PAGE - 1));
    if (p > m)
        munmap(m, (size_t)(p - m));
    size_t tail = (size_t)(m + len + XMALLOC_HUGE_PAGE - (p + len));
    if (tail)
        munmap(p + len, tail);
#ifdef MADV_HUGEPAGE
    madvise(p, len, MADV_HUGEPAGE); /* advice only: failure changes nothing */
#endif
    return p;
}

size_t xbig_capacity(size_t count, size_t size)
{
    size_t n = s_mul(count, size);
    return n < XMALLOC_HUGE_PAGE / 8 ? n : s_big_bytes(n);
}

void xbig_free(void *p, size_t count, size_t size)
{
    size_t n = s_mul(count, size);
    if (!p)
        return;
    if (n < XMALLOC_HUGE_PAGE / 8)
        free(p);
    else
        munmap(p, s_big_bytes(n));
}
