/* coordinator/jobs.c: see jobs.h. Tiles to issue again wait in a binary min-heap
 * keyed by tile index, so the earliest frame's tiles always go first; lease
 * deadlines wait in a second min-heap keyed by time, checked lazily (an entry
 * whose lease was answered meanwhile is dropped when it comes up). */
#include "coordinator/jobs.h"

#include <assert.h>
#include <stdlib.h>
#include <string.h>

#include "base/xmalloc.h"

struct s_img {
    struct jobs_image pub;
    struct jobs_tile *tiles; /* while in work: from its first issue to its release */
    uint64_t *sums;          /* after its release, for a while: its tiles' checksums */
};

struct s_due {
    double at;
    uint64_t lease;
    uint32_t worker;
};

struct jobs {
    struct s_img *images;
    uint32_t nimages, cap_images;
    uint64_t ntiles;
    uint64_t next_new; /* first never-issued tile */
    uint32_t *heap;    /* tiles to issue again */
    uint64_t nheap, cap_heap;
    struct s_due *due; /* lease deadlines */
    size_t ndue, cap_due;
    uint64_t done, leased;
    uint32_t images_done;
    uint32_t *work; /* the images whose tile records exist, in no order */
    uint32_t nwork, cap_work;
    uint32_t *kept; /* released images that keep their checksums, oldest first (a ring) */
    uint32_t kept_head, nkept, cap_kept;
    uint64_t kept_tiles;
    int64_t exhausted; /* 1 + a tile issued JOBS_MAX_EPOCH times, not issued again; 0: none */
};

/* What jobs_tile shows for an image without records: never issued, or settled. */
static const struct jobs_tile s_never = {
    .state = JOBS_PENDING, .span = 1, .worker = JOBS_NOBODY, .old_worker = JOBS_NOBODY};
static const struct jobs_tile s_done = {
    .state = JOBS_DONE, .span = 1, .worker = JOBS_NOBODY, .old_worker = JOBS_NOBODY};
static const struct jobs_tile s_failed = {
    .state = JOBS_FAILED, .span = 1, .worker = JOBS_NOBODY, .old_worker = JOBS_NOBODY};

struct jobs *jobs_new(void) { return xcalloc(1, sizeof(struct jobs)); }

int64_t jobs_exhausted(struct jobs *j)
{
    int64_t t = j->exhausted - 1;
    j->exhausted = 0;
    return t;
}

void jobs_destroy(struct jobs **jp)
{
    if (!jp || !*jp)
        return;
    struct jobs *j = *jp;
    for (uint32_t i = 0; i < j->nimages; i++) {
        free(j->images[i].tiles);
        free(j->images[i].sums);
    }
    free(j->images);
    free(j->kept);
    free(j->heap);
    free(j->due);
    free(j->work);
    free(j);
    *jp = NULL;
}

uint64_t jobs_tiles_of(uint32_t width, uint32_t height, uint32_t tile)
{
    assert(tile > 0);
    return (uint64_t)((width + (uint64_t)tile - 1) / tile) *
           (uint64_t)((height + (uint64_t)tile - 1) / tile);
}

int64_t jobs_add_image(struct jobs *j, uint32_t scene, uint32_t camera, uint32_t width,
                       uint32_t height, uint32_t tile)
{
    assert(width > 0 && height > 0 && tile > 0);
    uint64_t n = jobs_tiles_of(width, height, tile);
    if (j->nimages >= JOBS_MAX_IMAGES || j->ntiles + n > JOBS_MAX_TILES)
        return -1;
    if (j->nimages == j->cap_images) {
        j->cap_images = j->cap_images ? 2 * j->cap_images : 16;
        j->images = xreallocarray(j->images, j->cap_images, sizeof *j->images);
    }
    struct s_img *im = &j->images[j->nimages];
    memset(im, 0, sizeof *im);
    im->pub.scene = scene;
    im->pub.camera = camera;
    im->pub.width = width;
    im->pub.height = height;
    im->pub.tile = tile;
    im->pub.tiles_x = (width + tile - 1) / tile;
    im->pub.tiles_y = (height + tile - 1) / tile;
    im->pub.first_tile = (uint32_t)j->ntiles;
    im->pub.ntiles = (uint32_t)n;
    j->ntiles += n;
    return j->nimages++;
}

