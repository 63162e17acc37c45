/* coordinator/jobs.h: the job table: images, their tile grids, and tile leases.
 *
 * Owns: each image's grid (tile side, tiles per row; jobs_tile_rect maps a tile
 * to its rectangle, jobs_tile_at a rectangle's corner back to its tile), which
 * tiles are pending, leased (to whom, under which lease, until when) or done,
 * and the order they go out in: by tile index, which is image order (frame N
 * before frame N+1), with tiles that came back handed out again before any new
 * one.
 *
 * Tiles are numbered across the job, image after image (an image's tiles are
 * first_tile .. first_tile + ntiles - 1, row by row). An image's tile records
 * exist only while it is in work: from its first issue (or restore) until
 * jobs_image_release, so a job of 100,000 frames costs 100,000 image records
 * and the tiles of the few frames being rendered, not every tile up front.
 *
 * A lease is (epoch << 32 | tile index): every issue of a tile gets a new
 * epoch. A lease may cover a span: up to JOBS_MAX_SPAN never-issued tiles side
 * by side in one tile row, sent as one rectangle; only a first issue (epoch 1)
 * is a span, so a lease of epoch 1 covers the tiles its first tile headed and
 * any later epoch one tile.
 *
 * First result wins: a tile may be held under two leases at once, its latest
 * and one earlier one, when the earlier one was overdue (its deadline passed,
 * or its holder went silent) and the tile was issued again to be sure. A
 * result is accepted for each tile it covers that is not yet done and whose
 * lease it is, from the holder of that lease; a result for a tile already done
 * is a duplicate (compared with the accepted pixels), and one for a lease that
 * is no longer either of a tile's two is late (dropped).
 *
 * A plain data structure: no sockets, no threads, no clocks (times are the
 * caller's milliseconds), no pixels.
 *
 * Not here: workers (registry.c), pixels and files (assembly.c). */
#ifndef TESSERA_COORDINATOR_JOBS_H
#define TESSERA_COORDINATOR_JOBS_H

#include <stdint.h>

enum jobs_state { JOBS_PENDING, JOBS_LEASED, JOBS_DONE, JOBS_FAILED };

/* Most tiles one lease covers. */
#define JOBS_MAX_SPAN 16
/* Distinct workers a tile may fail on before its image fails. */
#define JOBS_MAX_FAILED_WORKERS 3
/* Most tiles a job may have: a lease names its tile in 32 bits. */
#define JOBS_MAX_TILES 0xfffffff0u
/* Most issues of one tile: a lease's epoch fits in 16 bits (above it a farm
 * names the lease's job). A tile issued this often is not issued again
 * (jobs_exhausted): its image fails. */
#define JOBS_MAX_EPOCH 0xffffu
/* Most images a job may have. */
#define JOBS_MAX_IMAGES (1u << 24)
/* No worker: a tile's holder when it has none. */
#define JOBS_NOBODY UINT32_MAX
/* Checksums of accepted tiles are kept after their image's records go, for
 * the most recently released images whose tiles number at most this in all
 * (8 bytes each: 16 MiB), so that a late duplicate is still compared. */
#define JOBS_KEEP_SUMS ((uint64_t)1 << 21)

struct jobs_rect {
    uint32_t x, y, w, h;
};

/* A tile as the job table knows it. */
struct jobs_tile {
    uint8_t state;   /* enum jobs_state */
    uint8_t nfailed; /* distinct workers that failed it */
    uint8_t span;    /* tiles of its first lease: 1 or more when it headed it, 0 when it was
                        a later member of a span (meaningful once issued) */
    uint8_t queued;  /* in the queue of tiles to issue again */
    uint32_t epoch;  /* issues so far */
    uint32_t worker; /* holder of the latest lease (JOBS_NOBODY: none valid) */
    uint32_t old_epoch,
        old_worker; /* an earlier lease still valid (old_worker JOBS_NOBODY: none) */
    uint32_t failed_by[JOBS_MAX_FAILED_WORKERS];
    uint64_t checksum; /* of the accepted pixels (a later duplicate is compared) */
};

struct jobs_image {
    uint32_t scene, camera;
    uint32_t width, height;
    uint32_t tile;             /* tile side, pixels */
    uint32_t tiles_x, tiles_y; /* the grid */
    uint32_t first_tile, ntiles;
    uint32_t tiles_done;
    int failed;
    int released; /* its tile records are gone (jobs_image_release) */
};

struct jobs;

struct jobs *jobs_new(void);
void jobs_destroy(struct jobs **j);

/* Tiles an image of that size has at that tile side. */
uint64_t jobs_tiles_of(uint32_t width, uint32_t height, uint32_t tile);
/* Adds an image cut into tile x tile pixels (edge tiles smaller), row by row;
 * returns its index, or -1 when the job would pass JOBS_MAX_IMAGES or
 * JOBS_MAX_TILES (the caller bounds jobs before adding them). */
int64_t jobs_add_image(struct jobs *j, uint32_t scene, uint32_t camera, uint32_t width,
                       uint32_t height, uint32_t tile);

/* ---- the grid ---- */
uint32_t jobs_tile_image(const struct jobs *j, uint32_t tile);
void jobs_tile_rect(const struct jobs *j, uint32_t tile, struct jobs_rect *r);
/* The tile of `image` whose rectangle starts at (x, y), or -1. */
int64_t jobs_tile_at(const struct jobs *j, uint32_t image, uint32_t x, uint32_t y);

