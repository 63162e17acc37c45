/* coordinator/coordinator.c: see coordinator.h and proto/PROTOCOL.md. */
#include "coordinator/coordinator.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <time.h>
#include <zmq.h>

#include "coordinator/assets.h"
#include "coordinator/jobs.h"
#include "coordinator/progress.h"
#include "core/fileio.h"
#include "core/film.h"
#include "core/image_png.h"
#include "core/xmalloc.h"
#include "proto/link.h"
#include "proto/msg.h"

struct s_worker {
    uint8_t id[LINK_MAX_PEER_ID];
    size_t idlen;
    uint32_t key; /* stable index: what jobs.c records as the tile holder */
    char name[128];
    uint32_t threads;
    uint32_t window, outstanding;
    double last_recv, last_send;
    int alive;
};

/* One output image: its file and, while tiles arrive, its film. */
struct s_image {
    char path[4096];
    struct film *film;
    int written;
    int reported;
};

struct s_coord {
    const struct coord_opts *o;
    void *sock;
    struct assets *assets;
    struct jobs *jobs;
    struct s_image *images;
    struct coord_report *rep;
    int *scene_of_assets; /* assets scene index -> report index */
    double *scene_first_tile_ms;
    int *scene_images_left;
    struct s_worker *workers;
    uint32_t nworkers, cap_workers;
    uint64_t session;
    uint64_t rays;
    double t0, last_status;
    struct progress pg;
    int failures;
};

static double s_now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

static void s_report_line(struct s_coord *C, const struct diag *d)
{
    char line[DIAG_FILE_MAX + DIAG_MSG_MAX + 16];
    diag_format(d, line, sizeof line);
    progress_clear(&C->pg);
    fprintf(stderr, "tessera: %s\n", line);
}

static void s_log(struct s_coord *C, const char *fmt, const char *a, const char *b)
{
    if (!C->o->verbose)
        return;
    progress_clear(&C->pg);
    fprintf(stderr, fmt, a ? a : "", b ? b : "");
}

static void s_fail(struct s_coord *C, int status)
{
    int cur = C->rep->status;
    C->rep->status = cur == 2 || status == 2 ? 2 : status;
}

static struct s_worker *s_find_worker(struct s_coord *C, const uint8_t *id, size_t n)
{
    for (uint32_t i = 0; i < C->nworkers; i++) {
        struct s_worker *w = &C->workers[i];
        if (w->alive && w->idlen == n && !memcmp(w->id, id, n))
            return w;
    }
    return NULL;
}

static int s_send(struct s_coord *C, struct s_worker *w, const struct msg *m)
{
    struct diag d;
    diag_clear(&d);
    int rc = link_send(C->sock, w->id, w->idlen, m, &d);
    if (rc == 0)
        w->last_send = s_now_ms();
    return rc;
}

static void s_send_to(struct s_coord *C, const uint8_t *id, size_t n, const struct msg *m)
{
    struct diag d;
    diag_clear(&d);
    link_send(C->sock, id, n, m, &d);
}

static void s_text(struct msg_str *s, const char *t)
{
    s->p = t;
    s->len = (uint16_t)strlen(t);
}

/* A worker is gone (timeout, goodbye, violation): its tiles return. */
static void s_drop_worker(struct s_coord *C, struct s_worker *w, const char *why)
{
    uint32_t n = jobs_release_worker(C->jobs, w->key);
    char tail[96];
    snprintf(tail, sizeof tail, " (%u tiles back in the queue)", n);
    if (C->o->verbose) {
        progress_clear(&C->pg);
        fprintf(stderr, "tessera: worker %s left: %s%s\n", w->name, why, n ? tail : "");
    }
    w->alive = 0;
    w->outstanding = 0;
}

static void s_violation(struct s_coord *C, struct s_worker *w, const char *why)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_GOODBYE;
    s_text(&m.u.goodbye.reason, "protocol violation");
    s_send(C, w, &m);
    s_drop_worker(C, w, why);
}