/* ---- the grid ---------------------------------------------------------------- */

/* The image a tile index falls in (binary search over first_tile). */
static uint32_t s_image_of(const struct jobs *j, uint64_t tile)
{
    assert(tile < j->ntiles);
    uint32_t lo = 0, hi = j->nimages - 1;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo + 1) / 2;
        if (j->images[mid].pub.first_tile <= tile)
            lo = mid;
        else
            hi = mid - 1;
    }
    return lo;
}

uint32_t jobs_tile_image(const struct jobs *j, uint32_t tile) { return s_image_of(j, tile); }

void jobs_tile_rect(const struct jobs *j, uint32_t tile, struct jobs_rect *r)
{
    const struct jobs_image *im = &j->images[s_image_of(j, tile)].pub;
    uint32_t k = tile - im->first_tile;
    r->x = k % im->tiles_x * im->tile;
    r->y = k / im->tiles_x * im->tile;
    r->w = im->width - r->x < im->tile ? im->width - r->x : im->tile;
    r->h = im->height - r->y < im->tile ? im->height - r->y : im->tile;
}

int64_t jobs_tile_at(const struct jobs *j, uint32_t image, uint32_t x, uint32_t y)
{
    if (image >= j->nimages)
        return -1;
    const struct jobs_image *im = &j->images[image].pub;
    if (x % im->tile || y % im->tile || x >= im->width || y >= im->height)
        return -1;
    return (int64_t)im->first_tile + (int64_t)(y / im->tile) * im->tiles_x + x / im->tile;
}

/* The record of a tile, made with its image's if `make` and not made yet;
 * NULL when its image has none (never issued, without `make`; or released). */
static struct jobs_tile *s_tile(struct jobs *j, uint64_t tile, int make)
{
    struct s_img *im = &j->images[s_image_of(j, tile)];
    if (!im->tiles) {
        if (!make || im->pub.released)
            return NULL;
        im->tiles = xmallocarray(im->pub.ntiles, sizeof *im->tiles);
        for (uint32_t i = 0; i < im->pub.ntiles; i++)
            im->tiles[i] = s_never;
        if (j->nwork == j->cap_work) {
            j->cap_work = j->cap_work ? 2 * j->cap_work : 16;
            j->work = xreallocarray(j->work, j->cap_work, sizeof *j->work);
        }
        j->work[j->nwork++] = (uint32_t)(im - j->images);
    }
    return &im->tiles[tile - im->pub.first_tile];
}

/* ---- the queue of tiles to issue again ------------------------------------ */

static void s_heap_push(struct jobs *j, uint32_t v)
{
    if (j->nheap == j->cap_heap) {
        j->cap_heap = j->cap_heap ? 2 * j->cap_heap : 64;
        j->heap = xreallocarray(j->heap, j->cap_heap, sizeof *j->heap);
    }
    uint64_t i = j->nheap++;
    while (i > 0 && j->heap[(i - 1) / 2] > v) {
        j->heap[i] = j->heap[(i - 1) / 2];
        i = (i - 1) / 2;
    }
    j->heap[i] = v;
}

static uint32_t s_heap_pop(struct jobs *j)
{
    uint32_t top = j->heap[0];
    uint32_t last = j->heap[--j->nheap];
    uint64_t i = 0;
    for (;;) {
        uint64_t c = 2 * i + 1;
        if (c >= j->nheap)
            break;
        if (c + 1 < j->nheap && j->heap[c + 1] < j->heap[c])
            c++;
        if (j->heap[c] >= last)
            break;
        j->heap[i] = j->heap[c];
        i = c;
    }
    if (j->nheap)
        j->heap[i] = last;
    return top;
}

