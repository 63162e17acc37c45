/* tests/test_jobs.c: the job table. Tiles cover every image exactly once (edge tiles
 * smaller) in image order; a lease is accepted exactly once, and stale, duplicate and forged
 * leases are refused; released tiles go out again before new ones, lowest index first;
 * losing a worker returns exactly its leases; a failed image hands out nothing more, voids
 * its leases and counts as done; a span leases a row's adjacent new tiles as one and comes
 * back as single tiles; and a long seeded simulation of many workers over many
 * images keeps every counter consistent with a simple model and ends with every tile done
 * exactly once. */
#include "coordinator/jobs.h"

#include <stdint.h>

#include "base/xmalloc.h"
#include "tests/test.h"

static uint64_t s_rng_state;

static void s_seed(uint64_t seed) { s_rng_state = seed; }

/* splitmix64: a fixed, seeded sequence, so every failure reproduces. */
static uint64_t s_rand(void)
{
    uint64_t z = (s_rng_state += 0x9e3779b97f4a7c15u);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9u;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebu;
    return z ^ (z >> 31);
}

static uint32_t s_below(uint32_t n) { return (uint32_t)(s_rand() % n); }

/* Counters of the table, checked together. */
static void s_check_counts(const struct jobs *j, uint64_t done, uint64_t leased,
                           uint32_t images_done)
{
    CHECK_INT(jobs_tiles_done(j), done);
    CHECK_INT(jobs_leased(j), leased);
    CHECK_INT(jobs_images_done(j), images_done);
    CHECK_INT(jobs_finished(j), images_done == jobs_image_count(j));
}

/* One image's tiles: row by row from first_tile, tile x tile except at the right and bottom
 * edges, covering every pixel exactly once. */
static void s_check_cover(const struct jobs *j, uint32_t image, uint32_t width, uint32_t height,
                          uint32_t tile)
{
    const struct jobs_image *im = jobs_image(j, image);
    uint32_t tx = (width + tile - 1) / tile, ty = (height + tile - 1) / tile;
    CHECK_INT(im->width, width);
    CHECK_INT(im->height, height);
    CHECK_INT(im->ntiles, (uint64_t)tx * ty);
    CHECK_INT(im->tiles_done, 0);
    CHECK_INT(im->failed, 0);
    uint8_t *cover = xcalloc((size_t)width * height, 1);
    int bad = 0;
    for (uint32_t k = 0; k < im->ntiles && !bad; k++) {
        const struct jobs_tile *t = jobs_tile(j, im->first_tile + k);
        uint32_t cx = k % tx, cy = k / tx;
        uint32_t ew = cx == tx - 1 ? width - cx * tile : tile;
        uint32_t eh = cy == ty - 1 ? height - cy * tile : tile;
        if (t->image != image || t->x != cx * tile || t->y != cy * tile || t->w != ew ||
            t->h != eh || t->state != JOBS_PENDING || t->epoch != 0 || t->nfailed != 0) {
            fprintf(stderr, "  image %ux%u tile %u: (%u, %u) %ux%u of image %u, expected (%u, %u)"
                            " %ux%u\n",
                    width, height, k, t->x, t->y, t->w, t->h, t->image, cx * tile, cy * tile, ew,
                    eh);
            bad = 1;
            break;
        }
        if ((uint64_t)t->x + t->w > width || (uint64_t)t->y + t->h > height) {
            bad = 1;
            break;
        }
        for (uint32_t y = t->y; y < t->y + t->h; y++)
            for (uint32_t x = t->x; x < t->x + t->w; x++)
                cover[(size_t)y * width + x]++;
    }
    CHECK(!bad);
    size_t wrong = 0;
    for (size_t i = 0; i < (size_t)width * height; i++)
        wrong += cover[i] != 1;
    CHECK_INT(wrong, 0);
    free(cover);
}

TEST(jobs_tiles_cover_each_image_exactly_once)
{
    static const uint32_t sizes[][3] = {
        {1, 1, 64}, {33, 17, 8}, {4096, 2160, 64}, {64, 64, 64}, {65, 1, 64}, {1, 1000, 7},
    };
    struct jobs *j = jobs_new();
    uint64_t total = 0;
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++) {
        uint32_t im = jobs_add_image(j, 10 + (uint32_t)i, 20 + (uint32_t)i, sizes[i][0],
                                     sizes[i][1], sizes[i][2]);
        CHECK_INT(im, i);
        CHECK_INT(jobs_image(j, im)->scene, 10 + i);
        CHECK_INT(jobs_image(j, im)->camera, 20 + i);
        CHECK_INT(jobs_image(j, im)->first_tile, total);
        total += jobs_image(j, im)->ntiles;
    }
    CHECK_INT(jobs_image_count(j), sizeof sizes / sizeof sizes[0]);
    CHECK_INT(jobs_tile_count(j), total);
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++)
        s_check_cover(j, (uint32_t)i, sizes[i][0], sizes[i][1], sizes[i][2]);
    /* the counts the spec examples imply */
    CHECK_INT(jobs_image(j, 0)->ntiles, 1);
    CHECK_INT(jobs_tile(j, jobs_image(j, 0)->first_tile)->w, 1);
    CHECK_INT(jobs_image(j, 1)->ntiles, 5 * 3);
    CHECK_INT(jobs_image(j, 2)->ntiles, 64 * 34);
    const struct jobs_tile *last = jobs_tile(j, jobs_image(j, 2)->first_tile + 64 * 34 - 1);
    CHECK_INT(last->w, 64);
    CHECK_INT(last->h, 2160 - 33 * 64);
    s_check_counts(j, 0, 0, 0);
    jobs_destroy(&j);
    CHECK(j == NULL);
    jobs_destroy(&j); /* safe twice */
}

