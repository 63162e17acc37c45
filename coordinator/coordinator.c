/* coordinator/coordinator.c: see coordinator.h and proto/PROTOCOL.md. */
#include "coordinator/coordinator.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sodium.h>
#include <sys/random.h>
#include <time.h>
#include <unistd.h>
#include <zmq.h>

#include "coordinator/assets.h"
#include "coordinator/jobs.h"
#include "coordinator/journal.h"
#include "coordinator/progress.h"
#include "coordinator/writer.h"
#include "base/digest.h"
#include "base/fileio.h"
#include "core/film.h"
#include "core/image_png.h"
#include "base/xmalloc.h"
#include "proto/link.h"
#include "proto/msg.h"

_Static_assert(COORD_SPAN_MAX_TILES <= JOBS_MAX_SPAN, "a span the job table cannot lease");

struct s_worker {
    uint8_t id[LINK_MAX_PEER_ID];
    size_t idlen;
    uint32_t key; /* stable index: what jobs.c records as the tile holder */
    char name[128];
    uint32_t threads;
    uint32_t window, outstanding;
    uint32_t tiles_out; /* tiles its outstanding leases cover */
    double last_recv, last_send;
    int alive;
    int heard; /* sent something other than HELLO since its WELCOME */
    /* silent past its deadline: its leases went back to the queue, but a
     * frozen worker that wakes up keeps its session (its late results are
     * checked and dropped); forgotten after COORD_FORGET_MS */
    int silent;
    uint32_t stale; /* tiles it held when it went silent, still on their way */
    /* who it is, for faults and the blocklist: its CURVE key when the
     * connection has one, else the name it gave */
    char ident[COORD_IDENT_MAX];
    uint32_t faults; /* proven faults (carried over from its earlier sessions) */
    /* 1 + the assets index of the scene whose MANIFEST went ahead of its last
     * TILE in this session (0: none yet); see s_offer_manifest */
    int offered;
};

/* One output image: its file and, while tiles arrive, its film. */
struct s_image {
    char path[4096];
    struct film *film;
    int writing; /* complete, with the image writer */
    int written;
    int reported;
    uint64_t journal_bytes; /* its tile records in the journal */
};

struct s_coord {
    const struct coord_opts *o;
    void *sock;
    struct writer *writer;
    struct film *spare_film; /* the last one released, for the next image its size */
    struct assets *assets;
    struct jobs *jobs;
    struct s_image *images;
    struct coord_report *rep;
    int *scene_of_assets; /* assets scene index -> report index */
    double *scene_first_tile_ms;
    double job_first_tile_ms; /* the job's first tile out (0: none yet) */
    double *scene_tile_us; /* mean render time of a tile, for spans (0: none yet) */
    int started;           /* tiles go out (see coord_opts.min_workers) */
    int halted;            /* an image could not be written: the job stops */
    uint32_t images_written; /* by this run */
    int *scene_images_left;
    struct s_worker *workers;
    uint32_t nworkers, cap_workers;
    uint64_t session;
    uint64_t rays;
    double t0, last_status;
    struct progress pg;
    /* scene argument i, camera c -> image index (or -1): img_of[img_base[i] + c] */
    int *img_base, *img_of, *assets_of_arg;
    struct journal *journal;
    int journal_pending; /* to be created with the first record */
    uint8_t fingerprint[JOURNAL_FINGERPRINT_SIZE];
    uint32_t *suspects; /* tiles some worker failed, not yet settled */
    size_t nsuspects, cap_suspects;
    char (*blocked)[COORD_IDENT_MAX];
    int nblocked;
    uint8_t *scratch; /* one tile of 8-bit pixels */
    size_t scratch_cap;
    float *px; /* one row of a result's radiance */
    size_t px_cap;
    /* results taken in whose pixels are not yet in their film: a ring of
     * COORD_INTAKE_MAX, the one record of such pixels (s_in_intake) */
    struct s_intake *intake;
    uint32_t intake_head, intake_n;
};

/* A RESULT whose lease was settled when it arrived (the next tiles went out
 * at once) and whose pixels go in later, in arrival order: an accepted one,
 * or a late duplicate to compare with the accepted pixels. */
