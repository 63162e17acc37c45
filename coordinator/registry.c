/* coordinator/registry.c: see registry.h. Sessions are allocated once and kept
 * on a free list when they end; lookups by peer id and by key go through
 * base/hashmap. Admission's scans for a session to end run only when the
 * table or a source's share is full. */
#include "coordinator/registry.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/hashmap.h"
#include "base/xmalloc.h"

struct registry {
    struct registry_worker **live; /* the live sessions, in no order */
    uint32_t nlive;
    struct registry_worker **spare; /* ended sessions, for reuse */
    uint32_t nspare;
    struct hashmap *by_id, *by_key;
    struct hashmap *unproven_of; /* source -> unproven sessions it holds */
    struct hashmap *faults;      /* ident -> proven faults */
    struct hashmap *blocked;     /* ident -> 1 */
    uint32_t next_key;
    uint64_t opened;
    /* the last ended sessions, a ring: who they were */
    struct s_gone {
        uint32_t key;
        char ident[REGISTRY_IDENT_MAX];
        char name[128];
    } * gone;
    uint32_t gone_next, ngone;
};

struct registry *registry_new(void)
{
    struct registry *r = xcalloc(1, sizeof *r);
    r->live = xcalloc(REGISTRY_MAX_SESSIONS, sizeof *r->live);
    r->spare = xcalloc(REGISTRY_MAX_SESSIONS, sizeof *r->spare);
    r->by_id = hashmap_new();
    r->by_key = hashmap_new();
    r->unproven_of = hashmap_new();
    r->faults = hashmap_new();
    r->blocked = hashmap_new();
    r->gone = xcalloc(REGISTRY_MAX_SESSIONS, sizeof *r->gone);
    return r;
}

void registry_destroy(struct registry **rp)
{
    if (!rp || !*rp)
        return;
    struct registry *r = *rp;
    for (uint32_t i = 0; i < r->nlive; i++) {
        hashmap_destroy(&r->live[i]->leases);
        free(r->live[i]);
    }
    for (uint32_t i = 0; i < r->nspare; i++)
        free(r->spare[i]);
    free(r->live);
    free(r->spare);
    hashmap_destroy(&r->by_id);
    hashmap_destroy(&r->by_key);
    hashmap_destroy(&r->unproven_of);
    hashmap_destroy(&r->faults);
    hashmap_destroy(&r->blocked);
    free(r->gone);
    free(r);
    *rp = NULL;
}

static struct registry_worker *s_ptr(uint64_t v) { return (struct registry_worker *)(uintptr_t)v; }

struct registry_worker *registry_find(struct registry *r, const uint8_t *id, size_t n)
{
    uint64_t v;
    return n && hashmap_get(r->by_id, id, n, &v) ? s_ptr(v) : NULL;
}

struct registry_worker *registry_by_key(struct registry *r, uint32_t key)
{
    uint64_t v;
    return hashmap_get_u64(r->by_key, key, &v) ? s_ptr(v) : NULL;
}

/* The unproven sessions a source holds, changed by delta. */
static uint64_t s_unproven(struct registry *r, const char *source, int delta)
{
    size_t len = strlen(source) + 1; /* with its NUL: never an empty key */
    uint64_t c = 0;
    hashmap_get(r->unproven_of, source, len, &c);
    if (delta < 0 && c > 0)
        c--;
    else if (delta > 0)
        c++;
    if (delta && c == 0)
        hashmap_remove(r->unproven_of, source, len, NULL);
    else if (delta)
        hashmap_put(r->unproven_of, source, len, c);
    return c;
}

static uint32_t s_new_key(struct registry *r)
{
    if (r->next_key == UINT32_MAX) /* UINT32_MAX is the job table's "nobody" */
        r->next_key = 0;
    return r->next_key++;
}

/* The session to end for room: the oldest unproven one (of `source` only, if
 * given), else (when `silent_too`) the oldest silent one; NULL if none. */
static struct registry_worker *s_victim(struct registry *r, const char *source, int silent_too)
{
    struct registry_worker *best = NULL;
    for (uint32_t i = 0; i < r->nlive; i++) {
        struct registry_worker *w = r->live[i];
        if (w->heard || (source && strcmp(w->source, source)))
            continue;
        if (!best || w->welcomed_ms < best->welcomed_ms)
            best = w;
    }
    if (best || !silent_too)
        return best;
    for (uint32_t i = 0; i < r->nlive; i++) {
        struct registry_worker *w = r->live[i];
        if (w->silent && (!best || w->last_recv < best->last_recv))
            best = w;
    }
    return best;
}

struct registry_worker *registry_open(struct registry *r, const uint8_t *id, size_t n,
                                      const char *source, double now_ms, int *evicted,
                                      uint32_t *evicted_key)
{
    *evicted = 0;
    struct registry_worker *victim = NULL;
    if (s_unproven(r, source, 0) >= REGISTRY_MAX_UNPROVEN)
        victim = s_victim(r, source, 0);
    else if (r->nlive == REGISTRY_MAX_SESSIONS && !(victim = s_victim(r, NULL, 1)))
        return NULL;
    if (victim) {
        *evicted = 1;
        *evicted_key = victim->key;
        registry_close(r, victim);
    }
    struct registry_worker *w = r->nspare ? r->spare[--r->nspare] : xmalloc(sizeof *w);
    memset(w, 0, sizeof *w);
    w->key = s_new_key(r);
    w->idlen = n < sizeof w->id ? n : sizeof w->id;
    memcpy(w->id, id, w->idlen);
    snprintf(w->source, sizeof w->source, "%s", source);
    w->threads = 1;
    w->welcomed_ms = w->last_recv = now_ms;
    r->live[r->nlive++] = w;
    hashmap_put(r->by_id, w->id, w->idlen, (uint64_t)(uintptr_t)w);
    hashmap_put_u64(r->by_key, w->key, (uint64_t)(uintptr_t)w);
    s_unproven(r, w->source, 1);
    r->opened++;
    return w;
}

