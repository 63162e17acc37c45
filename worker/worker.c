/* worker/worker.c: see worker.h and proto/PROTOCOL.md (the conversation). */
#include "worker/worker.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "base/log.h"
#include "base/xmalloc.h"
#include "core/integrator.h"
#include "proto/client.h"
#include "proto/link.h"
#include "proto/msg.h"
#include "worker/cache.h"
#include "worker/fetch.h"
#include "worker/pool.h"

/* A tile in the render pool, and its RESULT once rendered. */
struct s_job {
    struct pool_job pj;
    struct link_frame result; /* encoded on the render thread (s_encode_result) */
    uint64_t lease;
    uint64_t session;
    uint8_t scene[PROTO_HASH_SIZE];
    uint32_t x, y, w, h;
};

struct s_worker {
    const struct worker_opts *o;
    struct client *link;
    struct pool *pool;
    struct cache *cache;
    struct fetch *fetch;
    char name[256];
    int welcomed;
    uint64_t session, sessions_begun;
    uint32_t heartbeat_ms, timeout_ms;
    double last_send, last_recv, last_hello;
    double hello_after;      /* no HELLO before this time (after a GOODBYE) */
    int said_goodbye;        /* "shutting down" was sent */
    double hello_fast_until; /* retry HELLO every WORKER_HELLO_FAST_MS until then */
    int bad_in_row;
    int done;
    int in_flight;         /* jobs in the pool */
    int in_flight_session; /* of them, this session's (what its credit covers) */
    uint32_t credit;       /* tiles granted to the coordinator this session */
    double tile_ms;        /* running mean of this session's tile render times */
};

static double s_now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

/* ---- sending ------------------------------------------------------------------ */

/* In the session, in order; what the socket cannot take waits in the outbox. */
static void s_send(struct s_worker *W, const struct msg *m)
{
    if (client_send(W->link, m) == 0)
        W->last_send = s_now_ms();
}

static void s_fetch_send(void *ctx, const struct msg *m)
{
    struct s_worker *W = ctx;
    if (W->welcomed)
        s_send(W, m);
}

static void s_send_hello(struct s_worker *W)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_HELLO;
    m.u.hello.version_min = PROTO_VERSION;
    m.u.hello.version_max = PROTO_VERSION;
    m.u.hello.threads = (uint32_t)pool_threads(W->pool);
    m.u.hello.name.p = W->name;
    m.u.hello.name.len = (uint16_t)strlen(W->name);
    if (client_try_send(W->link, &m) == 0) /* not queued: resent on its timer */
        W->hello_fast_until = 0;
    W->last_hello = s_now_ms();
}

static void s_send_error(struct s_worker *W, uint64_t lease, int code, const char *text)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_ERROR;
    m.u.error.lease = lease;
    m.u.error.code = (uint32_t)(-code);
    size_t n = strlen(text);
    m.u.error.text.p = text;
    m.u.error.text.len = (uint16_t)(n > PROTO_MAX_STRING ? PROTO_MAX_STRING : n);
    s_send(W, &m);
}

static void s_send_credit(struct s_worker *W, uint32_t tiles)
{
    struct msg c;
    memset(&c, 0, sizeof c);
    c.type = MSG_CREDIT;
    c.u.credit.tiles = tiles;
    s_send(W, &c);
}

/* A new session starts from nothing: waiting tiles and queued messages
 * belonged to the old one, whose tiles still in the pool finish and are dropped. */
static void s_reset_session(struct s_worker *W, const char *why)
{
    if (W->welcomed)
        log_msg(LOG_INFO, "worker %s: session ended (%s)", W->name, why);
    W->welcomed = 0;
    fetch_reset(W->fetch);
    client_drop_outbox(W->link);
    W->bad_in_row = 0;
    W->last_hello = 0;
    W->credit = 0;
    W->tile_ms = 0.0;
    W->in_flight_session = 0;
}

/* ---- tiles -------------------------------------------------------------------- */

/* pool_job.after, on the render thread: the RESULT is encoded while the tile's
 * pixels are in this thread's cache and in the thread's own buffer (pool.h),
 * which the next job reuses. The loop drops it if its session has ended. */
static void s_encode_result(struct pool_job *pj)
{
    struct s_job *j = pj->user;
    size_t n = (size_t)3 * j->w * j->h;
    /* the protocol carries finite, non-negative radiance; these map to the
     * same 8-bit values the originals would */
    for (size_t i = 0; i < n; i++) { /* branch-free: it vectorises */
        float f = pj->rgb[i];
        f = f >= 0.0f ? f : 0.0f;                /* negative, -0 and NaN */
        pj->rgb[i] = f < INFINITY ? f : 3.0e38f; /* +inf */
    }
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_RESULT;
    m.u.result.lease = j->lease;
    m.u.result.x = j->x, m.u.result.y = j->y, m.u.result.w = j->w, m.u.result.h = j->h;
    m.u.result.rays = pj->stats.primary_rays + pj->stats.secondary_rays + pj->stats.shadow_rays;
    m.u.result.render_us = (uint32_t)(pj->render_ms * 1e3);
    m.u.result.pixels = pj->rgb;
    link_frame_encode(&m, &j->result);
}