struct s_intake {
    struct link_in in; /* owns the frame the pixels are in */
    uint32_t worker;   /* the sender's key */
    uint32_t tile, n;  /* the lease's first tile and tile count */
    int late;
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

/* Render threads a worker said it has (at least one). */
static uint32_t s_worker_threads(const struct s_worker *w) { return w->threads ? w->threads : 1; }

/* One lease of w's, of n tiles, is back (its RESULT or its ERROR). */
static void s_lease_back(struct s_worker *w, uint32_t n)
{
    if (w->outstanding)
        w->outstanding--;
    w->tiles_out = w->tiles_out > n ? w->tiles_out - n : 0;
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

static void s_check_suspects(struct s_coord *C);

/* A worker is gone (timeout, goodbye, violation): its tiles return. */
static void s_drop_worker(struct s_coord *C, struct s_worker *w, const char *why)
{
    if (!w->alive)
        return;
    uint32_t n = jobs_release_worker(C->jobs, w->key);
    C->rep->tiles_requeued += n;
    char tail[96];
    snprintf(tail, sizeof tail, " (%u tiles back in the queue)", n);
    if (C->o->verbose) {
        progress_clear(&C->pg);
        fprintf(stderr, "tessera: worker %s left: %s%s\n", w->name, why, n ? tail : "");
    }
    w->alive = 0;
    w->silent = 0;
    w->outstanding = 0;
    w->tiles_out = 0;
    w->stale = 0;
    w->window = 0;
    /* a tile failed by every worker still here can no longer be rendered */
    s_check_suspects(C);
}

static void s_say_goodbye(struct s_coord *C, struct s_worker *w, const char *reason)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_GOODBYE;
    s_text(&m.u.goodbye.reason, reason);
    s_send(C, w, &m);
}

static int s_is_blocked(const struct s_coord *C, const char *ident)
{
    for (int i = 0; i < C->nblocked; i++)
        if (!strcmp(C->blocked[i], ident))
            return 1;
    return 0;
}

/* A worker did something only a faulty or hostile worker does. At
 * COORD_MAX_WORKER_FAULTS it is blocklisted for the rest of the job. */
static void s_fault(struct s_coord *C, struct s_worker *w, const char *why)
{
    if (s_is_blocked(C, w->ident))
        return; /* judged already: its failed tiles rendered later say nothing new */
    w->faults++;
    C->rep->worker_faults++;
    progress_clear(&C->pg);
    fprintf(stderr, "tessera: worker %s: fault %u of %d: %s\n", w->name, w->faults,
            COORD_MAX_WORKER_FAULTS, why);
    if (w->faults < COORD_MAX_WORKER_FAULTS)
        return;
    if (C->nblocked < COORD_MAX_BLOCKED) {
        C->blocked = xreallocarray(C->blocked, (size_t)C->nblocked + 1, sizeof *C->blocked);
        snprintf(C->blocked[C->nblocked++], COORD_IDENT_MAX, "%s", w->ident);
        C->rep->workers_blocklisted++;
    }
    fprintf(stderr, "tessera: worker %s is blocklisted for this job\n", w->name);
    if (w->alive) {
        s_say_goodbye(C, w, "blocklisted for this job");
        s_drop_worker(C, w, "blocklisted");
    }
}

static void s_violation(struct s_coord *C, struct s_worker *w, const char *why)
{
    C->rep->violations++;
    char text[DIAG_MSG_MAX + 32];
    snprintf(text, sizeof text, "protocol violation: %s", why);
    if (w->alive) {
        s_say_goodbye(C, w, "protocol violation");
        s_drop_worker(C, w, why);
    }
    s_fault(C, w, text);
}

/* A slot for a new session: a fresh one while under COORD_MAX_SESSIONS,
 * else the oldest gone one (so a flood of connections cannot grow memory). */
static struct s_worker *s_new_slot(struct s_coord *C)
{
    if (C->nworkers < COORD_MAX_SESSIONS) {
        if (C->nworkers == C->cap_workers) {
            C->cap_workers = C->cap_workers ? 2 * C->cap_workers : 16;
            C->workers = xreallocarray(C->workers, C->cap_workers, sizeof *C->workers);
        }
        struct s_worker *w = &C->workers[C->nworkers];
        memset(w, 0, sizeof *w);
        w->key = C->nworkers++;
        return w;
    }
    for (uint32_t i = 0; i < C->nworkers; i++) {
        struct s_worker *w = &C->workers[i];
        if (!w->alive && w->faults == 0) {
            uint32_t key = w->key;
            memset(w, 0, sizeof *w);
            w->key = key;
            return w;
        }
    }
    return NULL;
}

static void s_refuse(struct s_coord *C, const struct link_in *in, int code, const char *text)
{
    struct msg e;
    memset(&e, 0, sizeof e);
    e.type = MSG_ERROR;
    e.u.error.code = (uint32_t)(-code);
    s_text(&e.u.error.text, text);
    s_send_to(C, in->peer, in->peer_len, &e);
}

static void s_send_welcome(struct s_coord *C, struct s_worker *w)
{
    struct msg r;
    memset(&r, 0, sizeof r);
    r.type = MSG_WELCOME;
    r.u.welcome.version = PROTO_VERSION;
    r.u.welcome.heartbeat_ms = C->o->heartbeat_ms;
    r.u.welcome.timeout_ms = C->o->timeout_ms;
    r.u.welcome.session = C->session;
    s_send(C, w, &r);
}

static void s_on_hello(struct s_coord *C, const struct link_in *in)
{
    const struct msg *m = &in->m;
    if (m->u.hello.version_min > PROTO_VERSION || m->u.hello.version_max < PROTO_VERSION) {
        s_refuse(C, in, DIAG_EUSAGE, "no common protocol version");
        return;
    }
    char name[128], ident[COORD_IDENT_MAX], key[64];
    snprintf(name, sizeof name, "%.*s", (int)m->u.hello.name.len, m->u.hello.name.p);
    for (char *p = name; *p; p++)
        if ((unsigned char)*p < 0x20 || (unsigned char)*p == 0x7f)
            *p = '?';
    if (link_in_property(in, "User-Id", key, sizeof key) == 0)
        snprintf(ident, sizeof ident, "key:%s", key);
    else
        snprintf(ident, sizeof ident, "name:%s", name);
    if (s_is_blocked(C, ident)) {
        struct msg g;
        memset(&g, 0, sizeof g);
        g.type = MSG_GOODBYE;
        s_text(&g.u.goodbye.reason, "blocklisted for this job");
        s_send_to(C, in->peer, in->peer_len, &g);
        return;
    }
    /* a repeated HELLO on a connection is a reconnect: same slot, leases back;
     * but one before anything else since the WELCOME is the same handshake
     * (the worker says HELLO again after WORKER_HELLO_MS unanswered, and the
     * coordinator reads nothing while it plans a job): the same answer */
    struct s_worker *w = s_find_worker(C, in->peer, in->peer_len);
    uint32_t faults = 0;
    if (w && w->alive && !w->heard && !strcmp(w->ident, ident) &&
        w->threads == m->u.hello.threads) {
        w->last_recv = s_now_ms();
        s_send_welcome(C, w);
        return;
    }
    if (w) {
        faults = w->faults;
        s_drop_worker(C, w, "said HELLO again");
        uint32_t k = w->key;
        memset(w, 0, sizeof *w);
        w->key = k;
    } else {
        w = s_new_slot(C);
        if (!w) {
            s_refuse(C, in, DIAG_ELIMIT, "too many workers");
            return;
        }
    }
    /* faults follow a worker across its sessions */
    for (uint32_t i = 0; i < C->nworkers; i++) {
        struct s_worker *o = &C->workers[i];
        if (o != w && !o->alive && o->faults && !strcmp(o->ident, ident)) {
            faults += o->faults;
            o->faults = 0;
        }
    }
    memcpy(w->id, in->peer, in->peer_len);
    w->idlen = in->peer_len;
    snprintf(w->name, sizeof w->name, "%s", name);
    snprintf(w->ident, sizeof w->ident, "%s", ident);
    w->faults = faults;
    w->threads = m->u.hello.threads;
    w->alive = 1;
    w->last_recv = s_now_ms();
    C->rep->sessions++;
    s_send_welcome(C, w);
    s_log(C, "tessera: worker %s joined%s\n", w->name, NULL);
}

/* ---- the journal --------------------------------------------------------------- */

/* The journal cannot be written: one line, and the job goes on without it. */
static void s_journal_lost(struct s_coord *C, const struct diag *d)
{
    char line[DIAG_FILE_MAX + DIAG_MSG_MAX + 16];
    diag_format(d, line, sizeof line);
    progress_clear(&C->pg);
    fprintf(stderr, "tessera: %s; continuing without a journal (a restarted coordinator would "
                    "render this job's unfinished images again)\n", line);
    journal_close(&C->journal, 0);
}

static int s_journal_rewrite(struct s_coord *C, int sync, struct diag *d);
static int s_in_intake(const struct s_coord *C, uint32_t image, uint32_t tile);

static void s_journal_append(struct s_coord *C, const struct journal_entry *e, struct s_image *im)
{
    struct diag d;
    diag_clear(&d);
    if (C->journal_pending) {
        /* made with the first record: a job that never starts leaves no file */
        C->journal_pending = 0;
        if (s_journal_rewrite(C, 0, &d) != 0) { /* the first: nothing to replace */
            s_journal_lost(C, &d);
            return;
        }
        /* the new journal holds every accepted tile, this one included (its
         * pixels, in the scratch buffer, were overwritten meanwhile) */
        if (e->type == JOURNAL_TILE)
            return;
    }
    if (!C->journal)
        return;
    if (journal_append(C->journal, e, &d) != 0) {
        s_journal_lost(C, &d);
        return;
    }
    if (im)
        im->journal_bytes += journal_record_bytes(e);
}

static uint8_t *s_scratch(struct s_coord *C, size_t n)
{
    if (n > C->scratch_cap) {
        free(C->scratch);
        C->scratch = xmalloc(n);
        C->scratch_cap = n;
    }
    return C->scratch;
}

/* A buffer for one row of a result's radiance (n floats). */
static float *s_px(struct s_coord *C, size_t n)
{
    if (n > C->px_cap) {
        free(C->px);
        C->px = xmallocarray(n, sizeof(float));
        C->px_cap = n;
    }
    return C->px;
}

/* The TILE record of an accepted tile, from the film. */
static void s_journal_tile(struct s_coord *C, uint32_t tile, struct journal *to)
{
    const struct jobs_tile *t = jobs_tile(C->jobs, tile);
    const struct jobs_image *ji = jobs_image(C->jobs, t->image);
    struct s_image *im = &C->images[t->image];
    uint8_t *rgb = s_scratch(C, (size_t)t->w * t->h * 3);
    film_get_tile_rgb8(im->film, (int)t->x, (int)t->y, (int)t->w, (int)t->h, rgb);
    struct journal_entry e = {
        .type = JOURNAL_TILE,
        .scene = (uint32_t)C->scene_of_assets[ji->scene],
        .camera = ji->camera,
        .x = t->x, .y = t->y, .w = t->w, .h = t->h,
        .rgb = rgb,
    };
    if (to == C->journal) {
        s_journal_append(C, &e, im);
        return;
    }
    struct diag d;
    diag_clear(&d);
    if (journal_append(to, &e, &d) == 0)
        im->journal_bytes += journal_record_bytes(&e);
}

/* Writes a new journal holding only what is live (the accepted tiles of
 * images not yet written) and puts it in place of the old one. */
static int s_journal_rewrite(struct s_coord *C, int sync, struct diag *d)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", C->o->outdir, JOURNAL_NAME);
    struct journal *nj = journal_create(path, C->fingerprint, d);
    if (!nj)
        return d->code;
    for (uint32_t i = 0; i < jobs_image_count(C->jobs); i++) {
        struct s_image *im = &C->images[i];
        im->journal_bytes = 0;
        const struct jobs_image *ji = jobs_image(C->jobs, i);
        if (!im->film || im->written || ji->failed)
            continue;
        int waiting = s_in_intake(C, i, UINT32_MAX);
        for (uint32_t k = 0; k < ji->ntiles; k++)
            if (jobs_tile(C->jobs, ji->first_tile + k)->state == JOBS_DONE &&
                !(waiting && s_in_intake(C, i, ji->first_tile + k)))
                s_journal_tile(C, ji->first_tile + k, nj); /* the rest when they come in */
    }
    if (journal_commit(nj, sync, d) != 0) {
        journal_close(&nj, 0);
        return d->code;
    }
    journal_close(&C->journal, 0);
    C->journal = nj;
    return 0;
}

