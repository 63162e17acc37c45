/* coordinator/assembly.c: see assembly.h. */
#include "coordinator/assembly.h"

#include <stdlib.h>
#include <string.h>

#include "base/digest.h"
#include "base/fileio.h"
#include "base/hashmap.h"
#include "base/xmalloc.h"
#include "coordinator/writer.h"
#include "core/film.h"
#include "proto/msg.h"

struct s_image {
    char *path;
    struct film *film; /* while tiles arrive, until written */
    uint32_t scene_arg, camera;
    int writing; /* complete, with the writer */
    int written;
    int failed;
    uint64_t journal_bytes; /* its tile records in the journal */
};

/* A RESULT whose lease was settled when it arrived; its pixels go in later. */
struct s_intake {
    struct link_in in; /* owns the frame the pixels are in */
    uint32_t worker;   /* the sender's key */
    uint32_t tile, n;  /* the lease's first tile and tile count */
    uint32_t accepted, duplicate;
};

struct assembly {
    struct assembly_opts o;
    uint8_t fingerprint[JOURNAL_FINGERPRINT_SIZE];
    struct jobs *jobs;
    struct writer *writer;
    struct s_image *images;
    uint32_t nimages, cap_images;
    uint32_t added, settled;  /* images of the job, and those written or failed */
    struct hashmap *image_of; /* scene_arg << 32 | camera -> image */
    struct film *spare_film;  /* the last one written, for the next image its size */
    struct s_intake intake[ASSEMBLY_INTAKE_MAX];
    uint32_t intake_head, intake_n;
    struct journal *journal;
    int journal_pending; /* to be made with the first record */
    int lost;            /* the journal failed: lost_d waits to be reported */
    struct diag lost_d;
    uint8_t *scratch; /* one tile of 8-bit pixels */
    size_t scratch_cap;
    float *px; /* one row of a result's radiance */
    size_t px_cap;
};

struct assembly *assembly_new(const struct assembly_opts *o, struct jobs *jobs, struct diag *d)
{
    struct assembly *a = xcalloc(1, sizeof *a);
    a->o = *o;
    a->jobs = jobs;
    a->image_of = hashmap_new();
    a->writer = writer_new(d);
    if (!a->writer) {
        hashmap_destroy(&a->image_of);
        free(a);
        return NULL;
    }
    return a;
}

void assembly_destroy(struct assembly **ap)
{
    struct assembly *a = *ap;
    if (!a)
        return;
    for (uint32_t i = 0; i < a->intake_n; i++)
        link_in_release(&a->intake[(a->intake_head + i) % ASSEMBLY_INTAKE_MAX].in);
    writer_destroy(&a->writer);
    journal_close(&a->journal, 0);
    for (uint32_t i = 0; i < a->nimages; i++) {
        film_destroy(&a->images[i].film);
        free(a->images[i].path);
    }
    film_destroy(&a->spare_film);
    free(a->images);
    hashmap_destroy(&a->image_of);
    free(a->scratch);
    free(a->px);
    free(a);
    *ap = NULL;
}

void assembly_add_image(struct assembly *a, uint32_t image, const char *path, uint32_t scene_arg,
                        uint32_t camera)
{
    if (image >= a->cap_images) {
        a->cap_images = a->cap_images ? 2 * a->cap_images : 16;
        while (image >= a->cap_images)
            a->cap_images *= 2;
        a->images = xreallocarray(a->images, a->cap_images, sizeof *a->images);
    }
    struct s_image *im = &a->images[image];
    memset(im, 0, sizeof *im);
    im->path = xstrdup(path);
    im->scene_arg = scene_arg;
    im->camera = camera;
    a->added++;
    if (image >= a->nimages)
        a->nimages = image + 1;
    hashmap_put_u64(a->image_of, (uint64_t)scene_arg << 32 | camera, image);
}

/* ---- films ------------------------------------------------------------------- */

/* Films are reused: a sequence of same-sized frames then allocates (and the
 * kernel faults in and zeroes) one film, not one per frame. */
