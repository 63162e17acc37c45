/* coordinator/jobs.h: the job table: images, their tiles, and tile leases.
 *
 * Owns: which tiles exist, which are pending, leased (to which worker, under
 * which lease) or done, and the order they are handed out in: by tile index,
 * which is image order (frame N before frame N+1), with tiles that came back
 * (a worker died or failed) handed out again before any new one. A lease is
 * (epoch << 32 | tile index): every re-issue of a tile gets a new epoch, so a
 * late result for an old lease is recognised as stale in O(1) and every tile
 * is accepted exactly once.
 *
 * A lease may cover a span: up to JOBS_MAX_SPAN never-issued tiles side by
 * side in one tile row of one image, sent as one rectangle (one message each
 * way while tiles are cheap). Its lease names its first tile; only a first
 * issue can be a span, so a lease of epoch 1 covers the tiles its first tile
 * headed, and any later epoch one tile. Tiles stay the unit of everything
 * else: a span that comes back (failed, its worker gone) is requeued as
 * single tiles.
 *
 * A plain data structure: no sockets, no threads, no pixels.
 *
 * Not here: workers (coordinator.c), pixels and files (film.c). */
#ifndef TESSERA_COORDINATOR_JOBS_H
#define TESSERA_COORDINATOR_JOBS_H

#include <stdint.h>

enum jobs_state { JOBS_PENDING, JOBS_LEASED, JOBS_DONE, JOBS_FAILED };

/* Most tiles one lease covers. */
#define JOBS_MAX_SPAN 16

/* Distinct workers a tile may fail on before its image fails. */
#define JOBS_MAX_FAILED_WORKERS 3

struct jobs_tile {
    uint32_t image;
    uint32_t x, y, w, h;
    uint8_t state;     /* enum jobs_state */
    uint8_t nfailed;   /* distinct workers that failed it */
    uint8_t span;      /* tiles of its first lease: 1 or more when it headed it, 0 when
                          it was a later member of a span (meaningful once issued) */
    uint32_t epoch;    /* issues so far */
    uint32_t worker;   /* holder while leased */
    uint32_t failed_by[JOBS_MAX_FAILED_WORKERS];
    uint64_t checksum; /* of the accepted pixels (a later duplicate is compared) */
};

struct jobs_image {
    uint32_t scene, camera;
    uint32_t width, height;
    uint32_t first_tile, ntiles;
    uint32_t tiles_done;
    int failed;
};

struct jobs;

struct jobs *jobs_new(void);
void jobs_destroy(struct jobs **j);

/* Adds an image cut into tiles of tile x tile pixels (edge tiles smaller),
 * row by row; returns its index. */
uint32_t jobs_add_image(struct jobs *j, uint32_t scene, uint32_t camera, uint32_t width,
                        uint32_t height, uint32_t tile);

/* Leases the next tile to `worker`: the lowest-index requeued tile, else the
 * next never-issued one, passing over tiles this worker has already failed
 * (they wait for another worker). Returns its index and sets *lease, or -1
 * when nothing is pending for this worker. */
int64_t jobs_lease(struct jobs *j, uint32_t worker, uint64_t *lease);

/* jobs_lease, except that a never-issued tile takes with it up to
 * max_tiles - 1 never-issued tiles that follow it in its tile row (at most
 * JOBS_MAX_SPAN in all): one lease for them all. Returns the first tile. */
int64_t jobs_lease_span(struct jobs *j, uint32_t worker, uint32_t max_tiles, uint64_t *lease);

/* How many tiles, from the one it names, a lease covers (1 up to
 * JOBS_MAX_SPAN), or 0 when it names none (see jobs_tile_of_lease); and the
 * rectangle they make together. */
uint32_t jobs_lease_tiles(const struct jobs *j, uint64_t lease);
void jobs_lease_rect(const struct jobs *j, uint64_t lease, uint32_t *x, uint32_t *y, uint32_t *w,
                     uint32_t *h);

/* The first never-issued tile, or -1: what jobs_lease_span takes next when
 * nothing was requeued. */
int64_t jobs_next_new(const struct jobs *j);

/* Accepts a result for `lease`: returns the (first) tile index if the lease
 * is the outstanding one (its tiles become done), else -1 (stale, duplicate,
 * unknown or forged). */
int64_t jobs_complete(struct jobs *j, uint64_t lease);

/* Puts an outstanding lease's tiles back in the queue (a worker failed it,
 * or went away). Returns the (first) tile index, or -1 if the lease was not
 * outstanding. `failed` records its holder among each tile's failed workers. */
int64_t jobs_release(struct jobs *j, uint64_t lease, int failed);

/* The tile of `lease` if it is outstanding (the current lease of a leased
 * tile), else -1: to check a result before accepting it. */
int64_t jobs_outstanding(struct jobs *j, uint64_t lease);

/* The tile a lease names (any epoch), or -1 if it names none (an index out
 * of range, epoch 0 or one not reached, a later member of a span): for
 * checking a late duplicate against the accepted result. */
int64_t jobs_tile_of_lease(const struct jobs *j, uint64_t lease);
void jobs_set_checksum(struct jobs *j, uint32_t tile, uint64_t checksum);

/* Marks a pending tile done without a lease (restored from a journal). */
int jobs_mark_done(struct jobs *j, uint32_t tile);

/* Releases every lease held by `worker`; returns how many tiles they held. */
uint32_t jobs_release_worker(struct jobs *j, uint32_t worker);

/* Marks an image failed: its pending tiles are no longer handed out and its
 * leases are void. */
void jobs_fail_image(struct jobs *j, uint32_t image);

const struct jobs_tile *jobs_tile(const struct jobs *j, uint32_t tile);
const struct jobs_image *jobs_image(const struct jobs *j, uint32_t image);
uint32_t jobs_image_count(const struct jobs *j);
uint64_t jobs_tile_count(const struct jobs *j);
uint64_t jobs_tiles_done(const struct jobs *j);
uint32_t jobs_images_done(const struct jobs *j); /* complete or failed */
uint64_t jobs_leased(const struct jobs *j);
/* Every image complete or failed. */
int jobs_finished(const struct jobs *j);

#endif