static void s_journal_maybe_compact(struct s_coord *C)
{
    if (!C->journal)
        return;
    uint64_t all = journal_bytes(C->journal), live = journal_live_bytes(C->journal);
    uint64_t dead = all > live ? all - live : 0;
    if (dead < JOURNAL_COMPACT_BYTES || dead < live)
        return;
    struct diag d;
    diag_clear(&d);
    if (s_journal_rewrite(C, 1, &d) != 0)
        s_journal_lost(C, &d);
}

/* The job's identity for its journal: the scenes' content, in order, and
 * everything else that decides the pixels. */
static void s_fingerprint(struct s_coord *C, int nscenes)
{
    crypto_generichash_state st;
    crypto_generichash_init(&st, NULL, 0, JOURNAL_FINGERPRINT_SIZE);
    uint32_t head[5] = {1, (uint32_t)C->o->tile, (uint32_t)C->o->rounding, C->o->tile_flags,
                        (uint32_t)nscenes};
    crypto_generichash_update(&st, (const unsigned char *)"tessera job", 11);
    crypto_generichash_update(&st, (const unsigned char *)head, sizeof head);
    for (int i = 0; i < nscenes; i++) {
        uint8_t h[PROTO_HASH_SIZE] = {0};
        if (C->assets_of_arg[i] >= 0)
            memcpy(h, assets_scene(C->assets, C->assets_of_arg[i])->hash, PROTO_HASH_SIZE);
        crypto_generichash_update(&st, h, sizeof h);
    }
    crypto_generichash_final(&st, C->fingerprint, JOURNAL_FINGERPRINT_SIZE);
}

/* Films are reused: a sequence of same-sized frames then allocates (and the
 * kernel faults in and zeroes) one film, not one per frame. */
static struct film *s_film_get(struct s_coord *C, const struct jobs_image *ji)
{
    struct film *f = C->spare_film;
    if (f && f->width == (int)ji->width && f->height == (int)ji->height) {
        C->spare_film = NULL;
        film_clear(f);
        return f;
    }
    return film_new((int)ji->width, (int)ji->height, C->o->rounding);
}

static void s_film_put(struct s_coord *C, struct film **f)
{
    if (!*f)
        return;
    film_destroy(&C->spare_film);
    C->spare_film = *f;
    *f = NULL;
}

struct s_restore {
    struct s_coord *C;
    int nscenes;
    uint64_t tiles, images_before;
};

static int s_restore_one(void *ctx, const struct journal_entry *e)
{
    struct s_restore *R = ctx;
    struct s_coord *C = R->C;
    if (e->scene >= (uint32_t)R->nscenes || C->assets_of_arg[e->scene] < 0)
        return 0;
    const struct assets_scene *sc = assets_scene(C->assets, C->assets_of_arg[e->scene]);
    if (e->camera >= (uint32_t)sc->ncameras)
        return 0;
    if (e->type == JOURNAL_IMAGE) {
        R->images_before++;
        return 0;
    }
    int im = C->img_of[C->img_base[e->scene] + (int)e->camera];
    if (im < 0)
        return 0; /* that image is complete on disk */
    const struct jobs_image *ji = jobs_image(C->jobs, (uint32_t)im);
    uint32_t tile = (uint32_t)C->o->tile;
    if (e->x % tile || e->y % tile || e->x >= ji->width || e->y >= ji->height)
        return 0;
    uint32_t tx = (ji->width + tile - 1) / tile;
    uint32_t idx = ji->first_tile + (e->y / tile) * tx + e->x / tile;
    const struct jobs_tile *t = jobs_tile(C->jobs, idx);
    if (t->x != e->x || t->y != e->y || t->w != e->w || t->h != e->h)
        return 0;
    if (jobs_mark_done(C->jobs, idx) != 0)
        return 0; /* restored already */
    struct s_image *si = &C->images[im];
    if (!si->film)
        si->film = s_film_get(C, ji);
    film_put_tile_rgb8(si->film, (int)e->x, (int)e->y, (int)e->w, (int)e->h, e->rgb);
    R->tiles++;
    return 0;
}

static void s_write_image(struct s_coord *C, uint32_t image);

/* Starts the job's journal: with --resume, first takes back what the last
 * run's journal holds. */
static void s_journal_start(struct s_coord *C, int nscenes, int complete_before)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", C->o->outdir, JOURNAL_NAME);
    s_fingerprint(C, nscenes);
    C->rep->stale_removed += fileio_remove_stale(C->o->outdir, JOURNAL_NAME ".tmp.");
    if (C->rep->stale_removed)
        fprintf(stderr, "tessera: removed %d temporary file%s left by an interrupted run\n",
                C->rep->stale_removed, C->rep->stale_removed == 1 ? "" : "s");
    struct diag d;
    diag_clear(&d);
    if (C->o->resume) {
        struct s_restore R = {C, nscenes, 0, 0};
        struct journal_replay r;
        if (journal_replay(path, C->fingerprint, s_restore_one, &R, &r, &d) != 0) {
            s_report_line(C, &d);
            diag_clear(&d);
        } else if (r.mismatch) {
            fprintf(stderr, "tessera: %s is the journal of another job (other scenes or "
                            "settings): not used\n", path);
        }
        uint32_t restored_images = 0;
        for (uint32_t i = 0; i < jobs_image_count(C->jobs); i++)
            restored_images += C->images[i].film != NULL;
        C->rep->tiles_restored = R.tiles;
        fprintf(stderr,
                "tessera: resuming: %d image%s complete on disk, %llu tile%s of %u image%s "
                "restored from the journal: not rendered again%s\n",
                complete_before, complete_before == 1 ? "" : "s", (unsigned long long)R.tiles,
                R.tiles == 1 ? "" : "s", restored_images, restored_images == 1 ? "" : "s",
                r.dropped ? " (a torn last record was dropped)" : "");
        for (uint32_t i = 0; i < jobs_image_count(C->jobs); i++) {
            const struct jobs_image *ji = jobs_image(C->jobs, i);
            if (C->images[i].film && ji->tiles_done == ji->ntiles)
                s_write_image(C, i);
        }
    }
    if (C->rep->tiles_restored == 0) {
        C->journal_pending = 1;
        return;
    }
    if (s_journal_rewrite(C, 1, &d) != 0)
        s_journal_lost(C, &d);
}

/* A complete image goes to the writer thread; the loop carries on handing
 * out tiles meanwhile, and s_image_written finishes the job's side. */
static void s_write_image(struct s_coord *C, uint32_t image)
{
    struct s_image *im = &C->images[image];
    im->writing = 1;
    writer_submit(C->writer, im->film, im->path, image);
}

/* One of scene ri's images is written or has failed: the scene's render time,
 * and the job's, run to the last of them. */
