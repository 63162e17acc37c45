/* proto/link.h: protocol messages over ZeroMQ sockets.
 *
 * Owns: creating the coordinator's ROUTER and the worker's DEALER with the
 * options PROTOCOL.md sets (message size cap, high-water marks, mandatory
 * routing, no linger, transport heartbeats), and moving one decoded message
 * in or out. A received message keeps its ZeroMQ frame alive, so the decoded
 * fields that point into it stay valid until link_in_release. Sends hand the
 * encoded buffer to ZeroMQ without a copy.
 *
 * A socket is used only by the thread that created it (ZeroMQ's rule).
 *
 * Not here: message layouts (msg.c), what a message means (coordinator/,
 * worker/). */
#ifndef TESSERA_PROTO_LINK_H
#define TESSERA_PROTO_LINK_H

#include <stddef.h>
#include <stdint.h>

#include "base/diag.h"
#include "proto/msg.h"

/* Socket queue limits (ZMQ_SNDHWM / ZMQ_RCVHWM), messages. Credit keeps real
 * use far below them; they bound memory when a peer misbehaves. */
#define LINK_ROUTER_HWM 1000
#define LINK_DEALER_HWM 1000
/* Except what the coordinator's ROUTER takes in from one connection: the
 * largest RESULT is a span (coordinator.h; 786 KB at 64-pixel tiles), and 64
 * of them (54 MB with the message limit's slack) is what one connection can
 * make the coordinator hold. Past it ZeroMQ stops reading that connection
 * (TCP back-pressure): nothing is dropped, and credit keeps an honest worker
 * far below it. */
#define LINK_ROUTER_RCVHWM 64
/* Transport hygiene (liveness is the protocol's HEARTBEATs): the kernel drops
 * a TCP connection whose peer vanished, idle (keepalive: first probe after
 * LINK_TCP_KEEPALIVE_IDLE_S, then every LINK_TCP_KEEPALIVE_INTVL_S, dead after
 * LINK_TCP_KEEPALIVE_CNT unanswered) or with data unacknowledged for
 * LINK_TCP_MAXRT_MS (TCP_USER_TIMEOUT); ZeroMQ then reconnects a worker.
 * Not ZeroMQ's heartbeats: libzmq 4.3.4 aborts the process ("Assertion
 * failed: !_io_error", stream_engine_base.cpp) when a heartbeat falls due on a
 * connection that ended while its receive queue was full, which a stalled
 * loop thread and a flooding peer bring about (tests/e2e_faults.sh case 11).
 * No ZMQ_HEARTBEAT_IVL here, so neither side sends ZeroMQ PINGs either. */
#define LINK_TCP_KEEPALIVE_IDLE_S 10
#define LINK_TCP_KEEPALIVE_INTVL_S 2
#define LINK_TCP_KEEPALIVE_CNT 5
#define LINK_TCP_MAXRT_MS 30000
/* How often a DEALER whose peer is not there retries (ms): first after
 * LINK_RECONNECT_MS, doubling up to LINK_RECONNECT_MAX_MS and staying there,
 * so a waiting worker finds a new coordinator within 25 ms of its coming up
 * (a job whose workers were started first waits no longer for them), at 40
 * attempts a second and under 1% of a core (faster polling would cost more).
 * Each attempt is refused at once while nothing listens on the coordinator's
 * host; a host that does not answer holds one attempt until TCP gives up, so
 * it is not flooded.
 *
 * ZeroMQ adds a random jitter of up to LINK_RECONNECT_MS to every wait; at 1
 * there is none, so workers started together keep trying together and join
 * a new coordinator together: none renders a job's first image alone while
 * the others' retries come due. The coordinator's listen backlog
 * (LINK_BACKLOG) takes such a crowd. */
#define LINK_RECONNECT_MS 1
#define LINK_RECONNECT_MAX_MS 25
/* The retry interval of a patient DEALER (link_set_patient; ms), to which
 * ZeroMQ adds a random jitter of up to as much: a worker that has found no
 * coordinator for a while tries 2-4 times a second instead of 40, so it
 * spends a small fraction of the CPU a quick one does and sends its
 * coordinator's host a tenth of the connection attempts, and still joins
 * within half a second of the coordinator's coming up. */
#define LINK_RECONNECT_PATIENT_MS 250
/* Connections the coordinator's host queues before accepting them
 * (ZMQ_BACKLOG; the kernel caps it at net.core.somaxconn, 4096 by default). */
#define LINK_BACKLOG 1024
#define LINK_MAX_PEER_ID 255

enum link_kind { LINK_ROUTER, LINK_DEALER };

/* A new socket of that kind with the protocol's options, or NULL (*d set). */
void *link_socket(void *zctx, int kind, struct diag *d);
int link_bind(void *sock, const char *endpoint, struct diag *d);
/* Lowers the largest message the socket accepts (ZMQ_MAXMSGSIZE; a peer
 * that sends a larger one is disconnected by ZeroMQ before it is read). For
 * the endpoints bound or connected after the call. */
