/* coordinator/jobs.c: see jobs.h. Requeued tiles wait in a binary min-heap
 * keyed by tile index, so the earliest frame's tiles always go first. */
#include "coordinator/jobs.h"

#include <assert.h>
#include <stdlib.h>

#include "base/xmalloc.h"

struct jobs {
    struct jobs_tile *tiles;
    uint64_t ntiles, cap_tiles;
    struct jobs_image *images;
    uint32_t nimages, cap_images;
    uint64_t next_new; /* first never-issued tile */
    uint32_t *heap;    /* requeued tile indices */
    uint64_t nheap, cap_heap;
    uint64_t done, leased;
    uint32_t images_done;
};

struct jobs *jobs_new(void) { return xcalloc(1, sizeof(struct jobs)); }

void jobs_destroy(struct jobs **j)
{
    if (!j || !*j)
        return;
    free((*j)->tiles);
    free((*j)->images);
    free((*j)->heap);
    free(*j);
    *j = NULL;
}

uint32_t jobs_add_image(struct jobs *j, uint32_t scene, uint32_t camera, uint32_t width,
                        uint32_t height, uint32_t tile)
{
    assert(width > 0 && height > 0 && tile > 0);
    if (j->nimages == j->cap_images) {
        j->cap_images = j->cap_images ? 2 * j->cap_images : 16;
        j->images = xreallocarray(j->images, j->cap_images, sizeof *j->images);
    }
    uint32_t tx = (width + tile - 1) / tile, ty = (height + tile - 1) / tile;
    uint64_t n = (uint64_t)tx * ty;
    assert(j->ntiles + n < UINT32_MAX); /* tile indices fit the lease's low half */
    if (j->ntiles + n > j->cap_tiles) {
        while (j->ntiles + n > j->cap_tiles)
            j->cap_tiles = j->cap_tiles ? 2 * j->cap_tiles : 1024;
        j->tiles = xreallocarray(j->tiles, j->cap_tiles, sizeof *j->tiles);
    }
    uint32_t idx = j->nimages++;
    struct jobs_image *im = &j->images[idx];
    im->scene = scene;
    im->camera = camera;
    im->width = width;
    im->height = height;
    im->first_tile = (uint32_t)j->ntiles;
    im->ntiles = (uint32_t)n;
    im->tiles_done = 0;
    im->failed = 0;
    for (uint32_t y = 0; y < ty; y++)
        for (uint32_t x = 0; x < tx; x++) {
            struct jobs_tile *t = &j->tiles[j->ntiles++];
            t->image = idx;
            t->x = x * tile;
            t->y = y * tile;
            t->w = width - t->x < tile ? width - t->x : tile;
            t->h = height - t->y < tile ? height - t->y : tile;
            t->state = JOBS_PENDING;
            t->nfailed = 0;
            t->span = 1;
            t->epoch = 0;
            t->worker = 0;
            t->checksum = 0;
        }
    return idx;
}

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

static uint64_t s_lease_of(const struct jobs_tile *t, uint64_t index)
{
    return (uint64_t)t->epoch << 32 | index;
}

static int s_failed_by(const struct jobs_tile *t, uint32_t worker)
{
    for (uint8_t i = 0; i < t->nfailed; i++)
        if (t->failed_by[i] == worker)
            return 1;
    return 0;
}

/* Requeued tiles a worker may not take are set aside while looking, at most
 * this many per call (then the worker gets nothing this time). */
#define JOBS_MAX_PASSED_OVER 64

/* Tiles a lease of `epoch` naming t covers: a first issue covers what t
 * headed (0 for a later member of a span: no lease names it), a reissue one. */
static uint32_t s_span_of(const struct jobs_tile *t, uint32_t epoch)
{
    return epoch == 1 ? t->span : 1;
}

/* Issues tile idx (pending) with the n - 1 tiles after it (pending, never
 * issued, its row) to worker. */