static void s_image_settled(struct s_coord *C, int ri)
{
    double now = s_now_ms();
    if (--C->scene_images_left[ri] == 0)
        C->rep->scenes[ri].render_ms = now - C->scene_first_tile_ms[ri];
    if (C->job_first_tile_ms > 0.0)
        C->rep->render_ms = now - C->job_first_tile_ms;
}

/* The writer's result for an image: the journal learns that it is on disk
 * (its tile records are then dead) and the film goes. */
static void s_image_written(struct s_coord *C, uint32_t image, int rc, const struct diag *wd)
{
    const struct jobs_image *ji = jobs_image(C->jobs, image);
    struct s_image *im = &C->images[image];
    struct diag d = *wd;
    int ri = C->scene_of_assets[ji->scene];
    im->writing = 0;
    if (rc != 0) {
        /* the output folder cannot take the images (full, read-only, gone):
         * the job stops at the first, keeping what is written and journaled
         * for --resume, instead of rendering every frame to fail it too */
        if (!C->halted) {
            char line[DIAG_FILE_MAX + DIAG_MSG_MAX + 16];
            diag_format(&d, line, sizeof line);
            progress_clear(&C->pg);
            fprintf(stderr, "tessera: %s; stopping the job (%u of %u images written; "
                            "--resume renders the rest)\n",
                    line, C->images_written + (uint32_t)C->rep->skipped,
                    jobs_image_count(C->jobs) + (uint32_t)C->rep->skipped);
            C->halted = 1;
        }
        s_fail(C, 1);
        C->rep->scenes[ri].ok = 0;
    } else {
        C->images_written++;
        im->written = 1;
        C->rep->scenes[ri].images++;
        struct journal_entry e = {.type = JOURNAL_IMAGE, .scene = (uint32_t)ri,
                                  .camera = ji->camera};
        s_journal_append(C, &e, NULL);
        if (C->journal)
            journal_forget(C->journal, im->journal_bytes);
        im->journal_bytes = 0;
        s_journal_maybe_compact(C);
    }
    s_film_put(C, &im->film);
    s_image_settled(C, ri);
}

static void s_fail_image(struct s_coord *C, uint32_t image, int code, const char *why)
{
    const struct jobs_image *ji = jobs_image(C->jobs, image);
    struct s_image *im = &C->images[image];
    if (ji->failed || im->written || im->writing)
        return;
    if (!im->reported) {
        const struct assets_scene *sc = assets_scene(C->assets, (int)ji->scene);
        struct diag d;
        diag_clear(&d);
        diag_set(&d, DIAG_EINTERNAL, sc->file, 0, "image %s failed: %s",
                 sc->cameras[ji->camera].image_name, why);
        s_report_line(C, &d);
        im->reported = 1;
    }
    s_fail(C, diag_exit_status(code) == 2 ? 2 : 1);
    int ri = C->scene_of_assets[ji->scene];
    C->rep->scenes[ri].ok = 0;
    C->rep->images_failed++;
    jobs_fail_image(C->jobs, image);
    s_film_put(C, &im->film);
    if (C->journal)
        journal_forget(C->journal, im->journal_bytes);
    im->journal_bytes = 0;
    s_image_settled(C, ri);
}

/* Every worker connected now has failed the tile (and at least one is). */
static int s_failed_everywhere(const struct s_coord *C, const struct jobs_tile *t)
{
    int alive = 0;
    for (uint32_t i = 0; i < C->nworkers; i++) {
        const struct s_worker *w = &C->workers[i];
        if (!w->alive || w->silent)
            continue;
        alive = 1;
        int failed = 0;
        for (uint8_t k = 0; k < t->nfailed; k++)
            failed |= t->failed_by[k] == w->key;
        if (!failed)
            return 0;
    }
    return alive;
}

/* A tile that failed on COORD_MAX_TILE_FAILURES workers, or on every worker
 * there is, fails its image; the rest of the job goes on. */
static void s_check_tile(struct s_coord *C, uint32_t tile, int code, const char *why)
{
    const struct jobs_tile *t = jobs_tile(C->jobs, tile);
    if (t->state != JOBS_PENDING || t->nfailed == 0)
        return;
    if (t->nfailed < COORD_MAX_TILE_FAILURES && !s_failed_everywhere(C, t))
        return;
    char text[DIAG_MSG_MAX];
    snprintf(text, sizeof text, "a tile failed on %u worker%s: %s", t->nfailed,
             t->nfailed == 1 ? "" : "s", why);
    s_fail_image(C, t->image, code, text);
}

static void s_check_suspects(struct s_coord *C)
{
    size_t k = 0;
    for (size_t i = 0; i < C->nsuspects; i++) {
        uint32_t tile = C->suspects[i];
        s_check_tile(C, tile, DIAG_EINTERNAL, "and no other worker is connected");
        uint8_t st = jobs_tile(C->jobs, tile)->state;
        if (st == JOBS_PENDING || st == JOBS_LEASED)
            C->suspects[k++] = tile;
    }
    C->nsuspects = k;
}

/* Does a RESULT carry the rectangle of its lease (a span's, for a span)? */
static int s_rect_matches(const struct s_coord *C, const struct msg *m)
{
    uint32_t x, y, w, h;
    jobs_lease_rect(C->jobs, m->u.result.lease, &x, &y, &w, &h);
    return m->u.result.x == x && m->u.result.y == y && m->u.result.w == w && m->u.result.h == h;
}

/* A RESULT's pixels row by row, so they stay in the cache: into `film` (if
 * not NULL) at its lease's place, and into the digest of each of the lease's
 * n tiles t[0..n) (sum[n]), chained a row at a time, so that a tile's digest
 * is the same whatever the width of the lease it came in. What a duplicate is
 * compared by: a worker that crafts a collision (base/digest.h) only hides a
 * differing duplicate, which is dropped anyway; accepted pixels never depend
 * on it. */
static void s_result_rows(struct s_coord *C, const struct msg *m, const struct jobs_tile *t,
                          uint32_t n, struct film *film, uint64_t sum[JOBS_MAX_SPAN])
{
    uint32_t rw = m->u.result.w, rh = m->u.result.h;
    float *row = s_px(C, (size_t)3 * rw);
    struct msg_pixels rd;
    msg_pixels_begin(m, &rd);
    for (uint32_t k = 0; k < n; k++)
        sum[k] = 0;
    for (uint32_t y = 0; y < rh; y++) {
        msg_pixels_read(&rd, row, rw);
        if (film)
            film_put_tile(film, (int)t->x, (int)(t->y + y), (int)rw, 1, row);
        for (uint32_t k = 0; k < n; k++)
            sum[k] = digest64(row + (size_t)3 * (t[k].x - t->x),
                              (size_t)3 * t[k].w * sizeof(float), sum[k]);
    }
}

/* Puts a RESULT in the intake (which then owns its frame). */
static void s_intake_push(struct s_coord *C, struct link_in *in, uint32_t worker, uint32_t tile,
                          uint32_t n, int late)
{
    struct s_intake *it = &C->intake[(C->intake_head + C->intake_n++) % COORD_INTAKE_MAX];
    it->in = *in;
    it->worker = worker, it->tile = tile, it->n = n, it->late = late;
}

/* Whether an accepted result waiting in the intake holds pixels of `tile`,
 * or, with tile UINT32_MAX, of any tile of `image`. */
static int s_in_intake(const struct s_coord *C, uint32_t image, uint32_t tile)
{
    for (uint32_t i = 0; i < C->intake_n; i++) {
        const struct s_intake *it = &C->intake[(C->intake_head + i) % COORD_INTAKE_MAX];
        if (it->late)
            continue;
        if (tile == UINT32_MAX ? jobs_tile(C->jobs, it->tile)->image == image
                               : tile >= it->tile && tile - it->tile < it->n)
            return 1;
    }
    return 0;
}

/* A result for a lease that is not outstanding: a late or duplicate result
 * (dropped; compared with the accepted pixels of its tiles that are done, in
 * the intake, after them) or one for a tile never handed out (a violation).
 * 1 when the intake took the message. */