/* ---- leases ---- */

/* Leases the next tile to `worker`: the lowest-index queued tile, else the next
 * never-issued one with up to max_tiles - 1 never-issued tiles after it in its
 * row (at most JOBS_MAX_SPAN in all, one lease for them all), passing over
 * tiles this worker has failed (they wait for another worker). The lease is
 * overdue at deadline_ms (jobs_overdue). Returns its first tile and sets
 * *lease, or -1 when nothing is pending for this worker. */
int64_t jobs_lease_span(struct jobs *j, uint32_t worker, uint32_t max_tiles, double deadline_ms,
                        uint64_t *lease);
int64_t jobs_lease(struct jobs *j, uint32_t worker, double deadline_ms, uint64_t *lease);

/* A tile jobs_lease_span found issued JOBS_MAX_EPOCH times (left pending, never
 * issued again: the caller fails its image), or -1; each is told once. */
int64_t jobs_exhausted(struct jobs *j);

/* How many tiles, from the one it names, a lease covers (1 up to
 * JOBS_MAX_SPAN), or 0 when it names none; and their rectangle together. */
uint32_t jobs_lease_tiles(const struct jobs *j, uint64_t lease);
void jobs_lease_rect(const struct jobs *j, uint64_t lease, struct jobs_rect *r);
/* The tile a lease names (its first), or -1 if it names none: an index out of
 * range, an image not issued yet, epoch 0 or one not reached, a later member
 * of a span. */
int64_t jobs_tile_of_lease(const struct jobs *j, uint64_t lease);

/* The first never-issued tile, or -1: what jobs_lease_span takes next when
 * nothing is queued. */
int64_t jobs_next_new(const struct jobs *j);

/* What a result for a lease is, tile by tile (bit k: the lease's k-th tile). */
struct jobs_verdict {
    int64_t tile;       /* the lease's first tile, -1 if the lease names none */
    uint32_t n;         /* tiles it covers */
    uint32_t accepted;  /* now done with this result's pixels */
    uint32_t duplicate; /* done before: to compare with the accepted pixels */
    int foreign;        /* the lease is a valid one of another worker: a forgery */
};
/* Takes a result for `lease` from `worker` (see the top of this file). */
void jobs_result(struct jobs *j, uint64_t lease, uint32_t worker, struct jobs_verdict *v);

/* `worker` gives a lease up (it failed the tiles: `failed` records it among
 * each tile's failed workers; or it is full). Tiles held under no other
 * lease go back to the queue. Returns the tiles it covered that were its, or
 * 0 when the lease was not one of its. */
uint32_t jobs_release(struct jobs *j, uint64_t lease, uint32_t worker, int failed);
/* `worker` is gone: every lease of its is void, its tiles go back to the queue
 * unless another lease holds them. Returns how many tiles it held. */
uint32_t jobs_release_worker(struct jobs *j, uint32_t worker);
/* `worker` went silent: its leases stay valid (it may wake and finish them)
 * but its tiles go back to the queue to be issued again. Returns how many. */
uint32_t jobs_overdue_worker(struct jobs *j, uint32_t worker);
/* The next lease whose deadline is before now_ms and that still holds some
 * tile alone: its tiles go back to the queue (the lease stays valid) and it
 * is returned with its holder (1), or 0 when none is overdue. */
int jobs_overdue(struct jobs *j, double now_ms, uint64_t *lease, uint32_t *worker);

void jobs_set_checksum(struct jobs *j, uint32_t tile, uint64_t checksum);
/* The checksum of a done tile's accepted pixels: 1 and *sum while it is kept
 * (its image in work, or released recently: JOBS_KEEP_SUMS), else 0. */
int jobs_checksum(const struct jobs *j, uint32_t tile, uint64_t *sum);
/* Marks a pending tile done without a lease (restored from a journal). */
int jobs_mark_done(struct jobs *j, uint32_t tile);

/* Marks an image failed: its pending tiles are no longer handed out and its
 * leases are void. */
void jobs_fail_image(struct jobs *j, uint32_t image);
/* The image is settled (written or failed) and its tiles need no records any
 * more: they go; a result for them later is late. */
void jobs_image_release(struct jobs *j, uint32_t image);

/* A tile's record. For an image without records: a failed tile if the image
 * failed, a done one if it was released, else a pending, never-issued one.
 * Valid until the next call that changes the table. */
const struct jobs_tile *jobs_tile(const struct jobs *j, uint32_t tile);
const struct jobs_image *jobs_image(const struct jobs *j, uint32_t image);
uint32_t jobs_image_count(const struct jobs *j);
uint64_t jobs_tile_count(const struct jobs *j);
uint64_t jobs_tiles_done(const struct jobs *j);
uint32_t jobs_images_done(const struct jobs *j); /* complete or failed */
uint64_t jobs_leased(const struct jobs *j);      /* tiles in JOBS_LEASED */
/* Images whose tile records exist (in work). */
uint32_t jobs_images_in_work(const struct jobs *j);
/* Every image complete or failed. */
int jobs_finished(const struct jobs *j);

#endif