/* A tile goes (back) to the queue, once. */
static void s_queue(struct jobs *j, struct jobs_tile *t, uint64_t tile)
{
    if (!t->queued) {
        t->queued = 1;
        s_heap_push(j, (uint32_t)tile);
    }
}

/* ---- deadlines --------------------------------------------------------------- */

static void s_due_push(struct jobs *j, double at, uint64_t lease, uint32_t worker)
{
    if (j->ndue == j->cap_due) {
        j->cap_due = j->cap_due ? 2 * j->cap_due : 64;
        j->due = xreallocarray(j->due, j->cap_due, sizeof *j->due);
    }
    size_t i = j->ndue++;
    struct s_due v = {at, lease, worker};
    while (i > 0 && j->due[(i - 1) / 2].at > at) {
        j->due[i] = j->due[(i - 1) / 2];
        i = (i - 1) / 2;
    }
    j->due[i] = v;
}

static void s_due_pop(struct jobs *j)
{
    struct s_due last = j->due[--j->ndue];
    size_t i = 0;
    for (;;) {
        size_t c = 2 * i + 1;
        if (c >= j->ndue)
            break;
        if (c + 1 < j->ndue && j->due[c + 1].at < j->due[c].at)
            c++;
        if (j->due[c].at >= last.at)
            break;
        j->due[i] = j->due[c];
        i = c;
    }
    if (j->ndue)
        j->due[i] = last;
}

/* ---- leases ------------------------------------------------------------------ */

static uint64_t s_lease_of(uint32_t epoch, uint64_t tile) { return (uint64_t)epoch << 32 | tile; }

static int s_failed_by(const struct jobs_tile *t, uint32_t worker)
{
    for (uint8_t i = 0; i < t->nfailed; i++)
        if (t->failed_by[i] == worker)
            return 1;
    return 0;
}

static void s_record_failure(struct jobs_tile *t, uint32_t worker)
{
    if (!s_failed_by(t, worker) && t->nfailed < JOBS_MAX_FAILED_WORKERS)
        t->failed_by[t->nfailed++] = worker;
}

/* Requeued tiles a worker may not take are set aside while looking, at most
 * this many per call (then the worker gets nothing this time). */
#define JOBS_MAX_PASSED_OVER 64

/* Whether never-issued tile u may join a span headed by tile `head` (index h). */
static int s_joins(const struct jobs *j, const struct s_img *im, uint64_t h, uint64_t u)
{
    uint64_t first = im->pub.first_tile;
    if (u >= first + im->pub.ntiles)
        return 0;
    if ((h - first) / im->pub.tiles_x != (u - first) / im->pub.tiles_x)
        return 0; /* another row */
    (void)j;
    return im->tiles[u - first].state == JOBS_PENDING;
}

int64_t jobs_lease(struct jobs *j, uint32_t worker, double deadline_ms, uint64_t *lease)
{
    return jobs_lease_span(j, worker, 1, deadline_ms, lease);
}

