/* proto/link.c: see link.h. Uses only libzmq's C API (zmq.h, 4.x). */
#include "proto/link.h"

#include <assert.h>
#include <errno.h>
#include <netinet/in.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <zmq.h>

#include "base/bufpool.h"
#include "base/xmalloc.h"
#include "proto/ioguard.h"

/* ThreadSanitizer (make V=tsan) cannot see inside libzmq, which is not built
 * with it: a message handed from one thread to another over inproc:// would
 * look like a race on its bytes. Every send releases and every receive
 * acquires one sync point, which is the order libzmq gives them. */
#if defined(__SANITIZE_THREAD__)
void __tsan_acquire(void *addr);
void __tsan_release(void *addr);
static char s_handoff;
#define S_SENDING() __tsan_release(&s_handoff)
#define S_RECEIVED() __tsan_acquire(&s_handoff)
#else
#define S_SENDING() ((void)0)
#define S_RECEIVED() ((void)0)
#endif

static int s_opt(void *sock, int opt, int v) { return zmq_setsockopt(sock, opt, &v, sizeof v); }

void *link_socket(void *zctx, int kind, struct diag *d)
{
    void *s = zmq_socket(zctx, kind == LINK_ROUTER ? ZMQ_ROUTER : ZMQ_DEALER);
    if (!s) {
        diag_set(d, DIAG_EIO, NULL, 0, "cannot create a ZeroMQ socket: %s", zmq_strerror(errno));
        return NULL;
    }
    int64_t maxmsg = (int64_t)PROTO_MAX_MESSAGE + 64;
    int hwm = kind == LINK_ROUTER ? LINK_ROUTER_HWM : LINK_DEALER_HWM;
    int rc = zmq_setsockopt(s, ZMQ_MAXMSGSIZE, &maxmsg, sizeof maxmsg);
    rc |= s_opt(s, ZMQ_SNDHWM, hwm);
    rc |= s_opt(s, ZMQ_RCVHWM, kind == LINK_ROUTER ? LINK_ROUTER_RCVHWM : hwm);
    rc |= s_opt(s, ZMQ_LINGER, 0);
    rc |= s_opt(s, ZMQ_TCP_KEEPALIVE, 1);
    rc |= s_opt(s, ZMQ_TCP_KEEPALIVE_IDLE, LINK_TCP_KEEPALIVE_IDLE_S);
    rc |= s_opt(s, ZMQ_TCP_KEEPALIVE_INTVL, LINK_TCP_KEEPALIVE_INTVL_S);
    rc |= s_opt(s, ZMQ_TCP_KEEPALIVE_CNT, LINK_TCP_KEEPALIVE_CNT);
    rc |= s_opt(s, ZMQ_TCP_MAXRT, LINK_TCP_MAXRT_MS);
    if (kind == LINK_ROUTER) {
        rc |= s_opt(s, ZMQ_ROUTER_MANDATORY, 1);
        rc |= s_opt(s, ZMQ_BACKLOG, LINK_BACKLOG);
    } else {
        rc |= s_opt(s, ZMQ_RECONNECT_IVL, LINK_RECONNECT_MS);
        rc |= s_opt(s, ZMQ_RECONNECT_IVL_MAX, LINK_RECONNECT_MAX_MS);
        /* queue nothing for a peer that is not there yet: a HELLO sent before
         * the coordinator exists is resent by the worker's own timer */
        rc |= s_opt(s, ZMQ_IMMEDIATE, 1);
    }
    if (rc != 0) {
        diag_set(d, DIAG_EIO, NULL, 0, "cannot configure a ZeroMQ socket: %s", zmq_strerror(errno));
        zmq_close(s);
        return NULL;
    }
    return s;
}

/* tcp:// endpoints: libzmq takes port 99999 as 99999 - 65536 without a word,
 * so the port is checked here: 1..65535, or (bind only) '*' or 0 for any. */
static int s_endpoint_ok(const char *ep, int bind)
{
    if (strncmp(ep, "tcp://", 6) != 0)
        return 1;
    const char *colon = strrchr(ep + 6, ':');
    if (!colon || !colon[1])
        return 0;
    const char *port = colon + 1;
    if (!strcmp(port, "*"))
        return bind;
    char *e;
    long v = strtol(port, &e, 10);
    if (*e || e == port)
        return 0;
    return v >= 1 && v <= 65535 ? 1 : v == 0 && bind;
}

