/* cmd/remote.h: a client command's conversation with a service (tessera serve).
 *
 * Owns: the connection (proto/client.h's DEALER, with CURVE when keys are
 * given), the request numbers (a counter from 1: every request carries the
 * next one, and a reply counts only with the number of the request waited
 * for, so a late answer to an earlier request is dropped), waiting for the
 * reply, sending an idempotent request again when none came, on a new
 * connection from the second time on (the old one may be dead without TCP
 * knowing: a restarted service, a machine gone), and giving up after the
 * timeout, or, patient, saying once that the service is lost and once that it
 * is back. An ERROR reply becomes the caller's diagnostic: its code and its
 * one line, made safe to print.
 *
 * Idempotent: SUBMIT (the service knows its token), QUERY and GET. CONTROL is
 * sent once: a pause that arrived twice would be answered with an error.
 * PUT has no request number; its STOREDs come through remote_next.
 *
 * Used by one thread (ZeroMQ's rule).
 *
 * Not here: what the requests mean (submit.c, jobs.c, transfer.c), the
 * options that name the service (remote_args.h). */
#ifndef TESSERA_CMD_REMOTE_H
#define TESSERA_CMD_REMOTE_H

#include <stdatomic.h>

#include "base/diag.h"
#include "proto/link.h"
#include "proto/security.h"

/* No reply this long: an idempotent request is sent again (ms), then after
 * twice as long, up to REMOTE_RESEND_MAX_MS between sends. At most a third
 * of the timeout, so that even a short one sends again twice. 1 s is long
 * beside a service's usual answer (a millisecond on a LAN) and short beside
 * a restart. */
#define REMOTE_RESEND_MS 1000.0
#define REMOTE_RESEND_MAX_MS 4000.0
/* How often a wait looks at remote_opts.stop (ms). */
#define REMOTE_STOP_POLL_MS 100

struct remote_opts {
    const char *endpoint; /* tcp://host:port, ipc://..., inproc://... */
    /* CURVE: this client's key pair and the service's public key, or NULL */
    const struct security_keypair *key;
    const char *server_key;
    double timeout_ms; /* no answer this long: the service is not there */
    int patient;       /* never give up on silence (submit --wait) */
    atomic_int *stop;  /* set (by a signal handler) to end every wait; may be NULL */
};

struct remote;

/* Connects (in the background: nothing is waited for here). NULL and *d
 * (DIAG_EUSAGE for a bad endpoint) when it cannot. zctx is the caller's ZeroMQ
 * context, which outlives the remote, or NULL: the remote has its own. */
struct remote *remote_new(void *zctx, const struct remote_opts *o, struct diag *d);
void remote_destroy(struct remote **r);
const char *remote_endpoint(const struct remote *r);
/* Whether remote_opts.stop was set. */
int remote_stopped(const struct remote *r);

/* A mask of reply types for remote_call. */
#define REMOTE_REPLY(type) (1u << (type))

/* Gives `req` the next request number, sends it and waits for its reply, one
 * of the types in `replies`. Returns 0 with the reply in *in (release it with
 * link_in_release); 1 when the service answered ERROR (*d: its code, a DIAG
 * code not in the table made DIAG_EINTERNAL, and its text); or a negative DIAG
 * code with *d for a conversation that failed: DIAG_EIO "no answer from EP
 * within T s", for a
 * reply that does not decode or is of another type (a service that breaks
 * the protocol is not the user's bad input), and "interrupted" when stopped;
 * DIAG_EAUTH when the secure handshake is refused. Nothing to release but
 * after 0. */
int remote_call(struct remote *r, struct msg *req, unsigned replies, struct link_in *in,
                struct diag *d);

/* Sends m as it is (in order; what the socket cannot take yet waits): for
 * PUTs. remote_drop_unsent forgets what still waits (they are to be sent
 * again from elsewhere). */
void remote_send(struct remote *r, const struct msg *m);
void remote_drop_unsent(struct remote *r);
/* The next message in, within wait_ms: 1 with *in (release it), 0 none, or a
 * negative DIAG code as remote_call's (refused, malformed, interrupted). */
int remote_next(struct remote *r, long wait_ms, struct link_in *in, struct diag *d);

/* The schedule of a wait for an answer: when to send again, when to give up. */
struct remote_wait {
    double start, next_send, interval;
    int sends; /* sent again so far */
};
/* Starts (or, on progress, restarts) the clock of a wait. */
void remote_wait_start(const struct remote *r, struct remote_wait *w);
/* How long to wait for the next message now (ms). */
long remote_wait_ms(const struct remote *r, const struct remote_wait *w);
/* Called when nothing came: 1 when the request should be sent again now
 * (after remote_renew), 0 not yet, or DIAG_EIO "no answer from EP within T s"
 * once the timeout has passed (a patient remote says so once, as a log line,
 * and goes on: 0 or 1). */
int remote_wait_due(struct remote *r, struct remote_wait *w, struct diag *d);
/* Before sending again: from the second time on, a new connection. */
void remote_renew(struct remote *r, const struct remote_wait *w);

/* Text from the service (len bytes, not terminated) into out (n >= 1 bytes,
 * always terminated, cut at a character): valid UTF-8 (RFC 3629: no overlong
 * forms, no surrogates, nothing past U+10FFFF) kept, each control
 * character (C0, DEL, C1) and each byte that is not UTF-8 made '?', so that it
 * can neither move a terminal's cursor nor break a JSON string. Returns the
 * length written. */
size_t remote_clean(const char *p, size_t len, char *out, size_t n);

/* Monotonic milliseconds. */
double remote_now_ms(void);

#endif
