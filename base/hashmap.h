/* base/hashmap.h: the project's one hash table.
 *
 * Owns: a map from keys (byte strings of 1 to HASHMAP_KEY_MAX bytes, copied in)
 * to 64-bit values, by open addressing with linear probing: a power-of-two
 * table at most half full (counting removed slots), grown by doubling. Keys of
 * up to HASHMAP_INLINE bytes (content hashes, integers) live in their slot;
 * longer ones (a peer's routing id) on the heap. Keys are hashed with a seed
 * drawn per table from the system's random source, so a peer that chooses its
 * keys (a ZeroMQ routing id) cannot aim them at one chain.
 *
 * Callers keep their records in arrays of their own and map keys to indices
 * (or pointers). Lookups do not allocate; a put may grow the table, which
 * moves no record of the caller's. Not thread-safe: one owner.
 *
 * Not here: what the values mean; ordered iteration (hashmap_next visits in
 * table order, which depends on the seed). */
#ifndef TESSERA_BASE_HASHMAP_H
#define TESSERA_BASE_HASHMAP_H

#include <stddef.h>
#include <stdint.h>

#define HASHMAP_KEY_MAX 65535
#define HASHMAP_INLINE 32

struct hashmap;

struct hashmap *hashmap_new(void);
void hashmap_destroy(struct hashmap **m);

/* 1 and *val when key is in the map (val may be NULL), else 0. */
int hashmap_get(const struct hashmap *m, const void *key, size_t len, uint64_t *val);
/* Sets key's value, adding key if missing. Returns 1 if it was added. */
int hashmap_put(struct hashmap *m, const void *key, size_t len, uint64_t val);
/* Removes key; 1 and its value in *val (may be NULL) if it was there. */
int hashmap_remove(struct hashmap *m, const void *key, size_t len, uint64_t *val);
size_t hashmap_count(const struct hashmap *m);
void hashmap_clear(struct hashmap *m);

/* Visits every entry: start with *it = 0; returns 1 and the entry (its key
 * valid until the map changes) while there is one, then 0. */
int hashmap_next(const struct hashmap *m, size_t *it, const void **key, size_t *len, uint64_t *val);

/* The same for 64-bit integer keys (ids, indices, epoll data). */
static inline int hashmap_get_u64(const struct hashmap *m, uint64_t key, uint64_t *val)
{
    return hashmap_get(m, &key, sizeof key, val);
}
static inline int hashmap_put_u64(struct hashmap *m, uint64_t key, uint64_t val)
{
    return hashmap_put(m, &key, sizeof key, val);
}
static inline int hashmap_remove_u64(struct hashmap *m, uint64_t key, uint64_t *val)
{
    return hashmap_remove(m, &key, sizeof key, val);
}

#endif
