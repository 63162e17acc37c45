/* worker/worker.c: see worker.h and proto/PROTOCOL.md (the conversation). */
#include "worker/worker.h"

#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/eventfd.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>
#include <zmq.h>

#include "core/integrator.h"
#include "core/scene_xml.h"
#include "base/xmalloc.h"
#include "proto/link.h"
#include "proto/msg.h"
#include "proto/security.h"
#include "worker/cache.h"
#include "worker/pool.h"

/* ---- the loader thread: builds scenes off the loop ------------------------- */

enum { S_FETCH_MANIFEST, S_FETCH_BLOBS, S_LOADING, S_READY, S_FAILED };

struct s_pscene {
    uint8_t hash[PROTO_HASH_SIZE];
    int state; /* the loop thread's alone: a loader reports in loaded_rc */
    uint8_t *manifest_bytes; /* our copy of the MANIFEST frame */
    size_t manifest_len;
    struct msg manifest; /* decoded from manifest_bytes */
    int have_manifest;
    struct diag err; /* S_FAILED */
    double build_ms;
    struct s_pscene *next_load; /* loader queue link */
    struct s_pscene *next_done; /* finished list link, while in_done */
    int in_done;
    int loaded_rc; /* the loader's result, under s_loader.mu; state follows it in s_on_loaded */
    int refetches; /* times its blobs were found gone (CACHE_REFETCH) and fetched again */
    int held; /* the cache holds its scene for the tiles that wait (cache_build_scene) */
};

/* Two loader threads: one loads while tiles render (behind them, niced), the
 * other when nothing does (the render threads wait for it: at full
 * priority). A nice value cannot be lowered again without privilege, so the
 * choice is made per load, by the thread it goes to (worker.h). */
enum { S_LOAD_NOW, S_LOAD_BEHIND, S_LOADERS };

struct s_loader;
struct s_loader_thread {
    struct s_loader *L;
    int which;
    pthread_t th;
    int started;
};

struct s_loader {
    struct s_loader_thread t[S_LOADERS];
    pthread_mutex_t mu;
    pthread_cond_t cv[S_LOADERS];
    struct s_pscene *todo[S_LOADERS], *done_head;
    int stop;
    int efd;
    struct cache *cache;
    int nthreads;
    int warm; /* worker_opts.warm */
};

/* What a warm worker builds and renders before it connects (worker_opts.warm):
 * every kind of object and material the tracer has, in a few hundred pixels. */
static const char s_warm_xml[] =
    "<Scene><MaxRecursionDepth>3</MaxRecursionDepth><BackgroundColor>20 30 40</BackgroundColor>"
    "<Cameras><Camera id=\"1\"><Position>0 0.5 2</Position><Gaze>0 -0.1 -1</Gaze>"
    "<Up>0 1 0</Up><NearPlane>-1 1 -0.75 0.75</NearPlane><NearDistance>1.2</NearDistance>"
    "<ImageResolution>32 24</ImageResolution><ImageName>warm.png</ImageName></Camera>"
    "</Cameras><Lights><AmbientLight>25 25 25</AmbientLight><PointLight id=\"1\">"
    "<Position>2 4 0</Position><Intensity>20000 20000 20000</Intensity></PointLight>"
    "</Lights><Materials><Material id=\"1\"><AmbientReflectance>1 1 1</AmbientReflectance>"
    "<DiffuseReflectance>0.6 0.6 0.6</DiffuseReflectance><SpecularReflectance>0.3 0.3 0.3"
    "</SpecularReflectance><PhongExponent>20</PhongExponent></Material>"
    "<Material id=\"2\" type=\"mirror\"><AmbientReflectance>0.1 0.1 0.1</AmbientReflectance>"
    "<DiffuseReflectance>0.1 0.1 0.2</DiffuseReflectance><SpecularReflectance>0.5 0.5 0.5"
    "</SpecularReflectance><MirrorReflectance>0.7 0.7 0.7</MirrorReflectance></Material>"
    "<Material id=\"3\" type=\"dielectric\"><AmbientReflectance>0 0 0</AmbientReflectance>"
    "<DiffuseReflectance>0 0 0</DiffuseReflectance><SpecularReflectance>0 0 0"
    "</SpecularReflectance><AbsorptionCoefficient>0.01 0.01 0.01</AbsorptionCoefficient>"
    "<RefractionIndex>1.5</RefractionIndex></Material></Materials><Transformations>"
    "<Translation id=\"1\">0.5 0 0</Translation><Scaling id=\"1\">1 0.5 1</Scaling>"
    "<Rotation id=\"1\">30 0 1 0</Rotation></Transformations><VertexData>-5 -1 2 5 -1 2 "
    "5 -1 -10 -5 -1 -10 -1 0 -4 1.2 0.3 -5 -1.5 0 -6 -0.5 -0.5 -3</VertexData><Objects>"
    "<Mesh id=\"1\"><Material>1</Material><Faces>1 2 3 1 3 4</Faces></Mesh>"
    "<Mesh id=\"2\" shadingMode=\"smooth\"><Material>2</Material>"
    "<Transformations>r1</Transformations><Faces>5 6 7 5 7 8 6 7 8</Faces></Mesh>"
    "<MeshInstance id=\"3\" baseMeshId=\"2\"><Material>1</Material>"
    "<Transformations>s1 t1</Transformations></MeshInstance><Triangle id=\"1\">"
    "<Material>1</Material><Indices>5 6 7</Indices></Triangle><Sphere id=\"1\">"
    "<Material>3</Material><Center>5</Center><Radius>0.6</Radius></Sphere>"
    "<Sphere id=\"2\"><Material>1</Material><Center>8</Center><Radius>0.3</Radius>"
    "<Transformations>s1</Transformations></Sphere></Objects></Scene>";