void registry_close(struct registry *r, struct registry_worker *w)
{
    for (uint32_t i = 0; i < r->nlive; i++)
        if (r->live[i] == w) {
            r->live[i] = r->live[--r->nlive];
            break;
        }
    hashmap_remove(r->by_id, w->id, w->idlen, NULL);
    hashmap_remove_u64(r->by_key, w->key, NULL);
    if (!w->heard)
        s_unproven(r, w->source, -1);
    hashmap_destroy(&w->leases);
    w->tiles_out = 0;
    r->spare[r->nspare++] = w;
    struct s_gone *g = &r->gone[r->gone_next];
    r->gone_next = (r->gone_next + 1) % REGISTRY_MAX_SESSIONS;
    if (r->ngone < REGISTRY_MAX_SESSIONS)
        r->ngone++;
    g->key = w->key;
    memcpy(g->ident, w->ident, sizeof g->ident);
    memcpy(g->name, w->name, sizeof g->name);
}

int registry_who(const struct registry *r, uint32_t key, char ident[REGISTRY_IDENT_MAX],
                 char name[128])
{
    const struct registry_worker *w = registry_by_key((struct registry *)r, key);
    if (w) {
        memcpy(ident, w->ident, REGISTRY_IDENT_MAX);
        memcpy(name, w->name, 128);
        return 1;
    }
    for (uint32_t i = 0; i < r->ngone; i++)
        if (r->gone[i].key == key) {
            memcpy(ident, r->gone[i].ident, REGISTRY_IDENT_MAX);
            memcpy(name, r->gone[i].name, 128);
            return 1;
        }
    return 0;
}

uint32_t registry_restart(struct registry *r, struct registry_worker *w)
{
    uint32_t old = w->key;
    hashmap_remove_u64(r->by_key, old, NULL);
    w->key = s_new_key(r);
    hashmap_put_u64(r->by_key, w->key, (uint64_t)(uintptr_t)w);
    hashmap_destroy(&w->leases);
    w->tiles_out = 0;
    w->answered = 0;
    w->window = 0;
    w->silent = w->busy = w->offered = w->loaded = 0;
    if (w->heard) {
        w->heard = 0;
        s_unproven(r, w->source, 1);
    }
    return old;
}

void registry_heard(struct registry *r, struct registry_worker *w)
{
    if (w->heard)
        return;
    w->heard = 1;
    s_unproven(r, w->source, -1);
}

uint32_t registry_count(const struct registry *r) { return r->nlive; }

struct registry_worker *registry_at(struct registry *r, uint32_t i) { return r->live[i]; }

void registry_book(struct registry_worker *w, uint64_t lease, uint32_t tiles)
{
    if (!w->leases)
        w->leases = hashmap_new();
    if (hashmap_put_u64(w->leases, lease, tiles))
        w->tiles_out += tiles;
}

uint32_t registry_answered(struct registry_worker *w, uint64_t lease)
{
    uint64_t n;
    if (!w->leases || !hashmap_remove_u64(w->leases, lease, &n))
        return 0;
    w->tiles_out = w->tiles_out > n ? w->tiles_out - (uint32_t)n : 0;
    w->answered += n;
    return (uint32_t)n;
}

uint32_t registry_held(const struct registry_worker *w)
{
    return w->leases ? (uint32_t)hashmap_count(w->leases) : 0;
}

uint32_t registry_fault(struct registry *r, const char *ident)
{
    size_t len = strlen(ident) + 1;
    uint64_t c = 0;
    if (!hashmap_get(r->faults, ident, len, &c) &&
        hashmap_count(r->faults) >= REGISTRY_MAX_FAULTY) {
        /* full: an identity with a single fault makes room */
        size_t it = 0, klen;
        const void *key;
        uint64_t v;
        int freed = 0;
        while (!freed && hashmap_next(r->faults, &it, &key, &klen, &v))
            if (v == 1) {
                char *copy = xmalloc(klen);
                memcpy(copy, key, klen);
                hashmap_remove(r->faults, copy, klen, NULL);
                free(copy);
                freed = 1;
            }
        if (!freed)
            return 0;
    }
    hashmap_put(r->faults, ident, len, ++c);
    return (uint32_t)c;
}

uint32_t registry_faults(const struct registry *r, const char *ident)
{
    uint64_t c = 0;
    hashmap_get(r->faults, ident, strlen(ident) + 1, &c);
    return (uint32_t)c;
}

int registry_block(struct registry *r, const char *ident)
{
    size_t len = strlen(ident) + 1;
    if (hashmap_get(r->blocked, ident, len, NULL))
        return 0;
    if (hashmap_count(r->blocked) >= REGISTRY_MAX_BLOCKED)
        return -1;
    hashmap_put(r->blocked, ident, len, 1);
    return 1;
}

int registry_blocked(const struct registry *r, const char *ident)
{
    return hashmap_get(r->blocked, ident, strlen(ident) + 1, NULL);
}

uint64_t registry_opened(const struct registry *r) { return r->opened; }
