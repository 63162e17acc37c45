/* worker/fetch.h: the scenes a worker's tiles name, fetched and built.
 *
 * Owns: a record per scene (its MANIFEST fetched or offered, its blobs asked
 * for, built on a loader thread, built, or failed), the blobs asked for and not
 * yet received, the two loader threads (one loads behind tiles that render,
 * niced; one at full priority when nothing renders: WORKER_LOADER_NICE), the
 * tiles that wait for their scene, and the LOADED message of each scene built.
 * A worker never opens a path taken from a scene: plyFile names are looked up
 * in the manifest (cache.c).
 *
 * Not here: the blobs' bytes and built scenes (cache.c), rendering (pool.c),
 * the session (worker.c). */
#ifndef TESSERA_WORKER_FETCH_H
#define TESSERA_WORKER_FETCH_H

#include <stdint.h>

#include "base/diag.h"
#include "proto/link.h"
#include "proto/msg.h"
#include "worker/cache.h"

/* Times a scene's blobs may be found gone from the cache (a file removed or
 * damaged on disk: CACHE_REFETCH) and fetched again before the scene fails. */
#define WORKER_MAX_REFETCH 2
/* Scenes the worker keeps records of (fetching, building, built); settled
 * ones are forgotten first. A tile for one more is refused (ERROR). */
#define WORKER_MAX_SCENE_RECORDS 256
/* A scene that arrives while this worker renders (the next scene's tiles come
 * while the last ones of the current scene render) is loaded (parse, BVH
 * build, and the build's helper threads, which inherit it) at this nice value:
 * at the default priority the load takes CPU from the render threads. One that
 * arrives while nothing renders, the job's first, is loaded at the default
 * priority by the second loader thread: the render threads wait for it. */
#define WORKER_LOADER_NICE 10

/* How fetching sends (FETCH, LOADED) through the worker's session. */
struct fetch_ops {
    void *ctx;
    void (*send)(void *ctx, const struct msg *m);
};

struct fetch;

/* Starts the loader threads; with warm, each builds a small scene first (its
 * heap and the parser's code in memory before a job needs them). `name` (the
 * worker's) is copied for log lines. NULL (*d) when they cannot start. */
struct fetch *fetch_new(const char *name, struct cache *cache, int render_threads, int warm,
                        const struct fetch_ops *ops, struct diag *d);
void fetch_destroy(struct fetch **f);
/* Readable when a load has finished (for the worker's poll). */
int fetch_fd(const struct fetch *f);

enum fetch_state {
    FETCH_READY,  /* the scene is built: *s, held (cache_scene_release when done) */
    FETCH_WAIT,   /* it is being fetched or built: the tile waits here */
    FETCH_FAILED, /* it cannot be built: *err says why */
    FETCH_FULL,   /* too many scenes at once (WORKER_MAX_SCENE_RECORDS) */
};
/* The scene of a TILE of session `session`. */
int fetch_tile(struct fetch *f, const struct msg *tile, uint64_t session, struct scene **s,
               struct diag *err);
/* A MANIFEST (fetched, or offered ahead of a TILE) and a BLOB (the frame is
 * kept by the cache). `rendering`: tiles are in flight, so a scene that is
 * complete now loads behind them. */
void fetch_on_manifest(struct fetch *f, const struct link_in *in, int rendering);
void fetch_on_blob(struct fetch *f, struct link_in *in, int rendering);
/* Loads that finished: their LOADED sent, and each tile of `session` that
 * waited for them handed to start() (fetch_tile then answers READY or FAILED
 * for it); tiles of older sessions are dropped. */
void fetch_loaded(struct fetch *f, uint64_t session, int rendering,
                  void (*start)(void *ctx, const struct msg *tile), void *ctx);
/* Tiles waiting for their scene. */
int fetch_waiting(const struct fetch *f);
/* A session ended: its waiting tiles and the blobs it asked for are forgotten. */
void fetch_reset(struct fetch *f);

/* A built-in scene with every kind of object and material the tracer has, in a
 * few hundred pixels: what a warm worker renders before it connects. NULL if it
 * cannot be built (a bug, but no reason to stop). */
struct scene *fetch_warm_scene(int nthreads, struct diag *d);

#endif
