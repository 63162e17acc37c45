/* coordinator/coordinator.h: the protocol's coordinator side.
 *
 * Owns: one job: every camera image of every scene given, cut into tiles,
 * handed out in order to the workers that ask (credit windows: a worker with
 * more threads, or a faster one, gets more), the pixels taken back exactly
 * once per tile, each image written as its last tile arrives, worker liveness
 * (heartbeats, timeouts: a vanished worker's tiles go back to the queue),
 * progress on a terminal and a JSON status file.
 *
 * The same code runs as `tessera coordinator` (over TCP) and inside
 * `tessera render` (with its workers on inproc://).
 *
 * Not here: the job table (jobs.c), scene files (assets.c), workers. */
#ifndef TESSERA_COORDINATOR_COORDINATOR_H
#define TESSERA_COORDINATOR_COORDINATOR_H

#include <stdatomic.h>
#include <stdint.h>

#include "coordinator/jobs.h"
#include "base/diag.h"
#include "proto/security.h"

/* Liveness defaults: a side that sent nothing for HEARTBEAT_MS sends a
 * HEARTBEAT; a worker silent for TIMEOUT_MS loses its tiles. */
#define COORD_HEARTBEAT_MS 1000
#define COORD_TIMEOUT_MS 10000
/* A silent worker's session is kept this long (a frozen worker that wakes
 * up carries on), then forgotten (ms). */
#define COORD_FORGET_MS 600000
/* A turn of the coordinator's loop takes ~100 ms at most; a longer gap means
 * it was not running (SIGSTOP, a suspended machine), and every worker's
 * deadline is moved on by the gap (ms). */
#define COORD_STALL_MS 1000
/* Distinct workers a tile may fail on (an ERROR for it) before its image
 * fails; the rest of the job continues. A tile that every connected worker
 * has failed fails its image at once. */
#define COORD_MAX_TILE_FAILURES JOBS_MAX_FAILED_WORKERS
/* Proven faults after which a worker is blocklisted for the job: protocol
 * violations (a malformed message, a result for a tile it was not given or
 * for the wrong rectangle), a duplicate result whose pixels differ from the
 * accepted ones, a failed tile that another worker then rendered. A worker
 * is known by its CURVE key, or without CURVE by its name. */
#define COORD_MAX_WORKER_FAULTS 3
/* Worker sessions remembered per job; beyond it the slots of departed
 * workers are reused (bounds memory under a flood of connections). */
#define COORD_MAX_SESSIONS 4096
#define COORD_MAX_BLOCKED 1024
#define COORD_IDENT_MAX 160
/* Leases are sized by time. Over TCP every lease costs the two ends about
 * 0.1 ms of CPU (two ZeroMQ I/O threads and a handful of wake-ups, measured),
 * so while tiles are cheap one lease covers several tiles side by side in a
 * row (jobs.h, "span"): about COORD_SPAN_MS of work, at most
 * COORD_SPAN_MAX_TILES tiles and COORD_SPAN_MAX_PIXELS pixels (16 of the
 * default 64 x 64 tiles), the rest of a row in even spans. A lease is also at
 * most 1 / COORD_SPAN_SHARE of a render thread's fair share of its image's
 * never-issued tiles (guided self-scheduling), so leases shrink as an image
 * runs out and it ends on single tiles. A worker holds three leases per thread,
 * or COORD_QUEUE_MS of tiles per thread when leases are smaller (enough to
 * cover the round trip), but no more than 1 / COORD_SPAN_SHARE of its threads'
 * share of the image's unfinished tiles, so that no worker hoards an image's
 * end; its credit bounds it too. The tile time is an average per scene of the
 * RESULTs' render_us per tile, weighted COORD_SPAN_WEIGHT to the newest; until
 * a scene has one, its tiles go out one by one, COORD_TAIL_PER_THREAD per
 * thread. */
#define COORD_SPAN_MS 8.0
#define COORD_SPAN_MAX_TILES 16
#define COORD_SPAN_MAX_PIXELS 65536
#define COORD_SPAN_SHARE 2.0
#define COORD_QUEUE_MS 16.0
#define COORD_SPAN_WEIGHT 0.25
/* The largest message the coordinator reads (ZMQ_MAXMSGSIZE): a RESULT of
 * one lease, of the job's tile size or a span. With the ROUTER's
 * per-connection high-water mark (LINK_ROUTER_RCVHWM messages) this bounds what
 * one connection can make the coordinator hold. */
#define COORD_TILE_PIXELS(tile) ((size_t)(tile) * (size_t)(tile))
#define COORD_MAX_IN_MESSAGE(tile)                                                               \
    ((size_t)12 * (COORD_TILE_PIXELS(tile) > COORD_SPAN_MAX_PIXELS ? COORD_TILE_PIXELS(tile)     \
                                                                   : COORD_SPAN_MAX_PIXELS) +   \
     65536)