TEST(jobs_tiles_are_handed_out_in_image_order)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 33, 17, 8);
    jobs_add_image(j, 0, 1, 10, 10, 4);
    jobs_add_image(j, 1, 0, 1, 1, 16);
    uint64_t n = jobs_tile_count(j), lease;
    CHECK_INT(n, 15 + 9 + 1);
    uint32_t prev_image = 0;
    for (uint64_t i = 0; i < n; i++) {
        int64_t t = jobs_lease(j, 7, &lease);
        CHECK_INT(t, i);
        if (t < 0)
            break;
        CHECK_INT(lease & 0xffffffffu, t);
        CHECK(lease != 0); /* 0 means "no lease" in ERROR */
        const struct jobs_tile *tl = jobs_tile(j, (uint32_t)t);
        CHECK(tl->image >= prev_image);
        CHECK_INT(tl->state, JOBS_LEASED);
        CHECK_INT(tl->worker, 7);
        prev_image = tl->image;
    }
    CHECK_INT(jobs_lease(j, 7, &lease), -1);
    s_check_counts(j, 0, n, 0);
    jobs_destroy(&j);
}

TEST(jobs_lease_completes_exactly_once)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 16, 8, 8); /* 2 tiles */
    uint64_t a, b;
    CHECK_INT(jobs_lease(j, 1, &a), 0);
    CHECK_INT(jobs_lease(j, 2, &b), 1);
    CHECK(a != b);
    s_check_counts(j, 0, 2, 0);
    CHECK_INT(jobs_complete(j, a), 0);
    CHECK_INT(jobs_tile(j, 0)->state, JOBS_DONE);
    s_check_counts(j, 1, 1, 0);
    CHECK_INT(jobs_complete(j, a), -1); /* duplicate */
    CHECK_INT(jobs_release(j, a, 1), -1);
    CHECK_INT(jobs_tile(j, 0)->nfailed, 0);
    s_check_counts(j, 1, 1, 0);
    CHECK_INT(jobs_image(j, 0)->tiles_done, 1);
    CHECK_INT(jobs_complete(j, b), 1);
    s_check_counts(j, 2, 0, 1);
    CHECK_INT(jobs_complete(j, b), -1);
    s_check_counts(j, 2, 0, 1);
    CHECK_INT(jobs_image(j, 0)->tiles_done, 2);
    uint64_t c;
    CHECK_INT(jobs_lease(j, 1, &c), -1); /* a done tile is never handed out again */
    jobs_destroy(&j);
}

TEST(jobs_stale_lease_after_reissue_is_refused_and_new_one_accepted)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 8, 8, 8);
    uint64_t old, cur, again;
    CHECK_INT(jobs_lease(j, 1, &old), 0);
    CHECK_INT(jobs_release(j, old, 0), 0);
    CHECK_INT(jobs_tile(j, 0)->state, JOBS_PENDING);
    s_check_counts(j, 0, 0, 0);
    CHECK_INT(jobs_release(j, old, 0), -1); /* released once only */
    CHECK_INT(jobs_complete(j, old), -1);   /* pending now: nobody holds it */
    CHECK_INT(jobs_lease(j, 2, &cur), 0);
    CHECK(cur != old);
    CHECK_INT(jobs_tile(j, 0)->worker, 2);
    /* the first worker's late result and late failure are both stale */
    CHECK_INT(jobs_complete(j, old), -1);
    CHECK_INT(jobs_release(j, old, 1), -1);
    CHECK_INT(jobs_tile(j, 0)->state, JOBS_LEASED);
    CHECK_INT(jobs_tile(j, 0)->nfailed, 0);
    s_check_counts(j, 0, 1, 0);
    CHECK_INT(jobs_complete(j, cur), 0);
    s_check_counts(j, 1, 0, 1);
    CHECK_INT(jobs_complete(j, cur), -1);
    CHECK_INT(jobs_complete(j, old), -1);
    CHECK_INT(jobs_lease(j, 1, &again), -1);
    s_check_counts(j, 1, 0, 1);
    jobs_destroy(&j);
}

TEST(jobs_every_reissue_gets_a_new_lease)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 8, 8, 8);
    uint64_t seen[100];
    for (int i = 0; i < 100; i++) {
        CHECK_INT(jobs_lease(j, (uint32_t)i, &seen[i]), 0);
        CHECK_INT(jobs_tile(j, 0)->epoch, i + 1);
        for (int k = 0; k < i; k++)
            CHECK(seen[k] != seen[i]);
        CHECK_INT(jobs_release(j, seen[i], i % 2), 0);
    }
    /* 50 distinct workers failed it; the first JOBS_MAX_FAILED_WORKERS are recorded */
    CHECK_INT(jobs_tile(j, 0)->nfailed, JOBS_MAX_FAILED_WORKERS);
    CHECK_INT(jobs_tile(j, 0)->failed_by[0], 1);
    CHECK_INT(jobs_tile(j, 0)->failed_by[1], 3);
    for (int i = 0; i < 100; i++)
        CHECK_INT(jobs_complete(j, seen[i]), -1);
    uint64_t last;
    CHECK_INT(jobs_lease(j, 5, &last), -1); /* worker 5 failed it */
    CHECK_INT(jobs_lease(j, 200, &last), 0);
    CHECK_INT(jobs_complete(j, last), 0);
    s_check_counts(j, 1, 0, 1);
    jobs_destroy(&j);
}

