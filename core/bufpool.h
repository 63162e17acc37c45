/* core/bufpool.h: a few large buffers kept for reuse.
 *
 * Owns: the rule that a big buffer written whole again and again (a span's
 * pixels in a worker, an encoded RESULT in proto/link.c) is taken from and
 * given back to a small pool instead of being allocated and freed each time:
 * on a virtual machine the first write to a fresh page is what costs
 * (core/xmalloc.h, xbig). Buffers come from xbig, huge pages that are paged
 * in (zeroed) whole at the first write anywhere in them: right for buffers
 * written whole, like a span's pixels. A pool made with BUFPOOL_INIT_PARTIAL
 * is for buffers sized for the worst case and mostly written in part (an
 * encoded RESULT is a fraction of its bound when its tiles are runs): its
 * buffers come from malloc, where only the pages written are paged in. The
 * pool keeps at most BUFPOOL_MAX, the largest ones. Thread-safe (a mutex:
 * ZeroMQ gives link.c's buffers back on its own thread).
 *
 * Not here: how large a buffer its user needs. */
#ifndef TESSERA_CORE_BUFPOOL_H
#define TESSERA_CORE_BUFPOOL_H

#include <pthread.h>
#include <stddef.h>

#define BUFPOOL_MAX 8
#define BUFPOOL_PARTIAL_STEP ((size_t)64 << 10)

struct bufpool {
    pthread_mutex_t mu;
    void *p[BUFPOOL_MAX];
    size_t cap[BUFPOOL_MAX]; /* bytes */
    int n;
    int partial; /* buffers from malloc, not xbig (BUFPOOL_INIT_PARTIAL) */
};

#define BUFPOOL_INIT {PTHREAD_MUTEX_INITIALIZER, {0}, {0}, 0, 0}
#define BUFPOOL_INIT_PARTIAL {PTHREAD_MUTEX_INITIALIZER, {0}, {0}, 0, 1}

/* The smallest kept buffer of at least `need` bytes, or a new one of `need`
 * (xbig; from malloc, rounded up to BUFPOOL_PARTIAL_STEP, in a partial pool);
 * *cap is what it holds (xbig_capacity: a new one of 300 KiB holds 2 MiB),
 * what bufpool_give needs back. */
void *bufpool_take(struct bufpool *b, size_t need, size_t *cap);
/* Keeps p (cap bytes, from bufpool_take) for a later take; when the pool is
 * full, in place of the smallest kept buffer if p is larger. What is not kept
 * is freed. */
void bufpool_give(struct bufpool *b, void *p, size_t cap);
/* Frees every kept buffer. */
void bufpool_drain(struct bufpool *b);

#endif