static void s_issue(struct jobs *j, uint64_t idx, uint32_t n, uint32_t worker)
{
    for (uint32_t k = 0; k < n; k++) {
        struct jobs_tile *t = &j->tiles[idx + k];
        t->state = JOBS_LEASED;
        t->epoch++;
        t->worker = worker;
        if (t->epoch == 1)
            t->span = k == 0 ? (uint8_t)n : 0;
    }
    j->leased += n;
}

int64_t jobs_lease(struct jobs *j, uint32_t worker, uint64_t *lease)
{
    return jobs_lease_span(j, worker, 1, lease);
}

int64_t jobs_lease_span(struct jobs *j, uint32_t worker, uint32_t max_tiles, uint64_t *lease)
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
        if (j->nheap)
            idx = s_heap_pop(j);
        else if (j->next_new < j->ntiles)
            idx = j->next_new++, fresh = 1;
        else
            break;
        struct jobs_tile *t = &j->tiles[idx];
        if (t->state != JOBS_PENDING)
            continue; /* its image failed meanwhile (or a journal restored it) */
        if (s_failed_by(t, worker)) {
            passed[npassed++] = (uint32_t)idx;
            if (npassed == JOBS_MAX_PASSED_OVER)
                break;
            continue;
        }
        uint32_t n = 1;
        while (fresh && n < max_tiles && j->next_new < j->ntiles) {
            const struct jobs_tile *u = &j->tiles[j->next_new];
            if (u->state != JOBS_PENDING || u->image != t->image || u->y != t->y)
                break;
            n++;
            j->next_new++;
        }
        s_issue(j, idx, n, worker);
        *lease = s_lease_of(t, idx);
        got = (int64_t)idx;
        break;
    }
    for (int i = 0; i < npassed; i++)
        s_heap_push(j, passed[i]);
    return got;
}

/* The tile of an outstanding lease, or NULL. */
static struct jobs_tile *s_outstanding(struct jobs *j, uint64_t lease, uint64_t *idx)
{
    *idx = lease & 0xffffffffu;
    if (*idx >= j->ntiles)
        return NULL;
    struct jobs_tile *t = &j->tiles[*idx];
    if (t->state != JOBS_LEASED || s_lease_of(t, *idx) != lease || s_span_of(t, t->epoch) == 0)
        return NULL;
    return t;
}

static void s_image_settled(struct jobs *j, struct jobs_image *im)
{
    (void)im;
    j->images_done++;
}

int64_t jobs_complete(struct jobs *j, uint64_t lease)
{
    uint64_t idx;
    struct jobs_tile *t = s_outstanding(j, lease, &idx);
    if (!t)
        return -1;
    uint32_t n = s_span_of(t, t->epoch);
    for (uint32_t k = 0; k < n; k++)
        t[k].state = JOBS_DONE;
    j->leased -= n;
    j->done += n;
    struct jobs_image *im = &j->images[t->image];
    im->tiles_done += n;
    if (im->tiles_done == im->ntiles && !im->failed)
        s_image_settled(j, im);
    return (int64_t)idx;
}

int64_t jobs_release(struct jobs *j, uint64_t lease, int failed)
{
    uint64_t idx;
    struct jobs_tile *t = s_outstanding(j, lease, &idx);
    if (!t)
        return -1;
    uint32_t n = s_span_of(t, t->epoch);
    j->leased -= n;
    for (uint32_t k = 0; k < n; k++) {
        struct jobs_tile *u = &t[k];
        if (failed && !s_failed_by(u, u->worker) && u->nfailed < JOBS_MAX_FAILED_WORKERS)
            u->failed_by[u->nfailed++] = u->worker;
        u->state = JOBS_PENDING;
        s_heap_push(j, (uint32_t)(idx + k));
    }
    return (int64_t)idx;
}