TEST(jobs_forged_leases_are_refused)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 64, 64, 8); /* 64 tiles */
    uint64_t held[10];
    for (int i = 0; i < 10; i++)
        CHECK_INT(jobs_lease(j, 3, &held[i]), i);
    CHECK_INT(jobs_complete(j, held[9]), 9);
    const uint64_t n = jobs_tile_count(j);
    uint64_t forged[] = {
        0,
        UINT64_MAX,
        n,                                  /* index one past the end, epoch 0 */
        (uint64_t)1 << 32 | n,              /* one past the end, a plausible epoch */
        (uint64_t)1 << 32 | 0xffffffffu,    /* the largest index */
        0xffffffffu,                        /* the largest index, epoch 0 */
        held[0] & 0xffffffffu,              /* right tile, epoch 0 */
        held[0] + ((uint64_t)1 << 32),      /* right tile, next epoch */
        held[0] | (uint64_t)1 << 63,        /* right tile, epoch with the top bit */
        (uint64_t)1 << 32 | 20,             /* a tile never issued, the epoch it would get */
        held[9],                            /* a completed tile's lease, reused */
    };
    for (size_t k = 0; k < sizeof forged / sizeof forged[0]; k++) {
        CHECK_INT(jobs_complete(j, forged[k]), -1);
        CHECK_INT(jobs_release(j, forged[k], 1), -1);
    }
    s_seed(42);
    for (int i = 0; i < 100000; i++) {
        uint64_t v = s_rand();
        if (i % 2) /* half of them with an index in range: only the epoch is wrong */
            v = (v & ~(uint64_t)0xffffffffu) | s_below((uint32_t)n);
        int genuine = 0;
        for (int h = 0; h < 9; h++)
            genuine |= v == held[h];
        if (genuine)
            continue;
        if (jobs_complete(j, v) != -1 || jobs_release(j, v, 1) != -1) {
            fprintf(stderr, "  forged lease 0x%016llx accepted\n", (unsigned long long)v);
            CHECK(!"forged lease accepted");
            break;
        }
    }
    s_check_counts(j, 1, 9, 0);
    for (int i = 0; i < 64; i++)
        CHECK_INT(jobs_tile(j, (uint32_t)i)->nfailed, 0);
    /* the genuine leases still work */
    for (int i = 0; i < 9; i++)
        CHECK_INT(jobs_complete(j, held[i]), i);
    s_check_counts(j, 10, 0, 0);
    jobs_destroy(&j);
}

TEST(jobs_released_tiles_go_first_lowest_index_first)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 160, 8, 8); /* 20 tiles */
    uint64_t l[20], x;
    for (int i = 0; i < 10; i++)
        CHECK_INT(jobs_lease(j, 1, &l[i]), i);
    CHECK_INT(jobs_release(j, l[7], 0), 7);
    CHECK_INT(jobs_release(j, l[2], 1), 2);
    CHECK_INT(jobs_release(j, l[9], 0), 9);
    CHECK_INT(jobs_release(j, l[4], 0), 4);
    CHECK_INT(jobs_tile(j, 2)->nfailed, 1);
    CHECK_INT(jobs_tile(j, 2)->failed_by[0], 1);
    CHECK_INT(jobs_tile(j, 7)->nfailed, 0);
    s_check_counts(j, 0, 6, 0);
    static const int64_t want[] = {2, 4, 7, 9, 10, 11};
    for (int i = 0; i < 6; i++)
        CHECK_INT(jobs_lease(j, 2, &x), want[i]);
    /* interleaved: a tile released while others wait goes in its place */
    CHECK_INT(jobs_lease(j, 2, &l[12]), 12);
    CHECK_INT(jobs_lease(j, 2, &l[13]), 13);
    CHECK_INT(jobs_release(j, l[13], 0), 13);
    CHECK_INT(jobs_release(j, l[0], 0), 0);
    CHECK_INT(jobs_lease(j, 3, &x), 0);
    CHECK_INT(jobs_release(j, l[12], 0), 12);
    CHECK_INT(jobs_lease(j, 3, &x), 12);
    CHECK_INT(jobs_lease(j, 3, &x), 13);
    CHECK_INT(jobs_lease(j, 3, &x), 14);
    jobs_destroy(&j);
}

/* Many tiles released in random order come back sorted: the heap keeps min order through
 * pushes and pops of every shape. */
TEST(jobs_many_released_tiles_come_back_sorted)
{
    enum { N = 2000 };
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, N, 1, 1);
    uint64_t *l = xmallocarray(N, sizeof *l);
    uint32_t *order = xmallocarray(N, sizeof *order);
    for (uint32_t i = 0; i < N; i++) {
        CHECK_INT(jobs_lease(j, 1, &l[i]), i);
        order[i] = i;
    }
    s_seed(7);
    for (int round = 0; round < 5; round++) {
        uint32_t k = 1 + s_below(N);
        for (uint32_t i = N - 1; i > 0; i--) { /* Fisher-Yates */
            uint32_t r = s_below(i + 1), t = order[i];
            order[i] = order[r];
            order[r] = t;
        }
        uint8_t *back = xcalloc(N, 1);
        for (uint32_t i = 0; i < k; i++) {
            CHECK_INT(jobs_release(j, l[order[i]], 0), order[i]);
            back[order[i]] = 1;
        }
        CHECK_INT(jobs_leased(j), N - k);
        uint32_t next = 0, bad = 0;
        for (uint32_t i = 0; i < k; i++) {
            while (!back[next])
                next++;
            uint64_t lease;
            int64_t t = jobs_lease(j, 2, &lease);
            bad += t != (int64_t)next;
            if (t >= 0)
                l[t] = lease;
            next++;
        }
        CHECK_INT(bad, 0);
        uint64_t none;
        CHECK_INT(jobs_lease(j, 2, &none), -1);
        free(back);
    }
    CHECK_INT(jobs_leased(j), N);
    for (uint32_t i = 0; i < N; i++)
        CHECK_INT(jobs_complete(j, l[i]), i);
    s_check_counts(j, N, 0, 1);
    free(order);
    free(l);
    jobs_destroy(&j);
}

TEST(jobs_release_worker_returns_exactly_its_leases)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 80, 16, 8); /* 20 tiles */
    uint64_t l[20];
    /* tiles 0..11 to workers 1, 2, 3 in turn */
    for (uint32_t i = 0; i < 12; i++)
        CHECK_INT(jobs_lease(j, 1 + i % 3, &l[i]), i);
    CHECK_INT(jobs_complete(j, l[4]), 4); /* worker 2's, done: not a lease any more */
    CHECK_INT(jobs_release(j, l[7], 0), 7); /* worker 2's, already back */
    CHECK_INT(jobs_release_worker(j, 2), 2); /* tiles 1 and 10 */
    CHECK_INT(jobs_tile(j, 1)->state, JOBS_PENDING);
    CHECK_INT(jobs_tile(j, 10)->state, JOBS_PENDING);
    CHECK_INT(jobs_tile(j, 4)->state, JOBS_DONE);
    for (uint32_t i = 0; i < 12; i++)
        if (i % 3 != 1) {
            CHECK_INT(jobs_tile(j, i)->state, JOBS_LEASED);
            CHECK_INT(jobs_tile(j, i)->worker, 1 + i % 3);
        }
    CHECK_INT(jobs_complete(j, l[1]), -1);
    CHECK_INT(jobs_complete(j, l[10]), -1);
    s_check_counts(j, 1, 8, 0);
    CHECK_INT(jobs_release_worker(j, 2), 0);
    CHECK_INT(jobs_release_worker(j, 99), 0);
    /* the returned tiles go out first, in order, to whoever asks */
    uint64_t x;
    CHECK_INT(jobs_lease(j, 1, &x), 1);
    CHECK_INT(jobs_lease(j, 1, &x), 7);
    CHECK_INT(jobs_lease(j, 3, &x), 10);
    CHECK_INT(jobs_lease(j, 3, &x), 12);
    /* worker 1 now holds 0, 3, 6, 9 and the re-issued 1 and 7 */
    CHECK_INT(jobs_release_worker(j, 1), 6);
    CHECK_INT(jobs_release_worker(j, 3), 6); /* 2, 5, 8, 11, 10, 12 */
    s_check_counts(j, 1, 0, 0);
    CHECK_INT(jobs_release_worker(j, 1), 0);
    jobs_destroy(&j);
}