static void s_submit(struct s_worker *W, const struct msg *t, struct scene *s)
{
    struct s_job *j = xcalloc(1, sizeof *j);
    j->pj.scene = s; /* rgb NULL: the render thread's own buffer */
    j->pj.tile.camera = (int)t->u.tile.camera;
    j->pj.tile.x = (int)t->u.tile.x;
    j->pj.tile.y = (int)t->u.tile.y;
    j->pj.tile.w = (int)t->u.tile.w;
    j->pj.tile.h = (int)t->u.tile.h;
    j->pj.tile.flags = t->u.tile.flags & PROTO_TILE_CULL ? INTEGRATOR_CULL_BACK : 0;
    j->pj.user = j;
    j->pj.after = s_encode_result;
    j->lease = t->u.tile.lease;
    j->session = W->session;
    memcpy(j->scene, t->u.tile.scene, PROTO_HASH_SIZE);
    j->x = t->u.tile.x, j->y = t->u.tile.y, j->w = t->u.tile.w, j->h = t->u.tile.h;
    W->in_flight++;
    W->in_flight_session++;
    pool_push(W->pool, &j->pj);
}

/* A TILE (new, or one that waited for its scene). */
static void s_start_tile(void *ctx, const struct msg *t)
{
    struct s_worker *W = ctx;
    struct scene *s = NULL;
    struct diag err;
    diag_clear(&err);
    switch (fetch_tile(W->fetch, t, W->session, &s, &err)) {
    case FETCH_READY:
        s_submit(W, t, s);
        break;
    case FETCH_FULL:
        s_send_error(W, t->u.tile.lease, DIAG_ELIMIT, "too many scenes at once");
        break;
    case FETCH_FAILED: {
        char msg[DIAG_FILE_MAX + DIAG_MSG_MAX];
        diag_format(&err, msg, sizeof msg);
        s_send_error(W, t->u.tile.lease, err.code, msg);
        break;
    }
    default: /* it waits for its scene */
        break;
    }
}

/* Credit follows tile time: cheap tiles would leave the render threads waiting
 * for the round trip, so while tiles take less than WORKER_QUEUE_MS /
 * WORKER_CREDIT_PER_THREAD the worker grants more, up to
 * WORKER_MAX_CREDIT_PER_THREAD per thread. It never takes credit back within a
 * session (that would take refusals, and tiles bounced between workers). */
static void s_adapt_credit(struct s_worker *W, double ms)
{
    W->tile_ms = W->tile_ms > 0.0
                     ? (1.0 - WORKER_TILE_MS_WEIGHT) * W->tile_ms + WORKER_TILE_MS_WEIGHT * ms
                     : ms;
    uint32_t threads = (uint32_t)pool_threads(W->pool);
    double per_thread = WORKER_QUEUE_MS / (W->tile_ms > 1e-3 ? W->tile_ms : 1e-3);
    uint32_t want = per_thread >= WORKER_MAX_CREDIT_PER_THREAD ? WORKER_MAX_CREDIT_PER_THREAD
                    : per_thread <= WORKER_CREDIT_PER_THREAD   ? WORKER_CREDIT_PER_THREAD
                                                               : (uint32_t)per_thread;
    want *= threads;
    if (want >= W->credit + threads) {
        s_send_credit(W, want - W->credit);
        W->credit = want;
    }
}

/* Rendered tiles: their RESULTs go (in order; the outbox keeps what the
 * socket cannot take now). */
static void s_on_results(struct s_worker *W)
{
    struct pool_job *pj;
    while ((pj = pool_pop(W->pool, 0)) != NULL) {
        struct s_job *j = pj->user;
        W->in_flight--;
        if (j->session == W->session && W->in_flight_session > 0)
            W->in_flight_session--;
        if (W->welcomed && j->session == W->session) {
            if (client_send_frame(W->link, &j->result) == 0)
                W->last_send = s_now_ms();
            s_adapt_credit(W, pj->render_ms);
        } else {
            link_frame_free(&j->result); /* another session's */
        }
        cache_scene_release(W->cache, j->scene);
        free(j);
    }
}

/* ---- the conversation ------------------------------------------------------------ */

