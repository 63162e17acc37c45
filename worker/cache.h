/* worker/cache.h: what a worker keeps between tiles, keyed by content hash.
 *
 * Owns: blobs (the scene XML and PLY files the coordinator shipped), meshes
 * parsed from PLY blobs (shared by every scene that uses them: the frames of
 * an animation parse and build their meshes once), and committed scenes
 * (named by their manifest hash, so a scene is parsed and committed once per
 * worker, whatever the number of its tiles), and baked world-space meshes with
 * their BVHs by content (scene.h's bake cache: a frame whose geometry did not
 * move reuses the previous frame's BVH). With a cache directory, blobs
 * are also kept on disk under their hex hash, the only files a worker ever
 * writes; it never opens a path that comes from a scene.
 *
 * Memory is bounded: committed scenes beyond CACHE_MAX_SCENES that no
 * render job uses are dropped, least recently used first, and a PLY blob's
 * bytes are dropped once its mesh is parsed.
 *
 * Thread-safe: the worker's loop stores blobs while its loader threads build
 * scenes.
 *
 * Not here: the protocol (worker.c), rendering (pool.c). */
#ifndef TESSERA_WORKER_CACHE_H
#define TESSERA_WORKER_CACHE_H

#include <stddef.h>
#include <stdint.h>

#include "base/diag.h"
#include "core/scene.h"
#include "proto/msg.h"

/* Committed scenes kept when no job uses them (the frames of an animation
 * need only the current few). */
#define CACHE_MAX_SCENES 4
/* Baked world-space meshes kept by content (consecutive frames of a camera or
 * light animation share one). */
#define CACHE_MAX_BAKED 4

struct cache;

/* dir may be NULL (memory only); it is created if missing. */
struct cache *cache_new(const char *dir, struct diag *d);
void cache_destroy(struct cache **c);

/* 1 if the blob is held (in memory, or on disk: a file of its name, whose
 * content the loader checks when it reads it), else 0. Cheap: no file is
 * read. */
int cache_has_blob(struct cache *c, const uint8_t hash[PROTO_HASH_SIZE]);
/* Takes a blob's bytes as they came, without a copy: release(owner) is called
 * when the cache lets them go (at once if it holds the blob already). They
 * are checked against `hash` by the loader that first needs them
 * (cache_build_scene), not here: the worker's loop never reads a blob's
 * bytes. */
void cache_put_blob(struct cache *c, const uint8_t hash[PROTO_HASH_SIZE], const uint8_t *data,
                    size_t size, void (*release)(void *owner), void *owner);

/* A committed scene by its hash (a new reference that the caller returns with
 * cache_scene_release), or NULL. */
struct scene *cache_scene_get(struct cache *c, const uint8_t hash[PROTO_HASH_SIZE]);
void cache_scene_release(struct cache *c, const uint8_t hash[PROTO_HASH_SIZE]);

/* cache_build_scene's answer when a blob it needs is gone: the bytes that
 * came for it do not match its hash, or its file was removed or no longer
 * holds them (then it is deleted), so cache_has_blob says no now and the
 * worker fetches it again. */
#define CACHE_REFETCH 1

/* Builds the scene of a decoded MANIFEST whose blobs are all held: checks
 * those that came over the network against their hashes and writes them to
 * the cache directory (here, not on the worker's loop: hashing, writing and
 * fsyncing a large file take long), parses the XML
 * (plyFile names resolve through the manifest to cached meshes; a PLY that two
 * loaders need at once is parsed once), commits it on nthreads and stores it.
 * Returns 0, CACHE_REFETCH, or a DIAG code with *d set (the message names the
 * scene). On success the scene (built now or found) is held once for the
 * caller, who releases it (cache_scene_release) once the tiles that waited for
 * it hold it themselves: a scene just built is never evicted before they
 * start. Called from the loader threads. */
int cache_build_scene(struct cache *c, const struct msg *manifest, int nthreads, struct diag *d);

/* Counters for status output. */
uint64_t cache_blob_bytes(const struct cache *c);
int cache_scene_count(const struct cache *c);

#endif