static struct scene *s_warm_scene(int nthreads, struct diag *d)
{
    struct scene *s = scene_xml_parse(s_warm_xml, sizeof s_warm_xml - 1, "warm-up", NULL, NULL, d);
    if (s && scene_commit(s, nthreads, d) != 0)
        scene_destroy(&s);
    return s; /* NULL: no warm-up, nothing else changes */
}

static void *s_loader_main(void *arg)
{
    struct s_loader_thread *self = arg;
    struct s_loader *L = self->L;
    int k = self->which;
    pthread_setname_np(pthread_self(), k == S_LOAD_BEHIND ? "tessera-load" : "tessera-load-fg");
    /* advice: at the default priority the thread keeps loading */
    if (k == S_LOAD_BEHIND)
        (void)setpriority(PRIO_PROCESS, (id_t)gettid(), WORKER_LOADER_NICE);
    if (L->warm) { /* this thread's heap and the parser's code, before a job needs them */
        struct diag d;
        diag_clear(&d);
        struct scene *s = s_warm_scene(1, &d);
        scene_destroy(&s);
    }
    pthread_mutex_lock(&L->mu);
    for (;;) {
        while (!L->todo[k] && !L->stop)
            pthread_cond_wait(&L->cv[k], &L->mu);
        if (L->stop)
            break;
        struct s_pscene *p = L->todo[k];
        L->todo[k] = p->next_load;
        pthread_mutex_unlock(&L->mu);
        diag_clear(&p->err);
        struct timespec t0, t1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        int rc = cache_build_scene(L->cache, &p->manifest, L->nthreads, &p->err);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        p->build_ms = (t1.tv_sec - t0.tv_sec) * 1e3 + (t1.tv_nsec - t0.tv_nsec) * 1e-6;
        pthread_mutex_lock(&L->mu);
        p->loaded_rc = rc;
        if (rc == 0 && p->held)
            cache_scene_release(L->cache, p->hash); /* already held once */
        else if (rc == 0)
            p->held = 1;
        if (!p->in_done) { /* a record is on the finished list once */
            p->in_done = 1;
            p->next_done = L->done_head;
            L->done_head = p;
        }
        uint64_t one = 1;
        ssize_t w = write(L->efd, &one, sizeof one);
        (void)w;
    }
    pthread_mutex_unlock(&L->mu);
    return NULL;
}

/* ---- worker state ------------------------------------------------------------ */

struct s_job {
    struct pool_job pj;
    struct link_frame result; /* the RESULT, encoded on the render thread (s_encode_result) */
    uint64_t lease;
    uint64_t session;
    uint8_t scene[PROTO_HASH_SIZE];
    uint32_t x, y, w, h;
};

struct s_wait {
    struct msg tile; /* a TILE (no pointers into frames) */
    uint64_t session;
};

struct s_worker {
    const struct worker_opts *o;
    void *sock;
    struct pool *pool;
    struct cache *cache;
    struct s_loader L;
    char name[256];
    int welcomed;
    uint64_t session;
    uint32_t heartbeat_ms, timeout_ms;
    double last_send, last_recv, last_hello;
    int bad_in_row;
    int done;
    struct s_pscene **pscenes;
    int npscenes;
    uint8_t (*requested)[PROTO_HASH_SIZE]; /* blobs asked for and not yet received */
    int nrequested;
    struct s_wait *waits;
    int nwaits;
    int in_flight; /* jobs in the pool */
    int in_flight_session; /* of them, this session's (what its credit covers) */
    uint32_t credit; /* tiles granted to the coordinator this session */
    double tile_ms;  /* running mean of this session's tile render times */
    uint64_t sessions_begun;
    double hello_after; /* no HELLO before this time (after a GOODBYE) */
    double hello_fast_until; /* retry HELLO every WORKER_HELLO_FAST_MS until then */
    /* the connection's handshake, watched to tell a refused worker */
    void *monitor;
    int connecting; /* connected, handshake not yet done */
    double reconnect_at; /* connect again then (a connection met itself), or 0 */
    double alone_since;  /* no connection since then (0: one is up; see WORKER_PATIENT_AFTER_MS) */
    int patient;         /* connections made now retry slowly (link_set_patient) */
    int patient_link;    /* the connection that is up was made patient */
    int drop_first;      /* at reconnect_at, drop the connection before making it again */
    uint64_t self_met;   /* connections that met themselves */
    int hs_counted; /* this connection's failure is counted */
    double hs_last_failure;
    int hs_failures; /* in a row */
    int failed; /* stop: the coordinator will not let us in (fail set) */
    struct diag fail;
};

static double s_now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

#define S_STR2(x) #x
#define S_STR(x) S_STR2(x)

static void s_log(struct s_worker *W, const char *fmt, const char *a, const char *b)
{
    if (W->o->verbose)
        fprintf(stderr, fmt, W->name, a ? a : "", b ? b : "");
}

/* Sends an encoded frame (emptied either way). */
static int s_send_frame(struct s_worker *W, struct link_frame *f)
{
    struct diag d;
    diag_clear(&d);
    int rc = link_send_frame(W->sock, NULL, 0, f, &d);
    if (rc == 0)
        W->last_send = s_now_ms();
    return rc;
}

