/* coordinator/assembly.h: a job's images, put together from the results.
 *
 * Owns: each output image's file name and film, the intake (results whose
 * lease was settled when they arrived and whose pixels go in later, in arrival
 * order), the pixels of accepted tiles into films and their digests into the
 * job table, the comparison of duplicates with the accepted pixels, the crash
 * journal (every accepted tile until its image is on disk; restored by
 * --resume; compacted as images are written), and handing complete films to
 * the writer thread and taking its results back.
 *
 * The coordinator's loop takes results in (assembly_take) while it settles
 * their leases, so that no worker waits for another's pixels, then converts
 * one at a time (assembly_step) between turns; assembly_collect reports what
 * the writer finished. What happens to the job then (faults, the report, a
 * full disk stopping it) is the caller's: events tell it.
 *
 * Not here: which tiles exist and who holds them (jobs.c), workers. */
#ifndef TESSERA_COORDINATOR_ASSEMBLY_H
#define TESSERA_COORDINATOR_ASSEMBLY_H

#include <stdint.h>

#include "base/diag.h"
#include "coordinator/jobs.h"
#include "coordinator/journal.h"
#include "proto/link.h"

/* Results taken in whose pixels are not yet in their films, at most. A turn
 * of the coordinator's loop takes in every waiting message (settling each
 * lease and handing its worker the next tiles) before it converts the pixels
 * of one result; while this many wait, it takes in no more. With the largest
 * message it bounds the memory they hold. */
#define ASSEMBLY_INTAKE_MAX 32

struct assembly_opts {
    const char *outdir;
    int rounding; /* enum film_rounding */
    int resume;   /* restore the journal's tiles */
};

/* What the caller hears from assembly_step and assembly_collect. */
enum assembly_event_kind {
    ASSEMBLY_NONE,
    ASSEMBLY_DIFFERING,    /* a duplicate's pixels differ from the accepted ones: worker's fault */
    ASSEMBLY_WRITTEN,      /* an image is on disk */
    ASSEMBLY_WRITE_FAILED, /* an image could not be written (d says why) */
    ASSEMBLY_JOURNAL_LOST, /* the journal could not be written: the job goes on without */
};

struct assembly_event {
    int kind;
    uint32_t worker; /* DIFFERING: the sender's key */
    uint32_t image;  /* WRITTEN, WRITE_FAILED */
    struct diag d;   /* WRITE_FAILED, JOURNAL_LOST */
};

struct assembly;

/* NULL if the writer thread cannot start (*d). */
struct assembly *assembly_new(const struct assembly_opts *o, struct jobs *jobs, struct diag *d);
/* Converts what waits, waits for the writes handed over, then frees. */
void assembly_destroy(struct assembly **a);

/* Image `image` of the job table (added in order) is written to `path` (copied);
 * in the journal it is (scene_arg, camera): its scene's position among the
 * job's scene arguments and its camera's in the scene. */
void assembly_add_image(struct assembly *a, uint32_t image, const char *path, uint32_t scene_arg,
                        uint32_t camera);

/* Once every image is added: the journal is the job's whose identity is `fp`
 * (JOURNAL_FINGERPRINT_SIZE bytes: its scenes' content and settings). With
 * resume, takes back that journal's tiles of the images added (their tiles
 * become done in the job table, their pixels go into films; a complete one
 * goes to the writer), then starts the new journal. Without: a journal is
 * made with the first accepted tile (a job that never starts leaves none).
 * Returns the tiles restored; *restored_images and *dropped say how many
 * images they belong to and whether a torn last record was dropped; *ev an
 * unreadable journal. */
uint64_t assembly_start(struct assembly *a, const uint8_t *fp, uint32_t *restored_images,
                        int *dropped, struct assembly_event *ev);

/* Whether the intake has room for another result, and how many wait. */
int assembly_has_room(const struct assembly *a);
uint32_t assembly_waiting(const struct assembly *a);
/* Takes in a RESULT (its frame is kept until its pixels are in) for the tiles
 * of lease `tile`..+n: `accepted` (bit k) are now done with these pixels,
 * `duplicate` were done before and are compared. One with neither is not
 * taken (returns 0; the caller releases `in`). */
int assembly_take(struct assembly *a, struct link_in *in, uint32_t worker, uint32_t tile,
                  uint32_t n, uint32_t accepted, uint32_t duplicate);
/* Converts the oldest waiting result: 1 and *ev (ASSEMBLY_NONE if nothing
 * needs the caller) when there was one, 0 when none waits. */
int assembly_step(struct assembly *a, struct assembly_event *ev);

/* The writer's next result: 1 and *ev when there is one; with wait, blocks
 * until the writes handed over are all reported. */
int assembly_collect(struct assembly *a, int wait, struct assembly_event *ev);
/* A descriptor readable while the writer has results (for zmq_poll). */
int assembly_fd(const struct assembly *a);
/* Writes handed over and not yet collected. */
uint32_t assembly_writing(const struct assembly *a);

/* An image failed: its film and journal records go (the job table's side is
 * the caller's, jobs_fail_image). */
void assembly_fail_image(struct assembly *a, uint32_t image);
/* Whether an image is settled on this side: written, failed, or with the writer. */
int assembly_image_busy(const struct assembly *a, uint32_t image);

/* Each turn: the journal's records to the kernel, an fdatasync when due. */
void assembly_sync(struct assembly *a, double now_ms, struct assembly_event *ev);
/* At the job's end: a finished job's journal is removed, a stopped one's kept
 * (synced) for --resume. */
void assembly_finish(struct assembly *a, int finished);

#endif