int64_t jobs_lease_span(struct jobs *j, uint32_t worker, uint32_t max_tiles, double deadline_ms,
                        uint64_t *lease)
{
    uint32_t passed[JOBS_MAX_PASSED_OVER];
    int npassed = 0;
    int64_t got = -1;
    if (max_tiles < 1)
        max_tiles = 1;
    if (max_tiles > JOBS_MAX_SPAN)
        max_tiles = JOBS_MAX_SPAN;
    for (;;) {
        uint64_t idx;
        int fresh = 0;
        if (j->nheap) {
            idx = s_heap_pop(j);
        } else if (j->next_new < j->ntiles) {
            struct s_img *im = &j->images[s_image_of(j, j->next_new)];
            if (im->pub.failed || im->pub.released) { /* settled before its first issue */
                j->next_new = (uint64_t)im->pub.first_tile + im->pub.ntiles;
                continue;
            }
            idx = j->next_new++, fresh = 1;
        } else {
            break;
        }
        struct jobs_tile *t = s_tile(j, idx, 1);
        if (!t)
            continue; /* its image was released meanwhile */
        if (!fresh)
            t->queued = 0;
        if (t->state != JOBS_PENDING)
            continue; /* done meanwhile (a late result, a journal), or its image failed */
        if (t->epoch >= JOBS_MAX_EPOCH) {
            j->exhausted = (int64_t)idx + 1; /* the caller fails its image */
            continue;
        }
        if (s_failed_by(t, worker)) {
            passed[npassed++] = (uint32_t)idx;
            t->queued = 1; /* pushed back below */
            if (npassed == JOBS_MAX_PASSED_OVER)
                break;
            continue;
        }
        uint32_t n = 1;
        if (fresh) {
            struct s_img *im = &j->images[s_image_of(j, idx)];
            while (n < max_tiles && j->next_new < j->ntiles && s_joins(j, im, idx, j->next_new)) {
                n++;
                j->next_new++;
            }
        }
        for (uint32_t k = 0; k < n; k++) {
            struct jobs_tile *c = t + k;
            c->state = JOBS_LEASED;
            c->epoch++;
            c->worker = worker;
            if (c->epoch == 1)
                c->span = k == 0 ? (uint8_t)n : 0;
        }
        j->leased += n;
        *lease = s_lease_of(t->epoch, idx);
        s_due_push(j, deadline_ms, *lease, worker);
        got = (int64_t)idx;
        break;
    }
    for (int i = 0; i < npassed; i++)
        s_heap_push(j, passed[i]);
    return got;
}

/* The tile record a lease names and the tiles it covers; NULL when it names
 * none (or its image's records are gone: *released set). */
static struct jobs_tile *s_named(const struct jobs *j, uint64_t lease, uint32_t *n, int *released)
{
    uint64_t idx = lease & 0xffffffffu;
    uint32_t epoch = (uint32_t)(lease >> 32);
    *n = 0;
    *released = 0;
    if (idx >= j->ntiles || epoch == 0)
        return NULL;
    const struct s_img *im = &j->images[s_image_of(j, idx)];
    if (!im->tiles) {
        *released = im->pub.released;
        return NULL;
    }
    struct jobs_tile *t = &im->tiles[idx - im->pub.first_tile];
    if (epoch > t->epoch || (epoch == 1 && t->span == 0))
        return NULL;
    *n = epoch == 1 ? t->span : 1;
    return t;
}

int64_t jobs_tile_of_lease(const struct jobs *j, uint64_t lease)
{
    uint32_t n;
    int released;
    const struct jobs_tile *t = s_named(j, lease, &n, &released);
    return t || released ? (int64_t)(lease & 0xffffffffu) : -1;
}

uint32_t jobs_lease_tiles(const struct jobs *j, uint64_t lease)
{
    uint32_t n;
    int released;
    return s_named(j, lease, &n, &released) ? n : 0;
}

void jobs_lease_rect(const struct jobs *j, uint64_t lease, struct jobs_rect *r)
{
    uint32_t n = jobs_lease_tiles(j, lease);
    assert(n > 0);
    uint32_t idx = (uint32_t)(lease & 0xffffffffu);
    jobs_tile_rect(j, idx, r);
    struct jobs_rect last;
    jobs_tile_rect(j, idx + n - 1, &last);
    r->w = last.x + last.w - r->x;
}

int64_t jobs_next_new(const struct jobs *j)
{
    return j->next_new < j->ntiles ? (int64_t)j->next_new : -1;
}

/* Who holds tile c under a lease of `epoch`: its latest lease's holder, its
 * earlier one's, or JOBS_NOBODY (that lease is no longer either). */
static uint32_t s_holder(const struct jobs_tile *c, uint32_t epoch)
{
    if (c->state == JOBS_LEASED && c->epoch == epoch && c->worker != JOBS_NOBODY)
        return c->worker;
    if (c->old_worker != JOBS_NOBODY && c->old_epoch == epoch)
        return c->old_worker;
    return JOBS_NOBODY;
}