static int s_send(struct s_worker *W, const struct msg *m)
{
    struct link_frame f;
    link_frame_encode(m, &f);
    return s_send_frame(W, &f);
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
    double now = s_now_ms();
    if (s_send(W, &m) == 0)
        W->hello_fast_until = 0; /* sent: WORKER_HELLO_MS paces any resend */
    W->last_hello = now;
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

static void s_send_fetch(struct s_worker *W, const uint8_t *hash)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_FETCH;
    memcpy(m.u.fetch.hash, hash, PROTO_HASH_SIZE);
    s_send(W, &m);
}

/* A new session starts from nothing: waiting tiles belong to the old one. */
static void s_reset_session(struct s_worker *W, const char *why)
{
    if (W->welcomed)
        s_log(W, "worker %s: session ended (%s%s)\n", why, NULL);
    W->welcomed = 0;
    W->nwaits = 0;
    W->nrequested = 0;
    W->bad_in_row = 0;
    W->last_hello = 0;
    W->credit = 0;
    W->tile_ms = 0.0;
    W->in_flight_session = 0; /* the old session's tiles finish and are dropped */
}

static struct s_pscene *s_pscene(struct s_worker *W, const uint8_t *hash)
{
    for (int i = 0; i < W->npscenes; i++)
        if (!memcmp(W->pscenes[i]->hash, hash, PROTO_HASH_SIZE))
            return W->pscenes[i];
    return NULL;
}

/* Drops the record of one settled scene (built or failed, no tile waiting
 * for it) to make room; 0 if every record is in use. */
static int s_forget_a_scene(struct s_worker *W)
{
    for (int i = 0; i < W->npscenes; i++) {
        struct s_pscene *p = W->pscenes[i];
        if (p->state != S_READY && p->state != S_FAILED)
            continue;
        pthread_mutex_lock(&W->L.mu);
        int pending = p->in_done || p->held; /* the loop has not taken it back yet */
        pthread_mutex_unlock(&W->L.mu);
        if (pending)
            continue;
        int waited = 0;
        for (int k = 0; k < W->nwaits && !waited; k++)
            waited = !memcmp(W->waits[k].tile.u.tile.scene, p->hash, PROTO_HASH_SIZE);
        if (waited)
            continue;
        if (p->have_manifest)
            msg_release(&p->manifest);
        free(p->manifest_bytes);
        free(p);
        memmove(&W->pscenes[i], &W->pscenes[i + 1], (size_t)(W->npscenes - i - 1) * sizeof *W->pscenes);
        W->npscenes--;
        return 1;
    }
    return 0;
}

/* worker_opts.warm, on the render threads: the built-in scene in row bands,
 * two per thread, into the threads' own pixel buffers (pool.h), which are
 * thereby mapped for the first leases. */
static void s_warm_up(struct s_worker *W)
{
    double t0 = s_now_ms();
    int n = pool_threads(W->pool);
    struct diag d;
    diag_clear(&d);
    struct scene *s = s_warm_scene(n, &d);
    int warmed = s != NULL;
    if (!s)
        s_log(W, "worker %s: no warm-up: %s%s\n", d.msg, NULL); /* a bug, but no reason to stop */
    if (s) {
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
    }
    if (warmed) {
        char ms[32];
        snprintf(ms, sizeof ms, "%.1f", s_now_ms() - t0);
        s_log(W, "worker %s: warmed up in %s ms%s\n", ms, NULL);
    }
}

/* pool_job.after, on the render thread: the RESULT is encoded while the tile's
 * pixels are in this thread's cache (the loop thread, on another core, only
 * sends it) and in the thread's own buffer (pool.h), which the next job
 * reuses. The loop thread drops the RESULT if its session has ended
 * meanwhile. */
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
    struct s_job *j = xmalloc(sizeof *j);
    memset(j, 0, sizeof *j);
    j->pj.rgb = NULL; /* the render thread's own */
    j->pj.scene = s;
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

/* A tile is valid for a scene only if its camera exists and the image size
 * matches: a coordinator and a worker must agree on what they render. */
static int s_tile_fits(const struct msg *t, const struct scene *s)
{
    if (t->u.tile.camera >= (uint32_t)s->ncameras)
        return 0;
    const struct camera *c = &s->cameras[t->u.tile.camera];
    return (uint32_t)c->width == t->u.tile.image_w && (uint32_t)c->height == t->u.tile.image_h;
}

static void s_start_tile(struct s_worker *W, const struct msg *t)
{
    struct scene *s = cache_scene_get(W->cache, t->u.tile.scene);
    if (!s && !s_pscene(W, t->u.tile.scene) && W->npscenes >= WORKER_MAX_SCENE_RECORDS &&
        !s_forget_a_scene(W)) {
        s_send_error(W, t->u.tile.lease, DIAG_ELIMIT, "too many scenes at once");
        return;
    }
    if (s) {
        if (!s_tile_fits(t, s)) {
            cache_scene_release(W->cache, t->u.tile.scene);
            s_send_error(W, t->u.tile.lease, DIAG_EINPUT,
                         "the tile's camera or image size does not match its scene");
            return;
        }
        s_submit(W, t, s);
        return;
    }
    struct s_pscene *p = s_pscene(W, t->u.tile.scene);
    if (p && p->state == S_FAILED) {
        char msg[DIAG_FILE_MAX + DIAG_MSG_MAX];
        diag_format(&p->err, msg, sizeof msg);
        s_send_error(W, t->u.tile.lease, p->err.code, msg);
        return;
    }
    W->waits = xreallocarray(W->waits, (size_t)W->nwaits + 1, sizeof *W->waits);
    W->waits[W->nwaits].tile = *t;
    W->waits[W->nwaits].session = W->session;
    W->nwaits++;
    if (!p || p->state == S_READY) {
        /* unknown, or built once and evicted since: fetch its manifest */
        if (!p) {
            p = xcalloc(1, sizeof *p);
            memcpy(p->hash, t->u.tile.scene, PROTO_HASH_SIZE);
            W->pscenes = xreallocarray(W->pscenes, (size_t)W->npscenes + 1, sizeof *W->pscenes);
            W->pscenes[W->npscenes++] = p;
        }
        p->state = S_FETCH_MANIFEST;
        s_send_fetch(W, p->hash);
    }
}