TEST(jobs_fail_image_stops_its_tiles_and_counts_it_done)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 16, 8, 8); /* image 0: tiles 0, 1 */
    jobs_add_image(j, 0, 1, 32, 8, 8); /* image 1: tiles 2..5 */
    jobs_add_image(j, 0, 2, 16, 8, 8); /* image 2: tiles 6, 7 */
    uint64_t l[8], x;
    for (uint32_t i = 0; i < 5; i++)
        CHECK_INT(jobs_lease(j, 1, &l[i]), i);
    CHECK_INT(jobs_complete(j, l[2]), 2); /* image 1: one done, */
    CHECK_INT(jobs_release(j, l[3], 1), 3); /* one back in the queue, one leased (4), one new */
    s_check_counts(j, 1, 3, 0);
    jobs_fail_image(j, 1);
    CHECK(jobs_image(j, 1)->failed);
    s_check_counts(j, 1, 2, 1); /* its lease is void; it counts as done */
    CHECK_INT(jobs_tile(j, 2)->state, JOBS_DONE);
    for (uint32_t t = 3; t <= 5; t++)
        CHECK_INT(jobs_tile(j, t)->state, JOBS_FAILED);
    CHECK_INT(jobs_complete(j, l[4]), -1);
    CHECK_INT(jobs_release(j, l[4], 0), -1);
    CHECK_INT(jobs_release_worker(j, 1), 2); /* tiles 0 and 1 only */
    s_check_counts(j, 1, 0, 1);
    jobs_fail_image(j, 1); /* twice: counted once */
    s_check_counts(j, 1, 0, 1);
    /* only images 0 and 2 are handed out now: 0, 1 (requeued), then 6, 7 */
    static const int64_t want[] = {0, 1, 6, 7};
    for (int i = 0; i < 4; i++) {
        int64_t t = jobs_lease(j, 2, &x);
        CHECK_INT(t, want[i]);
        if (t >= 0)
            CHECK_INT(jobs_complete(j, x), t);
    }
    CHECK_INT(jobs_lease(j, 2, &x), -1);
    s_check_counts(j, 5, 0, 3);
    CHECK(jobs_finished(j));
    /* a complete image cannot fail afterwards */
    jobs_fail_image(j, 0);
    CHECK(!jobs_image(j, 0)->failed);
    s_check_counts(j, 5, 0, 3);
    jobs_destroy(&j);
}

TEST(jobs_finished_only_when_every_image_is_settled)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 16, 8, 8);
    jobs_add_image(j, 0, 1, 8, 8, 8);
    jobs_add_image(j, 0, 2, 8, 8, 8);
    CHECK(!jobs_finished(j));
    uint64_t a, b, c;
    CHECK_INT(jobs_lease(j, 1, &a), 0);
    CHECK_INT(jobs_lease(j, 1, &b), 1);
    CHECK_INT(jobs_lease(j, 1, &c), 2);
    CHECK_INT(jobs_complete(j, a), 0);
    s_check_counts(j, 1, 2, 0); /* half of image 0 */
    CHECK_INT(jobs_complete(j, c), 2);
    s_check_counts(j, 2, 1, 1); /* image 1, out of order */
    CHECK(!jobs_finished(j));
    jobs_fail_image(j, 2); /* never issued */
    s_check_counts(j, 2, 1, 2);
    CHECK(!jobs_finished(j));
    CHECK_INT(jobs_complete(j, b), 1);
    s_check_counts(j, 3, 0, 3);
    CHECK(jobs_finished(j));
    /* a new image makes it unfinished again */
    jobs_add_image(j, 0, 3, 8, 8, 8);
    CHECK(!jobs_finished(j));
    CHECK_INT(jobs_lease(j, 1, &a), 4);
    CHECK_INT(jobs_complete(j, a), 4);
    CHECK(jobs_finished(j));
    jobs_destroy(&j);
}

/* ---- the long simulation ------------------------------------------------------------- */

#define SIM_IMAGES 120
#define SIM_WORKERS 8
#define SIM_STEPS 60000
#define SIM_STALE 4096

struct sim_lease {
    uint64_t lease;
    uint32_t tile, worker, n; /* n tiles from `tile` */
};

/* The model: what the table must say, kept the simplest way. */
struct sim {
    struct jobs *j;
    uint32_t ntiles, nimages;
    uint8_t *state;     /* enum jobs_state per tile */
    uint8_t *requeued;  /* pending after a release */
    uint32_t *epoch;    /* issues so far */
    uint8_t *nfailed;   /* workers recorded as having failed it */
    uint32_t (*failed_by)[JOBS_MAX_FAILED_WORKERS];
    uint32_t *completions;
    uint32_t *img_left; /* tiles not yet done */
    uint8_t *img_failed;
    uint32_t next_new, images_done;
    uint32_t req_low; /* no requeued tile below this */
    uint64_t done;
    struct sim_lease *out; /* outstanding leases */
    uint32_t nout;
    uint64_t nleased; /* tiles they cover */
    uint64_t spans;   /* leases of more than one tile */
    uint64_t stale[SIM_STALE];
    uint32_t nstale;
};

