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
 * A plain data structure: no sockets, no threads, no pixels.
 *
 * Not here: workers (coordinator.c), pixels and files (film.c). */
#ifndef TESSERA_COORDINATOR_JOBS_H
#define TESSERA_COORDINATOR_JOBS_H

#include <stdint.h>

enum jobs_state { JOBS_PENDING, JOBS_LEASED, JOBS_DONE, JOBS_FAILED };

/* Distinct workers a tile may fail on before its image fails. */
#define JOBS_MAX_FAILED_WORKERS 3

struct jobs_tile {
    uint32_t image;
    uint32_t x, y, w, h;
    uint8_t state;     /* enum jobs_state */
    uint8_t nfailed;   /* distinct workers that failed it */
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

/* Accepts a result for `lease`: returns the tile index if the lease is the
 * outstanding one (the tile becomes done), else -1 (stale, duplicate,
 * unknown or forged). */
int64_t jobs_complete(struct jobs *j, uint64_t lease);

/* Puts an outstanding lease's tile back in the queue (a worker failed it, or
 * went away). Returns the tile index, or -1 if the lease was not
 * outstanding. `failed` records its holder among the tile's failed workers. */
int64_t jobs_release(struct jobs *j, uint64_t lease, int failed);

/* The tile of `lease` if it is outstanding (the current lease of a leased
 * tile), else -1: to check a result before accepting it. */
int64_t jobs_outstanding(struct jobs *j, uint64_t lease);

/* The tile a lease names (any epoch), or -1 if it names none: for checking a
 * late duplicate against the accepted result. */
int64_t jobs_tile_of_lease(const struct jobs *j, uint64_t lease);
void jobs_set_checksum(struct jobs *j, uint32_t tile, uint64_t checksum);

/* Marks a pending tile done without a lease (restored from a journal). */
int jobs_mark_done(struct jobs *j, uint32_t tile);

/* Releases every lease held by `worker`; returns how many. */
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
/* Tiles waiting to be leased: never issued, or requeued (a requeued tile of
 * an image that failed meanwhile still counts until it is passed over). */
uint64_t jobs_waiting(const struct jobs *j);
/* Every image complete or failed. */
int jobs_finished(const struct jobs *j);

#endif