static struct film *s_film_get(struct assembly *a, uint32_t image)
{
    const struct jobs_image *ji = jobs_image(a->jobs, image);
    struct film *f = a->spare_film;
    if (f && f->width == (int)ji->width && f->height == (int)ji->height) {
        a->spare_film = NULL;
        film_clear(f);
        return f;
    }
    return film_new((int)ji->width, (int)ji->height, a->o.rounding);
}

static void s_film_put(struct assembly *a, struct film **f)
{
    if (!*f)
        return;
    film_destroy(&a->spare_film);
    a->spare_film = *f;
    *f = NULL;
}

static uint8_t *s_scratch(struct assembly *a, size_t n)
{
    if (n > a->scratch_cap) {
        free(a->scratch);
        a->scratch = xmalloc(n);
        a->scratch_cap = n;
    }
    return a->scratch;
}

static float *s_px(struct assembly *a, size_t n)
{
    if (n > a->px_cap) {
        free(a->px);
        a->px = xmallocarray(n, sizeof(float));
        a->px_cap = n;
    }
    return a->px;
}

/* ---- the journal ------------------------------------------------------------- */

static void s_journal_lost(struct assembly *a, const struct diag *d)
{
    journal_close(&a->journal, 0);
    a->journal_pending = 0;
    if (!a->lost) {
        a->lost = 1;
        a->lost_d = *d;
    }
}

static int s_take_lost(struct assembly *a, struct assembly_event *ev)
{
    if (a->lost != 1)
        return 0;
    a->lost = 2; /* said once */
    ev->kind = ASSEMBLY_JOURNAL_LOST;
    ev->d = a->lost_d;
    return 1;
}

static int s_journal_rewrite(struct assembly *a, int sync, struct diag *d);

/* The TILE record of an accepted tile, from its image's film, into `to`. */
static void s_journal_tile(struct assembly *a, uint32_t tile, struct journal *to)
{
    uint32_t image = jobs_tile_image(a->jobs, tile);
    struct s_image *im = &a->images[image];
    struct jobs_rect r;
    jobs_tile_rect(a->jobs, tile, &r);
    uint8_t *rgb = s_scratch(a, (size_t)r.w * r.h * 3);
    film_get_tile_rgb8(im->film, (int)r.x, (int)r.y, (int)r.w, (int)r.h, rgb);
    struct journal_entry e = {
        .type = JOURNAL_TILE,
        .scene = im->scene_arg,
        .camera = im->camera,
        .x = r.x,
        .y = r.y,
        .w = r.w,
        .h = r.h,
        .rgb = rgb,
    };
    struct diag d;
    diag_clear(&d);
    if (journal_append(to, &e, &d) == 0)
        im->journal_bytes += journal_record_bytes(&e);
    else if (to == a->journal)
        s_journal_lost(a, &d);
}

/* The IMAGE record of a written image (a job without a journal yet has none
 * to make: it accepted no tile). */
static void s_journal_image(struct assembly *a, const struct s_image *im)
{
    if (!a->journal)
        return;
    struct journal_entry e = {.type = JOURNAL_IMAGE, .scene = im->scene_arg, .camera = im->camera};
    struct diag d;
    diag_clear(&d);
    if (journal_append(a->journal, &e, &d) != 0)
        s_journal_lost(a, &d);
}

/* Whether an accepted result waiting in the intake holds pixels of `tile`, or,
 * with tile UINT32_MAX, of any tile of `image`. */
static int s_in_intake(const struct assembly *a, uint32_t image, uint32_t tile)
{
    for (uint32_t i = 0; i < a->intake_n; i++) {
        const struct s_intake *it = &a->intake[(a->intake_head + i) % ASSEMBLY_INTAKE_MAX];
        if (!it->accepted)
            continue;
        if (tile == UINT32_MAX) {
            if (jobs_tile_image(a->jobs, it->tile) == image)
                return 1;
        } else if (tile >= it->tile && tile - it->tile < it->n &&
                   (it->accepted >> (tile - it->tile) & 1)) {
            return 1;
        }
    }
    return 0;
}

