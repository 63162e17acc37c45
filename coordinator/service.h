/* coordinator/service.h: `tessera serve`, a farm that stays up.
 *
 * Owns: the service's jobs from many clients: taking a submission (its blobs
 * by content hash, only those the service lacks; the job recorded on disk
 * once every blob is there, so a submission is whole or absent), the queue
 * (strict priority, then submission order; the farm shares the workers
 * between the jobs in work: dispatch.c), each job's state (queued, running,
 * paused, done, failed, cancelled) and its control by its owner, answering
 * what clients ask (jobs, workers, a job's images, an image's bytes), who may
 * do what (worker keys take tiles, submitter keys submit and control), the
 * bounds on submissions, and coming back after a restart: every job in its
 * state and priority, its accepted tiles from its journal.
 *
 * DIR holds everything: DIR/blobs (store.c), DIR/jobs/ID/job (what was
 * submitted; written once, the job directory renamed into place whole),
 * DIR/jobs/ID/state (its state and priority, replaced by rename), and
 * DIR/jobs/ID/images (its output images and journal).
 *
 * Not here: workers and tiles (the farm: coordinator.c and its parts). */
#ifndef TESSERA_COORDINATOR_SERVICE_H
#define TESSERA_COORDINATOR_SERVICE_H

#include <stdatomic.h>
#include <stdint.h>

#include "base/diag.h"
#include "coordinator/coordinator.h"

/* Defaults of the bounds (service_opts). */
#define SERVICE_MAX_SUBMIT_BYTES ((uint64_t)4 << 30) /* the blobs of one job */
#define SERVICE_MAX_FILES 100000                     /* scenes and PLY files of one job */
#define SERVICE_MAX_QUEUED 1000                      /* unfinished jobs of one owner */
#define SERVICE_MAX_DISK ((uint64_t)64 << 30)        /* the store's bytes */
/* Jobs in work at once (each with its images' films and a writer thread);
 * a job of a higher priority than one in work starts anyway. */
#define SERVICE_MAX_ACTIVE 16
/* The largest tile side a service takes (its socket's message bound). */
#define SERVICE_MAX_TILE 256

/* A key allowed to submit: its name in listings, and whether it may control
 * every job (admin) or only its own. */
struct service_submitter {
    char key[48];
    char name[64];
    int admin;
};

struct service_opts {
    const char *data;
    const struct coord_opts *co; /* binds, liveness, keys (allow: workers and submitters) */
    /* with CURVE: the worker keys and the submitter keys; NULL: plain text,
     * every local client may do everything */
    const struct security_allow *workers;
    const struct service_submitter *submitters;
    int nsubmitters;
    uint64_t max_submit_bytes, max_disk;
    uint32_t max_files, max_queued;
    atomic_int *stop;
};

/* Runs until *stop. 0, or *d when it cannot start (the data folder, the
 * endpoints). */
int service_run(void *zctx, const struct service_opts *o, struct diag *d);

#endif