static void s_on_welcome(struct s_worker *W, const struct msg *m)
{
    if (W->welcomed)
        return;
    W->welcomed = 1;
    /* a number of our own per session: a coordinator's session id is the
     * same across our reconnects to it */
    W->session = ++W->sessions_begun;
    W->heartbeat_ms = m->u.welcome.heartbeat_ms;
    W->timeout_ms = m->u.welcome.timeout_ms;
    log_msg(LOG_INFO, "worker %s: connected", W->name);
    W->credit = (uint32_t)(WORKER_CREDIT_PER_THREAD * pool_threads(W->pool));
    s_send_credit(W, W->credit);
}

static void s_on_message(struct s_worker *W, struct link_in *in)
{
    const struct msg *m = &in->m;
    W->last_recv = s_now_ms();
    W->bad_in_row = 0;
    int rendering = W->in_flight > 0;
    switch (m->type) {
    case MSG_WELCOME:
        s_on_welcome(W, m);
        break;
    case MSG_TILE:
        if (!W->welcomed)
            break;
        if ((uint32_t)(W->in_flight_session + fetch_waiting(W->fetch)) >= W->credit) {
            /* more work than it asked for: refused, so memory stays bounded */
            log_msg(LOG_INFO, "worker %s: refused a tile beyond its credit", W->name);
            s_send_error(W, m->u.tile.lease, DIAG_ELIMIT, "a tile beyond the credit granted");
            break;
        }
        s_start_tile(W, m);
        break;
    case MSG_MANIFEST:
        if (W->welcomed)
            fetch_on_manifest(W->fetch, in, rendering);
        break;
    case MSG_BLOB:
        if (W->welcomed)
            fetch_on_blob(W->fetch, in, rendering);
        break;
    case MSG_HEARTBEAT:
        break;
    case MSG_ERROR:
        if (m->u.error.lease == 0) /* not (or no longer) known to the coordinator */
            s_reset_session(W, "the coordinator does not know this worker");
        break;
    case MSG_GOODBYE: {
        char why[PROTO_MAX_STRING + 64];
        snprintf(why, sizeof why, "the coordinator said goodbye: %.*s",
                 (int)m->u.goodbye.reason.len, m->u.goodbye.reason.p);
        for (char *p = why; *p; p++)
            if ((unsigned char)*p < 0x20)
                *p = '?';
        s_reset_session(W, why);
        /* the next job (or a coordinator that changed its mind) in a while */
        W->hello_after = s_now_ms() + WORKER_RETRY_MS;
        if (W->o->once)
            W->done = 1;
        break;
    }
    default:
        log_msg(LOG_INFO, "worker %s: ignored an unexpected %s message", W->name,
                msg_type_name(m->type));
        break;
    }
}

static void s_read_messages(struct s_worker *W)
{
    for (int k = 0; k < 1000; k++) {
        struct link_in in;
        struct diag md;
        diag_clear(&md);
        int got = client_recv(W->link, &in, &md);
        if (got == 1) {
            s_on_message(W, &in);
        } else if (got < 0 && md.code == DIAG_EINPUT) {
            log_msg(LOG_INFO, "worker %s: dropped a malformed message: %s", W->name, md.msg);
            if (++W->bad_in_row >= WORKER_MAX_BAD)
                s_reset_session(W, "too many malformed messages");
        }
        link_in_release(&in);
        if (got == 0 || got == DIAG_EIO)
            break;
    }
}

/* HELLO until WELCOME, heartbeats, and a new session and connection when the
 * coordinator has gone silent. */
static void s_timers(struct s_worker *W, double now)
{
    int fast = !W->welcomed && now < W->hello_fast_until;
    if (!W->welcomed && now >= W->hello_after && client_up(W->link) &&
        now - W->last_hello >= (fast ? WORKER_HELLO_FAST_MS : WORKER_HELLO_MS))
        s_send_hello(W);
    if (W->welcomed && now - W->last_send >= W->heartbeat_ms) {
        struct msg hb;
        memset(&hb, 0, sizeof hb);
        hb.type = MSG_HEARTBEAT;
        if (client_try_send(W->link, &hb) == 0)
            W->last_send = now;
    }
    if (W->welcomed && now - W->last_recv > W->timeout_ms) {
        s_reset_session(W, "the coordinator went silent");
        /* and a fresh connection: the old one may be dead without TCP knowing */
        client_reconnect(W->link);
    }
}

/* ---- the run -------------------------------------------------------------------- */

/* worker_opts.warm, on the render threads: the built-in scene in row bands, two
 * per thread, into the threads' own pixel buffers (pool.h), which are thereby
 * mapped for the first leases. */