static void s_settled(struct jobs *j, struct s_img *im)
{
    (void)im;
    j->images_done++;
}

void jobs_result(struct jobs *j, uint64_t lease, uint32_t worker, struct jobs_verdict *v)
{
    memset(v, 0, sizeof *v);
    v->tile = -1;
    uint32_t n;
    int released;
    struct jobs_tile *t = s_named(j, lease, &n, &released);
    if (!t) {
        if (released) { /* a late result for an image already written or failed: of a
                           written one, a duplicate (its first tile, whose checksum may
                           still be kept) */
            v->tile = (int64_t)(lease & 0xffffffffu);
            v->n = 1;
            v->duplicate = !j->images[s_image_of(j, (uint64_t)v->tile)].pub.failed;
        }
        return;
    }
    uint64_t idx = lease & 0xffffffffu;
    uint32_t epoch = (uint32_t)(lease >> 32);
    v->tile = (int64_t)idx;
    v->n = n;
    for (uint32_t k = 0; k < n; k++) {
        uint32_t h = s_holder(&t[k], epoch);
        if (h != JOBS_NOBODY && h != worker && t[k].state != JOBS_DONE) {
            v->foreign = 1; /* a lease of someone else's: nothing of it counts */
            return;
        }
    }
    struct s_img *im = &j->images[s_image_of(j, idx)];
    for (uint32_t k = 0; k < n; k++) {
        struct jobs_tile *c = &t[k];
        if (c->state == JOBS_DONE) {
            v->duplicate |= 1u << k;
            continue;
        }
        if (c->state == JOBS_FAILED || s_holder(c, epoch) != worker)
            continue; /* its image failed, or this lease is neither of the tile's */
        if (c->state == JOBS_LEASED)
            j->leased--;
        c->state = JOBS_DONE;
        c->worker = c->old_worker = JOBS_NOBODY;
        j->done++;
        v->accepted |= 1u << k;
        if (++im->pub.tiles_done == im->pub.ntiles && !im->pub.failed)
            s_settled(j, im);
    }
}

/* Tile c (index tile) leaves its latest lease: back to the queue. */
static void s_unlease(struct jobs *j, struct jobs_tile *c, uint64_t tile)
{
    c->state = JOBS_PENDING;
    c->worker = JOBS_NOBODY;
    j->leased--;
    s_queue(j, c, tile);
}

uint32_t jobs_release(struct jobs *j, uint64_t lease, uint32_t worker, int failed)
{
    uint32_t n, got = 0;
    int released;
    struct jobs_tile *t = s_named(j, lease, &n, &released);
    if (!t)
        return 0;
    uint64_t idx = lease & 0xffffffffu;
    uint32_t epoch = (uint32_t)(lease >> 32);
    for (uint32_t k = 0; k < n; k++) {
        struct jobs_tile *c = &t[k];
        if (c->state == JOBS_LEASED && c->epoch == epoch && c->worker == worker) {
            if (failed)
                s_record_failure(c, worker);
            s_unlease(j, c, idx + k);
            got++;
        } else if (c->old_worker == worker && c->old_epoch == epoch) {
            if (failed)
                s_record_failure(c, worker);
            c->old_worker = JOBS_NOBODY;
            got++;
        }
    }
    return got;
}

/* The tiles of `worker` in the images in work: on its departure every lease
 * of its is void; on its silence its latest leases become the earlier ones. */
