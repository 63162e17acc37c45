/* coordinator/farm.h: a farm's run, as the coordinator's parts share it.
 *
 * Owns: the state that more than one part of the coordinator reads or changes:
 * the farm's (the socket, the workers, the scenes and blobs by content, the
 * jobs in work) and each job's (struct farm_job: its job table, its images,
 * its report, per-scene figures, its place in the schedule), and the few
 * helpers they all use. A one-job run (coord_run) is a farm of one job; a
 * service (service.c) adds and removes jobs as they come and go.
 *
 * Who does what with it:
 *   coordinator.c   sets it up, runs the turns, adds and removes jobs (coord_run)
 *   service.c       the jobs of a service, from its clients
 *   layout.c        a job's images from its scenes (bounds, names, --resume)
 *   conversation.c  what each message from a worker does; faults, blocklist
 *   dispatch.c      who gets which tiles, and the timers (silence, deadlines)
 *   status.c        progress for a person, the status file
 *
 * Internal to coordinator/: nothing outside includes it. */
#ifndef TESSERA_COORDINATOR_FARM_H
#define TESSERA_COORDINATOR_FARM_H

#include <stdint.h>
#include <time.h>

#include "coordinator/assembly.h"
#include "coordinator/assets.h"
#include "coordinator/coordinator.h"
#include "coordinator/jobs.h"
#include "coordinator/registry.h"

/* What one job of a farm is rendered with. */
struct farm_job_opts {
    const char *outdir;
    int tile;            /* tile side, pixels */
    int rounding;        /* enum film_rounding */
    unsigned tile_flags; /* PROTO_TILE_* for every tile */
    int resume;          /* skip complete outputs; take back the journal's tiles */
    const char *status_path;
    void (*on_progress)(void *ctx, const struct coord_progress *p);
    void *progress_ctx;
};

/* Where a job stands in the farm's schedule. */
enum farm_job_state { FARM_JOB_RUNNING, FARM_JOB_PAUSED, FARM_JOB_FINISHED };

/* One job of the farm: its tiles, its images, its report. Its leases carry
 * its slot in their top FARM_SLOT_SHIFT.. bits (a result names its job). */
struct farm_job {
    uint64_t id;   /* the service's job id; 0 in a one-job run */
    uint16_t slot; /* in every lease of this job: lease >> FARM_SLOT_SHIFT */
    struct farm_job_opts jo;
    struct coord_report *rep;
    struct jobs *jobs;
    struct assembly *images;
    int nscenes;
    /* per scene argument: its assets index (-1: not rendered), first tile out,
     * tile time (us, 0: none yet), images not yet settled */
    int *assets_of_arg;
    /* assets index - assets_base -> scene argument (-1: none): the job's
     * scenes were added to the farm's assets together, from assets_base on */
    int *arg_of_assets;
    int assets_base, nassets;
    double *first_tile_ms, *tile_us;
    int *images_left;
    double job_first_tile_ms;
    int halted; /* an image could not be written: the job stops */
    int state;  /* enum farm_job_state */
    int priority;
    uint32_t images_written;
    uint64_t rays;
    /* its fair share: the cost of the tiles it was issued (tiles at its
     * measured tile time, ms), on the farm's virtual clock */
    double served;
    double spent_us; /* render time of its accepted tiles, as their results say */
    uint64_t spent_tiles;
    double t0, last_status, last_progress;
    uint32_t *suspects; /* tiles some worker failed, not yet settled */
    size_t nsuspects, cap_suspects;
};

/* A lease on the wire: the job's slot above its job table's lease (whose
 * epoch stays below JOBS_MAX_EPOCH). */
#define FARM_SLOT_SHIFT 48
#define FARM_LOCAL_MASK (((uint64_t)1 << FARM_SLOT_SHIFT) - 1)

struct link_in;

struct farm {
    const struct coord_opts *o;
    /* the farm's own figures (sessions, faults); in a one-job run the job's report */
    struct coord_report *rep;
    void *sock;
    struct assets *assets; /* every job's scenes and blobs, by content */
    struct registry *reg;
    struct farm_job **jobs; /* in work: running, paused, or winding up */
    uint32_t njobs, cap_jobs;
    int started; /* tiles go out (coord_opts.min_workers) */
    int service; /* a service: a worker's blocklist is per job, jobs come and go */
    struct security_zap *zap;
    uint64_t session;
    double tile_us; /* the last tile time measured, for a job's share before its own */
    double t0, last_turn;
    /* a service's handlers: a client's message (1: it took the frame), and a
     * job that ended (finished, stopped by a full disk); NULL in a one-job run */
    int (*on_client)(void *ctx, struct link_in *in);
    void (*on_job_end)(void *ctx, struct farm_job *J);
    /* whether a CURVE key may take tiles (NULL: every key let in may) */
    int (*may_work)(void *ctx, const char *key);
    void *ctx;
};

