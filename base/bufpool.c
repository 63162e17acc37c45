/* base/bufpool.c: see bufpool.h. */
#include "base/bufpool.h"

#include <stdlib.h>

#include "base/xmalloc.h"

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
        size_t n = (need + BUFPOOL_STEP - 1) / BUFPOOL_STEP * BUFPOOL_STEP;
        *cap = n ? n : BUFPOOL_STEP;
        p = xmalloc(*cap);
    }
    return p;
}

void bufpool_give(struct bufpool *b, void *p, size_t cap)
{
    void *drop = p; /* what is not kept */
    pthread_mutex_lock(&b->mu);
    if (b->n < BUFPOOL_MAX) {
        b->p[b->n] = p;
        b->cap[b->n++] = cap;
        drop = NULL;
    } else {
        int small = 0;
        for (int i = 1; i < b->n; i++)
            small = b->cap[i] < b->cap[small] ? i : small;
        if (b->cap[small] < cap) {
            drop = b->p[small];
            b->p[small] = p;
            b->cap[small] = cap;
        }
    }
    pthread_mutex_unlock(&b->mu);
    free(drop);
}

void bufpool_drain(struct bufpool *b)
{
    pthread_mutex_lock(&b->mu);
    for (int i = 0; i < b->n; i++)
        free(b->p[i]);
    b->n = 0;
    pthread_mutex_unlock(&b->mu);
}