static uint32_t s_each_of_worker(struct jobs *j, uint32_t worker, int silent)
{
    uint32_t n = 0;
    for (uint32_t w = 0; w < j->nwork; w++) {
        struct s_img *im = &j->images[j->work[w]];
        for (uint32_t k = 0; k < im->pub.ntiles; k++) {
            struct jobs_tile *c = &im->tiles[k];
            uint64_t tile = (uint64_t)im->pub.first_tile + k;
            if (c->state == JOBS_LEASED && c->worker == worker) {
                if (silent) { /* its lease stays valid as the earlier one */
                    c->old_epoch = c->epoch;
                    c->old_worker = worker;
                }
                s_unlease(j, c, tile);
                n++;
            } else if (!silent && c->old_worker == worker) {
                c->old_worker = JOBS_NOBODY;
            }
        }
    }
    return n;
}

uint32_t jobs_release_worker(struct jobs *j, uint32_t worker)
{
    return s_each_of_worker(j, worker, 0);
}

uint32_t jobs_overdue_worker(struct jobs *j, uint32_t worker)
{
    return s_each_of_worker(j, worker, 1);
}

/* Rebuilds the deadline heap with only the entries whose lease is still some
 * tile's latest: entries of answered leases otherwise pile up while their
 * deadlines are far. */
static void s_due_prune(struct jobs *j)
{
    size_t k = 0;
    for (size_t i = 0; i < j->ndue; i++) {
        uint32_t n;
        int released;
        const struct jobs_tile *t = s_named(j, j->due[i].lease, &n, &released);
        int live = 0;
        uint32_t epoch = (uint32_t)(j->due[i].lease >> 32);
        for (uint32_t m = 0; t && m < n && !live; m++)
            live =
                t[m].state == JOBS_LEASED && t[m].epoch == epoch && t[m].worker == j->due[i].worker;
        if (live)
            j->due[k++] = j->due[i];
    }
    size_t n = k;
    j->ndue = 0;
    struct s_due *keep = xmallocarray(n ? n : 1, sizeof *keep);
    memcpy(keep, j->due, n * sizeof *keep);
    for (size_t i = 0; i < n; i++)
        s_due_push(j, keep[i].at, keep[i].lease, keep[i].worker);
    free(keep);
}

int jobs_overdue(struct jobs *j, double now_ms, uint64_t *lease, uint32_t *worker)
{
    if (j->ndue > 4 * j->leased + 1024)
        s_due_prune(j);
    while (j->ndue && j->due[0].at <= now_ms) {
        struct s_due e = j->due[0];
        s_due_pop(j);
        uint32_t n;
        int released;
        struct jobs_tile *t = s_named(j, e.lease, &n, &released);
        uint32_t epoch = (uint32_t)(e.lease >> 32);
        int moved = 0;
        for (uint32_t k = 0; t && k < n; k++) {
            struct jobs_tile *c = &t[k];
            if (c->state == JOBS_LEASED && c->epoch == epoch && c->worker == e.worker) {
                c->old_epoch = epoch;
                c->old_worker = e.worker;
                s_unlease(j, c, (e.lease & 0xffffffffu) + k);
                moved = 1;
            }
        }
        if (moved) {
            *lease = e.lease;
            *worker = e.worker;
            return 1;
        }
    }
    return 0;
}

void jobs_set_checksum(struct jobs *j, uint32_t tile, uint64_t checksum)
{
    struct jobs_tile *t = s_tile(j, tile, 0);
    if (t)
        t->checksum = checksum;
}

int jobs_mark_done(struct jobs *j, uint32_t tile)
{
    if (tile >= j->ntiles)
        return -1;
    struct jobs_tile *t = s_tile(j, tile, 1);
    if (!t || t->state != JOBS_PENDING)
        return -1;
    t->state = JOBS_DONE;
    j->done++;
    struct s_img *im = &j->images[s_image_of(j, tile)];
    if (++im->pub.tiles_done == im->pub.ntiles && !im->pub.failed)
        s_settled(j, im);
    return 0;
}