/* The scene argument of a job's scene (its assets index), or -1. */
static inline int farm_arg_of(const struct farm_job *J, uint32_t si)
{
    int k = (int)si - J->assets_base;
    return k >= 0 && k < J->nassets ? J->arg_of_assets[k] : -1;
}

/* The identity a worker's faults in job J are counted under: its own in a
 * one-job run, "jobN/" and its own in a service (a job's blocklist). */
void farm_job_ident(const struct farm *F, const struct farm_job *J, const char *ident,
                    char out[REGISTRY_IDENT_MAX]);

/* The job a lease belongs to, or NULL (a job no longer in work: a late result). */
struct farm_job *farm_job_of_lease(const struct farm *F, uint64_t lease);
static inline uint64_t farm_wire_lease(const struct farm_job *J, uint64_t local)
{
    return (uint64_t)J->slot << FARM_SLOT_SHIFT | local;
}
static inline uint64_t farm_local_lease(uint64_t wire) { return wire & FARM_LOCAL_MASK; }

static inline double farm_now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

/* The process exit status the job is heading for: 2 (bad input) wins over 1. */
static inline void farm_fail(struct farm_job *J, int status)
{
    int cur = J->rep->status;
    J->rep->status = cur == 2 || status == 2 ? 2 : status;
}

/* One image of the job is settled (written, failed): its scene's render time
 * and the job's run to the last of them. */
static inline void farm_image_settled(struct farm_job *J, uint32_t image)
{
    int arg = farm_arg_of(J, jobs_image(J->jobs, image)->scene);
    double now = farm_now_ms();
    if (--J->images_left[arg] == 0)
        J->rep->scenes[arg].render_ms = now - J->first_tile_ms[arg];
    if (J->job_first_tile_ms > 0.0)
        J->rep->render_ms = now - J->job_first_tile_ms;
}

/* Says a diagnostic as one line. */
void farm_say(const struct diag *d);
/* ---- a farm's life (coordinator.c): the one-job run and the service share it ---- */

/* Loads scene argument i of a job into the farm's assets: its index, or a
 * negative DIAG code and *d. */
typedef int (*farm_load_fn)(void *ctx, int i, struct assets *a, struct diag *d);

/* Binds the socket (its largest message max_in), with CURVE when o says so,
 * and makes the worker table. 0, or *d. */
int farm_open(struct farm *F, void *zctx, const struct coord_opts *o, size_t max_in,
              struct diag *d);
/* GOODBYE to every worker (`why`), then closes everything. */
void farm_close(struct farm *F, const char *why);
/* Lays out a job (J: id, jo, rep with rep->scenes of nscenes entries,
 * priority set by the caller) from its scenes, takes back its journal when
 * jo.resume, and puts it in work. Returns 0, or *d when it cannot start at all
 * (its output folder unwritable); single scenes that fail are said and
 * reflected in J->rep->status. */
int farm_job_add(struct farm *F, struct farm_job *J, char *const *names, int nscenes,
                 farm_load_fn load, void *ctx, struct diag *d);
/* One turn: waits up to timeout_ms for a message, takes every message in,
 * hands out tiles, converts a result, collects written images, runs the
 * timers. A service's jobs that end are handed to on_job_end and leave the farm. */
void farm_turn(struct farm *F, int timeout_ms);
/* Whether a job has nothing more to do (every image written or failed, or halted). */
int farm_job_done(const struct farm_job *J);
/* Takes a job out of work: the results taken in go into its images, the
 * complete ones are written; its journal is removed when it finished, kept
 * otherwise (stopped: a restart resumes it); its leases are void (their late
 * results are dropped). J stays the caller's (farm_job_free). */
void farm_job_remove(struct farm *F, struct farm_job *J);
void farm_job_free(struct farm_job *J);
/* A job paused, resumed, or moved to another priority. A job that comes back
 * to running, or to a new priority, shares from now on: it is not owed the
 * tiles it did not get meanwhile. */
void farm_job_set(struct farm *F, struct farm_job *J, int state, int priority);

#endif