static void s_sim_stale(struct sim *s, uint64_t lease)
{
    s->stale[s->nstale++ % SIM_STALE] = lease;
}

static int s_sim_failed_by(const struct sim *s, uint32_t t, uint32_t w)
{
    for (uint8_t i = 0; i < s->nfailed[t]; i++)
        if (s->failed_by[t][i] == w)
            return 1;
    return 0;
}

/* The tile the table must hand out next to worker w: the lowest requeued one that w has not
 * failed (after passing over at most 64 it has), else the next new one whose image has not
 * failed. */
static int64_t s_sim_expected(struct sim *s, uint32_t w)
{
    while (s->req_low < s->next_new &&
           !(s->requeued[s->req_low] && s->state[s->req_low] == JOBS_PENDING))
        s->req_low++;
    int passed = 0;
    for (uint32_t t = s->req_low; t < s->next_new; t++) {
        if (!(s->requeued[t] && s->state[t] == JOBS_PENDING))
            continue;
        if (!s_sim_failed_by(s, t, w))
            return t;
        if (++passed == 64)
            return -1;
    }
    for (uint32_t t = s->next_new; t < s->ntiles; t++)
        if (s->state[t] == JOBS_PENDING)
            return t;
    return -1;
}

static void s_sim_requeue(struct sim *s, uint32_t t)
{
    s->state[t] = JOBS_PENDING;
    s->requeued[t] = 1;
    if (t < s->req_low)
        s->req_low = t;
}

static void s_sim_drop(struct sim *s, uint32_t k)
{
    s->nleased -= s->out[k].n;
    s->out[k] = s->out[--s->nout];
}

static void s_sim_add_image(struct sim *s, const uint32_t (*dims)[3])
{
    uint32_t im = jobs_add_image(s->j, s->nimages % 5, s->nimages, dims[s->nimages][0],
                                 dims[s->nimages][1], dims[s->nimages][2]);
    CHECK_INT(im, s->nimages);
    const struct jobs_image *ji = jobs_image(s->j, im);
    CHECK_INT(ji->first_tile, s->ntiles);
    for (uint32_t t = s->ntiles; t < s->ntiles + ji->ntiles; t++)
        s->state[t] = JOBS_PENDING;
    s->img_left[im] = ji->ntiles;
    s->ntiles += ji->ntiles;
    s->nimages++;
}

static int s_sim_step(struct sim *s)
{
    int before = test_failures_in_this_test;
    uint32_t op = s_below(100);
    if (op < 45) { /* a worker asks for a tile, or for a span of them */
        uint32_t w = s_below(SIM_WORKERS);
        uint32_t max = s_below(2) ? 1 : 1 + s_below(JOBS_MAX_SPAN + 1); /* one past: clamped */
        uint64_t lease = 0;
        int64_t want = s_sim_expected(s, w), got = jobs_lease_span(s->j, w, max, &lease);
        CHECK_INT(got, want);
        if (got >= 0 && got == want) {
            uint32_t t = (uint32_t)got, n = 1;
            const struct jobs_tile *head = jobs_tile(s->j, t);
            /* a never-issued tile takes the never-issued pending ones after it in its row */
            if (t >= s->next_new)
                while (n < max && n < JOBS_MAX_SPAN && t + n < s->ntiles &&
                       s->state[t + n] == JOBS_PENDING &&
                       jobs_tile(s->j, t + n)->image == head->image &&
                       jobs_tile(s->j, t + n)->y == head->y)
                    n++;
            CHECK_INT(jobs_lease_tiles(s->j, lease), n);
            for (uint32_t k = 0; k < n; k++) {
                s->epoch[t + k]++;
                s->state[t + k] = JOBS_LEASED;
                s->requeued[t + k] = 0;
            }
            CHECK_INT(lease, (uint64_t)s->epoch[t] << 32 | t);
            if (t + n > s->next_new)
                s->next_new = t + n;
            s->out[s->nout++] = (struct sim_lease){lease, t, w, n};
            s->nleased += n;
            s->spans += n > 1;
        }
    } else if (op < 70 && s->nout) { /* a result arrives */
        uint32_t k = s_below(s->nout);
        struct sim_lease l = s->out[k];
        CHECK_INT(jobs_lease_tiles(s->j, l.lease), l.n);
        CHECK_INT(jobs_complete(s->j, l.lease), l.tile);
        uint32_t im = jobs_tile(s->j, l.tile)->image;
        for (uint32_t t = l.tile; t < l.tile + l.n; t++) {
            s->state[t] = JOBS_DONE;
            s->completions[t]++;
            s->done++;
            if (--s->img_left[im] == 0 && !s->img_failed[im])
                s->images_done++;
        }
        s_sim_drop(s, k);
        s_sim_stale(s, l.lease);
    } else if (op < 80 && s->nstale) { /* a late or duplicate message */
        uint64_t l = s->stale[s_below(s->nstale < SIM_STALE ? s->nstale : SIM_STALE)];
        if (s_below(2))
            CHECK_INT(jobs_complete(s->j, l), -1);
        else
            CHECK_INT(jobs_release(s->j, l, 1), -1);
    } else if (op < 90 && s->nout) { /* a worker fails a tile, or it is taken back */
        uint32_t k = s_below(s->nout);
        struct sim_lease l = s->out[k];
        int failed = (int)s_below(2);
        CHECK_INT(jobs_release(s->j, l.lease, failed), l.tile);
        for (uint32_t t = l.tile; t < l.tile + l.n; t++) {
            if (failed && !s_sim_failed_by(s, t, l.worker) &&
                s->nfailed[t] < JOBS_MAX_FAILED_WORKERS)
                s->failed_by[t][s->nfailed[t]++] = l.worker;
            s_sim_requeue(s, t);
        }
        s_sim_drop(s, k);
        s_sim_stale(s, l.lease);
    } else if (op < 92) { /* a worker is lost */
        uint32_t w = s_below(SIM_WORKERS), n = 0;
        for (uint32_t k = 0; k < s->nout;) {
            if (s->out[k].worker == w) {
                for (uint32_t t = s->out[k].tile; t < s->out[k].tile + s->out[k].n; t++)
                    s_sim_requeue(s, t);
                n += s->out[k].n;
                s_sim_stale(s, s->out[k].lease);
                s_sim_drop(s, k);
            } else {
                k++;
            }
        }
        CHECK_INT(jobs_release_worker(s->j, w), n);
    } else if (op < 99) { /* a forged lease */
        uint64_t v = s_rand();
        if (s_below(2))
            v = (v & ~(uint64_t)0xffffffffu) | s_below(s->ntiles);
        int genuine = 0;
        for (uint32_t k = 0; k < s->nout; k++)
            genuine |= s->out[k].lease == v;
        if (!genuine) {
            CHECK_INT(jobs_complete(s->j, v), -1);
            CHECK_INT(jobs_release(s->j, v, 0), -1);
        }
    } else if (s_below(40) == 0) { /* rarely, an image fails */
        uint32_t im = s_below(s->nimages);
        const struct jobs_image *ji = jobs_image(s->j, im);
        if (!s->img_failed[im] && s->img_left[im] > 0) {
            s->img_failed[im] = 1;
            s->images_done++;
            for (uint32_t t = ji->first_tile; t < ji->first_tile + ji->ntiles; t++)
                if (s->state[t] == JOBS_PENDING || s->state[t] == JOBS_LEASED)
                    s->state[t] = JOBS_FAILED;
            for (uint32_t k = 0; k < s->nout;) {
                if (s->state[s->out[k].tile] == JOBS_FAILED) {
                    s_sim_stale(s, s->out[k].lease);
                    s_sim_drop(s, k);
                } else {
                    k++;
                }
            }
        }
        jobs_fail_image(s->j, im);
    }
    s_check_counts(s->j, s->done, s->nleased, s->images_done);
    return test_failures_in_this_test == before;
}

