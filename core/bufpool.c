/* core/bufpool.c: see bufpool.h. */
#include "core/bufpool.h"

#include "core/xmalloc.h"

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
    if (!p) {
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
    xbig_free(p, cap, 1);
}

void bufpool_drain(struct bufpool *b)
{
    pthread_mutex_lock(&b->mu);
    for (int i = 0; i < b->n; i++)
        xbig_free(b->p[i], b->cap[i], 1);
    b->n = 0;
    pthread_mutex_unlock(&b->mu);
}
