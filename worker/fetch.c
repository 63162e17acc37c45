/* worker/fetch.c: see fetch.h. The loop thread owns every record's state; a
 * loader reports its result under the loader's mutex (loaded_rc) and wakes the
 * loop through an eventfd, and the loop moves the record on (fetch_loaded). */
#include "worker/fetch.h"

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/eventfd.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include "base/log.h"
#include "base/xmalloc.h"
#include "core/scene_file.h"

enum { S_FETCH_MANIFEST, S_FETCH_BLOBS, S_LOADING, S_READY, S_FAILED };

struct s_pscene {
    uint8_t hash[PROTO_HASH_SIZE];
    int state;               /* the loop thread's alone: a loader reports in loaded_rc */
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
    int held;      /* the cache holds its scene for the tiles that wait (cache_build_scene) */
};

/* Two loader threads: one loads while tiles render (behind them, niced), the
 * other when nothing does (the render threads wait for it: at full
 * priority). A nice value cannot be lowered again without privilege, so the
 * choice is made per load, by the thread it goes to (fetch.h). */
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
    int warm; /* build a small scene first */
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

struct scene *fetch_warm_scene(int nthreads, struct diag *d)
{
    struct scene *s = scene_file_parse(s_warm_xml, sizeof s_warm_xml - 1, "warm-up", NULL, NULL, d);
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
        struct scene *s = fetch_warm_scene(1, &d);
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

/* A tile waiting for its scene. */
struct s_wait {
    struct msg tile; /* a TILE (no pointers into frames) */
    uint64_t session;
};

struct fetch {
    char name[256]; /* the worker's, for log lines */
    struct s_loader L;
    struct cache *cache;
    struct fetch_ops ops;
    struct s_pscene **pscenes;
    int npscenes;
    uint8_t (*requested)[PROTO_HASH_SIZE]; /* blobs asked for and not yet received */
    int nrequested;
    struct s_wait *waits;
    int nwaits;
};

static void s_send_fetch(struct fetch *f, const uint8_t *hash)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_FETCH;
    memcpy(m.u.fetch.hash, hash, PROTO_HASH_SIZE);
    f->ops.send(f->ops.ctx, &m);
}

struct fetch *fetch_new(const char *name, struct cache *cache, int render_threads, int warm,
                        const struct fetch_ops *ops, struct diag *d)
{
    struct fetch *f = xcalloc(1, sizeof *f);
    snprintf(f->name, sizeof f->name, "%s", name);
    f->cache = cache;
    f->ops = *ops;
    struct s_loader *L = &f->L;
    pthread_mutex_init(&L->mu, NULL);
    L->efd = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    L->cache = cache;
    L->nthreads = render_threads;
    L->warm = warm;
    for (int k = 0; k < S_LOADERS; k++) {
        pthread_cond_init(&L->cv[k], NULL);
        L->t[k].L = L;
        L->t[k].which = k;
    }
    for (int k = 0; k < S_LOADERS; k++) {
        if (L->efd < 0 || pthread_create(&L->t[k].th, NULL, s_loader_main, &L->t[k]) != 0) {
            diag_set(d, DIAG_EINTERNAL, NULL, 0, "cannot start the scene loader threads");
            fetch_destroy(&f);
            return NULL;
        }
        L->t[k].started = 1;
    }
    return f;
}

void fetch_destroy(struct fetch **fp)
{
    struct fetch *f = *fp;
    if (!f)
        return;
    struct s_loader *L = &f->L;
    pthread_mutex_lock(&L->mu);
    L->stop = 1;
    for (int k = 0; k < S_LOADERS; k++)
        pthread_cond_broadcast(&L->cv[k]);
    pthread_mutex_unlock(&L->mu);
    for (int k = 0; k < S_LOADERS; k++)
        if (L->t[k].started)
            pthread_join(L->t[k].th, NULL);
    if (L->efd >= 0)
        close(L->efd);
    pthread_mutex_destroy(&L->mu);
    for (int k = 0; k < S_LOADERS; k++)
        pthread_cond_destroy(&L->cv[k]);
    for (int i = 0; i < f->npscenes; i++) {
        struct s_pscene *p = f->pscenes[i];
        if (p->held)
            cache_scene_release(f->cache, p->hash);
        if (p->have_manifest)
            msg_release(&p->manifest);
        free(p->manifest_bytes);
        free(p);
    }
    free(f->pscenes);
    free(f->requested);
    free(f->waits);
    free(f);
    *fp = NULL;
}

