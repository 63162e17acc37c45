/* worker/worker.h: a render worker: the protocol's worker side.
 *
 * Owns: the session with one coordinator (HELLO, WELCOME, credit,
 * heartbeats, reconnecting when the coordinator is not there yet or goes
 * away), fetching the scenes that tiles name (MANIFEST, then only the blobs
 * its cache lacks), building them on a loader thread so the loop stays
 * responsive, rendering tiles on its pool, and sending RESULTs.
 *
 * The same code runs as `tessera worker` (a process of its own, over TCP)
 * and inside `tessera render` (a thread, over inproc://).
 *
 * Not here: the coordinator (coordinator/), the cache (cache.c), the render
 * threads (pool.c). */
#ifndef TESSERA_WORKER_WORKER_H
#define TESSERA_WORKER_WORKER_H

#include <stdatomic.h>

#include "base/diag.h"
#include "proto/security.h"

/* Tiles a worker asks for per render thread: enough that no thread waits for
 * the network round trip, few enough that a slow worker holds little work. */
#define WORKER_CREDIT_PER_THREAD 2
/* A worker aims at WORKER_QUEUE_MS of queued work per render thread: tiles
 * faster than WORKER_QUEUE_MS / WORKER_CREDIT_PER_THREAD earn more credit (up
 * to WORKER_MAX_CREDIT_PER_THREAD per thread), so the round trip is hidden
 * (see s_adapt_credit). On a machine whose cores all render, the round trip
 * over TCP waits for the scheduler at every thread it crosses (two ZeroMQ I/O
 * threads, the coordinator, the worker's own): 0.2 ms typically, 1 ms one
 * time in ten and up to 4 ms, measured; with 0.5 ms of queued work a farm's
 * render threads sat idle 24 ms of a 170-tile image, with 8 ms, 8 ms. With
 * 8 ms a one-thread worker had two 4.5 ms spans of a cheap scene, and went
 * idle 4-5 ms at a time when the coordinator, converting another worker's
 * pixels, answered late; 16 ms (three spans) halved that idle time. The
 * tile time is an average weighted WORKER_TILE_MS_WEIGHT to the newest tile,
 * so the credit follows an image's cheap first rows within a few tiles. */
#define WORKER_QUEUE_MS 16.0
#define WORKER_TILE_MS_WEIGHT 0.5
#define WORKER_MAX_CREDIT_PER_THREAD 8
/* Resend HELLO this often until WELCOME (ms): a HELLO sent before the
 * connection exists is not queued (ZMQ_IMMEDIATE), so this bounds the delay
 * from "coordinator up" to "worker at work". Duplicates are harmless: the
 * coordinator treats a repeated HELLO as a reconnect. */
#define WORKER_HELLO_MS 50
/* After the connection's handshake succeeds (the monitor says so), HELLO goes
 * out at once, retried this often (ms) for up to WORKER_HELLO_FAST_WINDOW_MS
 * while ZeroMQ has not yet attached the connection: a worker waiting for its
 * coordinator starts working within a millisecond of the handshake instead
 * of at the next WORKER_HELLO_MS tick. */
#define WORKER_HELLO_FAST_MS 1
#define WORKER_HELLO_FAST_WINDOW_MS 100
/* A connection that met itself (link_self_connected), or whose coordinator
 * went silent past its deadline, is dropped at once and made again this much
 * later (ms): soon, since the coordinator may be about to bind the port, but
 * not in a loop if the same local port comes back. */
#define WORKER_RECONNECT_MS 25
/* Times a scene's blobs may be found gone from the cache (a file removed or
 * damaged on disk: CACHE_REFETCH) and fetched again before the scene fails. */
#define WORKER_MAX_REFETCH 2
/* A worker that has had no connection to its coordinator for this long
 * (ms; since it started or its last connection ended) retries every
 * LINK_RECONNECT_PATIENT_MS (plus jitter) instead of every
 * LINK_RECONNECT_MAX_MS, and its loop wakes only every WORKER_PATIENT_POLL_MS:
 * it may wait for hours, and need not cost 0.7% of a core meanwhile. Once
 * connected it is quick again, for the next time its coordinator goes away
 * (a restart with --resume is found within 25 ms). worker_opts.patient_after_ms
 * overrides it (tessera worker --patience). */
#define WORKER_PATIENT_AFTER_MS 30000.0
#define WORKER_PATIENT_POLL_MS 100
/* Consecutive undecodable messages before the worker resets its session. */
#define WORKER_MAX_BAD 16
/* After a GOODBYE, wait this long before saying HELLO again (ms). */
#define WORKER_RETRY_MS 1000
/* Scenes the worker keeps records of (fetching, building, built); settled
 * ones are forgotten first. A tile for one more is refused (ERROR). */
#define WORKER_MAX_SCENE_RECORDS 256
/* A scene that arrives while this worker renders (the next scene's tiles
 * come while the last ones of the current scene render and its image is
 * encoded) is loaded (parse, BVH build, and the build's helper threads, which
 * inherit it) at this nice value: at the default priority the load took CPU
 * from them (in a farm every worker loads every scene). One that arrives
 * while nothing renders, the job's first, is loaded at the default priority
 * by a second loader thread: the render threads wait for it, and niced it
 * took ~3 ms instead of ~1 ms for a small scene while the other worker and
 * the coordinator ran (traced). */
#define WORKER_LOADER_NICE 10
/* Failed secure handshakes in a row after which the worker gives up: the
 * coordinator refuses its key, or --server-key is not the coordinator's. */
#define WORKER_MAX_HANDSHAKE_FAILURES 3
/* After a failed handshake, ZeroMQ normally tries again within
 * LINK_RECONNECT_MAX_MS; no new attempt for this long means it will not (ms). */
#define WORKER_HANDSHAKE_RETRY_MS 3000
/* A turn of the worker's loop takes at most ~100 ms; a gap longer than this
 * means the process was not running (SIGSTOP, a suspended machine), and the
 * coordinator's deadline is moved on by the gap (ms). */
#define WORKER_STALL_MS 500

struct worker_opts {
    const char *endpoint; /* e.g. tcp://host:5555 or inproc://name */
    int threads;          /* render threads, >= 1 */
    const char *name;     /* shown by the coordinator; NULL: host name and pid */
    const char *cache_dir; /* NULL: memory only */
    /* CURVE: this worker's key pair and the coordinator's public key, or
     * NULL for plain text */
    const struct security_keypair *key;
    const char *server_key;
    int once;             /* return after the coordinator's GOODBYE (in-process use) */
    /* before connecting, build a small built-in scene on both loader threads,
     * render a few tiles of it on every render thread and write spare pixel
     * buffers (worker_run): a standalone worker's first job then finds its
     * code, its threads' heaps and its buffers in memory, as every later job
     * does. Measured on simple_transform alone (33 ms in the farm): two fresh
     * workers were 4.5 ms slower than two that had rendered a job before. */
    int warm;
    int verbose;          /* one line per session event on stderr */
    double patient_after_ms; /* 0: WORKER_PATIENT_AFTER_MS */
    atomic_int *stop; /* set (by a signal handler, another thread) to stop; may be NULL */
};

/* Runs until *stop is set or, with `once`, the job is done. Uses its own
 * socket in zctx. Returns 0, or a DIAG code (*d set) when it cannot start. */
int worker_run(void *zctx, const struct worker_opts *o, struct diag *d);

#endif