static int s_on_late_result(struct s_coord *C, struct s_worker *w, struct link_in *in)
{
    const struct msg *m = &in->m;
    int64_t ti = jobs_tile_of_lease(C->jobs, m->u.result.lease);
    if (ti < 0) {
        s_violation(C, w, "a result for a tile it was never given");
        return 0;
    }
    if (!s_rect_matches(C, m)) {
        s_violation(C, w, "a result's rectangle does not match its lease");
        return 0;
    }
    C->rep->results_dropped++;
    if (w->stale)
        w->stale--;
    uint32_t n = jobs_lease_tiles(C->jobs, m->u.result.lease), done = 0;
    for (uint32_t k = 0; k < n; k++)
        done += jobs_tile(C->jobs, (uint32_t)ti + k)->state == JOBS_DONE;
    if (!done)
        return 0;
    s_intake_push(C, in, w->key, (uint32_t)ti, n, 1);
    return 1;
}

/* A late duplicate's pixels against the accepted ones (their digests). */
static void s_compare_late(struct s_coord *C, const struct s_intake *it)
{
    const struct jobs_tile *t = jobs_tile(C->jobs, it->tile);
    uint64_t sum[JOBS_MAX_SPAN];
    s_result_rows(C, &it->in.m, t, it->n, NULL, sum);
    int differs = 0;
    for (uint32_t k = 0; k < it->n; k++)
        if (t[k].state == JOBS_DONE && sum[k] != t[k].checksum)
            differs = 1;
    if (differs) {
        C->rep->duplicates_differing++;
        s_fault(C, &C->workers[it->worker],
                "a duplicate result whose pixels differ from the accepted ones");
    }
}

static uint32_t s_threads(const struct s_coord *C);
static void s_dispatch_worker(struct s_coord *C, struct s_worker *w, uint32_t threads);

/* A RESULT: its lease is settled and the worker's next tiles go out now; the
 * pixels wait in the intake (s_intake_take), so that a turn takes in every
 * result that is waiting, and keeps every worker busy, before it converts
 * any. 1 when the intake took the message. */
static int s_on_result(struct s_coord *C, struct s_worker *w, struct link_in *in)
{
    const struct msg *m = &in->m;
    int64_t ti = jobs_outstanding(C->jobs, m->u.result.lease);
    if (ti < 0)
        return s_on_late_result(C, w, in);
    const struct jobs_tile *t = jobs_tile(C->jobs, (uint32_t)ti);
    if (t->worker != w->key) {
        /* someone else's lease: a worker only returns tiles it was given */
        s_violation(C, w, "a result for a tile leased to another worker");
        return 0;
    }
    uint32_t n = jobs_lease_tiles(C->jobs, m->u.result.lease);
    if (!s_rect_matches(C, m)) {
        /* the pixels are not for this lease: it goes back, the worker goes
         * (counted once, as the violation) */
        jobs_release(C->jobs, m->u.result.lease, 0);
        C->rep->tiles_requeued += n;
        s_violation(C, w, "a result's rectangle does not match its lease");
        return 0;
    }
    jobs_complete(C->jobs, m->u.result.lease);
    s_lease_back(w, n);
    const struct jobs_image *ji = jobs_image(C->jobs, t->image);
    int ri = C->scene_of_assets[ji->scene];
    double us = (double)m->u.result.render_us / n, *mean = &C->scene_tile_us[ri];
    us = us > 1.0 ? us : 1.0;
    *mean = *mean > 0.0 ? (1.0 - COORD_SPAN_WEIGHT) * *mean + COORD_SPAN_WEIGHT * us : us;
    s_dispatch_worker(C, w, s_threads(C));
    C->rep->tiles_rendered += n;
    C->rays += m->u.result.rays;
    C->rep->scenes[ri].rays += m->u.result.rays;
    s_intake_push(C, in, w->key, (uint32_t)ti, n, 0);
    /* the workers that failed these tiles failed where another succeeded */
    for (uint32_t k = 0; k < n; k++)
        for (uint8_t f = 0; f < t[k].nfailed; f++)
            if (t[k].failed_by[f] < C->nworkers && t[k].failed_by[f] != w->key)
                s_fault(C, &C->workers[t[k].failed_by[f]],
                        "failed a tile that another worker rendered");
    return 1;
}

/* The oldest result in the intake: an accepted one's pixels go into the
 * film, the digests and the journal (and a complete image to the writer). */
static void s_intake_take(struct s_coord *C)
{
    struct s_intake *it = &C->intake[C->intake_head];
    C->intake_head = (C->intake_head + 1) % COORD_INTAKE_MAX;
    C->intake_n--;
    if (it->late) {
        s_compare_late(C, it);
        link_in_release(&it->in);
        return;
    }
    const struct jobs_tile *t = jobs_tile(C->jobs, it->tile);
    const struct jobs_image *ji = jobs_image(C->jobs, t->image);
    struct s_image *im = &C->images[t->image];
    if (ji->failed) { /* failed meanwhile: its film is gone */
        link_in_release(&it->in);
        return;
    }
    if (!im->film)
        im->film = s_film_get(C, ji);
    uint64_t sum[JOBS_MAX_SPAN];
    s_result_rows(C, &it->in.m, t, it->n, im->film, sum);
    link_in_release(&it->in);
    for (uint32_t k = 0; k < it->n; k++)
        jobs_set_checksum(C->jobs, it->tile + k, sum[k]);
    for (uint32_t k = 0; k < it->n; k++)
        s_journal_tile(C, it->tile + k, C->journal);
    if (ji->tiles_done == ji->ntiles && !s_in_intake(C, t->image, UINT32_MAX))
        s_write_image(C, t->image);
}

static void s_on_error(struct s_coord *C, struct s_worker *w, const struct msg *m)
{
    if (m->u.error.lease == 0)
        return;
    int64_t ti = jobs_outstanding(C->jobs, m->u.error.lease);
    if (ti < 0 || jobs_tile(C->jobs, (uint32_t)ti)->worker != w->key) {
        if (w->stale && jobs_tile_of_lease(C->jobs, m->u.error.lease) >= 0)
            w->stale--;
        return; /* stale, or not its tile */
    }
    uint32_t n = jobs_lease_tiles(C->jobs, m->u.error.lease);
    int code = -(int)m->u.error.code;
    if (code >= 0 || code < -200)
        code = DIAG_EINTERNAL;
    if (code == DIAG_ELIMIT) {
        /* the worker is full (more tiles than its credit, too many scenes):
         * not the tile's fault; it goes to whoever has room */
        jobs_release(C->jobs, m->u.error.lease, 0);
        C->rep->tiles_requeued += n;
        s_lease_back(w, n);
        if (w->window > 1)
            w->window--; /* believe it: fewer tiles at once */
        return;
    }
    jobs_release(C->jobs, m->u.error.lease, 1);
    s_lease_back(w, n);
    C->rep->tile_errors++;
    C->rep->tiles_requeued += n;
    char why[PROTO_MAX_STRING + 64];
    snprintf(why, sizeof why, "%.*s", (int)m->u.error.text.len, m->u.error.text.p);
    for (char *p = why; *p; p++)
        if ((unsigned char)*p < 0x20)
            *p = '?';
    if (C->o->verbose) {
        progress_clear(&C->pg);
        fprintf(stderr, "tessera: worker %s failed a tile: %s\n", w->name, why);
    }
    for (uint32_t k = 0; k < n; k++) {
        if (C->nsuspects == C->cap_suspects) {
            C->cap_suspects = C->cap_suspects ? 2 * C->cap_suspects : 64;
            C->suspects = xreallocarray(C->suspects, C->cap_suspects, sizeof *C->suspects);
        }
        C->suspects[C->nsuspects++] = (uint32_t)ti + k;
    }
    for (uint32_t k = 0; k < n; k++)
        s_check_tile(C, (uint32_t)ti + k, code, why);
    if (C->nsuspects > 4 * jobs_leased(C->jobs) + 1024)
        s_check_suspects(C); /* prune settled ones */
}

