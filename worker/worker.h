/* worker/worker.h: a render worker: the protocol's worker side.
 *
 * Owns: the session with one coordinator (HELLO, WELCOME, credit, heartbeats,
 * a new session when the coordinator goes silent, says GOODBYE or no longer
 * knows it), tiles to the render pool and RESULTs back, encoded on the render
 * thread and sent in order (a RESULT the socket cannot take waits: never
 * dropped).
 *
 * The same code runs as `tessera worker` (a process of its own, over TCP)
 * and inside `tessera render` (a thread, over inproc://).
 *
 * Not here: keeping the connection up (proto/client.c), fetching and building
 * scenes (fetch.c), the cache (cache.c), the render threads (pool.c). */
#ifndef TESSERA_WORKER_WORKER_H
#define TESSERA_WORKER_WORKER_H

#include <stdatomic.h>

#include "base/diag.h"
#include "proto/security.h"

/* Credit a worker grants per render thread after WELCOME: enough that no
 * thread waits for the network round trip, few enough that a slow worker holds
 * little work. */
#define WORKER_CREDIT_PER_THREAD 2
/* A worker aims at WORKER_QUEUE_MS of queued work per render thread: while its
 * tiles take less than WORKER_QUEUE_MS / WORKER_CREDIT_PER_THREAD it grants
 * more credit, up to WORKER_MAX_CREDIT_PER_THREAD per thread, so that the
 * round trip (0.2-4 ms over TCP on a machine whose cores all render) is
 * hidden. The tile time is an average weighted WORKER_TILE_MS_WEIGHT to the
 * newest tile, so credit follows an image's cheap first rows within a few
 * tiles. 16 ms: about three of the coordinator's spans (COORD_SPAN_MS). */
#define WORKER_QUEUE_MS 16.0
#define WORKER_TILE_MS_WEIGHT 0.5
#define WORKER_MAX_CREDIT_PER_THREAD 8
/* Resend HELLO this often until WELCOME (ms): a HELLO sent before the
 * connection exists is not queued (ZMQ_IMMEDIATE), so this bounds the delay
 * from "coordinator up" to "worker at work". Duplicates are harmless: the
 * coordinator answers a repeated HELLO with the same WELCOME. */
#define WORKER_HELLO_MS 50
/* After the connection's handshake succeeds, HELLO goes out at once, retried
 * this often (ms) for up to WORKER_HELLO_FAST_WINDOW_MS while ZeroMQ has not
 * yet attached the connection: a waiting worker starts within a millisecond of
 * the handshake instead of at the next WORKER_HELLO_MS tick. */
#define WORKER_HELLO_FAST_MS 1
#define WORKER_HELLO_FAST_WINDOW_MS 100
/* Consecutive undecodable messages before the worker resets its session. */
#define WORKER_MAX_BAD 16
/* After a GOODBYE, wait this long before saying HELLO again (ms). */
#define WORKER_RETRY_MS 1000
/* How long a stopping worker's GOODBYE gets to leave before its socket closes
 * (ms): a coordinator that is not reading for longer hears of it by silence. */
#define WORKER_GOODBYE_LINGER_MS 200
/* A turn of the worker's loop takes at most ~100 ms; a gap longer than this
 * means the process was not running (SIGSTOP, a suspended machine), and the
 * coordinator's deadline is moved on by the gap (ms). */
#define WORKER_STALL_MS 500

struct worker_opts {
    const char *endpoint;  /* e.g. tcp://host:5555 or inproc://name */
    int threads;           /* render threads, >= 1 */
    const char *name;      /* shown by the coordinator; NULL: host name and pid */
    const char *cache_dir; /* NULL: memory only */
    /* CURVE: this worker's key pair and the coordinator's public key, or
     * NULL for plain text */
    const struct security_keypair *key;
    const char *server_key;
    int once; /* return after the coordinator's GOODBYE (in-process use) */
    /* before connecting, build a small built-in scene on both loader threads,
     * render a few tiles of it on every render thread and write spare pixel
     * buffers: a standalone worker's first job then finds its code, its
     * threads' heaps and its buffers in memory, as every later job does */
    int warm;
    double patient_after_ms; /* 0: CLIENT_PATIENT_AFTER_MS (proto/client.h) */
    atomic_int *stop;        /* set (by a signal handler, another thread) to stop; may be NULL */
};

/* Runs until *stop is set or, with `once`, the job is done. Uses its own
 * socket in zctx. Returns 0, or a DIAG code (*d set) when it cannot start or
 * the coordinator will not let it in. */
int worker_run(void *zctx, const struct worker_opts *o, struct diag *d);

#endif