/* Every tile's state (and holder) as the model says. */
static int s_sim_check_tiles(const struct sim *s)
{
    uint32_t bad = 0;
    for (uint32_t t = 0; t < s->ntiles; t++)
        bad += jobs_tile(s->j, t)->state != s->state[t] || jobs_tile(s->j, t)->epoch != s->epoch[t];
    for (uint32_t k = 0; k < s->nout; k++)
        for (uint32_t t = s->out[k].tile; t < s->out[k].tile + s->out[k].n; t++)
            bad += jobs_tile(s->j, t)->worker != s->out[k].worker;
    for (uint32_t im = 0; im < s->nimages; im++)
        bad += jobs_image(s->j, im)->failed != s->img_failed[im];
    CHECK_INT(bad, 0);
    return bad == 0;
}

/* A span: one lease for the never-issued tiles after its first one in the same row of the
 * same image, never past max_tiles or JOBS_MAX_SPAN; its rectangle is theirs together; only
 * its first tile's lease is one; it completes, fails or goes back as a whole, and comes back
 * as single tiles whose old span lease still names the span (for late results). */
TEST(jobs_span_leases_adjacent_tiles_of_a_row_as_one)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 40, 16, 8); /* tiles 0-4 (row 0), 5-9 (row 1) */
    jobs_add_image(j, 0, 1, 24, 8, 8);  /* tiles 10-12, the same y as row 0 */
    uint64_t a, b, c, d, e;
    uint32_t x, y, w, h;
    CHECK_INT(jobs_next_new(j), 0);
    CHECK_INT(jobs_lease_span(j, 1, 3, &a), 0);
    CHECK_INT(jobs_lease_tiles(j, a), 3);
    jobs_lease_rect(j, a, &x, &y, &w, &h);
    CHECK(x == 0 && y == 0 && w == 24 && h == 8);
    for (uint32_t t = 0; t < 3; t++)
        CHECK(jobs_tile(j, t)->state == JOBS_LEASED && jobs_tile(j, t)->worker == 1 &&
              jobs_tile(j, t)->epoch == 1);
    CHECK_INT(jobs_leased(j), 3);
    CHECK_INT(jobs_next_new(j), 3);
    /* the row ends after two more */
    CHECK_INT(jobs_lease_span(j, 2, JOBS_MAX_SPAN, &b), 3);
    CHECK_INT(jobs_lease_tiles(j, b), 2);
    jobs_lease_rect(j, b, &x, &y, &w, &h);
    CHECK(x == 24 && y == 0 && w == 16 && h == 8);
    /* a later member's index names no lease */
    uint64_t member = (uint64_t)1 << 32 | 1;
    CHECK_INT(jobs_outstanding(j, member), -1);
    CHECK_INT(jobs_tile_of_lease(j, member), -1);
    CHECK_INT(jobs_lease_tiles(j, member), 0);
    CHECK_INT(jobs_complete(j, member), -1);
    CHECK_INT(jobs_release(j, member, 1), -1);
    /* the next row, all five; then the next image, not joined to the last row */
    CHECK_INT(jobs_lease_span(j, 1, 100, &c), 5);
    CHECK_INT(jobs_lease_tiles(j, c), 5);
    jobs_lease_rect(j, c, &x, &y, &w, &h);
    CHECK(x == 0 && y == 8 && w == 40 && h == 8);
    CHECK_INT(jobs_lease_span(j, 1, 2, &d), 10);
    CHECK_INT(jobs_lease_tiles(j, d), 2);
    /* a span completes as a whole */
    CHECK_INT(jobs_complete(j, a), 0);
    CHECK_INT(jobs_complete(j, a), -1);
    CHECK_INT(jobs_tiles_done(j), 3);
    CHECK_INT(jobs_image(j, 0)->tiles_done, 3);
    CHECK_INT(jobs_leased(j), 2 + 5 + 2);
    /* one that fails goes back as single tiles, each failed by its holder */
    CHECK_INT(jobs_release(j, b, 1), 3);
    CHECK_INT(jobs_leased(j), 5 + 2);
    for (uint32_t t = 3; t < 5; t++)
        CHECK(jobs_tile(j, t)->state == JOBS_PENDING && jobs_tile(j, t)->nfailed == 1 &&
              jobs_tile(j, t)->failed_by[0] == 2);
    CHECK_INT(jobs_lease_span(j, 3, JOBS_MAX_SPAN, &e), 3);
    CHECK_INT(e, (uint64_t)2 << 32 | 3);
    CHECK_INT(jobs_lease_tiles(j, e), 1);
    /* the old span lease still names both tiles and their rectangle, for a late result */
    CHECK_INT(jobs_tile_of_lease(j, b), 3);
    CHECK_INT(jobs_lease_tiles(j, b), 2);
    jobs_lease_rect(j, b, &x, &y, &w, &h);
    CHECK(x == 24 && y == 0 && w == 16 && h == 8);
    CHECK_INT(jobs_complete(j, b), -1);
    /* losing a worker returns the tiles of all its leases */
    CHECK_INT(jobs_release_worker(j, 1), 5 + 2);
    CHECK_INT(jobs_leased(j), 1);
    CHECK_INT(jobs_complete(j, c), -1);
    /* requeued tiles go out one by one, lowest first, even when a span may be taken */
    uint64_t f;
    CHECK_INT(jobs_lease_span(j, 3, JOBS_MAX_SPAN, &f), 4);
    CHECK_INT(jobs_lease_tiles(j, f), 1);
    CHECK_INT(jobs_lease_span(j, 3, JOBS_MAX_SPAN, &f), 5);
    CHECK_INT(jobs_lease_tiles(j, f), 1);
    /* a failed image voids its spans */
    jobs_destroy(&j);
    j = jobs_new();
    jobs_add_image(j, 0, 0, 32, 8, 8);
    CHECK_INT(jobs_lease_span(j, 1, 4, &a), 0);
    jobs_fail_image(j, 0);
    CHECK_INT(jobs_leased(j), 0);
    CHECK_INT(jobs_complete(j, a), -1);
    CHECK_INT(jobs_next_new(j), -1);
    jobs_destroy(&j);
}

