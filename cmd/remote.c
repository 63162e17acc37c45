/* cmd/remote.c: see remote.h. */
#include "cmd/remote.h"

#include <assert.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <zmq.h>

#include "base/log.h"
#include "base/xmalloc.h"
#include "proto/client.h"

/* The shortest interval between sends (ms), whatever the timeout. */
#define REMOTE_RESEND_MIN_MS 10.0

struct remote {
    void *own_zctx; /* made here, or NULL */
    struct client *c;
    char endpoint[1024];
    double timeout_ms;
    int patient;
    atomic_int *stop;
    uint32_t next_request;
    int lost; /* "no answer" said (patient), "answers again" not yet */
};

double remote_now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

struct remote *remote_new(void *zctx, const struct remote_opts *o, struct diag *d)
{
    struct remote *r = xcalloc(1, sizeof *r);
    snprintf(r->endpoint, sizeof r->endpoint, "%s", o->endpoint);
    r->timeout_ms = o->timeout_ms;
    r->patient = o->patient;
    r->stop = o->stop;
    r->next_request = 1;
    struct client_opts co = {o->endpoint, "tessera client", o->key, o->server_key, 0.0};
    if (!zctx && !(zctx = r->own_zctx = zmq_ctx_new())) {
        diag_set(d, DIAG_EIO, NULL, 0, "cannot create a ZeroMQ context");
        remote_destroy(&r);
        return NULL;
    }
    r->c = client_new(zctx, &co, d);
    if (!r->c)
        remote_destroy(&r);
    return r;
}

void remote_destroy(struct remote **rp)
{
    struct remote *r = *rp;
    if (!r)
        return;
    client_destroy(&r->c);
    if (r->own_zctx)
        zmq_ctx_term(r->own_zctx);
    free(r);
    *rp = NULL;
}

const char *remote_endpoint(const struct remote *r) { return r->endpoint; }

int remote_stopped(const struct remote *r) { return r->stop && atomic_load(r->stop); }

size_t remote_clean(const char *p, size_t len, char *out, size_t n)
{
    static const uint32_t least[5] = {0, 0, 0x80, 0x800, 0x10000}; /* no overlong forms */
    size_t o = 0, i = 0;
    while (i < len) {
        unsigned char c = (unsigned char)p[i];
        size_t k = c < 0x80 ? 1 : (c >> 5) == 6 ? 2 : (c >> 4) == 14 ? 3 : (c >> 3) == 30 ? 4 : 0;
        int ok = k > 0 && i + k <= len;
        uint32_t cp = k == 1 ? c : c & (0x7fu >> k);
        for (size_t j = 1; ok && j < k; j++) {
            ok = ((unsigned char)p[i + j] & 0xc0) == 0x80;
            cp = cp << 6 | ((unsigned char)p[i + j] & 0x3f);
        }
        ok = ok && cp >= least[k] && cp <= 0x10ffff && !(cp >= 0xd800 && cp <= 0xdfff);
        int shown = ok && cp >= 0x20 && !(cp >= 0x7f && cp < 0xa0);
        size_t w = shown ? k : 1;
        if (o + w >= n)
            break;
        if (shown)
            memcpy(out + o, p + i, k);
        else
            out[o] = '?';
        o += w;
        i += ok ? k : 1; /* a control character is one '?'; a stray byte too */
    }
    out[o] = '\0';
    return o;
}

/* ---- waiting ---------------------------------------------------------------- */

void remote_wait_start(const struct remote *r, struct remote_wait *w)
{
    w->start = remote_now_ms();
    w->interval = r->timeout_ms / 3 < REMOTE_RESEND_MS ? r->timeout_ms / 3 : REMOTE_RESEND_MS;
    if (w->interval < REMOTE_RESEND_MIN_MS)
        w->interval = REMOTE_RESEND_MIN_MS;
    w->next_send = w->start + w->interval;
    w->sends = 0;
}

long remote_wait_ms(const struct remote *r, const struct remote_wait *w)
{
    double now = remote_now_ms();
    double until = w->next_send;
    double give_up = w->start + r->timeout_ms;
    if (give_up > now && give_up < until)
        until = give_up;
    return until > now ? (long)(until - now) + 1 : 1;
}

int remote_wait_due(struct remote *r, struct remote_wait *w, struct diag *d)
{
    double now = remote_now_ms();
    if (now - w->start >= r->timeout_ms) {
        if (!r->patient)
            return diag_set(d, DIAG_EIO, NULL, 0, "no answer from %s within %g s", r->endpoint,
                            r->timeout_ms / 1e3);
        if (!r->lost)
            log_msg(LOG_WARN, "tessera: no answer from %s within %g s: trying until it answers",
                    r->endpoint, r->timeout_ms / 1e3);
        r->lost = 1;
    }
    if (now < w->next_send)
        return 0;
    w->sends++;
    w->interval = 2 * w->interval < REMOTE_RESEND_MAX_MS ? 2 * w->interval : REMOTE_RESEND_MAX_MS;
    w->next_send = now + w->interval;
    return 1;
}

void remote_renew(struct remote *r, const struct remote_wait *w)
{
    if (w->sends > 1) /* the first time on the same connection: a slow answer still arrives */
        client_reconnect(r->c);
}

/* ---- messages ---------------------------------------------------------------- */

void remote_send(struct remote *r, const struct msg *m) { (void)client_send(r->c, m); }

void remote_drop_unsent(struct remote *r) { client_drop_outbox(r->c); }