/* Results taken in whose pixels are not yet in their images, at most. A turn
 * of the coordinator's loop takes in every waiting message (settling each
 * lease and handing its worker the next tiles) before it converts the pixels
 * of one result, so that no worker waits for the pixels of another; while
 * this many wait, it takes in no more. With COORD_MAX_IN_MESSAGE it bounds
 * the memory they hold. */
#define COORD_INTAKE_MAX 32
/* The fewest tiles a worker may hold per render thread (see COORD_SPAN_MS):
 * at an image's end, and before its scene's tile time is known. */
#define COORD_TAIL_PER_THREAD 2
/* How long the GOODBYEs of a finished job get to leave before the socket
 * closes (ms; link_close_flush), so that closing does not throw away what is
 * still queued. A message to a vanished worker is refused at once
 * (ZMQ_ROUTER_MANDATORY), so only a live but stalled one can make an exit
 * wait this long. Not enough on its own: when a worker's last message is
 * still unread, the kernel answers the close with a reset, and the worker can
 * lose a GOODBYE it has not read yet (it then keeps its dead session until
 * the next coordinator says "does not know this worker"); closing cleanly
 * would need the coordinator to read its connections empty first. */
#define COORD_GOODBYE_LINGER_MS 200
/* Names in the output folder that begin with this are the coordinator's own
 * (the journal is JOURNAL_NAME): no image may be called so. */
#define COORD_OWN_PREFIX ".tessera-"
/* How often the status file is rewritten (ms). */
#define COORD_STATUS_MS 1000

struct coord_opts {
    const char *const *binds; /* endpoints to bind (at least one) */
    int nbinds;
    const char *outdir;
    int tile;            /* tile side, pixels */
    int rounding;        /* enum film_rounding */
    unsigned tile_flags; /* PROTO_TILE_* for every tile */
    const char *status_path; /* JSON status file, or NULL */
    int progress;        /* draw the progress bar (on a terminal) */
    int verbose;         /* log worker events on stderr */
    uint32_t heartbeat_ms, timeout_ms;
    /* no tile goes out until this many workers have joined (0 or 1: the
     * first one starts the job); once started, the job goes on with any */
    uint32_t min_workers;
    int resume;          /* skip complete outputs; take back the journal's tiles */
    /* CURVE on every endpoint but inproc://: the coordinator's key pair and
     * the workers allowed in; NULL for plain text */
    const struct security_keypair *server_key;
    const struct security_allow *allow;
    atomic_int *stop; /* set (by a signal handler, a thread) to abandon the job; may be NULL */
};

/* Per scene figures, for --stats. */
struct coord_scene_report {
    const char *file;
    int ok;             /* every image written */
    int images;         /* images written */
    double parse_ms;    /* on the coordinator */
    double build_ms;    /* on the first worker that reported it */
    double render_ms;   /* first tile out to its last image written */
    uint64_t triangles;
    uint64_t rays;
};

struct coord_report {
    struct coord_scene_report *scenes; /* nscenes entries, owned by the caller */
    int nscenes;
    int status; /* process exit status: 0, 2 (bad input), 1 (other failures) */
    /* every output image of the job in order (rendered now or skipped by
     * resume), for assembling a video; freed by coord_report_release */
    char **images;
    int nimages;
    int skipped; /* images resume found complete */
    double render_ms; /* the job's first tile out to its last image written or failed */
    /* what happened to the tiles and the workers (docs/RELIABILITY.md) */
    uint64_t tiles_total;      /* of the images this run had to make */
    uint64_t tiles_restored;   /* taken from the journal (--resume) */
    uint64_t tiles_rendered;   /* tiles of the results accepted */
    uint64_t leases;           /* TILE messages sent: fewer than tiles while spans go out */
    uint64_t tiles_requeued;   /* tiles taken back (worker gone, error, bad result) */
    uint64_t results_dropped;  /* late or duplicate results */
    uint64_t duplicates_differing;
    uint64_t tile_errors;      /* ERROR reports on tiles */
    uint64_t worker_faults, violations;
    uint32_t sessions;         /* worker sessions welcomed */
    uint64_t scene_loads;      /* LOADED reports: a worker built (or found) a scene */
    uint32_t workers_blocklisted;
    uint32_t images_failed;
    unsigned long auth_refused; /* connections the allow-list refused */
    /* connection errors held back from libzmq's engine while it was not
     * reading (proto/ioguard.h): each one a connection that, unguarded,
     * could have aborted the process */
    uint64_t io_errors_held;
    int stale_removed;          /* temporaries of killed runs removed (--resume) */
};

void coord_report_release(struct coord_report *rep);

/* Runs the job over `nscenes` scene files. Returns once every image is
 * written or failed (or *stop is set). Errors of single scenes are reported
 * on stderr and reflected in rep->status; the return value is 0 unless the
 * job could not start at all (bad endpoint, unwritable output folder: *d). */
int coord_run(void *zctx, const struct coord_opts *o, char *const *scenes, int nscenes,
              struct coord_report *rep, struct diag *d);

#endif
