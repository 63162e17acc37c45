/* coordinator/coordinator.h: the protocol's coordinator side.
 *
 * Owns: one job's run: loading its scenes (assets.c), laying out its images
 * (jobs.c), the conversation with every worker (HELLO, credit, TILE, RESULT,
 * ERROR, FETCH, heartbeats), who gets which tiles (leases sized by time,
 * deadlines, backups of overdue leases), what a worker's misbehaviour costs it
 * (faults, the blocklist: registry.c), and the loop that runs it all until
 * every image is written (assembly.c) or the job is stopped; progress for a
 * person (a callback) and a JSON status file.
 *
 * The same code runs as `tessera coordinator` (over TCP), inside `tessera
 * render` (with its workers on inproc://), and, with many jobs at once, as
 * `tessera serve` (service.h).
 *
 * Not here: the job table (jobs.c), workers' sessions (registry.c), images
 * and the journal (assembly.c), scene files (assets.c), drawing progress
 * (cmd/). */
#ifndef TESSERA_COORDINATOR_COORDINATOR_H
#define TESSERA_COORDINATOR_COORDINATOR_H

#include <stdatomic.h>
#include <stdint.h>

#include "base/diag.h"
#include "coordinator/jobs.h"
#include "coordinator/registry.h"
#include "proto/security.h"

/* Liveness defaults: a side that sent nothing for HEARTBEAT_MS sends a
 * HEARTBEAT; a worker silent for TIMEOUT_MS loses its tiles. */
#define COORD_HEARTBEAT_MS 1000
#define COORD_TIMEOUT_MS 10000
/* A silent worker's session is kept this long (a frozen worker that wakes
 * up carries on), then forgotten (ms); sooner when the table needs the room. */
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
#define COORD_MAX_SESSIONS REGISTRY_MAX_SESSIONS
/* Leases are sized by time. Over TCP every lease costs the two ends CPU of
 * its own (a TILE and a RESULT through ZeroMQ, however many tiles it
 * covers), so while tiles are cheap one lease covers several tiles side by
 * side in a row (jobs.h, "span"): about COORD_SPAN_MS of work, at most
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
#define COORD_TAIL_PER_THREAD 2
/* The threads a worker is planned for: what it said, but no more than
 * COORD_START_THREADS plus the tiles it has answered in its session, so that
 * a peer that claims thousands of threads and renders nothing holds the tiles
 * of a few (2 x 8), and an honest large worker reaches its size within a few
 * round trips. */
#define COORD_START_THREADS 8
/* A lease is overdue, and its tiles are issued again (the lease stays valid:
 * the first result wins), once it has been out for --timeout-ms plus
 * COORD_LEASE_FACTOR times the time its worker should take for it (its queue
 * ahead of it and the lease, at the scene's tile time, over its threads), plus
 * COORD_LOAD_FACTOR times the scene's parse and build time while the worker has
 * not reported the scene loaded. Generous: a backup costs work, never pixels. */
#define COORD_LEASE_FACTOR 8.0
#define COORD_LOAD_FACTOR 4.0
/* The largest message the coordinator reads (ZMQ_MAXMSGSIZE): a RESULT of
 * one lease, of the job's tile size or a span. With the ROUTER's
 * per-connection high-water mark (LINK_ROUTER_RCVHWM messages) this bounds what
 * one connection can make the coordinator hold. */
#define COORD_TILE_PIXELS(tile) ((size_t)(tile) * (size_t)(tile))
#define COORD_MAX_IN_MESSAGE(tile)                                                            \
    ((size_t)12 * (COORD_TILE_PIXELS(tile) > COORD_SPAN_MAX_PIXELS ? COORD_TILE_PIXELS(tile)  \
                                                                   : COORD_SPAN_MAX_PIXELS) + \
     65536)
/* What one job may be: at most this many pixels in all (about 530,000 frames
 * of 1920 x 1080), and JOBS_MAX_IMAGES images and JOBS_MAX_TILES tiles; a
 * larger job is refused at its start (exit 2), not laid out. */
#define COORD_MAX_JOB_PIXELS ((uint64_t)1 << 40)
/* How long the GOODBYEs of a finished job get to leave before the socket
 * closes (ms; link_close_flush). A message to a vanished worker is refused at
 * once (ZMQ_ROUTER_MANDATORY), so only a live but stalled one can make an exit
 * wait this long. A worker that still misses one keeps its session until the
 * next coordinator says it does not know it. */