/* One message if one waits: 1, 0, or a negative code (*d). */
static int s_take(struct remote *r, struct link_in *in, struct diag *d)
{
    struct diag md;
    diag_clear(&md);
    int got = client_recv(r->c, in, &md);
    if (got == 1) {
        if (r->lost)
            log_msg(LOG_WARN, "tessera: %s answers again", r->endpoint);
        r->lost = 0;
        return 1;
    }
    link_in_release(in); /* after 0 too: link_recv holds a frame either way */
    if (got == DIAG_EINPUT)
        return diag_set(d, DIAG_EIO, NULL, 0, "%s sent a message that does not decode: %s",
                        r->endpoint, md.msg);
    if (got < 0)
        return diag_set(d, DIAG_EIO, NULL, 0, "cannot receive from %s: %s", r->endpoint, md.msg);
    return 0;
}

int remote_next(struct remote *r, long wait_ms, struct link_in *in, struct diag *d)
{
    double until = remote_now_ms() + (double)wait_ms;
    for (;;) {
        int got = s_take(r, in, d);
        if (got != 0)
            return got;
        if (remote_stopped(r))
            return diag_set(d, DIAG_EIO, NULL, 0, "interrupted");
        double now = remote_now_ms();
        if (now >= until)
            return 0;
        long ms = (long)(until - now) + 1;
        (void)client_wait(r->c, NULL, 0, ms < REMOTE_STOP_POLL_MS ? ms : REMOTE_STOP_POLL_MS);
        struct diag ed;
        diag_clear(&ed);
        if (client_event(r->c, &ed) == CLIENT_REFUSED)
            return diag_set(d, ed.code ? ed.code : DIAG_EAUTH, NULL, 0, "%s: %s", r->endpoint,
                            ed.msg);
    }
}

static void s_set_request(struct msg *m, uint32_t n)
{
    switch (m->type) {
    case MSG_SUBMIT:
        m->u.submit.request = n;
        break;
    case MSG_QUERY:
        m->u.query.request = n;
        break;
    case MSG_CONTROL:
        m->u.control.request = n;
        break;
    case MSG_GET:
        m->u.get.request = n;
        break;
    default:
        assert(!"remote_call: not a request");
    }
}

/* The request number a reply answers, or 0 when it answers none. */
static uint64_t s_reply_to(const struct msg *m)
{
    switch (m->type) {
    case MSG_NEED:
        return m->u.need.request;
    case MSG_JOBS:
        return m->u.jobs.request;
    case MSG_WORKERS:
        return m->u.workers.request;
    case MSG_IMAGES:
        return m->u.images.request;
    case MSG_DATA:
        return m->u.data.request;
    case MSG_ERROR:
        return m->u.error.lease;
    default:
        return 0;
    }
}

static int s_known_code(int code)
{
    switch (code) {
#define REMOTE_X_KNOWN(name, value, text, status) \
    case value:                                   \
        return code != DIAG_OK;
        DIAG_CODES(REMOTE_X_KNOWN)
#undef REMOTE_X_KNOWN
    }
    return 0;
}

/* An ERROR reply as the caller's diagnostic: its code (one not in the table
 * is DIAG_EINTERNAL) and its text made safe to print. Returns 2. */
static int s_error(const struct msg *m, struct diag *d)
{
    int code = -(int)m->u.error.code;
    if (!s_known_code(code))
        code = DIAG_EINTERNAL;
    char text[DIAG_MSG_MAX];
    remote_clean(m->u.error.text.p, m->u.error.text.len, text, sizeof text);
    diag_set(d, code, NULL, 0, "%s", text[0] ? text : diag_strerror(code));
    return 2;
}

/* A message in while waiting for request n (req): 1 it is the reply (kept in
 * *in), 0 it is not (released), 2 an ERROR (released), or a negative code
 * (released). */
static int s_match(const struct remote *r, const struct msg *req, uint32_t n, unsigned replies,
                   struct link_in *in, struct diag *d)
{
    if (s_reply_to(&in->m) != n) {
        link_in_release(in); /* a late answer to an earlier request, or a STORED */
        return 0;
    }
    int rc = 1;
    if (in->m.type == MSG_ERROR)
        rc = s_error(&in->m, d);
    else if (!(replies & REMOTE_REPLY(in->m.type)))
        rc = diag_set(d, DIAG_EIO, NULL, 0, "%s answered %s with %s", r->endpoint,
                      msg_type_name(req->type), msg_type_name(in->m.type));
    if (rc != 1)
        link_in_release(in);
    return rc;
}

int remote_call(struct remote *r, struct msg *req, unsigned replies, struct link_in *in,
                struct diag *d)
{
    uint32_t n = r->next_request++;
    s_set_request(req, n);
    int idempotent = req->type != MSG_CONTROL;
    if (client_send(r->c, req) != 0)
        return diag_set(d, DIAG_EIO, NULL, 0, "cannot send to %s", r->endpoint);
    struct remote_wait w;
    remote_wait_start(r, &w);
    for (;;) {
        int got = remote_next(r, remote_wait_ms(r, &w), in, d);
        if (got < 0)
            return got;
        if (got == 1) {
            int rc = s_match(r, req, n, replies, in, d);
            if (rc != 0)
                return rc == 1 ? 0 : rc == 2 ? 1 : rc;
            continue;
        }
        int due = remote_wait_due(r, &w, d);
        if (due < 0)
            return due;
        if (due && idempotent) {
            remote_renew(r, &w);
            if (client_outbox(r->c) == 0) /* else it still waits for a connection */
                (void)client_send(r->c, req);
        }
    }
}