int fetch_fd(const struct fetch *f) { return f->L.efd; }
int fetch_waiting(const struct fetch *f) { return f->nwaits; }

void fetch_reset(struct fetch *f)
{
    f->nwaits = 0;
    f->nrequested = 0;
}

static struct s_pscene *s_pscene(struct fetch *f, const uint8_t *hash)
{
    for (int i = 0; i < f->npscenes; i++)
        if (!memcmp(f->pscenes[i]->hash, hash, PROTO_HASH_SIZE))
            return f->pscenes[i];
    return NULL;
}

static struct s_pscene *s_new_pscene(struct fetch *f, const uint8_t *hash)
{
    struct s_pscene *p = xcalloc(1, sizeof *p);
    memcpy(p->hash, hash, PROTO_HASH_SIZE);
    f->pscenes = xreallocarray(f->pscenes, (size_t)f->npscenes + 1, sizeof *f->pscenes);
    f->pscenes[f->npscenes++] = p;
    return p;
}

/* Drops the record of one settled scene (built or failed, no tile waiting
 * for it) to make room; 0 if every record is in use. */
static int s_forget_a_scene(struct fetch *f)
{
    for (int i = 0; i < f->npscenes; i++) {
        struct s_pscene *p = f->pscenes[i];
        if (p->state != S_READY && p->state != S_FAILED)
            continue;
        pthread_mutex_lock(&f->L.mu);
        int pending = p->in_done || p->held; /* the loop has not taken it back yet */
        pthread_mutex_unlock(&f->L.mu);
        if (pending)
            continue;
        int waited = 0;
        for (int k = 0; k < f->nwaits && !waited; k++)
            waited = !memcmp(f->waits[k].tile.u.tile.scene, p->hash, PROTO_HASH_SIZE);
        if (waited)
            continue;
        if (p->have_manifest)
            msg_release(&p->manifest);
        free(p->manifest_bytes);
        free(p);
        memmove(&f->pscenes[i], &f->pscenes[i + 1],
                (size_t)(f->npscenes - i - 1) * sizeof *f->pscenes);
        f->npscenes--;
        return 1;
    }
    return 0;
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

int fetch_tile(struct fetch *f, const struct msg *t, uint64_t session, struct scene **out,
               struct diag *err)
{
    struct scene *s = cache_scene_get(f->cache, t->u.tile.scene);
    if (!s && !s_pscene(f, t->u.tile.scene) && f->npscenes >= WORKER_MAX_SCENE_RECORDS &&
        !s_forget_a_scene(f))
        return FETCH_FULL;
    if (s) {
        if (!s_tile_fits(t, s)) {
            cache_scene_release(f->cache, t->u.tile.scene);
            diag_set(err, DIAG_EINPUT, NULL, 0,
                     "the tile's camera or image size does not match its scene");
            return FETCH_FAILED;
        }
        *out = s;
        return FETCH_READY;
    }
    struct s_pscene *p = s_pscene(f, t->u.tile.scene);
    if (p && p->state == S_FAILED) {
        *err = p->err;
        return FETCH_FAILED;
    }
    f->waits = xreallocarray(f->waits, (size_t)f->nwaits + 1, sizeof *f->waits);
    f->waits[f->nwaits].tile = *t;
    f->waits[f->nwaits].session = session;
    f->nwaits++;
    if (!p || p->state == S_READY) {
        /* unknown, or built once and evicted since: fetch its manifest */
        if (!p)
            p = s_new_pscene(f, t->u.tile.scene);
        p->state = S_FETCH_MANIFEST;
        s_send_fetch(f, p->hash);
    }
    return FETCH_WAIT;
}

static int s_requested(struct fetch *f, const uint8_t *hash, int remove)
{
    for (int i = 0; i < f->nrequested; i++)
        if (!memcmp(f->requested[i], hash, PROTO_HASH_SIZE)) {
            if (remove)
                memcpy(f->requested[i], f->requested[--f->nrequested], PROTO_HASH_SIZE);
            return 1;
        }
    return 0;
}

static void s_need_blob(struct fetch *f, const uint8_t *hash, int *missing)
{
    if (cache_has_blob(f->cache, hash))
        return;
    (*missing)++;
    if (s_requested(f, hash, 0))
        return;
    f->requested = xreallocarray(f->requested, (size_t)f->nrequested + 1, sizeof *f->requested);
    memcpy(f->requested[f->nrequested++], hash, PROTO_HASH_SIZE);
    s_send_fetch(f, hash);
}

/* Counts a fetching scene's missing blobs (asking for them); with none left
 * hands it to a loader: behind the tiles this worker is rendering, or at once
 * for the render threads that have nothing else. */
static void s_advance(struct fetch *f, struct s_pscene *p, int rendering)
{
    if (p->state != S_FETCH_BLOBS)
        return;
    int missing = 0;
    s_need_blob(f, p->manifest.u.manifest.xml, &missing);
    for (uint32_t i = 0; i < p->manifest.u.manifest.count; i++)
        s_need_blob(f, p->manifest.u.manifest.files[i].hash, &missing);
    if (missing)
        return;
    p->state = S_LOADING;
    int k = rendering ? S_LOAD_BEHIND : S_LOAD_NOW;
    pthread_mutex_lock(&f->L.mu);
    p->next_load = NULL;
    struct s_pscene **q = &f->L.todo[k];
    while (*q)
        q = &(*q)->next_load;
    *q = p;
    pthread_cond_signal(&f->L.cv[k]);
    pthread_mutex_unlock(&f->L.mu);
}

/* A MANIFEST the worker asked for (FETCH), or one the coordinator sent ahead
 * of a scene's first TILE (PROTOCOL.md): an offered one is taken as the answer
 * to the FETCH the worker would send, unless the worker has the scene or is
 * already fetching it. Nothing changes until it has been checked: a bad offer
 * leaves the scene to be fetched as usual when its tile comes. */
void fetch_on_manifest(struct fetch *f, const struct link_in *in, int rendering)
{
    const struct msg *m = &in->m;
    const uint8_t *hash = m->u.manifest.scene;
    struct s_pscene *p = s_pscene(f, hash);
    if (p && p->state != S_FETCH_MANIFEST && p->state != S_READY)
        return; /* fetching, loading or failed: an offer that crossed its FETCH */
    if (!p || p->state == S_READY) {
        struct scene *have = cache_scene_get(f->cache, hash);
        if (have) {
            cache_scene_release(f->cache, hash);
            return; /* offered, and already here */
        }
    }
    uint8_t h[PROTO_HASH_SIZE];
    msg_manifest_hash(m, h);
    if (memcmp(h, hash, PROTO_HASH_SIZE)) {
        log_msg(LOG_INFO, "worker %s: dropped a MANIFEST whose content does not match its hash",
                f->name);
        return;
    }
    /* our own copy of the frame: the decoded names point into it */
    uint8_t *bytes = xmalloc(in->bytes);
    memcpy(bytes, link_in_data(in), in->bytes);
    struct msg decoded;
    struct diag d;
    diag_clear(&d);
    if (msg_decode(bytes, in->bytes, &decoded, &d) != 0) {
        free(bytes);
        return;
    }
    if (!p) {
        if (f->npscenes >= WORKER_MAX_SCENE_RECORDS && !s_forget_a_scene(f)) {
            msg_release(&decoded);
            free(bytes);
            return; /* its tile will say "too many scenes at once" */
        }
        p = s_new_pscene(f, hash);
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
    s_advance(f, p, rendering);
}

/* A BLOB's bytes go to the cache as they came, in their frame: checked against
 * their hash, written to disk and parsed on a loader. */
void fetch_on_blob(struct fetch *f, struct link_in *in, int rendering)
{
    const struct msg *m = &in->m;
    if (!s_requested(f, m->u.blob.hash, 1)) {
        log_msg(LOG_INFO, "worker %s: dropped a BLOB it did not ask for", f->name);
        return;
    }
    cache_put_blob(f->cache, m->u.blob.hash, m->u.blob.data, m->u.blob.size, link_kept_free,
                   link_in_keep(in));
    for (int i = 0; i < f->npscenes; i++)
        s_advance(f, f->pscenes[i], rendering);
}

/* LOADED: the scene is built (for the coordinator's progress and statistics). */
static void s_send_loaded(struct fetch *f, struct s_pscene *p)
{
    struct scene *sc = cache_scene_get(f->cache, p->hash);
    if (!sc)
        return;
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_LOADED;
    memcpy(m.u.loaded.scene, p->hash, PROTO_HASH_SIZE);
    m.u.loaded.build_us = (uint32_t)(p->build_ms * 1e3);
    m.u.loaded.triangles = sc->stats.triangles;
    f->ops.send(f->ops.ctx, &m);
    cache_scene_release(f->cache, p->hash);
}

void fetch_loaded(struct fetch *f, uint64_t session, int rendering,
                  void (*start)(void *ctx, const struct msg *tile), void *ctx)
{
    uint64_t v;
    ssize_t r = read(f->L.efd, &v, sizeof v);
    (void)r;
    /* the finished records, taken off the list (a record is on it once) */
    struct s_pscene **done = NULL;
    int ndone = 0;
    pthread_mutex_lock(&f->L.mu);
    for (struct s_pscene *p = f->L.done_head; p; p = p->next_done) {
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
    f->L.done_head = NULL;
    pthread_mutex_unlock(&f->L.mu);
    for (int i = 0; i < ndone; i++) {
        struct s_pscene *p = done[i];
        char msg[DIAG_FILE_MAX + DIAG_MSG_MAX];
        diag_format(&p->err, msg, sizeof msg);
        if (p->state == S_FETCH_BLOBS) {
            log_msg(LOG_INFO, "worker %s: fetching again: %s", f->name, msg);
            s_advance(f, p, rendering);
        } else if (p->state == S_FAILED) {
            log_msg(LOG_INFO, "worker %s: scene failed: %s", f->name, msg);
        } else {
            s_send_loaded(f, p);
        }
    }
    int n = f->nwaits;
    struct s_wait *waits = f->waits;
    f->waits = NULL;
    f->nwaits = 0;
    for (int i = 0; i < n; i++) {
        if (waits[i].session != session)
            continue; /* another session's: dropped */
        struct s_pscene *p = s_pscene(f, waits[i].tile.u.tile.scene);
        if (p && (p->state == S_READY || p->state == S_FAILED)) {
            start(ctx, &waits[i].tile);
        } else {
            f->waits = xreallocarray(f->waits, (size_t)f->nwaits + 1, sizeof *f->waits);
            f->waits[f->nwaits++] = waits[i];
        }
    }
    free(waits);
    /* the tiles that waited hold their scenes now: the loader's hold goes */
    pthread_mutex_lock(&f->L.mu);
    for (int i = 0; i < ndone; i++)
        if (done[i]->held && !done[i]->in_done) {
            cache_scene_release(f->cache, done[i]->hash);
            done[i]->held = 0;
        }
    pthread_mutex_unlock(&f->L.mu);
    free(done);
}