static void s_warm_up(struct s_worker *W)
{
    double t0 = s_now_ms();
    int n = pool_threads(W->pool);
    struct diag d;
    diag_clear(&d);
    struct scene *s = fetch_warm_scene(n, &d);
    if (!s) {
        log_msg(LOG_INFO, "worker %s: no warm-up: %s", W->name, d.msg);
        return;
    }
    const struct camera *c = &s->cameras[0];
    int bands = 2 * n, bh = (c->height + bands - 1) / bands, pushed = 0;
    struct pool_job *jobs = xcalloc((size_t)bands, sizeof *jobs);
    for (int k = 0; k < bands && k * bh < c->height; k++) {
        struct pool_job *j = &jobs[k];
        j->scene = s;
        j->tile.x = 0, j->tile.y = k * bh, j->tile.w = c->width;
        j->tile.h = c->height - k * bh < bh ? c->height - k * bh : bh;
        pool_push(W->pool, j);
        pushed++;
    }
    for (int k = 0; k < pushed; k++)
        (void)pool_pop(W->pool, -1);
    free(jobs);
    scene_destroy(&s);
    log_msg(LOG_INFO, "worker %s: warmed up in %.1f ms", W->name, s_now_ms() - t0);
}

static void s_default_name(char *out, size_t n)
{
    char host[128] = "worker";
    gethostname(host, sizeof host - 1);
    host[sizeof host - 1] = '\0';
    snprintf(out, n, "%s:%ld", host, (long)getpid());
}

/* The loop: until stopped, refused, or (once) the job is done. */
static int s_loop(struct s_worker *W, struct diag *d)
{
    const struct worker_opts *o = W->o;
    double last_turn = s_now_ms();
    while (!W->done && !(o->stop && *o->stop)) {
        double now = s_now_ms();
        if (now - last_turn > WORKER_STALL_MS) /* this process was not running: */
            W->last_recv += now - last_turn;   /* the coordinator could not be heard */
        last_turn = now;
        s_timers(W, now);
        long timeout = W->welcomed ? (long)(W->heartbeat_ms / 2) : WORKER_HELLO_MS / 2;
        if (!W->welcomed && now < W->hello_fast_until)
            timeout = WORKER_HELLO_FAST_MS;
        if (timeout > 100)
            timeout = 100; /* bounds the delay before noticing *stop */
        int fds[2] = {pool_fd(W->pool), fetch_fd(W->fetch)};
        unsigned ready = client_wait(W->link, fds, 2, timeout);
        int ev = client_event(W->link, d);
        if (ev == CLIENT_REFUSED)
            return d->code;
        if (ev == CLIENT_UP && !W->welcomed) /* say HELLO now, not at the next tick */
            W->hello_fast_until = s_now_ms() + WORKER_HELLO_FAST_WINDOW_MS;
        if (ready & CLIENT_IN)
            s_read_messages(W);
        s_on_results(W);
        if (ready & (1u << 2))
            fetch_loaded(W->fetch, W->session, W->in_flight > 0, s_start_tile, W);
    }
    if (W->welcomed) {
        struct msg gb;
        memset(&gb, 0, sizeof gb);
        gb.type = MSG_GOODBYE;
        gb.u.goodbye.reason.p = "shutting down";
        gb.u.goodbye.reason.len = 13;
        s_send(W, &gb);
        W->said_goodbye = 1;
    }
    return 0;
}

int worker_run(void *zctx, const struct worker_opts *o, struct diag *d)
{
    struct s_worker W;
    memset(&W, 0, sizeof W);
    W.o = o;
    if (o->name)
        snprintf(W.name, sizeof W.name, "%s", o->name);
    else
        s_default_name(W.name, sizeof W.name);
    int rc = 0;
    struct fetch_ops ops = {&W, s_fetch_send};
    struct client_opts co = {o->endpoint, W.name, o->key, o->server_key, o->patient_after_ms};
    if (!(W.cache = cache_new(o->cache_dir, d)))
        return d->code;
    if (!(W.pool = pool_new(o->threads))) {
        rc = diag_set(d, DIAG_EINTERNAL, NULL, 0, "cannot start render threads");
        goto out;
    }
    if (o->warm)
        s_warm_up(&W);
    if (!(W.fetch = fetch_new(W.name, W.cache, pool_threads(W.pool), o->warm, &ops, d)) ||
        !(W.link = client_new(zctx, &co, d))) {
        rc = d->code;
        goto out;
    }
    rc = s_loop(&W, d);
out:
    /* a GOODBYE gets its moment to leave: its tiles go back to the queue at once,
     * not after the coordinator's timeout */
    client_destroy_flush(&W.link, W.said_goodbye ? WORKER_GOODBYE_LINGER_MS : 0);
    /* the jobs still in the pool finish (a tile each) and are freed */
    while (W.in_flight > 0) {
        struct s_job *j = pool_pop(W.pool, -1)->user;
        W.in_flight--;
        cache_scene_release(W.cache, j->scene);
        link_frame_free(&j->result);
        free(j);
    }
    pool_destroy(&W.pool);
    fetch_destroy(&W.fetch);
    cache_destroy(&W.cache);
    return rc;
}