static void s_on_hello(struct s_coord *C, const struct link_in *in)
{
    const struct msg *m = &in->m;
    struct s_worker *w = s_find_worker(C, in->peer, in->peer_len);
    if (w)
        s_drop_worker(C, w, "said HELLO again");
    if (m->u.hello.version_min > PROTO_VERSION || m->u.hello.version_max < PROTO_VERSION) {
        struct msg e;
        memset(&e, 0, sizeof e);
        e.type = MSG_ERROR;
        e.u.error.code = (uint32_t)(-DIAG_EUSAGE);
        s_text(&e.u.error.text, "no common protocol version");
        s_send_to(C, in->peer, in->peer_len, &e);
        return;
    }
    if (C->nworkers == C->cap_workers) {
        C->cap_workers = C->cap_workers ? 2 * C->cap_workers : 16;
        C->workers = xreallocarray(C->workers, C->cap_workers, sizeof *C->workers);
    }
    w = &C->workers[C->nworkers];
    memset(w, 0, sizeof *w);
    w->key = C->nworkers++;
    memcpy(w->id, in->peer, in->peer_len);
    w->idlen = in->peer_len;
    snprintf(w->name, sizeof w->name, "%.*s", (int)m->u.hello.name.len, m->u.hello.name.p);
    for (char *p = w->name; *p; p++)
        if ((unsigned char)*p < 0x20)
            *p = '?';
    w->threads = m->u.hello.threads;
    w->alive = 1;
    w->last_recv = s_now_ms();
    struct msg r;
    memset(&r, 0, sizeof r);
    r.type = MSG_WELCOME;
    r.u.welcome.version = PROTO_VERSION;
    r.u.welcome.heartbeat_ms = C->o->heartbeat_ms;
    r.u.welcome.timeout_ms = C->o->timeout_ms;
    r.u.welcome.session = C->session;
    s_send(C, w, &r);
    s_log(C, "tessera: worker %s joined%s\n", w->name, NULL);
}

static void s_write_image(struct s_coord *C, uint32_t image)
{
    const struct jobs_image *ji = jobs_image(C->jobs, image);
    struct s_image *im = &C->images[image];
    struct diag d;
    diag_clear(&d);
    int ri = C->scene_of_assets[ji->scene];
    if (film_write_png(im->film, im->path, &d) != 0) {
        s_report_line(C, &d);
        s_fail(C, 1);
        C->rep->scenes[ri].ok = 0;
    } else {
        im->written = 1;
        C->rep->scenes[ri].images++;
    }
    film_destroy(&im->film);
    if (--C->scene_images_left[ri] == 0)
        C->rep->scenes[ri].render_ms = s_now_ms() - C->scene_first_tile_ms[ri];
}

static void s_on_result(struct s_coord *C, struct s_worker *w, const struct msg *m)
{
    int64_t ti = jobs_complete(C->jobs, m->u.result.lease);
    if (ti < 0)
        return; /* stale, duplicate or never issued: every tile is taken once */
    const struct jobs_tile *t = jobs_tile(C->jobs, (uint32_t)ti);
    if (w->outstanding)
        w->outstanding--;
    if (t->x != m->u.result.x || t->y != m->u.result.y || t->w != m->u.result.w ||
        t->h != m->u.result.h) {
        /* the pixels are not for this tile: undo and treat as a fault */
        jobs_release(C->jobs, m->u.result.lease, 1);
        s_violation(C, w, "a result's rectangle does not match its lease");
        return;
    }
    const struct jobs_image *ji = jobs_image(C->jobs, t->image);
    struct s_image *im = &C->images[t->image];
    if (!im->film)
        im->film = film_new((int)ji->width, (int)ji->height, C->o->rounding);
    float *px = xmallocarray((size_t)3 * t->w * t->h, sizeof(float));
    msg_result_pixels(m, px);
    film_put_tile(im->film, (int)t->x, (int)t->y, (int)t->w, (int)t->h, px);
    free(px);
    C->rays += m->u.result.rays;
    C->rep->scenes[C->scene_of_assets[ji->scene]].rays += m->u.result.rays;
    if (ji->tiles_done == ji->ntiles)
        s_write_image(C, t->image);
}