void jobs_fail_image(struct jobs *j, uint32_t image)
{
    struct s_img *im = &j->images[image];
    if (im->pub.failed || im->pub.tiles_done == im->pub.ntiles)
        return;
    im->pub.failed = 1;
    for (uint32_t i = 0; im->tiles && i < im->pub.ntiles; i++) {
        struct jobs_tile *t = &im->tiles[i];
        if (t->state == JOBS_LEASED)
            j->leased--;
        if (t->state == JOBS_LEASED || t->state == JOBS_PENDING)
            t->state = JOBS_FAILED;
        t->worker = t->old_worker = JOBS_NOBODY;
    }
    s_settled(j, im);
}

/* A released image keeps its tiles' checksums; the oldest kept go when the
 * kept tiles pass JOBS_KEEP_SUMS. */
static void s_keep_sums(struct jobs *j, struct s_img *im, uint32_t image)
{
    if (im->pub.failed || im->pub.ntiles > JOBS_KEEP_SUMS)
        return;
    im->sums = xmallocarray(im->pub.ntiles, sizeof *im->sums);
    for (uint32_t k = 0; k < im->pub.ntiles; k++)
        im->sums[k] = im->tiles[k].checksum;
    if (j->nkept == j->cap_kept) { /* grow the ring, oldest first again */
        uint32_t cap = j->cap_kept ? 2 * j->cap_kept : 16;
        uint32_t *ring = xmallocarray(cap, sizeof *ring);
        for (uint32_t i = 0; i < j->nkept; i++)
            ring[i] = j->kept[(j->kept_head + i) % j->cap_kept];
        free(j->kept);
        j->kept = ring;
        j->kept_head = 0;
        j->cap_kept = cap;
    }
    j->kept[(j->kept_head + j->nkept++) % j->cap_kept] = image;
    j->kept_tiles += im->pub.ntiles;
    while (j->kept_tiles > JOBS_KEEP_SUMS) {
        struct s_img *old = &j->images[j->kept[j->kept_head]];
        j->kept_head = (j->kept_head + 1) % j->cap_kept;
        j->nkept--;
        j->kept_tiles -= old->pub.ntiles;
        free(old->sums);
        old->sums = NULL;
    }
}

int jobs_checksum(const struct jobs *j, uint32_t tile, uint64_t *sum)
{
    const struct s_img *im = &j->images[s_image_of(j, tile)];
    uint32_t k = tile - im->pub.first_tile;
    if (im->tiles && im->tiles[k].state == JOBS_DONE) {
        *sum = im->tiles[k].checksum;
        return 1;
    }
    if (im->sums) {
        *sum = im->sums[k];
        return 1;
    }
    return 0;
}

void jobs_image_release(struct jobs *j, uint32_t image)
{
    struct s_img *im = &j->images[image];
    assert(im->pub.failed || im->pub.tiles_done == im->pub.ntiles);
    if (im->tiles) {
        s_keep_sums(j, im, image);
        free(im->tiles);
        im->tiles = NULL;
        for (uint32_t w = 0; w < j->nwork; w++)
            if (j->work[w] == image) {
                j->work[w] = j->work[--j->nwork];
                break;
            }
    }
    im->pub.released = 1;
}

const struct jobs_tile *jobs_tile(const struct jobs *j, uint32_t tile)
{
    const struct s_img *im = &j->images[s_image_of(j, tile)];
    if (im->tiles)
        return &im->tiles[tile - im->pub.first_tile];
    if (im->pub.failed)
        return &s_failed;
    return im->pub.released ? &s_done : &s_never;
}

const struct jobs_image *jobs_image(const struct jobs *j, uint32_t image)
{
    return &j->images[image].pub;
}
uint32_t jobs_image_count(const struct jobs *j) { return j->nimages; }
uint64_t jobs_tile_count(const struct jobs *j) { return j->ntiles; }
uint64_t jobs_tiles_done(const struct jobs *j) { return j->done; }
uint32_t jobs_images_done(const struct jobs *j) { return j->images_done; }
uint64_t jobs_leased(const struct jobs *j) { return j->leased; }
uint32_t jobs_images_in_work(const struct jobs *j) { return j->nwork; }
int jobs_finished(const struct jobs *j) { return j->images_done == j->nimages; }