/* Writes a new journal holding only what is live (the accepted tiles of images
 * not yet written) and puts it in place of the old one. */
static int s_journal_rewrite(struct assembly *a, int sync, struct diag *d)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", a->o.outdir, JOURNAL_NAME);
    struct journal *nj = journal_create(path, a->fingerprint, d);
    if (!nj)
        return d->code;
    for (uint32_t i = 0; i < a->nimages; i++) {
        struct s_image *im = &a->images[i];
        im->journal_bytes = 0;
        const struct jobs_image *ji = jobs_image(a->jobs, i);
        if (!im->film || im->written || im->failed || ji->failed)
            continue;
        int waiting = s_in_intake(a, i, UINT32_MAX);
        for (uint32_t k = 0; k < ji->ntiles; k++) {
            uint32_t t = ji->first_tile + k;
            if (jobs_tile(a->jobs, t)->state == JOBS_DONE && !(waiting && s_in_intake(a, i, t)))
                s_journal_tile(a, t, nj); /* the rest when they come in */
        }
    }
    if (journal_commit(nj, sync, d) != 0) {
        journal_close(&nj, 0);
        return d->code;
    }
    journal_close(&a->journal, 0);
    a->journal = nj;
    return 0;
}

/* Once an image is written: rewritten when the records no longer needed are at
 * least JOURNAL_COMPACT_BYTES and no fewer than the live ones, unless every
 * image is settled (the journal then goes with the job). */
static void s_journal_maybe_compact(struct assembly *a)
{
    if (!a->journal || a->settled >= a->added)
        return;
    uint64_t all = journal_bytes(a->journal), live = journal_live_bytes(a->journal);
    uint64_t dead = all > live ? all - live : 0;
    if (dead < JOURNAL_COMPACT_BYTES || dead < live)
        return;
    struct diag d;
    diag_clear(&d);
    if (s_journal_rewrite(a, 1, &d) != 0)
        s_journal_lost(a, &d);
}

struct s_restore {
    struct assembly *a;
    uint64_t tiles;
};

static int s_restore_one(void *ctx, const struct journal_entry *e)
{
    struct s_restore *R = ctx;
    struct assembly *a = R->a;
    if (e->type != JOURNAL_TILE)
        return 0;
    uint64_t image;
    if (!hashmap_get_u64(a->image_of, (uint64_t)e->scene << 32 | e->camera, &image))
        return 0; /* not an image of this run (complete on disk) */
    int64_t t = jobs_tile_at(a->jobs, (uint32_t)image, e->x, e->y);
    if (t < 0)
        return 0;
    struct jobs_rect r;
    jobs_tile_rect(a->jobs, (uint32_t)t, &r);
    if (r.w != e->w || r.h != e->h || jobs_mark_done(a->jobs, (uint32_t)t) != 0)
        return 0; /* not this grid's, or restored already */
    struct s_image *im = &a->images[image];
    if (!im->film)
        im->film = s_film_get(a, (uint32_t)image);
    film_put_tile_rgb8(im->film, (int)e->x, (int)e->y, (int)e->w, (int)e->h, e->rgb);
    R->tiles++;
    return 0;
}

static void s_write_image(struct assembly *a, uint32_t image)
{
    struct s_image *im = &a->images[image];
    im->writing = 1;
    writer_submit(a->writer, im->film, im->path, image);
}