static void s_on_error(struct s_coord *C, struct s_worker *w, const struct msg *m)
{
    if (m->u.error.lease == 0)
        return;
    int64_t ti = jobs_release(C->jobs, m->u.error.lease, 1);
    if (ti < 0)
        return;
    if (w->outstanding)
        w->outstanding--;
    const struct jobs_tile *t = jobs_tile(C->jobs, (uint32_t)ti);
    if (t->nfailed < COORD_MAX_TILE_FAILURES)
        return;
    const struct jobs_image *ji = jobs_image(C->jobs, t->image);
    struct s_image *im = &C->images[t->image];
    if (!im->reported) {
        const struct assets_scene *sc = assets_scene(C->assets, (int)ji->scene);
        struct diag d;
        diag_clear(&d);
        diag_set(&d, DIAG_EINTERNAL, sc->file, 0, "image %s failed on the workers: %.*s",
                 sc->cameras[ji->camera].image_name, (int)m->u.error.text.len,
                 m->u.error.text.p);
        s_report_line(C, &d);
        im->reported = 1;
    }
    int code = -(int)m->u.error.code;
    s_fail(C, diag_exit_status(code) == 2 ? 2 : 1);
    int ri = C->scene_of_assets[ji->scene];
    C->rep->scenes[ri].ok = 0;
    jobs_fail_image(C->jobs, t->image);
    film_destroy(&im->film);
    if (--C->scene_images_left[ri] == 0)
        C->rep->scenes[ri].render_ms = s_now_ms() - C->scene_first_tile_ms[ri];
}

static void s_on_fetch(struct s_coord *C, struct s_worker *w, const struct msg *m)
{
    int si = assets_find_scene(C->assets, m->u.fetch.hash);
    struct diag d;
    diag_clear(&d);
    if (si >= 0) {
        const struct assets_scene *sc = assets_scene(C->assets, si);
        if (link_send_raw(C->sock, w->id, w->idlen, sc->manifest, sc->manifest_len, &d) == 0)
            w->last_send = s_now_ms();
        return;
    }
    const struct assets_blob *b = assets_blob(C->assets, m->u.fetch.hash);
    struct msg r;
    memset(&r, 0, sizeof r);
    if (b) {
        r.type = MSG_BLOB;
        memcpy(r.u.blob.hash, b->hash, PROTO_HASH_SIZE);
        r.u.blob.size = b->size;
        r.u.blob.data = b->data;
    } else {
        r.type = MSG_ERROR;
        r.u.error.code = (uint32_t)(-DIAG_ENOENT);
        s_text(&r.u.error.text, "unknown blob");
    }
    s_send(C, w, &r);
}

static void s_on_loaded(struct s_coord *C, const struct msg *m)
{
    int si = assets_find_scene(C->assets, m->u.loaded.scene);
    if (si < 0)
        return;
    struct coord_scene_report *r = &C->rep->scenes[C->scene_of_assets[si]];
    if (r->build_ms == 0.0)
        r->build_ms = m->u.loaded.build_us / 1e3;
    r->triangles = m->u.loaded.triangles;
}

static void s_on_message(struct s_coord *C, const struct link_in *in)
{
    const struct msg *m = &in->m;
    if (m->type == MSG_HELLO) {
        s_on_hello(C, in);
        return;
    }
    struct s_worker *w = s_find_worker(C, in->peer, in->peer_len);
    if (!w) {
        if (m->type == MSG_GOODBYE)
            return;
        struct msg e;
        memset(&e, 0, sizeof e);
        e.type = MSG_ERROR;
        e.u.error.code = (uint32_t)(-DIAG_EUSAGE);
        s_text(&e.u.error.text, "say HELLO first");
        s_send_to(C, in->peer, in->peer_len, &e);
        return;
    }
    w->last_recv = s_now_ms();
    switch (m->type) {
    case MSG_CREDIT:
        w->window += m->u.credit.tiles;
        if (w->window > 4 * PROTO_MAX_THREADS)
            w->window = 4 * PROTO_MAX_THREADS;
        break;
    case MSG_RESULT:
        s_on_result(C, w, m);
        break;
    case MSG_ERROR:
        s_on_error(C, w, m);
        break;
    case MSG_FETCH:
        s_on_fetch(C, w, m);
        break;
    case MSG_LOADED:
        s_on_loaded(C, m);
        break;
    case MSG_HEARTBEAT:
        break;
    case MSG_GOODBYE:
        s_drop_worker(C, w, "said goodbye");
        break;
    default: /* a coordinator-only message from a worker */
        s_violation(C, w, "sent a coordinator-only message");
        break;
    }
}

