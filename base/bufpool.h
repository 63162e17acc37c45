/* base/bufpool.h: a few large buffers kept for reuse.
 *
 * Owns: the rule that a big buffer filled again and again (an encoded RESULT
 * in proto/link.c) is taken from and given back to a small pool instead of
 * being allocated and freed each time: on a virtual machine the first write
 * to a fresh page is what costs (base/xmalloc.h). Buffers come from malloc in
 * steps of BUFPOOL_STEP, where only the pages written are paged in: right for
 * buffers sized for the worst case and mostly filled in part (an encoded
 * RESULT is a fraction of its bound when its tiles are runs). The pool keeps
 * at most BUFPOOL_MAX, the largest ones. Thread-safe (a mutex: ZeroMQ gives
 * link.c's buffers back on its own thread).
 *
 * Not here: how large a buffer its user needs; buffers written whole by one
 * thread (a render thread keeps its own, worker/pool.c). */
#ifndef TESSERA_BASE_BUFPOOL_H
#define TESSERA_BASE_BUFPOOL_H

#include <pthread.h>
#include <stddef.h>

#define BUFPOOL_MAX 8
#define BUFPOOL_STEP ((size_t)64 << 10)

struct bufpool {
    pthread_mutex_t mu;
    void *p[BUFPOOL_MAX];
    size_t cap[BUFPOOL_MAX]; /* bytes */
    int n;
};

#define BUFPOOL_INIT                           \
    {                                          \
        PTHREAD_MUTEX_INITIALIZER, {0}, {0}, 0 \
    }

/* The smallest kept buffer of at least `need` bytes, or a new one of `need`
 * rounded up to BUFPOOL_STEP; *cap is what it holds, what bufpool_give needs
 * back. */
void *bufpool_take(struct bufpool *b, size_t need, size_t *cap);
/* Keeps p (cap bytes, from bufpool_take) for a later take; when the pool is
 * full, in place of the smallest kept buffer if p is larger. What is not kept
 * is freed. */
void bufpool_give(struct bufpool *b, void *p, size_t cap);
/* Frees every kept buffer. */
void bufpool_drain(struct bufpool *b);

#endif
