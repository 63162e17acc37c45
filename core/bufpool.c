/* core/bufpool.c: see bufpool.h. */
#include "core/bufpool.h"

#include <stdlib.h>

#include "core/xmalloc.h"

static void s_free(const struct bufpool *b, void *p, size_t cap)
{
    if (b->partial)
        free(p);
    else
        xbig_free(p, cap, 1);
}

void *bufpool_take(struct bufpool *b, size_t need, size_t *cap)
{
    void *p = NULL;
    pthread_mutex_lock(&b->mu);
    int best = -1;
    for (int i = 0; i < b->n; i++)
        if (b->cap[i] >= need && (best < 0 || b->cap[i] < b->cap[best]))
            best = i;
    if (best >= 0) {
        p = b->p[best];
        *cap = b->cap[best];
        b->n--;
        b->p[best] = b->p[b->n];
        b->cap[best] = b->cap[b->n];
    }
    pthread_mutex_unlock(&b->mu);
    if (!p && b->partial) {
        size_t n = (need + BUFPOOL_PARTIAL_STEP - 1) / BUFPOOL_PARTIAL_STEP * BUFPOOL_PARTIAL_STEP;
        p = xmalloc(n);
        *cap = n;
    } else if (!p) {
        p = xbig(need, 1);
        *cap = xbig_capacity(need, 1); /* all of it: a later, larger need fits */
    }
    return p;
}

void bufpool_give(struct bufpool *b, void *p, size_t cap)
{
    pthread_mutex_lock(&b->mu);
    if (b->n < BUFPOOL_MAX) {
        b->p[b->n] = p;
        b->cap[b->n++] = cap;
        p = NULL;
    } else {
        int small = 0;
        for (int i = 1; i < b->n; i++)
            small = b->cap[i] < b->cap[small] ? i : small;
        if (b->cap[small] < cap) {
            void *q = b->p[small];
            size_t qc = b->cap[small];
            b->p[small] = p;
            b->cap[small] = cap;
            p = q;
            cap = qc;
        }
    }
    pthread_mutex_unlock(&b->mu);
    if (p)
        s_free(b, p, cap);
}

void bufpool_drain(struct bufpool *b)
{
    pthread_mutex_lock(&b->mu);
    for (int i = 0; i < b->n; i++)
        s_free(b, b->p[i], b->cap[i]);
    b->n = 0;
    pthread_mutex_unlock(&b->mu);
}