int link_bind(void *sock, const char *endpoint, struct diag *d)
{
    if (!s_endpoint_ok(endpoint, 1))
        return diag_set(d, DIAG_EUSAGE, NULL, 0, "bad endpoint %s (the port must be 1..65535)",
                        endpoint);
    if (zmq_bind(sock, endpoint) != 0)
        return diag_set(d, DIAG_EUSAGE, NULL, 0, "cannot bind %s: %s", endpoint,
                        zmq_strerror(errno));
    return 0;
}

int link_last_endpoint(void *sock, char *out, size_t n)
{
    size_t len = n;
    if (zmq_getsockopt(sock, ZMQ_LAST_ENDPOINT, out, &len) != 0)
        return -1;
    return 0;
}

int link_self_connected(int fd)
{
    struct sockaddr_storage a, b;
    socklen_t la = sizeof a, lb = sizeof b;
    memset(&a, 0, sizeof a);
    memset(&b, 0, sizeof b);
    if (fd < 0 || getsockname(fd, (struct sockaddr *)&a, &la) != 0 ||
        getpeername(fd, (struct sockaddr *)&b, &lb) != 0 || la != lb || a.ss_family != b.ss_family)
        return 0;
    if (a.ss_family == AF_INET) {
        const struct sockaddr_in *x = (const void *)&a, *y = (const void *)&b;
        return x->sin_port == y->sin_port && x->sin_addr.s_addr == y->sin_addr.s_addr;
    }
    if (a.ss_family == AF_INET6) {
        const struct sockaddr_in6 *x = (const void *)&a, *y = (const void *)&b;
        return x->sin6_port == y->sin6_port &&
               !memcmp(&x->sin6_addr, &y->sin6_addr, sizeof x->sin6_addr);
    }
    return 0;
}

int link_connect(void *sock, const char *endpoint, struct diag *d)
{
    if (!s_endpoint_ok(endpoint, 0))
        return diag_set(d, DIAG_EUSAGE, NULL, 0, "bad endpoint %s (the port must be 1..65535)",
                        endpoint);
    if (zmq_connect(sock, endpoint) != 0)
        return diag_set(d, DIAG_EUSAGE, NULL, 0, "cannot connect to %s: %s", endpoint,
                        zmq_strerror(errno));
    return 0;
}

int link_set_patient(void *sock, int patient)
{
    int rc =
        s_opt(sock, ZMQ_RECONNECT_IVL, patient ? LINK_RECONNECT_PATIENT_MS : LINK_RECONNECT_MS);
    rc |= s_opt(sock, ZMQ_RECONNECT_IVL_MAX,
                patient ? LINK_RECONNECT_PATIENT_MS : LINK_RECONNECT_MAX_MS);
    return rc ? -1 : 0;
}

void link_close(void **sock)
{
    if (sock && *sock) {
        zmq_close(*sock);
        *sock = NULL;
    }
}

void link_close_flush(void **sock, int linger_ms)
{
    if (sock && *sock)
        (void)s_opt(*sock, ZMQ_LINGER, linger_ms); /* failing, it closes at once as before */
    link_close(sock);
}

static void s_drain(void *sock)
{
    int more = 1;
    size_t sz = sizeof more;
    while (zmq_getsockopt(sock, ZMQ_RCVMORE, &more, &sz) == 0 && more) {
        zmq_msg_t junk;
        zmq_msg_init(&junk);
        if (zmq_msg_recv(&junk, sock, ZMQ_DONTWAIT) < 0) {
            zmq_msg_close(&junk);
            break;
        }
        zmq_msg_close(&junk);
        sz = sizeof more;
    }
}