uint64_t assembly_start(struct assembly *a, const uint8_t *fp, uint32_t *restored_images,
                        int *dropped, struct assembly_event *ev)
{
    memcpy(a->fingerprint, fp, JOURNAL_FINGERPRINT_SIZE);
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", a->o.outdir, JOURNAL_NAME);
    struct diag d;
    diag_clear(&d);
    struct s_restore R = {a, 0};
    *restored_images = 0;
    *dropped = 0;
    ev->kind = ASSEMBLY_NONE;
    if (a->o.resume) {
        struct journal_replay r;
        memset(&r, 0, sizeof r);
        if (journal_replay(path, a->fingerprint, s_restore_one, &R, &r, &d) != 0) {
            ev->kind = ASSEMBLY_JOURNAL_LOST;
            ev->d = d;
            diag_clear(&d);
        }
        *dropped = r.dropped != 0;
        for (uint32_t i = 0; i < a->nimages; i++) {
            const struct jobs_image *ji = jobs_image(a->jobs, i);
            *restored_images += a->images[i].film != NULL;
            if (a->images[i].film && ji->tiles_done == ji->ntiles)
                s_write_image(a, i);
        }
    }
    if (R.tiles == 0) {
        a->journal_pending = 1;
        return 0;
    }
    if (s_journal_rewrite(a, 1, &d) != 0)
        s_journal_lost(a, &d);
    return R.tiles;
}

/* ---- results ----------------------------------------------------------------- */

int assembly_has_room(const struct assembly *a) { return a->intake_n < ASSEMBLY_INTAKE_MAX; }

uint32_t assembly_waiting(const struct assembly *a) { return a->intake_n; }

int assembly_take(struct assembly *a, struct link_in *in, uint32_t worker, uint32_t tile,
                  uint32_t n, uint32_t accepted, uint32_t duplicate)
{
    if (!accepted && !duplicate)
        return 0;
    struct s_intake *it = &a->intake[(a->intake_head + a->intake_n++) % ASSEMBLY_INTAKE_MAX];
    it->in = *in;
    it->worker = worker, it->tile = tile, it->n = n;
    it->accepted = accepted, it->duplicate = duplicate;
    return 1;
}

/* A RESULT's pixels row by row, so they stay in the cache: the accepted
 * tiles' into `film` (if not NULL) and every tile's into its digest (sum[k]),
 * chained a row at a time, so that a tile's digest is the same whatever the
 * width of the lease it came in. What a duplicate is compared by: a worker
 * that crafts a collision (base/digest.h) only hides a differing duplicate,
 * which is dropped anyway; accepted pixels never depend on it. */
static void s_rows(struct assembly *a, const struct s_intake *it, struct film *film,
                   uint64_t sum[JOBS_MAX_SPAN])
{
    const struct msg *m = &it->in.m;
    uint32_t rw = m->u.result.w, rh = m->u.result.h;
    float *row = s_px(a, (size_t)3 * rw);
    struct jobs_rect r[JOBS_MAX_SPAN];
    for (uint32_t k = 0; k < it->n; k++) {
        jobs_tile_rect(a->jobs, it->tile + k, &r[k]);
        sum[k] = 0;
    }
    struct msg_pixels rd;
    msg_pixels_begin(m, &rd);
    int whole = film && it->accepted == (1u << it->n) - 1;
    for (uint32_t y = 0; y < rh; y++) {
        msg_pixels_read(&rd, row, rw);
        if (whole)
            film_put_tile(film, (int)r[0].x, (int)(r[0].y + y), (int)rw, 1, row);
        for (uint32_t k = 0; k < it->n; k++) {
            const float *seg = row + (size_t)3 * (r[k].x - r[0].x);
            if (film && !whole && (it->accepted >> k & 1))
                film_put_tile(film, (int)r[k].x, (int)(r[0].y + y), (int)r[k].w, 1, seg);
            sum[k] = digest64(seg, (size_t)3 * r[k].w * sizeof(float), sum[k]);
        }
    }
}