TEST(jobs_a_tile_is_not_given_back_to_a_worker_that_failed_it)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 24, 8, 8); /* 3 tiles */
    uint64_t a, b, c;
    CHECK_INT(jobs_lease(j, 1, &a), 0);
    CHECK_INT(jobs_release(j, a, 1), 0);
    /* worker 1 passes over tile 0 (it failed it) and gets the next new one */
    CHECK_INT(jobs_lease(j, 1, &b), 1);
    CHECK_INT(jobs_lease(j, 1, &c), 2);
    CHECK_INT(jobs_lease(j, 1, &c), -1); /* only tile 0 is left, and not for it */
    /* another worker gets it, first */
    CHECK_INT(jobs_lease(j, 2, &c), 0);
    CHECK_INT(jobs_release(j, c, 1), 0);
    CHECK_INT(jobs_tile(j, 0)->nfailed, 2);
    CHECK_INT(jobs_lease(j, 2, &c), -1);
    /* a release without failure (the worker went away) records nobody */
    CHECK_INT(jobs_lease(j, 3, &c), 0);
    CHECK_INT(jobs_release(j, c, 0), 0);
    CHECK_INT(jobs_tile(j, 0)->nfailed, 2);
    /* failing twice on the same worker counts once */
    CHECK_INT(jobs_lease(j, 3, &c), 0);
    CHECK_INT(jobs_release(j, c, 1), 0);
    CHECK_INT(jobs_lease(j, 4, &c), 0);
    uint64_t stale = c;
    CHECK_INT(jobs_release(j, c, 1), 0);
    CHECK_INT(jobs_tile(j, 0)->nfailed, 3);
    CHECK_INT(jobs_release(j, stale, 1), -1);
    /* the record is full: later workers may still take it */
    CHECK_INT(jobs_lease(j, 4, &c), 0);
    CHECK_INT(jobs_complete(j, c), 0);
    CHECK_INT(jobs_complete(j, b), 1);
    s_check_counts(j, 2, 1, 0);
    jobs_destroy(&j);
}

TEST(jobs_passing_over_many_failed_tiles_keeps_them_queued)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 8 * 200, 8, 8); /* 200 tiles */
    uint64_t l[200], x;
    for (int i = 0; i < 100; i++)
        CHECK_INT(jobs_lease(j, 1, &l[i]), i);
    for (int i = 0; i < 100; i++)
        CHECK_INT(jobs_release(j, l[i], 1), i);
    /* worker 1 looks at a bounded number of them per call, then gets nothing */
    CHECK_INT(jobs_lease(j, 1, &x), -1);
    s_check_counts(j, 0, 0, 0);
    /* none was lost: worker 2 gets all hundred, lowest first, then the new ones */
    for (int i = 0; i < 100; i++)
        CHECK_INT(jobs_lease(j, 2, &x), i);
    CHECK_INT(jobs_lease(j, 1, &x), 100);
    jobs_destroy(&j);
}

TEST(jobs_tile_of_lease_names_any_issued_epoch)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 16, 8, 8);
    uint64_t a, b;
    CHECK_INT(jobs_lease(j, 1, &a), 0);
    CHECK_INT(jobs_release(j, a, 0), 0);
    CHECK_INT(jobs_lease(j, 2, &b), 0);
    CHECK_INT(jobs_complete(j, b), 0);
    CHECK_INT(jobs_tile_of_lease(j, a), 0); /* an old epoch: a late duplicate */
    CHECK_INT(jobs_tile_of_lease(j, b), 0);
    CHECK_INT(jobs_tile_of_lease(j, b + ((uint64_t)1 << 32)), -1); /* not issued yet */
    CHECK_INT(jobs_tile_of_lease(j, a & 0xffffffffu), -1);          /* epoch 0 */
    CHECK_INT(jobs_tile_of_lease(j, (uint64_t)1 << 32 | 2), -1);    /* no such tile */
    CHECK_INT(jobs_tile_of_lease(j, (uint64_t)1 << 32 | 1), -1);    /* never issued */
    jobs_destroy(&j);
}