int link_recv(void *sock, int kind, struct link_in *in, struct diag *d)
{
    memset(in, 0, sizeof *in);
    zmq_msg_t *f = xmalloc(sizeof *f);
    zmq_msg_init(f);
    in->frame_ = f;
    if (kind == LINK_ROUTER) {
        zmq_msg_t id;
        zmq_msg_init(&id);
        if (zmq_msg_recv(&id, sock, ZMQ_DONTWAIT) < 0) {
            int e = errno;
            zmq_msg_close(&id);
            if (e == EAGAIN)
                return 0;
            return diag_set(d, DIAG_EIO, NULL, 0, "receive failed: %s", zmq_strerror(e));
        }
        size_t n = zmq_msg_size(&id);
        in->peer_len = n < sizeof in->peer ? n : sizeof in->peer;
        memcpy(in->peer, zmq_msg_data(&id), in->peer_len);
        int more = zmq_msg_more(&id);
        zmq_msg_close(&id);
        if (!more)
            return diag_set(d, DIAG_EINPUT, NULL, 0, "empty message (identity frame only)");
    }
    if (zmq_msg_recv(f, sock, kind == LINK_ROUTER ? 0 : ZMQ_DONTWAIT) < 0) {
        int e = errno;
        if (e == EAGAIN && kind == LINK_DEALER)
            return 0;
        return diag_set(d, DIAG_EIO, NULL, 0, "receive failed: %s", zmq_strerror(e));
    }
    S_RECEIVED();
    in->bytes = zmq_msg_size(f);
    if (zmq_msg_more(f)) {
        s_drain(sock);
        return diag_set(d, DIAG_EINPUT, NULL, 0, "a message of several frames");
    }
    int rc = msg_decode(zmq_msg_data(f), in->bytes, &in->m, d);
    if (rc)
        return rc;
    in->decoded = 1;
    return 1;
}

int link_set_max_message(void *sock, size_t bytes)
{
    int64_t v = (int64_t)bytes;
    return zmq_setsockopt(sock, ZMQ_MAXMSGSIZE, &v, sizeof v);
}

int link_in_property(const struct link_in *in, const char *name, char *out, size_t n)
{
    if (n)
        out[0] = '\0';
    if (!in->frame_)
        return -1;
    const char *v = zmq_msg_gets(in->frame_, name);
    if (!v || !*v)
        return -1;
    snprintf(out, n, "%s", v);
    return 0;
}

void *link_in_keep(struct link_in *in)
{
    void *f = in->frame_;
    in->frame_ = NULL;
    return f;
}

const void *link_in_data(const struct link_in *in)
{
    return in->frame_ ? zmq_msg_data(in->frame_) : NULL;
}

void link_kept_free(void *kept)
{
    if (kept) {
        zmq_msg_close(kept);
        free(kept);
    }
}

void link_in_release(struct link_in *in)
{
    if (in->decoded)
        msg_release(&in->m);
    in->decoded = 0;
    if (in->frame_) {
        zmq_msg_close(in->frame_);
        free(in->frame_);
        in->frame_ = NULL;
    }
}

/* Encoded frames go to ZeroMQ without a copy and ZeroMQ frees them, on its
 * I/O thread (or the receiver's, in-process) once sent. A RESULT is up to
 * 786 KB, and fresh memory for each would be paged in as it is written, a
 * fault for every 4 KiB of every RESULT (base/xmalloc.h). So a RESULT of
 * LINK_POOL_MIN to LINK_POOL_MAX_CAP bytes (its bound, msg_encode_bound) is
 * encoded into a buffer from a pool of the process's (base/bufpool.h), which
 * ZeroMQ's free gives back, for the next one. Its buffers come from malloc,
 * not huge pages: a RESULT whose tiles are runs fills a fraction of its
 * bound, and a huge page would be zeroed whole for it, 2 MiB for a few
 * hundred bytes. */
#define LINK_POOL_MIN ((size_t)64 << 10)
#define LINK_POOL_MAX_CAP ((size_t)2 << 20)

static struct bufpool s_pool = BUFPOOL_INIT;

/* A pooled buffer of at least `need` bytes into w; 0 (w left empty, to grow
 * by malloc) when `need` is outside the pool's sizes. */
static int s_pool_take(struct wire_w *w, size_t need)
{
    if (need < LINK_POOL_MIN || need > LINK_POOL_MAX_CAP)
        return 0;
    w->buf = bufpool_take(&s_pool, need, &w->cap);
    w->len = 0;
    return 1;
}

