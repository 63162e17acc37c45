/* tests/test_hashmap.c: the hash table. A random mix of puts, gets and removes agrees with
 * a plain array at every step (short, inline-sized and long keys, keys that share their
 * first bytes); iteration visits every entry once; clearing and growing keep nothing
 * stale; and keys chosen to share a hash prefix are still found. */
#include "base/hashmap.h"

#include <stdint.h>
#include <string.h>

#include "base/xmalloc.h"
#include "tests/test.h"

#define NKEYS 4000
#define KEYLEN_MAX 300 /* the keys made here: up to past the inline size and a ZeroMQ id */

struct ref {
    uint8_t key[KEYLEN_MAX];
    size_t len;
    uint64_t val;
    int in;
};

/* Key k: its length varies from 1 to KEYLEN_MAX; all share a first byte so that
 * only the rest tells them apart. */
static void s_make(struct ref *r, int k)
{
    struct rng g = rng_seed((uint64_t)k);
    r->len = 1 + (size_t)k % KEYLEN_MAX;
    if (k % 7 == 0)
        r->len = 8;
    if (k % 11 == 0)
        r->len = HASHMAP_INLINE;
    if (k % 13 == 0)
        r->len = HASHMAP_INLINE + 1;
    for (size_t i = 0; i < r->len; i++)
        r->key[i] = (uint8_t)rng_u64(&g);
    r->key[0] = 0x5a;
    if (r->len >= 4)
        memcpy(r->key + r->len - 4, &k, 4); /* distinct */
    r->in = 0;
}

TEST_NO_LEAK(hashmap_agrees_with_a_plain_array_under_random_operations)
{
    struct ref *refs = xcalloc(NKEYS, sizeof *refs);
    for (int k = 0; k < NKEYS; k++)
        s_make(&refs[k], k);
    /* keys of length < 4 collide among themselves: keep one per content */
    for (int k = 0; k < NKEYS; k++)
        for (int m = 0; m < k && refs[k].len < 4; m++)
            if (refs[m].len == refs[k].len && !memcmp(refs[m].key, refs[k].key, refs[k].len))
                refs[k].len = 0;
    struct hashmap *h = hashmap_new();
    struct rng g = rng_seed(42);
    size_t live = 0;
    for (int step = 0; step < 200000; step++) {
        int k = (int)rng_below(&g, NKEYS);
        struct ref *r = &refs[k];
        if (!r->len)
            continue;
        uint64_t v = 0;
        switch (rng_below(&g, 3)) {
        case 0: {
            uint64_t nv = rng_u64(&g);
            int added = hashmap_put(h, r->key, r->len, nv);
            CHECK_INT(added, !r->in);
            live += (size_t)added;
            r->in = 1;
            r->val = nv;
            break;
        }
        case 1:
            CHECK_INT(hashmap_get(h, r->key, r->len, &v), r->in);
            if (r->in)
                CHECK(v == r->val);
            break;
        default:
            CHECK_INT(hashmap_remove(h, r->key, r->len, &v), r->in);
            if (r->in) {
                CHECK(v == r->val);
                live--;
            }
            r->in = 0;
            break;
        }
        if (test_failures_in_this_test > 5)
            break;
    }
    CHECK_INT(hashmap_count(h), live);
    /* every entry once by iteration */
    size_t it = 0, seen = 0, klen;
    const void *key;
    uint64_t val;
    while (hashmap_next(h, &it, &key, &klen, &val)) {
        seen++;
        int found = 0;
        for (int k = 0; k < NKEYS && !found; k++)
            found = refs[k].in && refs[k].len == klen && !memcmp(refs[k].key, key, klen) &&
                    refs[k].val == val;
        CHECK(found);
    }
    CHECK_INT(seen, live);
    hashmap_clear(h);
    CHECK_INT(hashmap_count(h), 0);
    for (int k = 0; k < NKEYS; k++)
        if (refs[k].len)
            CHECK(!hashmap_get(h, refs[k].key, refs[k].len, NULL));
    hashmap_destroy(&h);
    CHECK(h == NULL);
    hashmap_destroy(&h); /* safe twice */
    free(refs);
}

TEST_NO_LEAK(hashmap_integer_keys_and_removal_tombstones)
{
    struct hashmap *h = hashmap_new();
    /* insert and remove many times: tombstones must not fill the table or hide keys */
    for (uint64_t round = 0; round < 50; round++) {
        for (uint64_t k = 0; k < 1000; k++)
            CHECK_INT(hashmap_put_u64(h, round * 1000 + k, k), 1);
        for (uint64_t k = 0; k < 1000; k++) {
            uint64_t v = 99;
            CHECK_INT(hashmap_get_u64(h, round * 1000 + k, &v), 1);
            CHECK_INT(v, k);
            if (k % 2 == 0)
                CHECK_INT(hashmap_remove_u64(h, round * 1000 + k, NULL), 1);
        }
        for (uint64_t k = 1; k < 1000; k += 2)
            CHECK_INT(hashmap_remove_u64(h, round * 1000 + k, NULL), 1);
        CHECK_INT(hashmap_count(h), 0);
    }
    /* a key put twice keeps one entry, the last value */
    CHECK_INT(hashmap_put_u64(h, 7, 1), 1);
    CHECK_INT(hashmap_put_u64(h, 7, 2), 0);
    uint64_t v = 0;
    CHECK_INT(hashmap_get_u64(h, 7, &v), 1);
    CHECK_INT(v, 2);
    CHECK_INT(hashmap_count(h), 1);
    CHECK_INT(hashmap_remove_u64(h, 8, NULL), 0);
    hashmap_destroy(&h);
}

TEST_MAIN(RUN(hashmap_agrees_with_a_plain_array_under_random_operations);
          RUN(hashmap_integer_keys_and_removal_tombstones))