uint32_t jobs_release_worker(struct jobs *j, uint32_t worker)
{
    uint32_t n = 0;
    if (!j->leased)
        return 0;
    /* leased tiles lie between the oldest requeued and next_new; a scan of
     * issued tiles is fine: this happens once per worker loss */
    for (uint64_t i = 0; i < j->next_new; i++) {
        struct jobs_tile *t = &j->tiles[i];
        uint32_t span = s_span_of(t, t->epoch); /* 0: released with its span's first */
        if (t->state == JOBS_LEASED && t->worker == worker && span) {
            jobs_release(j, s_lease_of(t, i), 0);
            n += span;
        }
    }
    return n;
}

void jobs_fail_image(struct jobs *j, uint32_t image)
{
    struct jobs_image *im = &j->images[image];
    if (im->failed || im->tiles_done == im->ntiles)
        return;
    im->failed = 1;
    for (uint32_t i = 0; i < im->ntiles; i++) {
        struct jobs_tile *t = &j->tiles[im->first_tile + i];
        if (t->state == JOBS_LEASED)
            j->leased--;
        if (t->state == JOBS_LEASED || t->state == JOBS_PENDING)
            t->state = JOBS_FAILED;
    }
    s_image_settled(j, im);
}

int64_t jobs_outstanding(struct jobs *j, uint64_t lease)
{
    uint64_t idx;
    return s_outstanding(j, lease, &idx) ? (int64_t)idx : -1;
}

int64_t jobs_tile_of_lease(const struct jobs *j, uint64_t lease)
{
    uint64_t idx = lease & 0xffffffffu;
    uint32_t epoch = (uint32_t)(lease >> 32);
    if (idx >= j->ntiles || epoch == 0 || epoch > j->tiles[idx].epoch ||
        s_span_of(&j->tiles[idx], epoch) == 0)
        return -1;
    return (int64_t)idx;
}

uint32_t jobs_lease_tiles(const struct jobs *j, uint64_t lease)
{
    int64_t idx = jobs_tile_of_lease(j, lease);
    return idx < 0 ? 0 : s_span_of(&j->tiles[idx], (uint32_t)(lease >> 32));
}

void jobs_lease_rect(const struct jobs *j, uint64_t lease, uint32_t *x, uint32_t *y, uint32_t *w,
                     uint32_t *h)
{
    uint32_t n = jobs_lease_tiles(j, lease);
    assert(n > 0);
    const struct jobs_tile *t = &j->tiles[lease & 0xffffffffu];
    *x = t->x, *y = t->y, *h = t->h, *w = 0;
    for (uint32_t k = 0; k < n; k++)
        *w += t[k].w;
}

int64_t jobs_next_new(const struct jobs *j)
{
    return j->next_new < j->ntiles ? (int64_t)j->next_new : -1;
}

void jobs_set_checksum(struct jobs *j, uint32_t tile, uint64_t checksum)
{
    j->tiles[tile].checksum = checksum;
}

int jobs_mark_done(struct jobs *j, uint32_t tile)
{
    if (tile >= j->ntiles || j->tiles[tile].state != JOBS_PENDING)
        return -1;
    struct jobs_tile *t = &j->tiles[tile];
    t->state = JOBS_DONE;
    j->done++;
    struct jobs_image *im = &j->images[t->image];
    if (++im->tiles_done == im->ntiles && !im->failed)
        s_image_settled(j, im);
    return 0;
}

const struct jobs_tile *jobs_tile(const struct jobs *j, uint32_t tile) { return &j->tiles[tile]; }
const struct jobs_image *jobs_image(const struct jobs *j, uint32_t image)
{
    return &j->images[image];
}
uint32_t jobs_image_count(const struct jobs *j) { return j->nimages; }
uint64_t jobs_tile_count(const struct jobs *j) { return j->ntiles; }
uint64_t jobs_tiles_done(const struct jobs *j) { return j->done; }
uint32_t jobs_images_done(const struct jobs *j) { return j->images_done; }
uint64_t jobs_leased(const struct jobs *j) { return j->leased; }
int jobs_finished(const struct jobs *j) { return j->images_done == j->nimages; }