static int s_requested(struct s_worker *W, const uint8_t *hash, int remove)
{
    for (int i = 0; i < W->nrequested; i++)
        if (!memcmp(W->requested[i], hash, PROTO_HASH_SIZE)) {
            if (remove)
                memcpy(W->requested[i], W->requested[--W->nrequested], PROTO_HASH_SIZE);
            return 1;
        }
    return 0;
}

static void s_need_blob(struct s_worker *W, const uint8_t *hash, int *missing)
{
    if (cache_has_blob(W->cache, hash))
        return;
    (*missing)++;
    if (s_requested(W, hash, 0))
        return;
    W->requested = xreallocarray(W->requested, (size_t)W->nrequested + 1, sizeof *W->requested);
    memcpy(W->requested[W->nrequested++], hash, PROTO_HASH_SIZE);
    s_send_fetch(W, hash);
}

/* Counts a fetching scene's missing blobs (asking for them); with none left
 * hands it to the loader. */
static void s_advance(struct s_worker *W, struct s_pscene *p)
{
    if (p->state != S_FETCH_BLOBS)
        return;
    int missing = 0;
    s_need_blob(W, p->manifest.u.manifest.xml, &missing);
    for (uint32_t i = 0; i < p->manifest.u.manifest.count; i++)
        s_need_blob(W, p->manifest.u.manifest.files[i].hash, &missing);
    if (missing)
        return;
    p->state = S_LOADING;
    /* behind the tiles this worker is rendering, or at once for the render
     * threads that have nothing else */
    int k = W->in_flight > 0 ? S_LOAD_BEHIND : S_LOAD_NOW;
    pthread_mutex_lock(&W->L.mu);
    p->next_load = NULL;
    struct s_pscene **q = &W->L.todo[k];
    while (*q)
        q = &(*q)->next_load;
    *q = p;
    pthread_cond_signal(&W->L.cv[k]);
    pthread_mutex_unlock(&W->L.mu);
}

/* A MANIFEST the worker asked for (FETCH), or one the coordinator sent ahead
 * of a scene's first TILE (PROTOCOL.md): an offered one is taken as the answer
 * to the FETCH the worker would send, unless the worker has the scene or is
 * already fetching it. Nothing changes until it has been checked: a bad offer
 * leaves the scene to be fetched as usual when its tile comes. */
static void s_on_manifest(struct s_worker *W, const struct link_in *in, const struct msg *m)
{
    const uint8_t *hash = m->u.manifest.scene;
    struct s_pscene *p = s_pscene(W, hash);
    if (p && p->state != S_FETCH_MANIFEST && p->state != S_READY)
        return; /* fetching, loading or failed: an offer that crossed its FETCH */
    if (!p || p->state == S_READY) {
        struct scene *have = cache_scene_get(W->cache, hash);
        if (have) {
            cache_scene_release(W->cache, hash);
            return; /* offered, and already here */
        }
    }
    uint8_t h[PROTO_HASH_SIZE];
    msg_manifest_hash(m, h);
    if (memcmp(h, hash, PROTO_HASH_SIZE)) {
        s_log(W, "worker %s: dropped a MANIFEST whose content does not match its hash%s%s\n",
              NULL, NULL);
        return;
    }
    /* keep our own copy of the frame: the decoded names point into it */
    uint8_t *bytes = xmalloc(in->bytes);
    memcpy(bytes, zmq_msg_data(in->frame_), in->bytes);
    struct msg decoded;
    struct diag d;
    diag_clear(&d);
    if (msg_decode(bytes, in->bytes, &decoded, &d) != 0) {
        free(bytes);
        return;
    }
    if (!p) {
        if (W->npscenes >= WORKER_MAX_SCENE_RECORDS && !s_forget_a_scene(W)) {
            msg_release(&decoded);
            free(bytes);
            return; /* its tile will say "too many scenes at once" */
        }
        p = xcalloc(1, sizeof *p);
        memcpy(p->hash, hash, PROTO_HASH_SIZE);
        W->pscenes = xreallocarray(W->pscenes, (size_t)W->npscenes + 1, sizeof *W->pscenes);
        W->pscenes[W->npscenes++] = p;
    }
    if (p->have_manifest) {
        msg_release(&p->manifest);
        free(p->manifest_bytes);
    }
    p->manifest_bytes = bytes;
    p->manifest_len = in->bytes;
    p->manifest = decoded;
    p->have_manifest = 1;
    p->state = S_FETCH_BLOBS;
    s_advance(W, p);
}