/* ZeroMQ's free: hint is a pooled buffer's capacity, or 0. */
static void s_free_buf(void *data, void *hint)
{
    size_t cap = (size_t)(uintptr_t)hint;
    if (cap == 0)
        free(data);
    else
        bufpool_give(&s_pool, data, cap);
}

void link_frame_encode(const struct msg *m, struct link_frame *f)
{
    struct wire_w w;
    wire_w_init(&w);
    size_t bound = msg_encode_bound(m);
    int pooled = s_pool_take(&w, bound);
    msg_encode(m, &w); /* within the bound: a pooled buffer is never realloc'ed */
    assert(!pooled || w.len <= bound);
    f->buf = w.buf;
    f->len = w.len;
    f->cap = pooled ? w.cap : 0;
}

void link_frame_free(struct link_frame *f)
{
    if (f->buf)
        s_free_buf(f->buf, (void *)(uintptr_t)f->cap);
    f->buf = NULL;
    f->len = f->cap = 0;
}

/* A failed send's return: LINK_BUSY for a full queue, DIAG_EIO otherwise. */
static int s_send_failed(int e, struct diag *d)
{
    if (e == EAGAIN)
        return LINK_BUSY;
    return diag_set(d, DIAG_EIO, NULL, 0, "send failed: %s", zmq_strerror(e));
}

/* Whether a DEALER can take a message now (ZMQ_EVENTS says ZMQ_POLLOUT: some
 * connection is under its ZMQ_SNDHWM). The socket is this thread's alone, so
 * the answer holds until the send. */
static int s_writable(void *sock)
{
    int ev = 0;
    size_t sz = sizeof ev;
    return zmq_getsockopt(sock, ZMQ_EVENTS, &ev, &sz) == 0 && (ev & ZMQ_POLLOUT);
}

int link_send_frame(void *sock, const uint8_t *peer, size_t peer_len, struct link_frame *fr,
                    struct diag *d)
{
    /* a full queue is found before the buffer is handed over, so that it stays
     * the caller's: a ROUTER checks the peer's queue at the identity frame (and
     * never refuses the body after it), a DEALER says so in ZMQ_EVENTS */
    if (peer && zmq_send(sock, peer, peer_len, ZMQ_SNDMORE | ZMQ_DONTWAIT) < 0) {
        int e = errno;
        if (e != EAGAIN)
            link_frame_free(fr);
        return s_send_failed(e, d);
    }
    if (!peer && !s_writable(sock))
        return LINK_BUSY;
    zmq_msg_t f;
    void *hint = (void *)(uintptr_t)fr->cap;
    if (zmq_msg_init_data(&f, fr->buf, fr->len, s_free_buf, hint) != 0) {
        link_frame_free(fr);
        return diag_set(d, DIAG_EIO, NULL, 0, "cannot queue a message: %s", zmq_strerror(errno));
    }
    /* ownership of the buffer passed to the frame */
    fr->buf = NULL;
    fr->len = fr->cap = 0;
    S_SENDING();
    if (zmq_msg_send(&f, sock, ZMQ_DONTWAIT) < 0) {
        int e = errno;
        zmq_msg_close(&f);
        return diag_set(d, DIAG_EIO, NULL, 0, "send failed: %s", zmq_strerror(e));
    }
    return 0;
}

int link_send(void *sock, const uint8_t *peer, size_t peer_len, const struct msg *m, struct diag *d)
{
    struct link_frame f;
    link_frame_encode(m, &f);
    int rc = link_send_frame(sock, peer, peer_len, &f, d);
    if (rc == LINK_BUSY)
        link_frame_free(&f); /* m stays the caller's, to be sent again */
    return rc;
}

int link_send_raw(void *sock, const uint8_t *peer, size_t peer_len, const void *buf, size_t len,
                  struct diag *d)
{
    if (peer && zmq_send(sock, peer, peer_len, ZMQ_SNDMORE | ZMQ_DONTWAIT) < 0)
        return s_send_failed(errno, d);
    if (!peer && !s_writable(sock))
        return LINK_BUSY;
    S_SENDING();
    if (zmq_send(sock, buf, len, ZMQ_DONTWAIT) < 0)
        return diag_set(d, DIAG_EIO, NULL, 0, "send failed: %s", zmq_strerror(errno));
    return 0;
}

uint64_t link_io_errors_held(void) { return ioguard_held(); }
