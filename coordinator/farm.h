/* coordinator/farm.h: one job's run, as the coordinator's parts share it.
 *
 * Owns: the state of a running job that more than one part of the coordinator
 * reads or changes (the socket, the job table, the workers, the images, the
 * report, per-scene figures), and the few helpers they all use.
 *
 * Who does what with it:
 *   coordinator.c   sets it up, runs the loop, winds it up (coord_run)
 *   layout.c        the job's images from its scenes (bounds, names, --resume)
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

struct farm {
    const struct coord_opts *o;
    struct coord_report *rep;
    void *sock;
    struct assets *assets;
    struct jobs *jobs;
    struct registry *reg;
    struct assembly *images;
    /* per scene argument: its assets index (-1: not rendered), first tile out,
     * tile time (us, 0: none yet), images not yet settled */
    int *assets_of_arg;
    int *arg_of_assets; /* assets index -> scene argument (-1: none) */
    double *first_tile_ms, *tile_us;
    int *images_left;
    double job_first_tile_ms;
    int started; /* tiles go out (coord_opts.min_workers) */
    int halted;  /* an image could not be written: the job stops */
    uint32_t images_written;
    uint64_t session;
    uint64_t rays;
    double t0, last_status, last_progress;
    uint32_t *suspects; /* tiles some worker failed, not yet settled */
    size_t nsuspects, cap_suspects;
};

static inline double farm_now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

/* The process exit status the job is heading for: 2 (bad input) wins over 1. */
static inline void farm_fail(struct farm *F, int status)
{
    int cur = F->rep->status;
    F->rep->status = cur == 2 || status == 2 ? 2 : status;
}

/* One image of the job is settled (written, failed): its scene's render time
 * and the job's run to the last of them. */
static inline void farm_image_settled(struct farm *F, uint32_t image)
{
    int arg = F->arg_of_assets[jobs_image(F->jobs, image)->scene];
    double now = farm_now_ms();
    if (--F->images_left[arg] == 0)
        F->rep->scenes[arg].render_ms = now - F->first_tile_ms[arg];
    if (F->job_first_tile_ms > 0.0)
        F->rep->render_ms = now - F->job_first_tile_ms;
}

/* Says a diagnostic as one line. */
void farm_say(const struct diag *d);

#endif