int assembly_step(struct assembly *a, struct assembly_event *ev)
{
    ev->kind = ASSEMBLY_NONE;
    if (s_take_lost(a, ev))
        return 1;
    if (!a->intake_n)
        return 0;
    struct s_intake *it = &a->intake[a->intake_head];
    a->intake_head = (a->intake_head + 1) % ASSEMBLY_INTAKE_MAX;
    a->intake_n--;
    uint32_t image = jobs_tile_image(a->jobs, it->tile);
    struct s_image *im = &a->images[image];
    const struct jobs_image *ji = jobs_image(a->jobs, image);
    int live = it->accepted && !ji->failed && !im->failed;
    if (live && !im->film)
        im->film = s_film_get(a, image);
    uint64_t sum[JOBS_MAX_SPAN];
    s_rows(a, it, live ? im->film : NULL, sum);
    link_in_release(&it->in);
    int differs = 0, journaled = 0;
    if (live && a->journal_pending) {
        /* the job's first accepted tiles: the journal is made holding them all */
        struct diag d;
        diag_clear(&d);
        a->journal_pending = 0;
        if (s_journal_rewrite(a, 0, &d) != 0)
            s_journal_lost(a, &d);
        journaled = 1;
    }
    for (uint32_t k = 0; k < it->n; k++) {
        uint32_t t = it->tile + k;
        if (live && (it->accepted >> k & 1)) {
            jobs_set_checksum(a->jobs, t, sum[k]);
            if (a->journal && !journaled)
                s_journal_tile(a, t, a->journal);
        } else if (it->duplicate >> k & 1) {
            uint64_t accepted;
            differs |= jobs_checksum(a->jobs, t, &accepted) && accepted != sum[k];
        }
    }
    if (live && ji->tiles_done == ji->ntiles && !im->writing && !im->written &&
        !s_in_intake(a, image, UINT32_MAX))
        s_write_image(a, image);
    if (differs) {
        ev->kind = ASSEMBLY_DIFFERING;
        ev->worker = it->worker;
    }
    return 1;
}

/* ---- the writer -------------------------------------------------------------- */

int assembly_collect(struct assembly *a, int wait, struct assembly_event *ev)
{
    ev->kind = ASSEMBLY_NONE;
    if (s_take_lost(a, ev))
        return 1;
    uint32_t image;
    int rc;
    struct diag d;
    if (!writer_done(a->writer, wait, &image, &rc, &d))
        return 0;
    struct s_image *im = &a->images[image];
    im->writing = 0;
    ev->image = image;
    if (rc != 0) {
        ev->kind = ASSEMBLY_WRITE_FAILED;
        ev->d = d;
    } else {
        ev->kind = ASSEMBLY_WRITTEN;
        im->written = 1;
        a->settled++;
        s_journal_image(a, im);
        if (a->journal)
            journal_forget(a->journal, im->journal_bytes);
        im->journal_bytes = 0;
        s_journal_maybe_compact(a);
        jobs_image_release(a->jobs, image);
    }
    s_film_put(a, &im->film);
    return 1;
}

int assembly_fd(const struct assembly *a) { return writer_fd(a->writer); }

uint32_t assembly_writing(const struct assembly *a) { return writer_pending(a->writer); }

void assembly_fail_image(struct assembly *a, uint32_t image)
{
    struct s_image *im = &a->images[image];
    if (im->failed || im->written || im->writing)
        return;
    im->failed = 1;
    a->settled++;
    s_film_put(a, &im->film);
    if (a->journal)
        journal_forget(a->journal, im->journal_bytes);
    im->journal_bytes = 0;
}

int assembly_image_busy(const struct assembly *a, uint32_t image)
{
    const struct s_image *im = &a->images[image];
    return im->failed || im->written || im->writing;
}

void assembly_sync(struct assembly *a, double now_ms, struct assembly_event *ev)
{
    ev->kind = ASSEMBLY_NONE;
    if (a->journal) {
        struct diag d;
        diag_clear(&d);
        if (journal_sync(a->journal, now_ms, 0, &d) != 0)
            s_journal_lost(a, &d);
    }
    s_take_lost(a, ev);
}

void assembly_finish(struct assembly *a, int finished)
{
    if (!a->journal)
        return;
    struct diag d;
    diag_clear(&d);
    if (!finished)
        journal_sync(a->journal, 0.0, 1, &d);
    journal_close(&a->journal, finished);
}