/* A BLOB's bytes go to the cache as they came, in their frame: checked
 * against their hash, written to disk and parsed on a loader. */
static void s_on_blob(struct s_worker *W, struct link_in *in, const struct msg *m)
{
    if (!s_requested(W, m->u.blob.hash, 1)) {
        s_log(W, "worker %s: dropped a BLOB it did not ask for%s%s\n", NULL, NULL);
        return;
    }
    cache_put_blob(W->cache, m->u.blob.hash, m->u.blob.data, m->u.blob.size, link_kept_free,
                   link_in_keep(in));
    for (int i = 0; i < W->npscenes; i++)
        s_advance(W, W->pscenes[i]);
}

/* Scenes the loader finished: start (or fail) the tiles that waited. */
static void s_on_loaded(struct s_worker *W)
{
    uint64_t v;
    ssize_t r = read(W->L.efd, &v, sizeof v);
    (void)r;
    /* the finished records, taken off the list (a record is on it once) */
    struct s_pscene **done = NULL;
    int ndone = 0;
    pthread_mutex_lock(&W->L.mu);
    for (struct s_pscene *p = W->L.done_head; p; p = p->next_done) {
        done = xreallocarray(done, (size_t)ndone + 1, sizeof *done);
        done[ndone++] = p;
        p->in_done = 0;
        if (p->loaded_rc == CACHE_REFETCH && p->refetches < WORKER_MAX_REFETCH) {
            p->refetches++;
            p->state = S_FETCH_BLOBS; /* what is gone is fetched again, below */
        } else {
            p->state = p->loaded_rc ? S_FAILED : S_READY;
        }
    }
    W->L.done_head = NULL;
    pthread_mutex_unlock(&W->L.mu);
    for (int i = 0; i < ndone; i++) {
        struct s_pscene *p = done[i];
        if (p->state == S_FETCH_BLOBS) {
            char msg[DIAG_FILE_MAX + DIAG_MSG_MAX];
            diag_format(&p->err, msg, sizeof msg);
            s_log(W, "worker %s: fetching again: %s%s\n", msg, NULL);
            s_advance(W, p);
            continue;
        }
        if (p->state == S_FAILED) {
            char msg[DIAG_FILE_MAX + DIAG_MSG_MAX];
            diag_format(&p->err, msg, sizeof msg);
            s_log(W, "worker %s: scene failed: %s%s\n", msg, NULL);
            continue;
        }
        struct scene *sc = cache_scene_get(W->cache, p->hash);
        if (sc && W->welcomed) {
            struct msg m;
            memset(&m, 0, sizeof m);
            m.type = MSG_LOADED;
            memcpy(m.u.loaded.scene, p->hash, PROTO_HASH_SIZE);
            m.u.loaded.build_us = (uint32_t)(p->build_ms * 1e3);
            m.u.loaded.triangles = sc->stats.triangles;
            s_send(W, &m);
        }
        if (sc)
            cache_scene_release(W->cache, p->hash);
    }
    int n = W->nwaits;
    struct s_wait *waits = W->waits;
    W->waits = NULL;
    W->nwaits = 0;
    for (int i = 0; i < n; i++) {
        if (waits[i].session != W->session || !W->welcomed)
            continue;
        struct s_pscene *p = s_pscene(W, waits[i].tile.u.tile.scene);
        if (p && (p->state == S_READY || p->state == S_FAILED))
            s_start_tile(W, &waits[i].tile);
        else {
            W->waits = xreallocarray(W->waits, (size_t)W->nwaits + 1, sizeof *W->waits);
            W->waits[W->nwaits++] = waits[i];
        }
    }
    free(waits);
    /* the tiles that waited hold their scenes now: the loader's hold goes */
    pthread_mutex_lock(&W->L.mu);
    for (int i = 0; i < ndone; i++)
        if (done[i]->held && !done[i]->in_done) {
            cache_scene_release(W->cache, done[i]->hash);
            done[i]->held = 0;
        }
    pthread_mutex_unlock(&W->L.mu);
    free(done);
}

static void s_on_message(struct s_worker *W, struct link_in *in)
{
    const struct msg *m = &in->m;
    W->last_recv = s_now_ms();
    W->bad_in_row = 0;
    switch (m->type) {
    case MSG_WELCOME:
        if (W->welcomed)
            break;
        W->welcomed = 1;
        /* a number of our own per session: a coordinator's session id is the
         * same across our reconnects to it */
        W->session = ++W->sessions_begun;
        (void)m->u.welcome.session;
        W->heartbeat_ms = m->u.welcome.heartbeat_ms;
        W->timeout_ms = m->u.welcome.timeout_ms;
        s_log(W, "worker %s: connected%s%s\n", NULL, NULL);
        {
            struct msg c;
            memset(&c, 0, sizeof c);
            c.type = MSG_CREDIT;
            c.u.credit.tiles = (uint32_t)(WORKER_CREDIT_PER_THREAD * pool_threads(W->pool));
            W->credit = c.u.credit.tiles;
            s_send(W, &c);
        }
        break;
    case MSG_TILE:
        if (!W->welcomed)
            break;
        if ((uint32_t)(W->in_flight_session + W->nwaits) >= W->credit) {
            /* more work than it asked for: refused, so memory stays bounded */
            s_log(W, "worker %s: refused a tile beyond its credit%s%s\n", NULL, NULL);
            s_send_error(W, m->u.tile.lease, DIAG_ELIMIT, "a tile beyond the credit granted");
            break;
        }
        s_start_tile(W, m);
        break;
    case MSG_MANIFEST:
        if (W->welcomed)
            s_on_manifest(W, in, m);
        break;
    case MSG_BLOB:
        if (W->welcomed)
            s_on_blob(W, in, m);
        break;
    case MSG_HEARTBEAT:
        break;
    case MSG_ERROR:
        if (m->u.error.lease == 0) {
            /* not (or no longer) known to the coordinator: start again */
            s_reset_session(W, "the coordinator does not know this worker");
        }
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
        s_log(W, "worker %s: ignored an unexpected %s message%s\n", msg_type_name(m->type), NULL);
        break;
    }
}