static void s_dispatch(struct s_coord *C)
{
    for (uint32_t i = 0; i < C->nworkers; i++) {
        struct s_worker *w = &C->workers[i];
        while (w->alive && w->outstanding < w->window) {
            uint64_t lease;
            int64_t ti = jobs_lease(C->jobs, w->key, &lease);
            if (ti < 0)
                return;
            const struct jobs_tile *t = jobs_tile(C->jobs, (uint32_t)ti);
            const struct jobs_image *ji = jobs_image(C->jobs, t->image);
            const struct assets_scene *sc = assets_scene(C->assets, (int)ji->scene);
            int ri = C->scene_of_assets[ji->scene];
            if (C->scene_first_tile_ms[ri] == 0.0)
                C->scene_first_tile_ms[ri] = s_now_ms();
            struct msg m;
            memset(&m, 0, sizeof m);
            m.type = MSG_TILE;
            m.u.tile.lease = lease;
            memcpy(m.u.tile.scene, sc->hash, PROTO_HASH_SIZE);
            m.u.tile.camera = ji->camera;
            m.u.tile.x = t->x, m.u.tile.y = t->y, m.u.tile.w = t->w, m.u.tile.h = t->h;
            m.u.tile.image_w = ji->width, m.u.tile.image_h = ji->height;
            m.u.tile.flags = C->o->tile_flags;
            if (s_send(C, w, &m) != 0) {
                jobs_release(C->jobs, lease, 0);
                s_drop_worker(C, w, "cannot be reached");
                break;
            }
            w->outstanding++;
        }
    }
}

static void s_timers(struct s_coord *C, double now)
{
    for (uint32_t i = 0; i < C->nworkers; i++) {
        struct s_worker *w = &C->workers[i];
        if (!w->alive)
            continue;
        if (now - w->last_recv > C->o->timeout_ms) {
            s_drop_worker(C, w, "went silent");
            continue;
        }
        if (now - w->last_send >= C->o->heartbeat_ms) {
            struct msg hb;
            memset(&hb, 0, sizeof hb);
            hb.type = MSG_HEARTBEAT;
            s_send(C, w, &hb);
        }
    }
}

static uint32_t s_alive(const struct s_coord *C)
{
    uint32_t n = 0;
    for (uint32_t i = 0; i < C->nworkers; i++)
        n += (uint32_t)C->workers[i].alive;
    return n;
}

static void s_status(struct s_coord *C, double now, int final)
{
    double el = (now - C->t0) / 1e3;
    uint64_t done = jobs_tiles_done(C->jobs), total = jobs_tile_count(C->jobs);
    double rate = el > 0 ? (double)C->rays / el : 0.0;
    double eta = done > 0 && done < total ? el * (double)(total - done) / (double)done : 0.0;
    char extra[160];
    snprintf(extra, sizeof extra, "%u/%u images  %u workers  %.1f Mrays/s",
             jobs_images_done(C->jobs), jobs_image_count(C->jobs), s_alive(C), rate / 1e6);
    progress_update(&C->pg, "", (long long)done, (long long)total, "tiles", extra);
    if (!C->o->status_path || (!final && now - C->last_status < COORD_STATUS_MS))
        return;
    C->last_status = now;
    struct fileio_tmp t;
    struct diag d;
    diag_clear(&d);
    if (fileio_tmp_open(&t, C->o->status_path, &d) != 0)
        return;
    fprintf(t.f,
            "{\"elapsed_s\": %.3f, \"tiles_done\": %llu, \"tiles_total\": %llu, "
            "\"images_done\": %u, \"images_total\": %u, \"workers\": %u, "
            "\"rays_per_s\": %.0f, \"eta_s\": %.3f, \"finished\": %s}\n",
            el, (unsigned long long)done, (unsigned long long)total, jobs_images_done(C->jobs),
            jobs_image_count(C->jobs), s_alive(C), rate, eta, final ? "true" : "false");
    fileio_tmp_commit(&t, &d);
}