int link_set_max_message(void *sock, size_t bytes);
/* The endpoint the socket bound last, as text (to report a "*" port). */
int link_last_endpoint(void *sock, char *out, size_t n);
int link_connect(void *sock, const char *endpoint, struct diag *d);
/* How often a DEALER's connections made after the call retry: every
 * LINK_RECONNECT_PATIENT_MS if `patient`, else as link_socket set it
 * (LINK_RECONNECT_MS doubling to LINK_RECONNECT_MAX_MS). ZeroMQ fixes the
 * interval of a connection when it is made, so a connection already made
 * keeps its own. 0 or -1. */
int link_set_patient(void *sock, int patient);
/* Whether the TCP connection on fd (a monitor's ZMQ_EVENT_CONNECTED value)
 * is connected to itself: a connect to a port of this machine's ephemeral
 * range where nothing listens can be given that very port as its own, and
 * the two ends meet (TCP's simultaneous open). Such a socket talks to itself
 * forever and holds the port its coordinator means to bind. */
int link_self_connected(int fd);
void link_close(void **sock);
/* Closes the socket after giving what it still has queued up to linger_ms
 * to go out (ZMQ_LINGER; every socket is made with 0, so that closing never
 * waits on a dead peer): for last words, such as a coordinator's GOODBYEs at
 * the end of a job. The wait happens in zmq_ctx_term. */
void link_close_flush(void **sock, int linger_ms);

struct link_in {
    uint8_t peer[LINK_MAX_PEER_ID];
    size_t peer_len; /* ROUTER: the sender's identity; DEALER: 0 */
    struct msg m;
    int decoded;  /* m is valid */
    size_t bytes; /* frame size */
    void *frame_; /* the zmq_msg_t holding the frame (opaque) */
};

/* Takes the received frame out of `in`: the decoded message's pointers into
 * it (a BLOB's bytes) stay valid after link_in_release, until
 * link_kept_free(the result), which any one thread may call. */
void *link_in_keep(struct link_in *in);
void link_kept_free(void *kept);
/* The received frame's bytes (in->bytes of them), valid until link_in_release. */
const void *link_in_data(const struct link_in *in);

/* Receives one message. Returns 1 when one was received and decoded into
 * in->m, 0 when none is waiting (non-blocking), and DIAG_EINPUT when a
 * message arrived but does not decode or has extra frames (*d says why; for a
 * ROUTER in->peer names the offender). Always call link_in_release after a
 * non-zero return. Other errors return DIAG_EIO. */
int link_recv(void *sock, int kind, struct link_in *in, struct diag *d);
void link_in_release(struct link_in *in);
/* A property of the connection a message came on (ZeroMQ metadata):
 * "User-Id" (the CURVE key the ZAP handler accepted), "Peer-Address". 0 and
 * the value in out, or -1 when there is none. */
int link_in_property(const struct link_in *in, const char *name, char *out, size_t n);

/* What a send returns when the peer's send queue is full (ZMQ_SNDHWM, EAGAIN):
 * nothing was sent and the caller still owns what it meant to send (a frame:
 * link_send_frame leaves it in place); the peer is there but not reading fast
 * enough, so the caller keeps it and sends again later. Never a drop. */
#define LINK_BUSY 1

/* Encodes and sends m (to `peer` on a ROUTER). Returns 0, LINK_BUSY (nothing sent,
 * nothing kept: m may be sent again), DIAG_EIO
 * when the peer is gone (EHOSTUNREACH) or another DIAG code. Never blocks. */
int link_send(void *sock, const uint8_t *peer, size_t peer_len, const struct msg *m,
              struct diag *d);

/* A message encoded ahead of its send, on any thread (a RESULT on the render
 * thread that made its pixels, while they are in its cache), then sent
 * without a copy by link_send_frame on the socket's thread, or dropped by
 * link_frame_free. link_send is the two at once. */
struct link_frame {
    uint8_t *buf;
    size_t len;
    size_t cap; /* of a pooled buffer (link.c's pool), else 0 */
};
void link_frame_encode(const struct msg *m, struct link_frame *f);
/* Sends f like link_send: on 0 its buffer passed to ZeroMQ (f is emptied); on
 * LINK_BUSY f is untouched, to be sent again; on an error it is freed. */
int link_send_frame(void *sock, const uint8_t *peer, size_t peer_len, struct link_frame *f,
                    struct diag *d);
void link_frame_free(struct link_frame *f);

/* Connection errors held back from libzmq's engine so far in this process
 * (proto/ioguard.h): every program that uses this file has the guard. */
uint64_t link_io_errors_held(void);

/* Sends bytes already encoded by msg_encode (copied); returns as link_send. */
int link_send_raw(void *sock, const uint8_t *peer, size_t peer_len, const void *buf, size_t len,
                  struct diag *d);

#endif