/* Credit follows tile time: cheap tiles (a sky, small tiles) would leave the
 * render threads waiting for the round trip, so while tiles take less than
 * WORKER_QUEUE_MS / WORKER_CREDIT_PER_THREAD the worker grants more, up to
 * WORKER_MAX_CREDIT_PER_THREAD per thread. It never takes credit back within
 * a session (that would take refusals, and tiles bounced between workers):
 * the cap bounds what a worker whose tiles turn slow can hold. */
static void s_adapt_credit(struct s_worker *W, double ms)
{
    W->tile_ms = W->tile_ms > 0.0
                     ? (1.0 - WORKER_TILE_MS_WEIGHT) * W->tile_ms + WORKER_TILE_MS_WEIGHT * ms
                     : ms;
    uint32_t threads = (uint32_t)pool_threads(W->pool);
    double per_thread = WORKER_QUEUE_MS / (W->tile_ms > 1e-3 ? W->tile_ms : 1e-3);
    uint32_t want = per_thread >= WORKER_MAX_CREDIT_PER_THREAD ? WORKER_MAX_CREDIT_PER_THREAD
                    : per_thread <= WORKER_CREDIT_PER_THREAD  ? WORKER_CREDIT_PER_THREAD
                                                              : (uint32_t)per_thread;
    want *= threads;
    if (want >= W->credit + threads) {
        struct msg c;
        memset(&c, 0, sizeof c);
        c.type = MSG_CREDIT;
        c.u.credit.tiles = want - W->credit;
        W->credit = want;
        s_send(W, &c);
    }
}

static void s_on_results(struct s_worker *W)
{
    struct pool_job *pj;
    while ((pj = pool_pop(W->pool, 0)) != NULL) {
        struct s_job *j = pj->user;
        W->in_flight--;
        if (j->session == W->session && W->in_flight_session > 0)
            W->in_flight_session--;
        if (W->welcomed && j->session == W->session) {
            s_send_frame(W, &j->result);
            s_adapt_credit(W, pj->render_ms);
        } else {
            link_frame_free(&j->result); /* another session's */
        }
        cache_scene_release(W->cache, j->scene);
        free(j);
    }
}

/* ---- the handshake watch ------------------------------------------------------ */

/* One monitor event: counts failed handshakes; the worker gives up after
 * WORKER_MAX_HANDSHAKE_FAILURES in a row (the coordinator will never let it in). */