/* An output that a previous run finished: a PNG that decodes entirely, at the
 * camera's size. (Outputs appear by rename only when complete, so anything
 * else under the name was damaged by something else, and is redone.) */
static int s_output_complete(const char *path, uint32_t w, uint32_t h)
{
    uint8_t *rgb;
    int pw, ph;
    struct diag d;
    diag_clear(&d);
    if (image_png_read(path, &rgb, &pw, &ph, &d) != 0)
        return 0;
    free(rgb);
    return (uint32_t)pw == w && (uint32_t)ph == h;
}

void coord_report_release(struct coord_report *rep)
{
    for (int i = 0; i < rep->nimages; i++)
        free(rep->images[i]);
    free(rep->images);
    rep->images = NULL;
    rep->nimages = 0;
}

/* Loads every scene and lays out its images; a bad scene is reported and
 * left out. */
static void s_plan(struct s_coord *C, char *const *scenes, int nscenes)
{
    char **paths = NULL;
    int npaths = 0;
    C->scene_of_assets = xcalloc((size_t)nscenes + 1, sizeof *C->scene_of_assets);
    for (int i = 0; i < nscenes; i++) {
        struct coord_scene_report *r = &C->rep->scenes[i];
        r->file = scenes[i];
        struct diag d;
        diag_clear(&d);
        int si = assets_add_scene(C->assets, scenes[i], &d);
        if (si < 0) {
            s_report_line(C, &d);
            s_fail(C, diag_exit_status(d.code));
            continue;
        }
        const struct assets_scene *sc = assets_scene(C->assets, si);
        r->parse_ms = sc->parse_ms;
        r->triangles = sc->triangles;
        /* two scenes must not write the same file */
        int clash = 0;
        for (int c = 0; c < sc->ncameras && !clash; c++) {
            char path[4096];
            snprintf(path, sizeof path, "%s/%s", C->o->outdir, sc->cameras[c].image_name);
            for (int k = 0; k < npaths && !clash; k++)
                if (!strcmp(paths[k], path)) {
                    diag_set(&d, DIAG_EINPUT, scenes[i], sc->cameras[c].line,
                             "ImageName '%s' of Camera %d is also written by an earlier scene",
                             sc->cameras[c].image_name, sc->cameras[c].id);
                    s_report_line(C, &d);
                    s_fail(C, 2);
                    clash = 1;
                }
        }
        if (clash)
            continue;
        C->scene_of_assets[si] = i;
        r->ok = 1;
        for (int c = 0; c < sc->ncameras; c++) {
            char out[4096];
            snprintf(out, sizeof out, "%s/%s", C->o->outdir, sc->cameras[c].image_name);
            C->rep->images = xreallocarray(C->rep->images, (size_t)C->rep->nimages + 1,
                                           sizeof *C->rep->images);
            C->rep->images[C->rep->nimages++] = xstrdup(out);
            paths = xreallocarray(paths, (size_t)npaths + 1, sizeof *paths);
            paths[npaths++] = xstrdup(out);
            if (C->o->resume &&
                s_output_complete(out, sc->cameras[c].width, sc->cameras[c].height)) {
                C->rep->skipped++;
                r->images++;
                continue;
            }
            uint32_t im = jobs_add_image(C->jobs, (uint32_t)si, (uint32_t)c, sc->cameras[c].width,
                                         sc->cameras[c].height, (uint32_t)C->o->tile);
            C->images = xreallocarray(C->images, (size_t)im + 1, sizeof *C->images);
            memset(&C->images[im], 0, sizeof C->images[im]);
            snprintf(C->images[im].path, sizeof C->images[im].path, "%s", out);
            C->scene_images_left[i]++;
        }
    }
    for (int k = 0; k < npaths; k++)
        free(paths[k]);
    free(paths);
}