/* A scene's MANIFEST goes ahead of the first TILE of it in a session (and again
 * when a worker's tiles change scene): a worker that lacks the scene takes it
 * as the answer to the FETCH it would have sent, and asks for the blobs at
 * once, a round trip sooner; one that has it ignores it (PROTOCOL.md). */
static int s_send_manifest(struct s_coord *C, struct s_worker *w, int scene)
{
    const struct assets_scene *sc = assets_scene(C->assets, scene);
    struct diag d;
    diag_clear(&d);
    if (link_send_raw(C->sock, w->id, w->idlen, sc->manifest, sc->manifest_len, &d) != 0)
        return -1;
    w->last_send = s_now_ms();
    return 0;
}

static int s_offer_manifest(struct s_coord *C, struct s_worker *w, int scene)
{
    if (w->offered == scene + 1)
        return 0;
    if (s_send_manifest(C, w, scene) != 0)
        return -1;
    w->offered = scene + 1;
    return 0;
}

static void s_on_fetch(struct s_coord *C, struct s_worker *w, const struct msg *m)
{
    int si = assets_find_scene(C->assets, m->u.fetch.hash);
    struct diag d;
    diag_clear(&d);
    if (si >= 0) {
        s_send_manifest(C, w, si);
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
    C->rep->scene_loads++;
    struct coord_scene_report *r = &C->rep->scenes[C->scene_of_assets[si]];
    if (r->build_ms == 0.0)
        r->build_ms = m->u.loaded.build_us / 1e3;
    r->triangles = m->u.loaded.triangles;
}

/* One message; 1 when the intake took it (and its frame). */
static int s_on_message(struct s_coord *C, struct link_in *in)
{
    const struct msg *m = &in->m;
    if (m->type == MSG_HELLO) {
        s_on_hello(C, in);
        return 0;
    }
    struct s_worker *w = s_find_worker(C, in->peer, in->peer_len);
    if (!w) {
        if (m->type == MSG_GOODBYE)
            return 0;
        struct msg e;
        memset(&e, 0, sizeof e);
        e.type = MSG_ERROR;
        e.u.error.code = (uint32_t)(-DIAG_EUSAGE);
        s_text(&e.u.error.text, "say HELLO first");
        s_send_to(C, in->peer, in->peer_len, &e);
        return 0;
    }
    w->last_recv = s_now_ms();
    w->heard = 1;
    if (w->silent) {
        w->silent = 0;
        if (C->o->verbose) {
            progress_clear(&C->pg);
            fprintf(stderr, "tessera: worker %s is back\n", w->name);
        }
    }
    switch (m->type) {
    case MSG_CREDIT:
        w->window += m->u.credit.tiles;
        if (w->window > 4 * PROTO_MAX_THREADS)
            w->window = 4 * PROTO_MAX_THREADS;
        break;
    case MSG_RESULT:
        return s_on_result(C, w, in);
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
    return 0;
}

/* The render threads of all reachable workers. */
static uint32_t s_threads(const struct s_coord *C)
{
    uint32_t n = 0;
    for (uint32_t i = 0; i < C->nworkers; i++)
        if (C->workers[i].alive && !C->workers[i].silent)
            n += s_worker_threads(&C->workers[i]);
    return n;
}

/* What the next lease to a worker may be (see COORD_SPAN_MS): `span` tiles,
 * and only while the worker holds fewer than `hold` tiles in all. */
struct s_plan {
    uint32_t span, hold;
};

static struct s_plan s_plan_lease(const struct s_coord *C, const struct s_worker *w,
                                  uint32_t threads)
{
    uint32_t wt = s_worker_threads(w);
    struct s_plan p = {1, COORD_TAIL_PER_THREAD * wt};
    int64_t next = jobs_next_new(C->jobs);
    if (next < 0 || threads == 0)
        return p;
    const struct jobs_tile *t = jobs_tile(C->jobs, (uint32_t)next);
    const struct jobs_image *ji = jobs_image(C->jobs, t->image);
    double us = C->scene_tile_us[C->scene_of_assets[ji->scene]];
    if (us <= 0.0)
        return p; /* no tile of this scene back yet: one by one */
    /* tiles are issued in index order, so these are the image's never-issued
     * ones; a lease takes at most 1 / COORD_SPAN_SHARE of their fair share */
    uint32_t left = ji->first_tile + ji->ntiles - (uint32_t)next;
    double share_ms = (double)left * us * 1e-3 / (COORD_SPAN_SHARE * (double)threads);
    double n = (share_ms < COORD_SPAN_MS ? share_ms : COORD_SPAN_MS) * 1e3 / us;
    double limits[] = {COORD_SPAN_MAX_TILES,
                       (double)(COORD_SPAN_MAX_PIXELS / ((uint64_t)t->w * t->h)),
                       (double)(PROTO_MAX_TILE / t->w)};
    for (size_t i = 0; i < sizeof limits / sizeof *limits; i++)
        n = n < limits[i] ? n : limits[i];
    p.span = n >= 2.0 ? (uint32_t)n : 1;
    /* the rest of the row in even spans: 13 tiles at 10 a lease go as 7 + 6 */
    uint32_t tile = (uint32_t)C->o->tile;
    uint32_t per_row = (ji->width + tile - 1) / tile;
    uint32_t in_row = per_row - ((uint32_t)next - ji->first_tile) % per_row;
    if (p.span > 1 && in_row > p.span) {
        uint32_t k = (in_row + p.span - 1) / p.span;
        p.span = (in_row + k - 1) / k;
    }
    /* three leases per thread, or COORD_QUEUE_MS of tiles when leases are
     * smaller, and no more than a fair share of the image's unfinished tiles:
     * the queue shrinks as they run out */
    double unfinished_ms = (double)(ji->ntiles - ji->tiles_done) * us * 1e-3 /
                           (COORD_SPAN_SHARE * (double)threads);
    double queue_ms = unfinished_ms < COORD_QUEUE_MS ? unfinished_ms : COORD_QUEUE_MS;
    double hold = queue_ms * 1e3 / us, floor3 = 3.0 * p.span;
    hold = hold > floor3 ? hold : floor3;
    hold = hold > COORD_TAIL_PER_THREAD ? hold : COORD_TAIL_PER_THREAD;
    hold *= wt;
    p.hold = hold < (double)UINT32_MAX ? (uint32_t)hold : UINT32_MAX;
    return p;
}

/* Leases tiles to w while its credit lasts and it holds fewer than the plan
 * says (s_plan_lease). */
static void s_dispatch_worker(struct s_coord *C, struct s_worker *w, uint32_t threads)
{
    while (w->alive && !w->silent && w->outstanding + w->stale < w->window) {
        struct s_plan p = s_plan_lease(C, w, threads);
        if (w->tiles_out && w->tiles_out + p.span > p.hold)
            break;
        uint64_t lease;
        int64_t ti = jobs_lease_span(C->jobs, w->key, p.span, &lease);
        if (ti < 0)
            break; /* none left, or none this worker may take: the next may */
        const struct jobs_tile *t = jobs_tile(C->jobs, (uint32_t)ti);
        const struct jobs_image *ji = jobs_image(C->jobs, t->image);
        const struct assets_scene *sc = assets_scene(C->assets, (int)ji->scene);
        int ri = C->scene_of_assets[ji->scene];
        if (C->scene_first_tile_ms[ri] == 0.0) {
            C->scene_first_tile_ms[ri] = s_now_ms();
            if (C->job_first_tile_ms == 0.0)
                C->job_first_tile_ms = C->scene_first_tile_ms[ri];
        }
        struct msg m;
        memset(&m, 0, sizeof m);
        m.type = MSG_TILE;
        m.u.tile.lease = lease;
        memcpy(m.u.tile.scene, sc->hash, PROTO_HASH_SIZE);
        m.u.tile.camera = ji->camera;
        jobs_lease_rect(C->jobs, lease, &m.u.tile.x, &m.u.tile.y, &m.u.tile.w, &m.u.tile.h);
        m.u.tile.image_w = ji->width, m.u.tile.image_h = ji->height;
        m.u.tile.flags = C->o->tile_flags;
        if (s_offer_manifest(C, w, (int)ji->scene) != 0 || s_send(C, w, &m) != 0) {
            jobs_release(C->jobs, lease, 0);
            s_drop_worker(C, w, "cannot be reached");
            break;
        }
        C->rep->leases++;
        w->outstanding++;
        w->tiles_out += jobs_lease_tiles(C->jobs, lease);
    }
}

static uint32_t s_alive(const struct s_coord *C);

static void s_dispatch(struct s_coord *C)
{
    if (!C->started) {
        if (s_alive(C) < C->o->min_workers)
            return; /* --min-workers: the farm is not all here yet */
        C->started = 1;
    }
    uint32_t threads = s_threads(C);
    for (uint32_t i = 0; i < C->nworkers; i++)
        s_dispatch_worker(C, &C->workers[i], threads);
}

static void s_timers(struct s_coord *C, double now)
{
    for (uint32_t i = 0; i < C->nworkers; i++) {
        struct s_worker *w = &C->workers[i];
        if (!w->alive)
            continue;
        if (w->silent) {
            if (now - w->last_recv > COORD_FORGET_MS)
                s_drop_worker(C, w, "stayed silent");
            continue;
        }
        if (now - w->last_recv > C->o->timeout_ms) {
            uint32_t n = jobs_release_worker(C->jobs, w->key);
            C->rep->tiles_requeued += n;
            w->stale = w->outstanding;
            w->outstanding = 0;
            w->tiles_out = 0;
            w->silent = 1;
            progress_clear(&C->pg);
            if (C->o->verbose)
                fprintf(stderr, "tessera: worker %s went silent (%u tiles back in the queue)\n",
                        w->name, n);
            s_check_suspects(C);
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
        n += (uint32_t)(C->workers[i].alive && !C->workers[i].silent);
    return n;
}

/* The status line (and the file, at most every COORD_STATUS_MS); `final` at
 * the job's end, `stopped` if it ended before every image was settled. */
static void s_status(struct s_coord *C, double now, int final, int stopped)
{
    double el = (now - C->t0) / 1e3;
    uint64_t done = jobs_tiles_done(C->jobs), total = jobs_tile_count(C->jobs);
    double rate = el > 0 ? (double)C->rays / el : 0.0;
    /* tiles a resume restored took no time: the rate is this run's own */
    long long base = (long long)C->rep->tiles_restored;
    double eta = progress_eta_s(el, base, (long long)done, (long long)total);
    /* images a resume found complete count as done: the totals are the job's */
    uint32_t skipped = (uint32_t)C->rep->skipped;
    uint32_t images_done = jobs_images_done(C->jobs) + skipped;
    uint32_t images_total = jobs_image_count(C->jobs) + skipped;
    char extra[160];
    snprintf(extra, sizeof extra, "%u/%u images  %u workers  %.1f Mrays/s", images_done,
             images_total, s_alive(C), rate / 1e6);
    progress_update(&C->pg, "", base, (long long)done, (long long)total, "tiles", extra);
    if (!C->o->status_path || (!final && now - C->last_status < COORD_STATUS_MS))
        return;
    C->last_status = now;
    struct fileio_tmp t;
    struct diag d;
    diag_clear(&d);
    if (fileio_tmp_open(&t, C->o->status_path, &d) != 0)
        return;
    char etas[32] = "null"; /* no rate yet */
    if (eta >= 0)
        snprintf(etas, sizeof etas, "%.3f", eta);
    fprintf(t.f,
            "{\"elapsed_s\": %.3f, \"tiles_done\": %llu, \"tiles_total\": %llu, "
            "\"images_done\": %u, \"images_total\": %u, \"workers\": %u, "
            "\"rays_per_s\": %.0f, \"eta_s\": %s, \"finished\": %s, \"stopped\": %s}\n",
            el, (unsigned long long)done, (unsigned long long)total, images_done, images_total,
            s_alive(C), rate, etas, final && !stopped ? "true" : "false",
            final && stopped ? "true" : "false");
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

/* Whether an image name is one the coordinator keeps for its own files in
 * the output folder: the journal and anything else named COORD_OWN_PREFIX...,
 * and the temporaries every output is written under before its rename
 * (".NAME.tmp.PID.N", base/fileio.h), which --resume removes. An image under
 * such a name would be renamed onto the journal, or removed as a stale
 * temporary. */
static int s_name_reserved(const char *name)
{
    if (!strncmp(name, COORD_OWN_PREFIX, strlen(COORD_OWN_PREFIX)))
        return 1;
    return name[0] == '.' && strstr(name, ".tmp.") != NULL;
}

/* Loads every scene and lays out its images; a bad scene is reported and
 * left out. Returns how many images --resume found complete on disk. */
static int s_plan(struct s_coord *C, char *const *scenes, int nscenes)
{
    char **paths = NULL;
    int npaths = 0;
    int complete = 0;
    C->scene_of_assets = xcalloc((size_t)nscenes + 1, sizeof *C->scene_of_assets);
    C->assets_of_arg = xmallocarray((size_t)nscenes + 1, sizeof *C->assets_of_arg);
    C->img_base = xcalloc((size_t)nscenes + 1, sizeof *C->img_base);
    int ncams = 0;
    for (int i = 0; i < nscenes; i++) {
        struct coord_scene_report *r = &C->rep->scenes[i];
        r->file = scenes[i];
        C->assets_of_arg[i] = -1;
        C->img_base[i] = ncams;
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
        for (int c = 0; c < sc->ncameras && !clash; c++)
            if (s_name_reserved(sc->cameras[c].image_name)) {
                diag_set(&d, DIAG_EINPUT, scenes[i], sc->cameras[c].line,
                         "ImageName '%s' of Camera %d is a name Tessera keeps for its own files "
                         "in the output folder (the journal, temporaries)",
                         sc->cameras[c].image_name, sc->cameras[c].id);
                s_report_line(C, &d);
                s_fail(C, 2);
                clash = 1;
            }
        if (clash)
            continue;
        C->scene_of_assets[si] = i;
        C->assets_of_arg[i] = si;
        r->ok = 1;
        C->img_of = xreallocarray(C->img_of, (size_t)ncams + sc->ncameras, sizeof *C->img_of);
        ncams += sc->ncameras;
        for (int c = 0; c < sc->ncameras; c++) {
            C->img_of[C->img_base[i] + c] = -1;
            char out[4096];
            snprintf(out, sizeof out, "%s/%s", C->o->outdir, sc->cameras[c].image_name);
            C->rep->images = xreallocarray(C->rep->images, (size_t)C->rep->nimages + 1,
                                           sizeof *C->rep->images);
            C->rep->images[C->rep->nimages++] = xstrdup(out);
            paths = xreallocarray(paths, (size_t)npaths + 1, sizeof *paths);
            paths[npaths++] = xstrdup(out);
            if (C->o->resume)
                C->rep->stale_removed += fileio_remove_stale_tmp(out);
            if (C->o->resume &&
                s_output_complete(out, sc->cameras[c].width, sc->cameras[c].height)) {
                C->rep->skipped++;
                r->images++;
                complete++;
                continue;
            }
            uint32_t im = jobs_add_image(C->jobs, (uint32_t)si, (uint32_t)c, sc->cameras[c].width,
                                         sc->cameras[c].height, (uint32_t)C->o->tile);
            C->images = xreallocarray(C->images, (size_t)im + 1, sizeof *C->images);
            memset(&C->images[im], 0, sizeof C->images[im]);
            snprintf(C->images[im].path, sizeof C->images[im].path, "%s", out);
            C->img_of[C->img_base[i] + c] = (int)im;
            C->scene_images_left[i]++;
        }
    }
    for (int k = 0; k < npaths; k++)
        free(paths[k]);
    free(paths);
    return complete;
}

/* Takes the writer's results; with wait, all of them (the end of a job). */
static void s_collect_writes(struct s_coord *C, int wait)
{
    uint32_t image;
    int rc;
    struct diag d;
    while (writer_done(C->writer, wait, &image, &rc, &d))
        s_image_written(C, image, rc, &d);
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
    if (access(o->outdir, W_OK | X_OK) != 0)
        return diag_set(d, DIAG_EUSAGE, NULL, 0, "cannot write in the output folder %s: %s",
                        o->outdir, strerror(errno));
    if (getrandom(&C.session, sizeof C.session, 0) != (ssize_t)sizeof C.session)
        C.session = (uint64_t)time(NULL);
    struct security_zap *zap = NULL;
    if (o->server_key && !(zap = security_zap_start(zctx, o->allow, d)))
        return d->code;
    C.sock = link_socket(zctx, LINK_ROUTER, d);
    if (!C.sock) {
        security_zap_stop(&zap);
        return d->code;
    }
    /* nothing a worker sends is larger than a RESULT of one tile */
    link_set_max_message(C.sock, COORD_MAX_IN_MESSAGE(o->tile));
    int curve = 0;
    for (int i = 0; i < o->nbinds; i++) {
        /* options apply to the endpoints bound after them: the in-process
         * worker's inproc:// endpoint (bound first) stays plain */
        if (o->server_key && !curve && strncmp(o->binds[i], "inproc://", 9) != 0) {
            if (security_server(C.sock, o->server_key, d) != 0) {
                link_close(&C.sock);
                security_zap_stop(&zap);
                return d->code;
            }
            curve = 1;
        }
        if (link_bind(C.sock, o->binds[i], d) != 0) {
            link_close(&C.sock);
            security_zap_stop(&zap);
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
            security_zap_stop(&zap);
            return d->code;
        }
        fileio_tmp_abort(&t);
    }
    C.assets = assets_new();
    C.jobs = jobs_new();
    C.scene_first_tile_ms = xcalloc((size_t)nscenes + 1, sizeof *C.scene_first_tile_ms);
    C.scene_tile_us = xcalloc((size_t)nscenes + 1, sizeof *C.scene_tile_us);
    C.scene_images_left = xcalloc((size_t)nscenes + 1, sizeof *C.scene_images_left);
    C.writer = writer_new(d);
    if (!C.writer) {
        jobs_destroy(&C.jobs);
        assets_destroy(&C.assets);
        free(C.scene_first_tile_ms);
        free(C.scene_tile_us);
        free(C.scene_images_left);
        link_close(&C.sock);
        security_zap_stop(&zap);
        return d->code;
    }
    C.t0 = s_now_ms();
    int complete = s_plan(&C, scenes, nscenes);
    C.rep->tiles_total = jobs_tile_count(C.jobs);
    C.intake = xcalloc(COORD_INTAKE_MAX, sizeof *C.intake);
    s_journal_start(&C, nscenes, complete);
    double last_turn = s_now_ms();
    /* the loop ends when every tile is in and every image on disk */
    while ((!jobs_finished(C.jobs) || C.intake_n || writer_pending(C.writer)) &&
           !(o->stop && *o->stop) && !C.halted) {
        zmq_pollitem_t it[2] = {{C.sock, 0, ZMQ_POLLIN, 0},
                                {NULL, writer_fd(C.writer), ZMQ_POLLIN, 0}};
        zmq_poll(it, 2, C.intake_n ? 0 : 100);
        double gap = s_now_ms() - last_turn;
        if (gap > COORD_STALL_MS) {
            /* the coordinator was not running (SIGSTOP, a suspended machine):
             * a worker's deadline counts only time it could be heard */
            for (uint32_t i = 0; i < C.nworkers; i++)
                C.workers[i].last_recv += gap;
        }
        /* every message waiting first (while the intake has room), then the
         * pixels of one result: a worker's next tiles never wait for another
         * worker's pixels */
        for (int k = 0; k < 4096 && C.intake_n < COORD_INTAKE_MAX; k++) {
            struct link_in in;
            struct diag md;
            diag_clear(&md);
            int got = link_recv(C.sock, LINK_ROUTER, &in, &md), kept = 0;
            if (got == 1) {
                kept = s_on_message(&C, &in);
            } else if (got == DIAG_EINPUT) {
                struct s_worker *w = s_find_worker(&C, in.peer, in.peer_len);
                if (w)
                    s_violation(&C, w, md.msg);
            }
            if (!kept)
                link_in_release(&in);
            if (got == 0 || got == DIAG_EIO)
                break;
        }
        s_dispatch(&C);
        if (C.intake_n)
            s_intake_take(&C);
        s_collect_writes(&C, 0);
        double now = s_now_ms();
        last_turn = now;
        s_timers(&C, now);
        s_status(&C, now, 0, 0);
        if (C.journal) {
            struct diag jd;
            diag_clear(&jd);
            if (journal_sync(C.journal, now, 0, &jd) != 0)
                s_journal_lost(&C, &jd);
        }
    }
    /* stopped or not, the tiles taken in go into their images (and the
     * journal), and the images complete are written */
    while (C.intake_n)
        s_intake_take(&C);
    s_collect_writes(&C, 1);
    writer_destroy(&C.writer);
    if (C.journal) {
        /* a finished job needs no journal; an abandoned one keeps it for --resume */
        int finished = jobs_finished(C.jobs);
        struct diag jd;
        diag_clear(&jd);
        if (!finished)
            journal_sync(C.journal, s_now_ms(), 1, &jd);
        journal_close(&C.journal, finished);
    }
    int stopped = !jobs_finished(C.jobs);
    s_status(&C, s_now_ms(), 1, stopped);
    progress_clear(&C.pg);
    if (stopped && o->stop && *o->stop && !C.halted)
        fprintf(stderr,
                "tessera: stopped: %llu of %llu tiles and %u of %u images done; --resume "
                "renders the rest\n",
                (unsigned long long)jobs_tiles_done(C.jobs),
                (unsigned long long)jobs_tile_count(C.jobs),
                C.images_written + (uint32_t)rep->skipped,
                jobs_image_count(C.jobs) + (uint32_t)rep->skipped);
    /* the job is over: let every worker know */
    int goodbyes = 0;
    for (uint32_t i = 0; i < C.nworkers; i++)
        if (C.workers[i].alive) {
            struct msg m;
            memset(&m, 0, sizeof m);
            m.type = MSG_GOODBYE;
            s_text(&m.u.goodbye.reason, "job done");
            s_send(&C, &C.workers[i], &m);
            goodbyes = 1;
        }
    for (uint32_t i = 0; i < jobs_image_count(C.jobs); i++)
        film_destroy(&C.images[i].film);
    film_destroy(&C.spare_film);
    if (stopped)
        s_fail(&C, 1);
    free(C.images);
    free(C.workers);
    free(C.scene_of_assets);
    free(C.scene_first_tile_ms);
    free(C.scene_tile_us);
    free(C.scene_images_left);
    free(C.assets_of_arg);
    free(C.img_base);
    free(C.img_of);
    free(C.suspects);
    free(C.blocked);
    free(C.scratch);
    free(C.px);
    free(C.intake);
    jobs_destroy(&C.jobs);
    assets_destroy(&C.assets);
    link_close_flush(&C.sock, goodbyes ? COORD_GOODBYE_LINGER_MS : 0);
    if (zap)
        rep->auth_refused = security_zap_refused(zap);
    rep->io_errors_held = link_io_errors_held();
    security_zap_stop(&zap);
    return 0;
}
