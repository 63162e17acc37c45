/* proto/client.c: see client.h. The handshake is watched on a ZeroMQ monitor
 * socket (ZMQ_EVENT_*), read before anything is sent on a new connection, so a
 * connection that met itself is dropped before a HELLO can go out on it. */
#include "proto/client.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <zmq.h>

#include "base/log.h"
#include "base/xmalloc.h"

#define S_STR2(x) #x
#define S_STR(x) S_STR2(x)

struct client {
    char endpoint[1024];
    char name[256];
    int keyed;
    double patient_after_ms;
    void *sock;
    void *monitor;       /* NULL for inproc:// (no handshake to watch) */
    int connecting;      /* connected, handshake not yet done */
    double reconnect_at; /* connect again then, or 0 */
    double alone_since;  /* no connection since then (0: one is up) */
    int patient;         /* connections made now retry slowly (link_set_patient) */
    int patient_link;    /* the connection that is up was made patient */
    int drop_first;      /* at reconnect_at, drop the connection before making it again */
    uint64_t self_met;
    int hs_counted; /* this connection's failure is counted */
    double hs_last_failure;
    int hs_failures;  /* in a row */
    int up;           /* CLIENT_UP waits to be reported */
    int live;         /* a connection's handshake succeeded and it is up (not one that
                        met itself) */
    int self_pending; /* a connection met itself: its handshake's success is not ours */
    int refused;      /* 1: CLIENT_REFUSED waits; 2: reported */
    struct diag fail;
    struct link_frame *q; /* the outbox, a ring */
    uint32_t qhead, qn, qcap;
};

static double s_now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

static void *s_monitor_open(void *zctx, void *sock)
{
    char ep[96];
    snprintf(ep, sizeof ep, "inproc://tessera-client-monitor-%p", sock);
    int events = ZMQ_EVENT_CONNECTED | ZMQ_EVENT_DISCONNECTED | ZMQ_EVENT_HANDSHAKE_SUCCEEDED |
                 ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL | ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL |
                 ZMQ_EVENT_HANDSHAKE_FAILED_AUTH;
    if (zmq_socket_monitor(sock, ep, events) != 0)
        return NULL;
    void *pair = zmq_socket(zctx, ZMQ_PAIR);
    if (pair && zmq_connect(pair, ep) != 0) {
        zmq_close(pair);
        pair = NULL;
    }
    return pair;
}

struct client *client_new(void *zctx, const struct client_opts *o, struct diag *d)
{
    struct client *c = xcalloc(1, sizeof *c);
    snprintf(c->endpoint, sizeof c->endpoint, "%s", o->endpoint);
    snprintf(c->name, sizeof c->name, "%s", o->name ? o->name : "worker");
    c->keyed = o->key != NULL;
    c->patient_after_ms = o->patient_after_ms > 0.0 ? o->patient_after_ms : CLIENT_PATIENT_AFTER_MS;
    c->sock = link_socket(zctx, LINK_DEALER, d);
    if (!c->sock || (o->key && security_client(c->sock, o->key, o->server_key, d) != 0)) {
        client_destroy(&c);
        return NULL;
    }
    if (strncmp(o->endpoint, "inproc://", 9) != 0)
        c->monitor = s_monitor_open(zctx, c->sock);
    if (link_connect(c->sock, o->endpoint, d) != 0) {
        client_destroy(&c);
        return NULL;
    }
    c->alone_since = s_now_ms();
    return c;
}

void client_destroy_flush(struct client **cp, int linger_ms)
{
    struct client *c = *cp;
    if (!c)
        return;
    client_drop_outbox(c);
    free(c->q);
    if (c->monitor) {
        zmq_socket_monitor(c->sock, NULL, 0);
        zmq_close(c->monitor);
    }
    link_close_flush(&c->sock, linger_ms);
    free(c);
    *cp = NULL;
}

void client_destroy(struct client **cp) { client_destroy_flush(cp, 0); }

/* A failed handshake: counted once per connection attempt; the last one, or a
 * refusal (the coordinator's final answer: ZeroMQ does not even retry those),
 * makes the client give up. */
static void s_handshake_failed(struct client *c, const char *why, int final)
{
    if (c->hs_counted)
        return;
    c->hs_counted = 1;
    c->hs_last_failure = s_now_ms();
    c->hs_failures++;
    int last = final || c->hs_failures >= CLIENT_MAX_HANDSHAKE_FAILURES;
    if (!last) /* ZeroMQ tries again; the last failure is said by the error the worker exits with */
        log_msg(LOG_INFO, "tessera worker %s: %s", c->name, why);
    else if (!c->refused) {
        c->refused = 1;
        diag_set(&c->fail, DIAG_EAUTH, NULL, 0, "%s: giving up", why);
    }
}