static void s_on_monitor(struct s_worker *W)
{
    for (;;) {
        zmq_msg_t ev, addr;
        zmq_msg_init(&ev);
        if (zmq_msg_recv(&ev, W->monitor, ZMQ_DONTWAIT) < 0) {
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
        if (more) {
            zmq_msg_init(&addr);
            zmq_msg_recv(&addr, W->monitor, 0);
            zmq_msg_close(&addr);
        }
        const char *why = NULL;
        const char *keyless = "the coordinator requires keys (give --key and --server-key), or "
                              "is not a Tessera coordinator";
        switch (event) {
        case ZMQ_EVENT_CONNECTED:
            if (link_self_connected((int)value)) {
                /* a coordinator not there yet on a port of the ephemeral
                 * range: the connect may have met itself (link.h); the
                 * port is freed now, the connect made again soon */
                if (W->self_met++ % 100 == 0) /* the first, and then now and then */
                    s_log(W, "worker %s: its connection to %s met itself (nothing listens there "
                             "yet): connecting again%s\n", W->o->endpoint, NULL);
                zmq_disconnect(W->sock, W->o->endpoint);
                W->reconnect_at = s_now_ms() + WORKER_RECONNECT_MS;
                break;
            }
            W->connecting = 1;
            W->hs_counted = 0;
            break;
        case ZMQ_EVENT_HANDSHAKE_SUCCEEDED:
            W->connecting = 0;
            W->hs_failures = 0;
            W->alone_since = 0;
            if (W->patient) { /* the next connections quick again; this one stays as made */
                (void)link_set_patient(W->sock, 0);
                W->patient = 0;
                W->patient_link = 1;
            }
            if (!W->welcomed) /* say HELLO now, not at the next tick */
                W->hello_fast_until = s_now_ms() + WORKER_HELLO_FAST_WINDOW_MS;
            break;
        case ZMQ_EVENT_HANDSHAKE_FAILED_AUTH:
            why = "the coordinator refused this worker's key (it is not on the coordinator's "
                  "--allow list)";
            break;
        case ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL:
        case ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL:
            if (value == ZMQ_PROTOCOL_ERROR_ZMTP_MECHANISM_MISMATCH)
                why = W->o->key ? "this worker uses keys and the coordinator does not" : keyless;
            else
                why = W->o->key ? "the secure handshake failed: is --server-key the "
                                  "coordinator's public key?"
                                : keyless;
            break;
        case ZMQ_EVENT_DISCONNECTED:
            if (W->connecting)
                why = W->o->key ? "the coordinator closed the connection during the secure "
                                  "handshake: is --server-key the coordinator's public key?"
                                : keyless;
            W->connecting = 0;
            if (!W->alone_since)
                W->alone_since = s_now_ms();
            if (W->patient_link && !W->reconnect_at) {
                /* it would retry slowly: made again, quick, once what it
                 * brought (a GOODBYE) is read; dropped now, that is lost */
                W->drop_first = 1;
                W->reconnect_at = s_now_ms() + WORKER_RECONNECT_MS;
            }
            W->patient_link = 0;
            break;
        default:
            break;
        }
        if (!why || W->hs_counted)
            continue; /* one failure per connection attempt */
        W->hs_counted = 1;
        W->hs_last_failure = s_now_ms();
        /* a refused key or a mechanism mismatch is the coordinator's final
         * answer (ZeroMQ does not even retry those) */
        int final = event == ZMQ_EVENT_HANDSHAKE_FAILED_AUTH ||
                    value == ZMQ_PROTOCOL_ERROR_ZMTP_MECHANISM_MISMATCH;
        W->hs_failures++;
        int last = final || W->hs_failures >= WORKER_MAX_HANDSHAKE_FAILURES;
        /* the last failure is said once, by the error the worker exits with;
         * the ones before it (ZeroMQ tries again) only with -v */
        if (!last && W->o->verbose)
            fprintf(stderr, "tessera worker %s: %s\n", W->name, why);
        if (last && !W->failed) {
            W->failed = 1;
            diag_set(&W->fail, DIAG_EAUTH, NULL, 0, "%s: giving up", why);
        }
    }
}

static void *s_monitor_open(void *zctx, void *sock)
{
    char ep[96];
    snprintf(ep, sizeof ep, "inproc://tessera-worker-monitor-%p", sock);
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

static void s_default_name(char *out, size_t n)
{
    char host[128] = "worker";
    gethostname(host, sizeof host - 1);
    host[sizeof host - 1] = '\0';
    snprintf(out, n, "%s:%ld", host, (long)getpid());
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
    W.cache = cache_new(o->cache_dir, d);
    if (!W.cache)
        return d->code;
    W.pool = pool_new(o->threads);
    if (!W.pool) {
        cache_destroy(&W.cache);
        return diag_set(d, DIAG_EINTERNAL, NULL, 0, "cannot start render threads");
    }
    if (o->warm)
        s_warm_up(&W);
    W.sock = link_socket(zctx, LINK_DEALER, d);
    if (!W.sock || (o->key && security_client(W.sock, o->key, o->server_key, d) != 0)) {
        rc = d->code;
        goto out;
    }
    if (strncmp(o->endpoint, "inproc://", 9) != 0)
        W.monitor = s_monitor_open(zctx, W.sock);
    if (link_connect(W.sock, o->endpoint, d) != 0) {
        rc = d->code;
        goto out;
    }
    pthread_mutex_init(&W.L.mu, NULL);
    W.L.efd = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    W.L.cache = W.cache;
    W.L.nthreads = pool_threads(W.pool);
    W.L.warm = o->warm;
    for (int k = 0; k < S_LOADERS; k++) {
        pthread_cond_init(&W.L.cv[k], NULL);
        W.L.t[k].L = &W.L;
        W.L.t[k].which = k;
    }
    for (int k = 0; k < S_LOADERS; k++) {
        if (pthread_create(&W.L.t[k].th, NULL, s_loader_main, &W.L.t[k]) != 0) {
            rc = diag_set(d, DIAG_EINTERNAL, NULL, 0, "cannot start the scene loader threads");
            goto out_loader;
        }
        W.L.t[k].started = 1;
    }
    double last_turn = s_now_ms();
    const double patient_after =
        o->patient_after_ms > 0.0 ? o->patient_after_ms : WORKER_PATIENT_AFTER_MS;
    W.alone_since = last_turn;
    int monitor_ready = 0;
    while (!W.done && !W.failed && !(o->stop && *o->stop)) {
        /* the connection's events before anything is sent: a connection that
         * met itself is dropped before a HELLO can go out on it */
        if (monitor_ready)
            s_on_monitor(&W);
        monitor_ready = 0;
        double now = s_now_ms();
        if (now - last_turn > WORKER_STALL_MS) {
            /* this process was not running (SIGSTOP, a suspended machine):
             * the coordinator's deadline counts only time it could be heard */
            W.last_recv += now - last_turn;
        }
        last_turn = now;
        int hello_fast = !W.welcomed && now < W.hello_fast_until;
        if (!W.welcomed && now >= W.hello_after &&
            now - W.last_hello >= (hello_fast ? WORKER_HELLO_FAST_MS : WORKER_HELLO_MS))
            s_send_hello(&W);
        if (W.welcomed && now - W.last_send >= W.heartbeat_ms) {
            struct msg hb;
            memset(&hb, 0, sizeof hb);
            hb.type = MSG_HEARTBEAT;
            s_send(&W, &hb);
        }
        if (W.welcomed && now - W.last_recv > W.timeout_ms) {
            s_reset_session(&W, "the coordinator went silent");
            /* and a fresh connection: the old one may be dead without TCP knowing
             * yet (the coordinator's machine went away; link.h) */
            if (!W.reconnect_at) {
                s_log(&W, "worker %s: connecting to %s again\n", o->endpoint, NULL);
                zmq_disconnect(W.sock, o->endpoint);
                W.reconnect_at = now + WORKER_RECONNECT_MS;
                W.patient_link = 0;
                if (!W.alone_since)
                    W.alone_since = now;
            }
        }
        if (W.monitor && !W.patient && !W.reconnect_at && !W.connecting && W.alone_since &&
            now - W.alone_since >= patient_after) {
            /* no coordinator for a while: try less often (WORKER_PATIENT_AFTER_MS) */
            s_log(&W,
                  "worker %s: nothing at %s for a while: trying every " S_STR(
                      LINK_RECONNECT_PATIENT_MS) " ms\n",
                  o->endpoint, NULL);
            (void)link_set_patient(W.sock, 1); /* as link_socket set them: it cannot fail */
            W.patient = 1;
            W.drop_first = 1; /* made again just below, patient */
            W.reconnect_at = now;
        }
        if (W.reconnect_at && now >= W.reconnect_at) {
            struct diag rd;
            diag_clear(&rd);
            W.reconnect_at = 0;
            if (W.drop_first)
                zmq_disconnect(W.sock, o->endpoint);
            W.drop_first = 0;
            if (link_connect(W.sock, o->endpoint, &rd) != 0) {
                W.failed = 1;
                W.fail = rd;
            }
        }
        zmq_pollitem_t items[4] = {
            {W.sock, 0, ZMQ_POLLIN, 0},
            {NULL, pool_fd(W.pool), ZMQ_POLLIN, 0},
            {NULL, W.L.efd, ZMQ_POLLIN, 0},
            {W.monitor, 0, ZMQ_POLLIN, 0},
        };
        long timeout = W.welcomed ? (long)(W.heartbeat_ms / 2) : WORKER_HELLO_MS / 2;
        if (W.patient && W.alone_since) /* the monitor wakes it when a connection is up */
            timeout = WORKER_PATIENT_POLL_MS;
        if (!W.welcomed && s_now_ms() < W.hello_fast_until)
            timeout = WORKER_HELLO_FAST_MS;
        if (timeout > 100)
            timeout = 100; /* bounds the delay before noticing *stop */
        zmq_poll(items, W.monitor ? 4 : 3, timeout);
        monitor_ready = W.monitor && (items[3].revents & ZMQ_POLLIN);
        if (W.hs_failures && !W.connecting && !W.failed &&
            s_now_ms() - W.hs_last_failure > WORKER_HANDSHAKE_RETRY_MS) {
            /* a failed handshake that ZeroMQ does not retry */
            W.failed = 1;
            diag_set(&W.fail, DIAG_EAUTH, NULL, 0,
                     "the coordinator at %s does not accept this worker's handshake: giving up",
                     o->endpoint);
        }
        for (int k = 0; k < 1000; k++) {
            struct link_in in;
            struct diag md;
            diag_clear(&md);
            int got = link_recv(W.sock, LINK_DEALER, &in, &md);
            if (got == 1)
                s_on_message(&W, &in);
            else if (got < 0 && md.code == DIAG_EINPUT) {
                s_log(&W, "worker %s: dropped a malformed message: %s%s\n", md.msg, NULL);
                if (++W.bad_in_row >= WORKER_MAX_BAD)
                    s_reset_session(&W, "too many malformed messages");
            }
            link_in_release(&in);
            if (got == 0 || got == DIAG_EIO)
                break;
        }
        s_on_results(&W);
        if (items[2].revents & ZMQ_POLLIN)
            s_on_loaded(&W);
    }
    if (W.welcomed) {
        struct msg gb;
        memset(&gb, 0, sizeof gb);
        gb.type = MSG_GOODBYE;
        gb.u.goodbye.reason.p = "shutting down";
        gb.u.goodbye.reason.len = 13;
        s_send(&W, &gb);
    }
out_loader:
    pthread_mutex_lock(&W.L.mu);
    W.L.stop = 1;
    for (int k = 0; k < S_LOADERS; k++)
        pthread_cond_broadcast(&W.L.cv[k]);
    pthread_mutex_unlock(&W.L.mu);
    for (int k = 0; k < S_LOADERS; k++)
        if (W.L.t[k].started)
            pthread_join(W.L.t[k].th, NULL);
    close(W.L.efd);
    pthread_mutex_destroy(&W.L.mu);
    for (int k = 0; k < S_LOADERS; k++)
        pthread_cond_destroy(&W.L.cv[k]);
out:
    if (W.monitor) {
        zmq_socket_monitor(W.sock, NULL, 0);
        zmq_close(W.monitor);
    }
    link_close(&W.sock);
    if (W.failed && rc == 0) {
        *d = W.fail;
        rc = d->code;
    }
    /* the jobs still in the pool finish (a tile each) and are freed */
    while (W.in_flight > 0) {
        struct pool_job *pj = pool_pop(W.pool, -1);
        struct s_job *j = pj->user;
        W.in_flight--;
        cache_scene_release(W.cache, j->scene);
        link_frame_free(&j->result);
        free(j);
    }
    pool_destroy(&W.pool);
    for (int i = 0; i < W.npscenes; i++) {
        if (W.pscenes[i]->have_manifest)
            msg_release(&W.pscenes[i]->manifest);
        free(W.pscenes[i]->manifest_bytes);
        free(W.pscenes[i]);
    }
    free(W.pscenes);
    free(W.requested);
    free(W.waits);
    cache_destroy(&W.cache);
    return rc;
}