#define COORD_GOODBYE_LINGER_MS 200
/* Names in the output folder that begin with this are the coordinator's own
 * (the journal is JOURNAL_NAME): no image may be called so. */
#define COORD_OWN_PREFIX ".tessera-"
/* How often the status file is rewritten (ms). */
#define COORD_STATUS_MS 1000
/* How often the progress callback is called at most (ms). */
#define COORD_PROGRESS_MS 100

/* What a person is shown while a job runs (coord_opts.on_progress). */
struct coord_progress {
    double elapsed_s;
    uint64_t tiles_done, tiles_total, tiles_restored;
    uint32_t images_done, images_total;
    uint32_t workers;
    double rays_per_s;
    double eta_s; /* -1 while there is no rate yet */
    int final;    /* the last call, at the job's end */
};

struct coord_opts {
    const char *const *binds; /* endpoints to bind (at least one) */
    int nbinds;
    const char *outdir;
    int tile;                /* tile side, pixels */
    int rounding;            /* enum film_rounding */
    unsigned tile_flags;     /* PROTO_TILE_* for every tile */
    const char *status_path; /* JSON status file, or NULL */
    /* called at most every COORD_PROGRESS_MS, and once at the end; may be NULL */
    void (*on_progress)(void *ctx, const struct coord_progress *p);
    void *progress_ctx;
    uint32_t heartbeat_ms, timeout_ms;
    /* no tile goes out until this many workers have joined (0 or 1: the
     * first one starts the job); once started, the job goes on with any */
    uint32_t min_workers;
    int resume; /* skip complete outputs; take back the journal's tiles */
    /* CURVE on every endpoint but inproc://: the coordinator's key pair and
     * the workers allowed in; NULL for plain text */
    const struct security_keypair *server_key;
    const struct security_allow *allow;
    atomic_int *stop; /* set (by a signal handler, a thread) to abandon the job; may be NULL */
};

/* Per scene figures, for --stats. */
struct coord_scene_report {
    const char *file;
    int ok;           /* every image written */
    int images;       /* images written */
    double parse_ms;  /* on the coordinator */
    double build_ms;  /* on the first worker that reported it */
    double render_ms; /* first tile out to its last image written */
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
    int skipped;      /* images resume found complete */
    double render_ms; /* the job's first tile out to its last image written or failed */
    /* what happened to the tiles and the workers (docs/RELIABILITY.md) */
    uint64_t tiles_total;     /* of the images this run had to make */
    uint64_t tiles_restored;  /* taken from the journal (--resume) */
    uint64_t tiles_rendered;  /* tiles of the results accepted */
    uint64_t leases;          /* TILE messages sent: fewer than tiles while spans go out */
    uint64_t tiles_requeued;  /* tiles taken back (worker gone, error, bad result) */
    uint64_t leases_overdue;  /* leases past their deadline, their tiles issued again */
    uint64_t results_dropped; /* late or duplicate results */
    uint64_t duplicates_differing;
    uint64_t tile_errors; /* ERROR reports on tiles */
    uint64_t worker_faults, violations;
    uint32_t sessions;         /* worker sessions welcomed */
    uint32_t sessions_evicted; /* unproven or silent sessions ended to make room */
    uint64_t scene_loads;      /* LOADED reports: a worker built (or found) a scene */
    uint32_t workers_blocklisted;
    uint32_t images_failed;
    unsigned long auth_refused; /* connections the allow-list refused */
    /* connection errors held back from libzmq's engine while it was not
     * reading (proto/ioguard.h): each one a connection that, unguarded,
     * could have aborted the process */
    uint64_t io_errors_held;
    int stale_removed; /* temporaries of killed runs removed (--resume) */
};

void coord_report_release(struct coord_report *rep);

/* Runs the job over `nscenes` scene files. Returns once every image is
 * written or failed (or *stop is set). Errors of single scenes are reported
 * on stderr and reflected in rep->status; the return value is 0 unless the
 * job could not start at all (bad endpoint, unwritable output folder: *d). */
int coord_run(void *zctx, const struct coord_opts *o, char *const *scenes, int nscenes,
              struct coord_report *rep, struct diag *d);

#endif