int coord_run(void *zctx, const struct coord_opts *o, char *const *scenes, int nscenes,
              struct coord_report *rep, struct diag *d)
{
    struct s_coord C;
    memset(&C, 0, sizeof C);
    C.o = o;
    C.rep = rep;
    rep->status = 0;
    rep->nscenes = nscenes;
    progress_init(&C.pg, o->progress ? 0 : -1);
    if (fileio_mkdirs(o->outdir, d) != 0)
        return d->code;
    if (getrandom(&C.session, sizeof C.session, 0) != (ssize_t)sizeof C.session)
        C.session = (uint64_t)time(NULL);
    C.sock = link_socket(zctx, LINK_ROUTER, d);
    if (!C.sock)
        return d->code;
    for (int i = 0; i < o->nbinds; i++) {
        if (link_bind(C.sock, o->binds[i], d) != 0) {
            link_close(&C.sock);
            return d->code;
        }
        const char *port = strrchr(o->binds[i], ':');
        char ep[256];
        if (port && (!strcmp(port, ":*") || !strcmp(port, ":0")) &&
            link_last_endpoint(C.sock, ep, sizeof ep) == 0)
            fprintf(stderr, "tessera: listening on %s\n", ep);
    }
    if (o->status_path) {
        /* an unwritable status file is found now, not silently every second */
        struct fileio_tmp t;
        if (fileio_tmp_open(&t, o->status_path, d) != 0) {
            link_close(&C.sock);
            return d->code;
        }
        fileio_tmp_abort(&t);
    }
    C.assets = assets_new();
    C.jobs = jobs_new();
    C.scene_first_tile_ms = xcalloc((size_t)nscenes + 1, sizeof *C.scene_first_tile_ms);
    C.scene_images_left = xcalloc((size_t)nscenes + 1, sizeof *C.scene_images_left);
    C.t0 = s_now_ms();
    s_plan(&C, scenes, nscenes);
    while (!jobs_finished(C.jobs) && !(o->stop && *o->stop)) {
        zmq_pollitem_t it = {C.sock, 0, ZMQ_POLLIN, 0};
        zmq_poll(&it, 1, 100);
        for (int k = 0; k < 4096; k++) {
            struct link_in in;
            struct diag md;
            diag_clear(&md);
            int got = link_recv(C.sock, LINK_ROUTER, &in, &md);
            if (got == 1) {
                s_on_message(&C, &in);
            } else if (got == DIAG_EINPUT) {
                struct s_worker *w = s_find_worker(&C, in.peer, in.peer_len);
                if (w)
                    s_violation(&C, w, md.msg);
            }
            link_in_release(&in);
            if (got == 0 || got == DIAG_EIO)
                break;
        }
        s_dispatch(&C);
        double now = s_now_ms();
        s_timers(&C, now);
        s_status(&C, now, 0);
    }
    s_status(&C, s_now_ms(), 1);
    progress_clear(&C.pg);
    /* the job is over: let every worker know */
    for (uint32_t i = 0; i < C.nworkers; i++)
        if (C.workers[i].alive) {
            struct msg m;
            memset(&m, 0, sizeof m);
            m.type = MSG_GOODBYE;
            s_text(&m.u.goodbye.reason, "job done");
            s_send(&C, &C.workers[i], &m);
        }
    for (uint32_t i = 0; i < jobs_image_count(C.jobs); i++)
        film_destroy(&C.images[i].film);
    if (o->stop && *o->stop && !jobs_finished(C.jobs))
        s_fail(&C, 1);
    free(C.images);
    free(C.workers);
    free(C.scene_of_assets);
    free(C.scene_first_tile_ms);
    free(C.scene_images_left);
    jobs_destroy(&C.jobs);
    assets_destroy(&C.assets);
    link_close(&C.sock);
    return 0;
}
