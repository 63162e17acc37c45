/* proto/client.h: a worker's connection to its coordinator, kept up.
 *
 * Owns: the DEALER socket and everything about keeping it connected: ZeroMQ's
 * reconnects, quick at first and patient after a while alone (a worker may
 * wait hours for its coordinator, and need not cost it CPU or flood its host),
 * a connection that meets itself (dropped), a coordinator gone silent (a fresh
 * connection, as the old one may be dead without TCP knowing), the secure
 * handshake watched through ZeroMQ's monitor (a refused key or a wrong server
 * key is the coordinator's final answer: CLIENT_REFUSED), and sending in
 * order with back-pressure: a message the socket cannot take now waits in the
 * outbox and goes first when it can (never dropped).
 *
 * Used by one thread (ZeroMQ's rule): the worker's loop.
 *
 * Not here: what the messages mean (worker/), the coordinator's socket (link.c). */
#ifndef TESSERA_PROTO_CLIENT_H
#define TESSERA_PROTO_CLIENT_H

#include <stdint.h>

#include "base/diag.h"
#include "proto/link.h"
#include "proto/security.h"

/* Alone this long (no connection since the start or the last one ended), a
 * client retries every LINK_RECONNECT_PATIENT_MS (plus jitter) instead of every
 * LINK_RECONNECT_MAX_MS, and client_wait wakes only every CLIENT_PATIENT_POLL_MS
 * (ms; client_opts.patient_after_ms overrides it). Once connected it is quick
 * again, for the next time its coordinator goes away. */
#define CLIENT_PATIENT_AFTER_MS 30000.0
#define CLIENT_PATIENT_POLL_MS 100
/* A connection that met itself, or whose coordinator went silent, is dropped
 * at once and made again this much later (ms): soon, since the coordinator may
 * be about to bind the port, but not in a loop if the same local port comes
 * back. */
#define CLIENT_RECONNECT_MS 25
/* Failed secure handshakes in a row after which the client gives up: the
 * coordinator refuses its key, or the server key is not the coordinator's. */
#define CLIENT_MAX_HANDSHAKE_FAILURES 3
/* After a failed handshake ZeroMQ normally tries again within
 * LINK_RECONNECT_MAX_MS; no new attempt for this long means it will not (ms). */
#define CLIENT_HANDSHAKE_RETRY_MS 3000

struct client_opts {
    const char *endpoint; /* tcp://host:port, ipc://..., inproc://... */
    const char *name;     /* for log lines */
    /* CURVE: this worker's key pair and the coordinator's public key, or NULL */
    const struct security_keypair *key;
    const char *server_key;
    double patient_after_ms; /* 0: CLIENT_PATIENT_AFTER_MS */
};

struct client;

/* Connects (ZeroMQ keeps trying in the background); NULL and *d when it cannot. */
struct client *client_new(void *zctx, const struct client_opts *o, struct diag *d);
void client_destroy(struct client **c);
/* The same, but what was sent last (a GOODBYE) gets up to linger_ms to leave. */
void client_destroy_flush(struct client **c, int linger_ms);

/* Waits up to timeout_ms for a message, for the outbox to drain, or for one of
 * `fds` to be readable, supervising the connection meanwhile (and then sending
 * what the outbox holds, as far as the socket takes it). Returns a mask:
 * CLIENT_IN when messages wait, and bit 1 << (1 + k) when fds[k] is readable. */
#define CLIENT_IN 1u
unsigned client_wait(struct client *c, const int *fds, int nfds, long timeout_ms);

/* Events of the last client_wait. */
enum client_event {
    CLIENT_QUIET,   /* nothing to say */
    CLIENT_UP,      /* a connection's handshake just succeeded: say HELLO now */
    CLIENT_REFUSED, /* the coordinator will not let this client in (*d says why) */
};
int client_event(struct client *c, struct diag *d);

/* One message in: as link_recv (1, 0 none waiting, DIAG_EINPUT, DIAG_EIO). */
int client_recv(struct client *c, struct link_in *in, struct diag *d);

/* Sends in order: what the socket cannot take now waits in the outbox (0). An
 * error only for a socket that is broken. */
int client_send(struct client *c, const struct msg *m);
int client_send_frame(struct client *c, struct link_frame *f);
/* Sends now or not at all (LINK_BUSY): for messages that are sent again on a
 * timer anyway (HELLO, HEARTBEAT). Not while the outbox holds anything. */
int client_try_send(struct client *c, const struct msg *m);
/* Messages waiting in the outbox; client_drop_outbox forgets them (a session
 * ended: they were its). */
uint32_t client_outbox(const struct client *c);
void client_drop_outbox(struct client *c);

/* Whether a connection is up: its handshake succeeded (the monitor said so)
 * and it is not one that met itself. Always 1 for inproc://. What is sent
 * while none is up goes nowhere (ZMQ_IMMEDIATE), or to a connection that met
 * itself: a HELLO waits for one. */
int client_up(const struct client *c);

/* The coordinator went silent: the connection is dropped and made again. */
void client_reconnect(struct client *c);
/* Connections that met themselves so far. */
uint64_t client_self_met(const struct client *c);

#endif