TEST(jobs_mark_done_restores_tiles_without_leases)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 16, 8, 8); /* tiles 0, 1 */
    jobs_add_image(j, 0, 1, 8, 8, 8);  /* tile 2 */
    CHECK_INT(jobs_mark_done(j, 1), 0);
    CHECK_INT(jobs_mark_done(j, 1), -1); /* once */
    CHECK_INT(jobs_mark_done(j, 3), -1); /* no such tile */
    s_check_counts(j, 1, 0, 0);
    uint64_t x;
    CHECK_INT(jobs_lease(j, 1, &x), 0); /* tile 1 is not handed out */
    CHECK_INT(jobs_lease(j, 1, &x), 2);
    CHECK_INT(jobs_mark_done(j, 2), -1); /* leased: not pending */
    CHECK_INT(jobs_complete(j, x), 2);
    s_check_counts(j, 2, 1, 1);
    jobs_destroy(&j);
}

TEST(jobs_random_simulation_keeps_counters_consistent_and_every_tile_done_once)
{
    uint32_t dims[SIM_IMAGES][3];
    uint32_t max_tiles = 0;
    s_seed(2024);
    for (int i = 0; i < SIM_IMAGES; i++) {
        dims[i][0] = 1 + s_below(400);
        dims[i][1] = 1 + s_below(250);
        dims[i][2] = 8 + s_below(17);
        max_tiles += ((dims[i][0] + dims[i][2] - 1) / dims[i][2]) *
                     ((dims[i][1] + dims[i][2] - 1) / dims[i][2]);
    }
    struct sim s;
    memset(&s, 0, sizeof s);
    s.j = jobs_new();
    s.state = xcalloc(max_tiles, 1);
    s.requeued = xcalloc(max_tiles, 1);
    s.epoch = xcalloc(max_tiles, sizeof *s.epoch);
    s.nfailed = xcalloc(max_tiles, 1);
    s.failed_by = xcalloc(max_tiles, sizeof *s.failed_by);
    s.completions = xcalloc(max_tiles, sizeof *s.completions);
    s.img_left = xcalloc(SIM_IMAGES, sizeof *s.img_left);
    s.img_failed = xcalloc(SIM_IMAGES, 1);
    s.out = xcalloc(max_tiles, sizeof *s.out);
    /* half the images up front, the rest while the farm runs (frames queued later) */
    while (s.nimages < SIM_IMAGES / 2)
        s_sim_add_image(&s, dims);
    int ok = 1;
    for (int step = 0; step < SIM_STEPS && ok; step++) {
        if (step % 1000 == 999)
            for (int k = 0; k < 2 && s.nimages < SIM_IMAGES; k++)
                s_sim_add_image(&s, dims);
        ok = s_sim_step(&s);
        if (ok && step % 500 == 0)
            ok = s_sim_check_tiles(&s);
        if (!ok)
            fprintf(stderr, "  simulation diverged at step %d\n", step);
    }
    while (s.nimages < SIM_IMAGES)
        s_sim_add_image(&s, dims);
    REQUIRE(ok);
    /* drain: every outstanding lease completes, then every pending tile is leased and done */
    while (s.nout) {
        struct sim_lease l = s.out[s.nout - 1];
        CHECK_INT(jobs_complete(s.j, l.lease), l.tile);
        for (uint32_t k = l.tile; k < l.tile + l.n; k++)
            s.completions[k]++;
        s.nout--;
    }
    CHECK(s.spans > 1000); /* spans were leased, and came back every way */
    uint64_t lease;
    int64_t t;
    while ((t = jobs_lease(s.j, SIM_WORKERS, &lease)) >= 0) { /* a worker that failed nothing */
        CHECK_INT(jobs_complete(s.j, lease), t);
        s.completions[t]++;
    }
    uint32_t failed = 0, bad = 0;
    uint64_t done = 0;
    for (uint32_t im = 0; im < s.nimages; im++) {
        const struct jobs_image *ji = jobs_image(s.j, im);
        failed += ji->failed != 0;
        for (uint32_t k = ji->first_tile; k < ji->first_tile + ji->ntiles; k++) {
            done += s.completions[k];
            /* a failed image's tiles: done at most once; all others exactly once */
            bad += ji->failed ? s.completions[k] > 1 : s.completions[k] != 1;
        }
        if (!ji->failed)
            CHECK_INT(ji->tiles_done, ji->ntiles);
    }
    CHECK_INT(bad, 0);
    CHECK_INT(jobs_tiles_done(s.j), done);
    CHECK_INT(jobs_leased(s.j), 0);
    CHECK_INT(jobs_images_done(s.j), SIM_IMAGES);
    CHECK(jobs_finished(s.j));
    CHECK(failed >= 1 && failed < SIM_IMAGES / 4); /* the simulation exercised failure, too */
    CHECK_INT(jobs_tile_count(s.j), max_tiles);
    free(s.state);
    free(s.requeued);
    free(s.epoch);
    free(s.nfailed);
    free(s.failed_by);
    free(s.completions);
    free(s.img_left);
    free(s.img_failed);
    free(s.out);
    jobs_destroy(&s.j);
}

TEST_MAIN(RUN(jobs_tiles_cover_each_image_exactly_once);
          RUN(jobs_a_tile_is_not_given_back_to_a_worker_that_failed_it);
          RUN(jobs_passing_over_many_failed_tiles_keeps_them_queued);
          RUN(jobs_tile_of_lease_names_any_issued_epoch);
          RUN(jobs_span_leases_adjacent_tiles_of_a_row_as_one);
          RUN(jobs_mark_done_restores_tiles_without_leases);
          RUN(jobs_tiles_are_handed_out_in_image_order);
          RUN(jobs_lease_completes_exactly_once);
          RUN(jobs_stale_lease_after_reissue_is_refused_and_new_one_accepted);
          RUN(jobs_every_reissue_gets_a_new_lease);
          RUN(jobs_forged_leases_are_refused);
          RUN(jobs_released_tiles_go_first_lowest_index_first);
          RUN(jobs_many_released_tiles_come_back_sorted);
          RUN(jobs_release_worker_returns_exactly_its_leases);
          RUN(jobs_fail_image_stops_its_tiles_and_counts_it_done);
          RUN(jobs_finished_only_when_every_image_is_settled);
          RUN(jobs_random_simulation_keeps_counters_consistent_and_every_tile_done_once))