static void s_on_event(struct client *c, uint16_t event, uint32_t value)
{
    const char *keyless = "the coordinator requires keys (give --key and --server-key), or "
                          "is not a Tessera coordinator";
    switch (event) {
    case ZMQ_EVENT_CONNECTED:
        if (link_self_connected((int)value)) {
            /* a coordinator not there yet on a port of the ephemeral range: the
             * connect may have met itself (link.h); the port is freed now, the
             * connect made again soon */
            if (c->self_met++ % 100 == 0) /* the first, and then now and then */
                log_msg(LOG_INFO,
                        "worker %s: its connection to %s met itself (nothing listens there "
                        "yet): connecting again",
                        c->name, c->endpoint);
            zmq_disconnect(c->sock, c->endpoint);
            c->reconnect_at = s_now_ms() + CLIENT_RECONNECT_MS;
            c->self_pending = 1;
            c->live = 0;
            return;
        }
        c->self_pending = 0;
        c->connecting = 1;
        c->hs_counted = 0;
        return;
    case ZMQ_EVENT_HANDSHAKE_SUCCEEDED:
        if (c->self_pending) { /* the connection that met itself */
            c->self_pending = 0;
            return;
        }
        c->live = 1;
        c->connecting = 0;
        c->hs_failures = 0;
        c->alone_since = 0;
        if (c->patient) { /* the next connections quick again; this one stays as made */
            (void)link_set_patient(c->sock, 0);
            c->patient = 0;
            c->patient_link = 1;
        }
        c->up = 1;
        return;
    case ZMQ_EVENT_HANDSHAKE_FAILED_AUTH:
        s_handshake_failed(c,
                           "the coordinator refused this worker's key (it is not on the "
                           "coordinator's --allow list)",
                           1);
        return;
    case ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL:
    case ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL:
        if (value == ZMQ_PROTOCOL_ERROR_ZMTP_MECHANISM_MISMATCH)
            s_handshake_failed(
                c, c->keyed ? "this worker uses keys and the coordinator does not" : keyless, 1);
        else
            s_handshake_failed(c,
                               c->keyed ? "the secure handshake failed: is --server-key the "
                                          "coordinator's public key?"
                                        : keyless,
                               0);
        return;
    case ZMQ_EVENT_DISCONNECTED:
        c->live = 0;
        if (c->connecting)
            s_handshake_failed(c,
                               c->keyed ? "the coordinator closed the connection during the "
                                          "secure handshake: is --server-key the "
                                          "coordinator's public key?"
                                        : keyless,
                               0);
        c->connecting = 0;
        if (!c->alone_since)
            c->alone_since = s_now_ms();
        if (c->patient_link && !c->reconnect_at) {
            /* it would retry slowly: made again, quick, once what it brought (a
             * GOODBYE) is read; dropped now, that is lost */
            c->drop_first = 1;
            c->reconnect_at = s_now_ms() + CLIENT_RECONNECT_MS;
        }
        c->patient_link = 0;
        return;
    default:
        return;
    }
}

static void s_read_monitor(struct client *c)
{
    for (;;) {
        zmq_msg_t ev;
        zmq_msg_init(&ev);
        if (zmq_msg_recv(&ev, c->monitor, ZMQ_DONTWAIT) < 0) {
            zmq_msg_close(&ev);
            return;
        }
        uint16_t event = 0;
        uint32_t value = 0;
        if (zmq_msg_size(&ev) >= 6) {
            memcpy(&event, zmq_msg_data(&ev), 2);
            memcpy(&value, (const char *)zmq_msg_data(&ev) + 2, 4);
        }
        int more = zmq_msg_more(&ev);
        zmq_msg_close(&ev);
        if (more) { /* the endpoint, unused */
            zmq_msg_t addr;
            zmq_msg_init(&addr);
            zmq_msg_recv(&addr, c->monitor, 0);
            zmq_msg_close(&addr);
        }
        s_on_event(c, event, value);
    }
}

/* Patience, and the connections to make again. */
static void s_supervise(struct client *c, double now)
{
    if (c->monitor && !c->patient && !c->reconnect_at && !c->connecting && c->alone_since &&
        now - c->alone_since >= c->patient_after_ms) {
        log_msg(LOG_INFO,
                "worker %s: nothing at %s for a while: trying every " S_STR(
                    LINK_RECONNECT_PATIENT_MS) " ms",
                c->name, c->endpoint);
        (void)link_set_patient(c->sock, 1); /* as link_socket set them: it cannot fail */
        c->patient = 1;
        c->drop_first = 1; /* made again just below, patient */
        c->reconnect_at = now;
        c->live = 0;
    }
    if (c->reconnect_at && now >= c->reconnect_at) {
        struct diag rd;
        diag_clear(&rd);
        c->reconnect_at = 0;
        c->live = 0;
        if (c->drop_first)
            zmq_disconnect(c->sock, c->endpoint);
        c->drop_first = 0;
        if (link_connect(c->sock, c->endpoint, &rd) != 0 && !c->refused) {
            c->refused = 1;
            c->fail = rd;
        }
    }
    if (c->hs_failures && !c->connecting && !c->refused &&
        now - c->hs_last_failure > CLIENT_HANDSHAKE_RETRY_MS) {
        c->refused = 1; /* a failed handshake that ZeroMQ does not retry */
        diag_set(&c->fail, DIAG_EAUTH, NULL, 0,
                 "the coordinator at %s does not accept this worker's handshake: giving up",
                 c->endpoint);
    }
}

