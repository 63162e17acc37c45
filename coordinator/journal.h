/* coordinator/journal.h: the coordinator's crash journal.
 *
 * Owns: one append-only file in the output folder recording the work a job
 * has finished: every accepted tile of an image not yet written (its
 * rectangle and its 8-bit pixels, which are all the image needs) and every
 * image written. Records reach the kernel at the end of every turn of the
 * coordinator's loop (one write for all the turn's records), so a killed
 * coordinator (kill -9) loses at most the tiles of that turn (they are
 * rendered again); the file is fdatasync'ed at most JOURNAL_SYNC_MS apart,
 * so a power cut loses at most that much. Records carry a length and a
 * checksum (base/digest.h): a torn last record is detected and dropped on
 * replay.
 *
 * The header holds the job's fingerprint (the scenes' content hashes, tile
 * size, rounding, tile flags): a journal is only replayed by the same job.
 * It is compacted by rewriting it (temporary name, fsync, rename) with the
 * live records only: at resume, and when records of written images make up
 * most of it.
 *
 * Layout (little endian):
 *   header: "TSRJ" u32 version(2) u8 fingerprint[32]
 *   record: u32 payload_len u32 type payload[payload_len] u8 checksum[8]
 *     type 1 TILE:  u32 scene u32 camera u32 x y w h  u8 rgb[w*h*3]
 *     type 2 IMAGE: u32 scene u32 camera
 *   checksum: digest64 (base/digest.h) of the 8 bytes before the payload,
 *     then of the fixed fields, then of the pixels, chained; little endian.
 * A journal of version 1 (BLAKE2b-128 checksums, 16 bytes) is another job's:
 * not replayed.
 * `scene` is the scene's position among the job's scene arguments, `camera`
 * the camera's position in its scene.
 *
 * Not here: which tiles an image has (jobs.c), the images (film.c). */
#ifndef TESSERA_COORDINATOR_JOURNAL_H
#define TESSERA_COORDINATOR_JOURNAL_H

#include <stddef.h>
#include <stdint.h>

#include "base/diag.h"

#define JOURNAL_NAME ".tessera-journal"
#define JOURNAL_FINGERPRINT_SIZE 32
/* Longest time between fdatasync calls while records are being written (ms). */
#define JOURNAL_SYNC_MS 1000
/* The journal is rewritten with its live records alone once an image is
 * written and the records no longer needed (those of written images) are at
 * least JOURNAL_COMPACT_BYTES and at least as many bytes as the live ones: it
 * then stays within about twice what a restart needs plus this much, and the
 * rewrites copy no more bytes than the appends wrote. 1 MiB: a few frames of
 * a small animation between rewrites, one rewrite per frame of a large one. */
#define JOURNAL_COMPACT_BYTES ((uint64_t)1 << 20)
/* Largest tile a record may hold (pixels): the protocol's own limit. */
#define JOURNAL_MAX_TILE_PIXELS (1u << 20)

enum journal_record { JOURNAL_TILE = 1, JOURNAL_IMAGE = 2 };

struct journal_entry {
    int type; /* enum journal_record */
    uint32_t scene, camera;
    uint32_t x, y, w, h; /* TILE */
    const uint8_t *rgb;  /* TILE: w * h * 3 bytes, valid during the callback */
};

/* Called for each intact record of a replayed journal; return 0 to go on. */
typedef int (*journal_visit_fn)(void *ctx, const struct journal_entry *e);

struct journal_replay {
    uint64_t records; /* intact records replayed */
    uint64_t dropped; /* bytes after the last intact record (a torn write) */
    int found;        /* a journal was there */
    int mismatch;     /* it was for another job (different fingerprint) */
};

struct journal;

/* Reads the journal at `path` if it exists and its fingerprint is `fp`,
 * calling `visit` for every intact record in order. A missing file, or one
 * for another job, replays nothing (r says which). An unreadable file is an
 * error. Nothing is written. */
int journal_replay(const char *path, const uint8_t fp[JOURNAL_FINGERPRINT_SIZE],
                   journal_visit_fn visit, void *ctx, struct journal_replay *r, struct diag *d);

/* Starts a fresh journal (under a temporary name until journal_commit): the
 * caller appends the live records, then commits, after which it replaces any
 * old journal at `path` and appends go to it. With `sync` the commit
 * fdatasyncs the file before the rename and fsyncs the folder after it (the
 * old journal is replaced by a complete new one even across a power cut);
 * without, both wait for the next journal_sync, JOURNAL_SYNC_MS later (for a
 * job's first journal, where there is no old one to lose: the loop thread
 * does not wait on the disk at the job's first tile). */
struct journal *journal_create(const char *path, const uint8_t fp[JOURNAL_FINGERPRINT_SIZE],
                               struct diag *d);
int journal_commit(struct journal *j, int sync, struct diag *d);

/* Adds a record to an in-memory buffer (written when it fills, and by
 * journal_sync, journal_commit and journal_close): the coordinator calls
 * journal_sync once per turn of its loop, so a kill -9 loses at most the
 * records of that turn, whose tiles are rendered again. */
int journal_append(struct journal *j, const struct journal_entry *e, struct diag *d);

/* Writes the buffered records; then fdatasync if records were written and
 * JOURNAL_SYNC_MS passed since the last one (or `force`). now_ms is on
 * CLOCK_MONOTONIC; journal_commit's fdatasync counts as one. */
int journal_sync(struct journal *j, double now_ms, int force, struct diag *d);

/* Bytes in the file, and bytes of records the caller still counts as live
 * (journal_append counts each record live; journal_forget subtracts). */
uint64_t journal_bytes(const struct journal *j);
uint64_t journal_live_bytes(const struct journal *j);
void journal_forget(struct journal *j, uint64_t record_bytes);
/* The size of a record for `e` in the file. */
uint64_t journal_record_bytes(const struct journal_entry *e);

/* Closes; with `remove` the file is deleted (the job finished), but only if
 * the name still holds the file this journal wrote: a file put in its place
 * by anyone else is left alone. */
void journal_close(struct journal **j, int remove);

#endif
