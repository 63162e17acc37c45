/* base/hashmap.c: see hashmap.h. Linear probing (Knuth, TAOCP vol. 3, 6.4,
 * algorithm L) with tombstones; the table is rebuilt when live and removed
 * slots together would pass half of it. */
#include "base/hashmap.h"

#include <assert.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <time.h>

#include "base/digest.h"
#include "base/xmalloc.h"

enum { S_EMPTY, S_USED, S_GONE };

struct s_slot {
    uint64_t hash;
    uint64_t val;
    uint16_t len;
    uint8_t state;
    union {
        uint8_t in[HASHMAP_INLINE];
        uint8_t *heap;
    } key;
};

struct hashmap {
    struct s_slot *slots;
    size_t cap, used, gone; /* cap is 0 or a power of two */
    uint64_t seed;
};

struct hashmap *hashmap_new(void)
{
    struct hashmap *m = xcalloc(1, sizeof *m);
    if (getrandom(&m->seed, sizeof m->seed, GRND_NONBLOCK) != (ssize_t)sizeof m->seed)
        m->seed = (uint64_t)time(NULL) * 0x9e3779b97f4a7c15u ^ (uint64_t)(uintptr_t)m;
    return m;
}

static const uint8_t *s_key(const struct s_slot *s)
{
    return s->len > HASHMAP_INLINE ? s->key.heap : s->key.in;
}

static void s_free_key(struct s_slot *s)
{
    if (s->len > HASHMAP_INLINE)
        free(s->key.heap);
}

void hashmap_clear(struct hashmap *m)
{
    for (size_t i = 0; i < m->cap; i++)
        if (m->slots[i].state == S_USED)
            s_free_key(&m->slots[i]);
    free(m->slots);
    m->slots = NULL;
    m->cap = m->used = m->gone = 0;
}

void hashmap_destroy(struct hashmap **mp)
{
    if (!mp || !*mp)
        return;
    hashmap_clear(*mp);
    free(*mp);
    *mp = NULL;
}

static uint64_t s_hash(const struct hashmap *m, const void *key, size_t len)
{
    return digest64(key, len, m->seed);
}

/* The slot holding key, or NULL. */
static struct s_slot *s_find(const struct hashmap *m, const void *key, size_t len, uint64_t h)
{
    if (!m->cap)
        return NULL;
    for (size_t i = h & (m->cap - 1), n = 0; n < m->cap; i = (i + 1) & (m->cap - 1), n++) {
        struct s_slot *s = &m->slots[i];
        if (s->state == S_EMPTY)
            return NULL;
        if (s->state == S_USED && s->hash == h && s->len == len && !memcmp(s_key(s), key, len))
            return s;
    }
    return NULL;
}

/* Places a slot's contents (key already owned) in a fresh table. */
static void s_place(struct s_slot *slots, size_t cap, const struct s_slot *from)
{
    size_t i = from->hash & (cap - 1);
    while (slots[i].state != S_EMPTY)
        i = (i + 1) & (cap - 1);
    slots[i] = *from;
}

static void s_grow(struct hashmap *m)
{
    size_t cap = m->cap ? m->cap : 16;
    while ((m->used + 1) * 4 > cap) /* a quarter full after a rebuild */
        cap *= 2;
    struct s_slot *slots = xcalloc(cap, sizeof *slots);
    for (size_t i = 0; i < m->cap; i++)
        if (m->slots[i].state == S_USED)
            s_place(slots, cap, &m->slots[i]);
    free(m->slots);
    m->slots = slots;
    m->cap = cap;
    m->gone = 0;
}

int hashmap_get(const struct hashmap *m, const void *key, size_t len, uint64_t *val)
{
    assert(len >= 1 && len <= HASHMAP_KEY_MAX);
    const struct s_slot *s = s_find(m, key, len, s_hash(m, key, len));
    if (s && val)
        *val = s->val;
    return s != NULL;
}

int hashmap_put(struct hashmap *m, const void *key, size_t len, uint64_t val)
{
    assert(len >= 1 && len <= HASHMAP_KEY_MAX);
    uint64_t h = s_hash(m, key, len);
    struct s_slot *s = s_find(m, key, len, h);
    if (s) {
        s->val = val;
        return 0;
    }
    if ((m->used + m->gone + 1) * 2 > m->cap)
        s_grow(m);
    size_t i = h & (m->cap - 1);
    while (m->slots[i].state == S_USED)
        i = (i + 1) & (m->cap - 1);
    s = &m->slots[i];
    if (s->state == S_GONE)
        m->gone--;
    s->state = S_USED;
    s->hash = h;
    s->val = val;
    s->len = (uint16_t)len;
    if (len > HASHMAP_INLINE) {
        s->key.heap = xmalloc(len);
        memcpy(s->key.heap, key, len);
    } else {
        memcpy(s->key.in, key, len);
    }
    m->used++;
    return 1;
}

int hashmap_remove(struct hashmap *m, const void *key, size_t len, uint64_t *val)
{
    assert(len >= 1 && len <= HASHMAP_KEY_MAX);
    struct s_slot *s = s_find(m, key, len, s_hash(m, key, len));
    if (!s)
        return 0;
    if (val)
        *val = s->val;
    s_free_key(s);
    s->state = S_GONE;
    m->used--;
    m->gone++;
    return 1;
}

size_t hashmap_count(const struct hashmap *m) { return m->used; }

int hashmap_next(const struct hashmap *m, size_t *it, const void **key, size_t *len, uint64_t *val)
{
    for (; *it < m->cap; (*it)++) {
        const struct s_slot *s = &m->slots[*it];
        if (s->state != S_USED)
            continue;
        if (key)
            *key = s_key(s);
        if (len)
            *len = s->len;
        if (val)
            *val = s->val;
        (*it)++;
        return 1;
    }
    return 0;
}