/* Sends what waits in the outbox, in order, while the socket takes it. */
static void s_flush(struct client *c)
{
    while (c->qn) {
        struct diag d;
        diag_clear(&d);
        struct link_frame *f = &c->q[c->qhead];
        int rc = link_send_frame(c->sock, NULL, 0, f, &d);
        if (rc == LINK_BUSY)
            return;
        c->qhead = (c->qhead + 1) % c->qcap;
        c->qn--;
    }
}

unsigned client_wait(struct client *c, const int *fds, int nfds, long timeout_ms)
{
    s_supervise(c, s_now_ms());
    zmq_pollitem_t items[8];
    int n = 0;
    items[n++] = (zmq_pollitem_t){c->sock, 0, (short)(ZMQ_POLLIN | (c->qn ? ZMQ_POLLOUT : 0)), 0};
    int mon = -1;
    if (c->monitor) {
        mon = n;
        items[n++] = (zmq_pollitem_t){c->monitor, 0, ZMQ_POLLIN, 0};
    }
    int first_fd = n;
    for (int k = 0; k < nfds && n < 8; k++)
        items[n++] = (zmq_pollitem_t){NULL, fds[k], ZMQ_POLLIN, 0};
    if (c->patient && c->alone_since && !c->qn)
        timeout_ms = CLIENT_PATIENT_POLL_MS; /* the monitor wakes it when a connection is up */
    if (c->reconnect_at) {
        long until = (long)(c->reconnect_at - s_now_ms()) + 1;
        timeout_ms = until < timeout_ms ? (until > 0 ? until : 0) : timeout_ms;
    }
    zmq_poll(items, n, timeout_ms);
    if (mon >= 0 && (items[mon].revents & ZMQ_POLLIN))
        s_read_monitor(c);
    s_flush(c);
    unsigned ready = (items[0].revents & ZMQ_POLLIN) ? CLIENT_IN : 0;
    for (int k = 0; k < nfds && first_fd + k < n; k++)
        if (items[first_fd + k].revents & ZMQ_POLLIN)
            ready |= 1u << (1 + k);
    return ready;
}

int client_event(struct client *c, struct diag *d)
{
    if (c->refused == 1) {
        c->refused = 2;
        *d = c->fail;
        return CLIENT_REFUSED;
    }
    if (c->up) {
        c->up = 0;
        return CLIENT_UP;
    }
    return CLIENT_QUIET;
}

int client_recv(struct client *c, struct link_in *in, struct diag *d)
{
    return link_recv(c->sock, LINK_DEALER, in, d);
}

int client_send_frame(struct client *c, struct link_frame *f)
{
    struct diag d;
    diag_clear(&d);
    if (!c->qn) {
        int rc = link_send_frame(c->sock, NULL, 0, f, &d);
        if (rc != LINK_BUSY)
            return rc;
    }
    if (c->qn == c->qcap) { /* grow the ring, in order */
        uint32_t cap = c->qcap ? 2 * c->qcap : 64;
        struct link_frame *q = xmallocarray(cap, sizeof *q);
        for (uint32_t i = 0; i < c->qn; i++)
            q[i] = c->q[(c->qhead + i) % c->qcap];
        free(c->q);
        c->q = q;
        c->qhead = 0;
        c->qcap = cap;
    }
    c->q[(c->qhead + c->qn++) % c->qcap] = *f;
    f->buf = NULL;
    f->len = f->cap = 0;
    return 0;
}

int client_send(struct client *c, const struct msg *m)
{
    struct link_frame f;
    link_frame_encode(m, &f);
    return client_send_frame(c, &f);
}

int client_try_send(struct client *c, const struct msg *m)
{
    if (c->qn)
        return LINK_BUSY;
    struct diag d;
    diag_clear(&d);
    return link_send(c->sock, NULL, 0, m, &d);
}

uint32_t client_outbox(const struct client *c) { return c->qn; }

void client_drop_outbox(struct client *c)
{
    while (c->qn) {
        link_frame_free(&c->q[c->qhead]);
        c->qhead = (c->qhead + 1) % c->qcap;
        c->qn--;
    }
}

int client_up(const struct client *c) { return !c->monitor || c->live; }

void client_reconnect(struct client *c)
{
    c->live = 0;
    if (c->reconnect_at)
        return;
    log_msg(LOG_INFO, "worker %s: connecting to %s again", c->name, c->endpoint);
    zmq_disconnect(c->sock, c->endpoint);
    c->reconnect_at = s_now_ms() + CLIENT_RECONNECT_MS;
    c->patient_link = 0;
    if (!c->alone_since)
        c->alone_since = s_now_ms();
}

uint64_t client_self_met(const struct client *c) { return c->self_met; }
