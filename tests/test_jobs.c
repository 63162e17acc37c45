/* tests/test_jobs.c: the job table. The grid covers every image exactly once (edge tiles
 * smaller) and maps tiles to rectangles and back; tiles go out in image order; a result is
 * accepted exactly once, and stale, duplicate, forged and foreign leases are refused;
 * released tiles go out again before new ones, lowest index first; losing a worker returns
 * exactly its leases; a failed image hands out nothing more, voids its leases and counts as
 * done; a span leases a row's adjacent new tiles as one and comes back as single tiles; an
 * overdue lease is issued again while it stays valid, and whichever result comes first wins;
 * tile records exist only for the images in work, so a job of a hundred thousand large
 * frames costs little; and a long seeded simulation of many workers over many images,
 * against a simple model, ends with every tile done exactly once. */
#include "coordinator/jobs.h"

#include <stdint.h>

#include "base/xmalloc.h"
#include "tests/test.h"

#define FAR 1e18 /* a deadline that never comes */

/* Counters of the table, checked together. */
static void s_check_counts(const struct jobs *j, uint64_t done, uint64_t leased,
                           uint32_t images_done)
{
    CHECK_INT(jobs_tiles_done(j), done);
    CHECK_INT(jobs_leased(j), leased);
    CHECK_INT(jobs_images_done(j), images_done);
    CHECK_INT(jobs_finished(j), images_done == jobs_image_count(j));
}

/* A result for lease from worker: the accepted mask (-1 when the lease names nothing,
 * -2 when it is another worker's). */
static int64_t s_result(struct jobs *j, uint64_t lease, uint32_t worker)
{
    struct jobs_verdict v;
    jobs_result(j, lease, worker, &v);
    if (v.foreign)
        return -2;
    if (v.tile < 0)
        return -1;
    return v.accepted;
}

static int64_t s_lease(struct jobs *j, uint32_t worker, uint64_t *lease)
{
    return jobs_lease(j, worker, FAR, lease);
}

/* One image's grid: row by row from first_tile, tile x tile except at the right and bottom
 * edges, covering every pixel exactly once; jobs_tile_at maps each corner back. */
static void s_check_cover(const struct jobs *j, uint32_t image, uint32_t width, uint32_t height,
                          uint32_t tile)
{
    const struct jobs_image *im = jobs_image(j, image);
    uint32_t tx = (width + tile - 1) / tile, ty = (height + tile - 1) / tile;
    CHECK_INT(im->width, width);
    CHECK_INT(im->height, height);
    CHECK_INT(im->tile, tile);
    CHECK_INT(im->tiles_x, tx);
    CHECK_INT(im->tiles_y, ty);
    CHECK_INT(im->ntiles, (uint64_t)tx * ty);
    CHECK_INT(jobs_tiles_of(width, height, tile), (uint64_t)tx * ty);
    CHECK_INT(im->tiles_done, 0);
    CHECK_INT(im->failed, 0);
    uint8_t *cover = xcalloc((size_t)width * height, 1);
    int bad = 0;
    for (uint32_t k = 0; k < im->ntiles && !bad; k++) {
        struct jobs_rect r;
        jobs_tile_rect(j, im->first_tile + k, &r);
        const struct jobs_tile *t = jobs_tile(j, im->first_tile + k);
        uint32_t cx = k % tx, cy = k / tx;
        uint32_t ew = cx == tx - 1 ? width - cx * tile : tile;
        uint32_t eh = cy == ty - 1 ? height - cy * tile : tile;
        if (jobs_tile_image(j, im->first_tile + k) != image || r.x != cx * tile ||
            r.y != cy * tile || r.w != ew || r.h != eh || t->state != JOBS_PENDING ||
            t->epoch != 0 || t->nfailed != 0 ||
            jobs_tile_at(j, image, r.x, r.y) != (int64_t)(im->first_tile + k)) {
            fprintf(stderr, "  image %ux%u tile %u: (%u, %u) %ux%u, expected (%u, %u) %ux%u\n",
                    width, height, k, r.x, r.y, r.w, r.h, cx * tile, cy * tile, ew, eh);
            bad = 1;
            break;
        }
        for (uint32_t y = r.y; y < r.y + r.h; y++)
            for (uint32_t x = r.x; x < r.x + r.w; x++)
                cover[(size_t)y * width + x]++;
    }
    CHECK(!bad);
    size_t wrong = 0;
    for (size_t i = 0; i < (size_t)width * height; i++)
        wrong += cover[i] != 1;
    CHECK_INT(wrong, 0);
    /* corners that are not a tile's */
    CHECK_INT(jobs_tile_at(j, image, 1 % tile ? 1 : width, 0), -1);
    CHECK_INT(jobs_tile_at(j, image, 0, height + tile), -1);
    CHECK_INT(jobs_tile_at(j, image + 1000, 0, 0), -1);
    free(cover);
}

TEST_NO_LEAK(jobs_grid_covers_each_image_exactly_once_and_maps_back)
{
    static const uint32_t sizes[][3] = {
        {1, 1, 64}, {33, 17, 8}, {4096, 2160, 64}, {64, 64, 64}, {65, 1, 64}, {1, 1000, 7},
    };
    struct jobs *j = jobs_new();
    uint64_t total = 0;
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++) {
        int64_t im = jobs_add_image(j, 10 + (uint32_t)i, 20 + (uint32_t)i, sizes[i][0], sizes[i][1],
                                    sizes[i][2]);
        CHECK_INT(im, i);
        CHECK_INT(jobs_image(j, (uint32_t)im)->scene, 10 + i);
        CHECK_INT(jobs_image(j, (uint32_t)im)->camera, 20 + i);
        CHECK_INT(jobs_image(j, (uint32_t)im)->first_tile, total);
        total += jobs_image(j, (uint32_t)im)->ntiles;
    }
    CHECK_INT(jobs_image_count(j), sizeof sizes / sizeof sizes[0]);
    CHECK_INT(jobs_tile_count(j), total);
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++)
        s_check_cover(j, (uint32_t)i, sizes[i][0], sizes[i][1], sizes[i][2]);
    CHECK_INT(jobs_image(j, 1)->ntiles, 5 * 3);
    CHECK_INT(jobs_image(j, 2)->ntiles, 64 * 34);
    struct jobs_rect last;
    jobs_tile_rect(j, jobs_image(j, 2)->first_tile + 64 * 34 - 1, &last);
    CHECK_INT(last.w, 64);
    CHECK_INT(last.h, 2160 - 33 * 64);
    s_check_counts(j, 0, 0, 0);
    CHECK_INT(jobs_images_in_work(j), 0); /* nothing made before it is needed */
    jobs_destroy(&j);
    CHECK(j == NULL);
    jobs_destroy(&j); /* safe twice */
}

TEST_NO_LEAK(jobs_tiles_are_handed_out_in_image_order)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 33, 17, 8);
    jobs_add_image(j, 0, 1, 10, 10, 4);
    jobs_add_image(j, 1, 0, 1, 1, 16);
    uint64_t n = jobs_tile_count(j), lease;
    CHECK_INT(n, 15 + 9 + 1);
    uint32_t prev_image = 0;
    for (uint64_t i = 0; i < n; i++) {
        int64_t t = s_lease(j, 7, &lease);
        CHECK_INT(t, i);
        if (t < 0)
            break;
        CHECK_INT(lease & 0xffffffffu, t);
        CHECK(lease != 0); /* 0 means "no lease" in ERROR */
        const struct jobs_tile *tl = jobs_tile(j, (uint32_t)t);
        CHECK(jobs_tile_image(j, (uint32_t)t) >= prev_image);
        CHECK_INT(tl->state, JOBS_LEASED);
        CHECK_INT(tl->worker, 7);
        prev_image = jobs_tile_image(j, (uint32_t)t);
    }
    CHECK_INT(s_lease(j, 7, &lease), -1);
    s_check_counts(j, 0, n, 0);
    jobs_destroy(&j);
}

TEST_NO_LEAK(jobs_a_result_is_accepted_exactly_once)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 16, 8, 8); /* 2 tiles */
    uint64_t a, b;
    CHECK_INT(s_lease(j, 1, &a), 0);
    CHECK_INT(s_lease(j, 2, &b), 1);
    CHECK(a != b);
    s_check_counts(j, 0, 2, 0);
    CHECK_INT(s_result(j, a, 1), 1);
    CHECK_INT(jobs_tile(j, 0)->state, JOBS_DONE);
    s_check_counts(j, 1, 1, 0);
    struct jobs_verdict v;
    jobs_result(j, a, 1, &v); /* again: a duplicate, to compare */
    CHECK(v.tile == 0 && v.n == 1 && v.accepted == 0 && v.duplicate == 1 && !v.foreign);
    CHECK_INT(jobs_release(j, a, 1, 1), 0);
    CHECK_INT(jobs_tile(j, 0)->nfailed, 0);
    s_check_counts(j, 1, 1, 0);
    CHECK_INT(s_result(j, b, 1), -2); /* worker 2's lease, from worker 1 */
    CHECK_INT(jobs_tile(j, 1)->state, JOBS_LEASED);
    CHECK_INT(s_result(j, b, 2), 1);
    s_check_counts(j, 2, 0, 1);
    CHECK_INT(s_result(j, b, 2), 0);
    s_check_counts(j, 2, 0, 1);
    CHECK_INT(jobs_image(j, 0)->tiles_done, 2);
    uint64_t c;
    CHECK_INT(s_lease(j, 1, &c), -1); /* a done tile is never handed out again */
    jobs_destroy(&j);
}

TEST_NO_LEAK(jobs_a_released_lease_is_stale_and_the_new_one_accepted)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 8, 8, 8);
    uint64_t old, cur, again;
    CHECK_INT(s_lease(j, 1, &old), 0);
    CHECK_INT(jobs_release(j, old, 1, 0), 1);
    CHECK_INT(jobs_tile(j, 0)->state, JOBS_PENDING);
    s_check_counts(j, 0, 0, 0);
    CHECK_INT(jobs_release(j, old, 1, 0), 0); /* released once only */
    CHECK_INT(s_result(j, old, 1), 0);        /* given up: nobody holds it under that lease */
    CHECK_INT(s_lease(j, 2, &cur), 0);
    CHECK(cur != old);
    CHECK_INT(jobs_tile(j, 0)->worker, 2);
    CHECK_INT(s_result(j, old, 1), 0);
    CHECK_INT(jobs_release(j, old, 1, 1), 0);
    CHECK_INT(jobs_tile(j, 0)->state, JOBS_LEASED);
    CHECK_INT(jobs_tile(j, 0)->nfailed, 0);
    s_check_counts(j, 0, 1, 0);
    CHECK_INT(s_result(j, cur, 2), 1);
    s_check_counts(j, 1, 0, 1);
    CHECK_INT(s_result(j, cur, 2), 0);
    CHECK_INT(s_lease(j, 1, &again), -1);
    s_check_counts(j, 1, 0, 1);
    jobs_destroy(&j);
}

TEST_NO_LEAK(jobs_every_reissue_gets_a_new_lease)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 8, 8, 8);
    uint64_t seen[100];
    for (int i = 0; i < 100; i++) {
        CHECK_INT(s_lease(j, (uint32_t)i, &seen[i]), 0);
        CHECK_INT(jobs_tile(j, 0)->epoch, i + 1);
        for (int k = 0; k < i; k++)
            CHECK(seen[k] != seen[i]);
        CHECK_INT(jobs_release(j, seen[i], (uint32_t)i, i % 2), 1);
    }
    /* 50 distinct workers failed it; the first JOBS_MAX_FAILED_WORKERS are recorded */
    CHECK_INT(jobs_tile(j, 0)->nfailed, JOBS_MAX_FAILED_WORKERS);
    CHECK_INT(jobs_tile(j, 0)->failed_by[0], 1);
    CHECK_INT(jobs_tile(j, 0)->failed_by[1], 3);
    for (int i = 0; i < 100; i++)
        CHECK_INT(s_result(j, seen[i], (uint32_t)i), 0);
    uint64_t last;
    CHECK_INT(s_lease(j, 5, &last), -1); /* worker 5 failed it */
    CHECK_INT(s_lease(j, 200, &last), 0);
    CHECK_INT(s_result(j, last, 200), 1);
    s_check_counts(j, 1, 0, 1);
    jobs_destroy(&j);
}

TEST_NO_LEAK(jobs_forged_leases_are_refused)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 64, 64, 8); /* 64 tiles */
    uint64_t held[10];
    for (int i = 0; i < 10; i++)
        CHECK_INT(s_lease(j, 3, &held[i]), i);
    CHECK_INT(s_result(j, held[9], 3), 1);
    const uint64_t n = jobs_tile_count(j);
    uint64_t forged[] = {
        0,
        UINT64_MAX,
        n,                               /* index one past the end, epoch 0 */
        (uint64_t)1 << 32 | n,           /* one past the end, a plausible epoch */
        (uint64_t)1 << 32 | 0xffffffffu, /* the largest index */
        0xffffffffu,                     /* the largest index, epoch 0 */
        held[0] & 0xffffffffu,           /* right tile, epoch 0 */
        held[0] + ((uint64_t)1 << 32),   /* right tile, next epoch */
        held[0] | (uint64_t)1 << 63,     /* right tile, epoch with the top bit */
        (uint64_t)1 << 32 | 20,          /* a tile never issued, the epoch it would get */
    };
    for (size_t k = 0; k < sizeof forged / sizeof forged[0]; k++) {
        CHECK_INT(s_result(j, forged[k], 3), -1);
        CHECK_INT(jobs_release(j, forged[k], 3, 1), 0);
    }
    /* a valid lease from a worker that does not hold it is foreign, and changes nothing */
    CHECK_INT(s_result(j, held[0], 4), -2);
    CHECK_INT(jobs_release(j, held[0], 4, 1), 0);
    struct rng g = rng_seed(42);
    for (int i = 0; i < 100000; i++) {
        uint64_t v = rng_u64(&g);
        if (i % 2) /* half of them with an index in range: only the epoch is wrong */
            v = (v & ~(uint64_t)0xffffffffu) | rng_below(&g, (uint32_t)n);
        int genuine = 0;
        for (int h = 0; h < 10; h++)
            genuine |= v == held[h];
        if (genuine)
            continue;
        if (s_result(j, v, 3) != -1 || jobs_release(j, v, 3, 1) != 0) {
            fprintf(stderr, "  forged lease 0x%016llx accepted\n", (unsigned long long)v);
            CHECK(!"forged lease accepted");
            break;
        }
    }
    s_check_counts(j, 1, 9, 0);
    for (int i = 0; i < 64; i++)
        CHECK_INT(jobs_tile(j, (uint32_t)i)->nfailed, 0);
    for (int i = 0; i < 9; i++) /* the genuine leases still work */
        CHECK_INT(s_result(j, held[i], 3), 1);
    s_check_counts(j, 10, 0, 0);
    jobs_destroy(&j);
}

TEST_NO_LEAK(jobs_released_tiles_go_first_lowest_index_first)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 160, 8, 8); /* 20 tiles */
    uint64_t l[20], x;
    for (int i = 0; i < 10; i++)
        CHECK_INT(s_lease(j, 1, &l[i]), i);
    CHECK_INT(jobs_release(j, l[7], 1, 0), 1);
    CHECK_INT(jobs_release(j, l[2], 1, 1), 1);
    CHECK_INT(jobs_release(j, l[9], 1, 0), 1);
    CHECK_INT(jobs_release(j, l[4], 1, 0), 1);
    CHECK_INT(jobs_tile(j, 2)->nfailed, 1);
    CHECK_INT(jobs_tile(j, 2)->failed_by[0], 1);
    CHECK_INT(jobs_tile(j, 7)->nfailed, 0);
    s_check_counts(j, 0, 6, 0);
    static const int64_t want[] = {2, 4, 7, 9, 10, 11};
    for (int i = 0; i < 6; i++)
        CHECK_INT(s_lease(j, 2, &x), want[i]);
    /* interleaved: a tile released while others wait goes in its place */
    CHECK_INT(s_lease(j, 2, &l[12]), 12);
    CHECK_INT(s_lease(j, 2, &l[13]), 13);
    CHECK_INT(jobs_release(j, l[13], 2, 0), 1);
    CHECK_INT(jobs_release(j, l[0], 1, 0), 1);
    CHECK_INT(s_lease(j, 3, &x), 0);
    CHECK_INT(jobs_release(j, l[12], 2, 0), 1);
    CHECK_INT(s_lease(j, 3, &x), 12);
    CHECK_INT(s_lease(j, 3, &x), 13);
    CHECK_INT(s_lease(j, 3, &x), 14);
    jobs_destroy(&j);
}

/* Many tiles released in random order come back sorted: the heap keeps min order through
 * pushes and pops of every shape. */
TEST_NO_LEAK(jobs_many_released_tiles_come_back_sorted)
{
    enum { N = 2000 };
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, N, 1, 1);
    uint64_t *l = xmallocarray(N, sizeof *l);
    uint32_t *order = xmallocarray(N, sizeof *order);
    for (uint32_t i = 0; i < N; i++) {
        CHECK_INT(s_lease(j, 1, &l[i]), i);
        order[i] = i;
    }
    struct rng g = rng_seed(7);
    for (int round = 0; round < 5; round++) {
        uint32_t k = 1 + rng_below(&g, N);
        for (uint32_t i = N - 1; i > 0; i--) { /* Fisher-Yates */
            uint32_t r = rng_below(&g, i + 1), t = order[i];
            order[i] = order[r];
            order[r] = t;
        }
        uint8_t *back = xcalloc(N, 1);
        for (uint32_t i = 0; i < k; i++) {
            CHECK_INT(jobs_release(j, l[order[i]], 1, 0), 1);
            back[order[i]] = 1;
        }
        CHECK_INT(jobs_leased(j), N - k);
        uint32_t next = 0, bad = 0;
        for (uint32_t i = 0; i < k; i++) {
            while (!back[next])
                next++;
            uint64_t lease;
            int64_t t = s_lease(j, 1, &lease);
            bad += t != (int64_t)next;
            if (t >= 0)
                l[t] = lease;
            next++;
        }
        CHECK_INT(bad, 0);
        uint64_t none;
        CHECK_INT(s_lease(j, 1, &none), -1);
        free(back);
    }
    CHECK_INT(jobs_leased(j), N);
    for (uint32_t i = 0; i < N; i++)
        CHECK_INT(s_result(j, l[i], 1), 1);
    s_check_counts(j, N, 0, 1);
    free(order);
    free(l);
    jobs_destroy(&j);
}

TEST_NO_LEAK(jobs_release_worker_returns_exactly_its_leases)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 80, 16, 8); /* 20 tiles */
    uint64_t l[20];
    for (uint32_t i = 0; i < 12; i++) /* tiles 0..11 to workers 1, 2, 3 in turn */
        CHECK_INT(s_lease(j, 1 + i % 3, &l[i]), i);
    CHECK_INT(s_result(j, l[4], 2), 1);        /* worker 2's, done */
    CHECK_INT(jobs_release(j, l[7], 2, 0), 1); /* worker 2's, already back */
    CHECK_INT(jobs_release_worker(j, 2), 2);   /* tiles 1 and 10 */
    CHECK_INT(jobs_tile(j, 1)->state, JOBS_PENDING);
    CHECK_INT(jobs_tile(j, 10)->state, JOBS_PENDING);
    CHECK_INT(jobs_tile(j, 4)->state, JOBS_DONE);
    for (uint32_t i = 0; i < 12; i++)
        if (i % 3 != 1) {
            CHECK_INT(jobs_tile(j, i)->state, JOBS_LEASED);
            CHECK_INT(jobs_tile(j, i)->worker, 1 + i % 3);
        }
    CHECK_INT(s_result(j, l[1], 2), 0); /* gone: its lease is void */
    CHECK_INT(s_result(j, l[10], 2), 0);
    s_check_counts(j, 1, 8, 0);
    CHECK_INT(jobs_release_worker(j, 2), 0);
    CHECK_INT(jobs_release_worker(j, 99), 0);
    uint64_t x;
    CHECK_INT(s_lease(j, 1, &x), 1); /* the returned tiles go out first, in order */
    CHECK_INT(s_lease(j, 1, &x), 7);
    CHECK_INT(s_lease(j, 3, &x), 10);
    CHECK_INT(s_lease(j, 3, &x), 12);
    CHECK_INT(jobs_release_worker(j, 1), 6); /* 0, 3, 6, 9 and the re-issued 1 and 7 */
    CHECK_INT(jobs_release_worker(j, 3), 6); /* 2, 5, 8, 11, 10, 12 */
    s_check_counts(j, 1, 0, 0);
    CHECK_INT(jobs_release_worker(j, 1), 0);
    jobs_destroy(&j);
}

TEST_NO_LEAK(jobs_fail_image_stops_its_tiles_and_counts_it_done)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 16, 8, 8); /* image 0: tiles 0, 1 */
    jobs_add_image(j, 0, 1, 32, 8, 8); /* image 1: tiles 2..5 */
    jobs_add_image(j, 0, 2, 16, 8, 8); /* image 2: tiles 6, 7 */
    uint64_t l[8], x;
    for (uint32_t i = 0; i < 5; i++)
        CHECK_INT(s_lease(j, 1, &l[i]), i);
    CHECK_INT(s_result(j, l[2], 1), 1);        /* image 1: one done, */
    CHECK_INT(jobs_release(j, l[3], 1, 1), 1); /* one back in the queue, one leased, one new */
    s_check_counts(j, 1, 3, 0);
    jobs_fail_image(j, 1);
    CHECK(jobs_image(j, 1)->failed);
    s_check_counts(j, 1, 2, 1); /* its lease is void; it counts as done */
    CHECK_INT(jobs_tile(j, 2)->state, JOBS_DONE);
    for (uint32_t t = 3; t <= 5; t++)
        CHECK_INT(jobs_tile(j, t)->state, JOBS_FAILED);
    CHECK_INT(s_result(j, l[4], 1), 0);
    CHECK_INT(jobs_release(j, l[4], 1, 0), 0);
    CHECK_INT(jobs_release_worker(j, 1), 2); /* tiles 0 and 1 only */
    s_check_counts(j, 1, 0, 1);
    jobs_fail_image(j, 1); /* twice: counted once */
    s_check_counts(j, 1, 0, 1);
    static const int64_t want[] = {0, 1, 6, 7}; /* images 0 and 2 only */
    for (int i = 0; i < 4; i++) {
        int64_t t = s_lease(j, 2, &x);
        CHECK_INT(t, want[i]);
        if (t >= 0)
            CHECK_INT(s_result(j, x, 2), 1);
    }
    CHECK_INT(s_lease(j, 2, &x), -1);
    s_check_counts(j, 5, 0, 3);
    CHECK(jobs_finished(j));
    jobs_fail_image(j, 0); /* a complete image cannot fail afterwards */
    CHECK(!jobs_image(j, 0)->failed);
    s_check_counts(j, 5, 0, 3);
    jobs_destroy(&j);
}

TEST_NO_LEAK(jobs_finished_only_when_every_image_is_settled)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 16, 8, 8);
    jobs_add_image(j, 0, 1, 8, 8, 8);
    jobs_add_image(j, 0, 2, 8, 8, 8);
    CHECK(!jobs_finished(j));
    uint64_t a, b, c;
    CHECK_INT(s_lease(j, 1, &a), 0);
    CHECK_INT(s_lease(j, 1, &b), 1);
    CHECK_INT(s_lease(j, 1, &c), 2);
    CHECK_INT(s_result(j, a, 1), 1);
    s_check_counts(j, 1, 2, 0); /* half of image 0 */
    CHECK_INT(s_result(j, c, 1), 1);
    s_check_counts(j, 2, 1, 1); /* image 1, out of order */
    jobs_fail_image(j, 2);      /* never issued */
    s_check_counts(j, 2, 1, 2);
    CHECK(!jobs_finished(j));
    CHECK_INT(s_result(j, b, 1), 1);
    s_check_counts(j, 3, 0, 3);
    CHECK(jobs_finished(j));
    jobs_add_image(j, 0, 3, 8, 8, 8); /* a new image makes it unfinished again */
    CHECK(!jobs_finished(j));
    CHECK_INT(s_lease(j, 1, &a), 4);
    CHECK_INT(s_result(j, a, 1), 1);
    CHECK(jobs_finished(j));
    jobs_destroy(&j);
}

/* A span: one lease for the never-issued tiles after its first one in the same row of the
 * same image, never past max_tiles or JOBS_MAX_SPAN; its rectangle is theirs together; only
 * its first tile's lease is one; it completes or fails as a whole and comes back as single
 * tiles. */
TEST_NO_LEAK(jobs_span_leases_adjacent_tiles_of_a_row_as_one)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 40, 16, 8); /* tiles 0-4 (row 0), 5-9 (row 1) */
    jobs_add_image(j, 0, 1, 24, 8, 8);  /* tiles 10-12, the same y as row 0 */
    uint64_t a, b, c, d, e;
    struct jobs_rect r;
    CHECK_INT(jobs_next_new(j), 0);
    CHECK_INT(jobs_lease_span(j, 1, 3, FAR, &a), 0);
    CHECK_INT(jobs_lease_tiles(j, a), 3);
    jobs_lease_rect(j, a, &r);
    CHECK(r.x == 0 && r.y == 0 && r.w == 24 && r.h == 8);
    for (uint32_t t = 0; t < 3; t++)
        CHECK(jobs_tile(j, t)->state == JOBS_LEASED && jobs_tile(j, t)->worker == 1 &&
              jobs_tile(j, t)->epoch == 1);
    CHECK_INT(jobs_leased(j), 3);
    CHECK_INT(jobs_next_new(j), 3);
    CHECK_INT(jobs_lease_span(j, 2, JOBS_MAX_SPAN, FAR, &b), 3); /* the row ends after two */
    CHECK_INT(jobs_lease_tiles(j, b), 2);
    jobs_lease_rect(j, b, &r);
    CHECK(r.x == 24 && r.y == 0 && r.w == 16 && r.h == 8);
    uint64_t member = (uint64_t)1 << 32 | 1; /* a later member's index names no lease */
    CHECK_INT(jobs_tile_of_lease(j, member), -1);
    CHECK_INT(jobs_lease_tiles(j, member), 0);
    CHECK_INT(s_result(j, member, 1), -1);
    CHECK_INT(jobs_release(j, member, 1, 1), 0);
    CHECK_INT(jobs_lease_span(j, 1, 100, FAR, &c), 5); /* the next row, all five */
    CHECK_INT(jobs_lease_tiles(j, c), 5);
    jobs_lease_rect(j, c, &r);
    CHECK(r.x == 0 && r.y == 8 && r.w == 40 && r.h == 8);
    CHECK_INT(jobs_lease_span(j, 1, 2, FAR, &d), 10); /* the next image, not joined */
    CHECK_INT(jobs_lease_tiles(j, d), 2);
    CHECK_INT(s_result(j, a, 1), 7); /* a span completes as a whole */
    CHECK_INT(s_result(j, a, 1), 0);
    CHECK_INT(jobs_tiles_done(j), 3);
    CHECK_INT(jobs_image(j, 0)->tiles_done, 3);
    CHECK_INT(jobs_leased(j), 2 + 5 + 2);
    CHECK_INT(jobs_release(j, b, 2, 1), 2); /* back as single tiles, failed by their holder */
    CHECK_INT(jobs_leased(j), 5 + 2);
    for (uint32_t t = 3; t < 5; t++)
        CHECK(jobs_tile(j, t)->state == JOBS_PENDING && jobs_tile(j, t)->nfailed == 1 &&
              jobs_tile(j, t)->failed_by[0] == 2);
    CHECK_INT(jobs_lease_span(j, 3, JOBS_MAX_SPAN, FAR, &e), 3);
    CHECK_INT(e, (uint64_t)2 << 32 | 3);
    CHECK_INT(jobs_lease_tiles(j, e), 1);
    CHECK_INT(jobs_tile_of_lease(j, b), 3); /* the old span lease still names its tiles */
    CHECK_INT(jobs_lease_tiles(j, b), 2);
    CHECK_INT(s_result(j, b, 2), 0); /* given up: late */
    CHECK_INT(jobs_release_worker(j, 1), 5 + 2);
    CHECK_INT(jobs_leased(j), 1);
    CHECK_INT(s_result(j, c, 1), 0);
    uint64_t f; /* requeued tiles go out one by one, lowest first */
    CHECK_INT(jobs_lease_span(j, 3, JOBS_MAX_SPAN, FAR, &f), 4);
    CHECK_INT(jobs_lease_tiles(j, f), 1);
    CHECK_INT(jobs_lease_span(j, 3, JOBS_MAX_SPAN, FAR, &f), 5);
    CHECK_INT(jobs_lease_tiles(j, f), 1);
    jobs_destroy(&j);
    j = jobs_new(); /* a failed image voids its spans */
    jobs_add_image(j, 0, 0, 32, 8, 8);
    CHECK_INT(jobs_lease_span(j, 1, 4, FAR, &a), 0);
    jobs_fail_image(j, 0);
    CHECK_INT(jobs_leased(j), 0);
    CHECK_INT(s_result(j, a, 1), 0);
    CHECK_INT(s_lease(j, 1, &a), -1);
    jobs_destroy(&j);
}

/* An overdue lease is issued again and both are valid: whichever result comes first is
 * accepted, the other is a duplicate. A third issue drops the oldest. Silence does the
 * same for every lease of a worker at once; departure voids them. */
TEST_NO_LEAK(jobs_an_overdue_lease_is_issued_again_and_the_first_result_wins)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 32, 8, 8); /* tiles 0-3 */
    uint64_t a, b, c, l;
    uint32_t w;
    CHECK_INT(jobs_lease_span(j, 1, 2, 100.0, &a), 0); /* tiles 0, 1, due at 100 */
    CHECK_INT(jobs_lease(j, 2, 500.0, &b), 2);
    CHECK_INT(jobs_overdue(j, 99.0, &l, &w), 0);
    CHECK_INT(jobs_overdue(j, 100.0, &l, &w), 1);
    CHECK(l == a && w == 1);
    CHECK_INT(jobs_overdue(j, 100.0, &l, &w), 0); /* once */
    s_check_counts(j, 0, 1, 0);
    CHECK_INT(jobs_tile(j, 0)->state, JOBS_PENDING);
    CHECK(jobs_tile(j, 0)->old_worker == 1 && jobs_tile(j, 0)->old_epoch == 1);
    /* the backups go out first, one tile each, to whoever asks */
    CHECK_INT(jobs_lease(j, 3, FAR, &c), 0);
    CHECK_INT(c, (uint64_t)2 << 32 | 0);
    uint64_t c1;
    CHECK_INT(jobs_lease(j, 3, FAR, &c1), 1);
    /* the slow worker's span comes first: both tiles are its; the backups are duplicates */
    CHECK_INT(s_result(j, a, 1), 3);
    struct jobs_verdict v;
    jobs_result(j, c, 3, &v);
    CHECK(v.accepted == 0 && v.duplicate == 1 && !v.foreign);
    s_check_counts(j, 2, 1, 0);
    /* the other way round: the backup first, the original then a duplicate */
    CHECK_INT(jobs_overdue(j, 600.0, &l, &w), 1);
    CHECK(l == b && w == 2);
    CHECK_INT(jobs_lease(j, 4, FAR, &c), 2);
    CHECK_INT(s_result(j, c, 4), 1);
    jobs_result(j, b, 2, &v);
    CHECK(v.accepted == 0 && v.duplicate == 1 && !v.foreign);
    /* a forger cannot pass for either holder */
    uint64_t e;
    CHECK_INT(jobs_lease(j, 5, 700.0, &e), 3);
    CHECK_INT(jobs_overdue(j, 700.0, &l, &w), 1);
    CHECK_INT(jobs_lease(j, 6, 800.0, &c), 3);
    CHECK_INT(s_result(j, e, 7), -2);
    CHECK_INT(s_result(j, c, 7), -2);
    /* a third issue drops the oldest lease: it is late then */
    CHECK_INT(jobs_overdue(j, 800.0, &l, &w), 1);
    CHECK_INT(jobs_lease(j, 8, FAR, &l), 3);
    CHECK_INT(s_result(j, e, 5), 0); /* 5's lease is no longer one of the tile's two */
    CHECK_INT(s_result(j, c, 6), 1); /* 6's still is */
    s_check_counts(j, 4, 0, 1);
    jobs_destroy(&j);

    /* silence keeps a worker's leases valid; departure voids them */
    j = jobs_new();
    jobs_add_image(j, 0, 0, 24, 8, 8);
    CHECK_INT(jobs_lease(j, 1, FAR, &a), 0);
    CHECK_INT(jobs_lease(j, 1, FAR, &b), 1);
    CHECK_INT(jobs_lease(j, 2, FAR, &c), 2);
    CHECK_INT(jobs_overdue_worker(j, 1), 2);
    s_check_counts(j, 0, 1, 0);
    CHECK_INT(jobs_lease(j, 2, FAR, &l), 0);
    CHECK_INT(s_result(j, a, 1), 1); /* the frozen worker woke up first */
    CHECK_INT(s_result(j, l, 2), 0);
    CHECK_INT(jobs_release_worker(j, 1), 0); /* tile 1: its lease goes, and the tile is pending */
    CHECK_INT(s_result(j, b, 1), 0);
    CHECK_INT(jobs_lease(j, 2, FAR, &l), 1);
    CHECK_INT(s_result(j, l, 2), 1);
    CHECK_INT(s_result(j, c, 2), 1);
    s_check_counts(j, 3, 0, 1);
    jobs_destroy(&j);
}

TEST_NO_LEAK(jobs_a_tile_is_not_given_back_to_a_worker_that_failed_it)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 24, 8, 8); /* 3 tiles */
    uint64_t a, b, c;
    CHECK_INT(s_lease(j, 1, &a), 0);
    CHECK_INT(jobs_release(j, a, 1, 1), 1);
    CHECK_INT(s_lease(j, 1, &b), 1); /* worker 1 passes over tile 0 */
    CHECK_INT(s_lease(j, 1, &c), 2);
    CHECK_INT(s_lease(j, 1, &c), -1); /* only tile 0 is left, and not for it */
    CHECK_INT(s_lease(j, 2, &c), 0);
    CHECK_INT(jobs_release(j, c, 2, 1), 1);
    CHECK_INT(jobs_tile(j, 0)->nfailed, 2);
    CHECK_INT(s_lease(j, 2, &c), -1);
    CHECK_INT(s_lease(j, 3, &c), 0); /* a release without failure records nobody */
    CHECK_INT(jobs_release(j, c, 3, 0), 1);
    CHECK_INT(jobs_tile(j, 0)->nfailed, 2);
    CHECK_INT(s_lease(j, 3, &c), 0); /* failing twice on the same worker counts once */
    CHECK_INT(jobs_release(j, c, 3, 1), 1);
    CHECK_INT(s_lease(j, 4, &c), 0);
    uint64_t stale = c;
    CHECK_INT(jobs_release(j, c, 4, 1), 1);
    CHECK_INT(jobs_tile(j, 0)->nfailed, 3);
    CHECK_INT(jobs_release(j, stale, 4, 1), 0);
    CHECK_INT(s_lease(j, 4, &c), 0); /* the record is full: later workers may still take it */
    CHECK_INT(s_result(j, c, 4), 1);
    CHECK_INT(s_result(j, b, 1), 1);
    s_check_counts(j, 2, 1, 0);
    jobs_destroy(&j);
}

TEST_NO_LEAK(jobs_passing_over_many_failed_tiles_keeps_them_queued)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 8 * 200, 8, 8); /* 200 tiles */
    uint64_t l[200], x;
    for (int i = 0; i < 100; i++)
        CHECK_INT(s_lease(j, 1, &l[i]), i);
    for (int i = 0; i < 100; i++)
        CHECK_INT(jobs_release(j, l[i], 1, 1), 1);
    CHECK_INT(s_lease(j, 1, &x), -1); /* a bounded look per call, then nothing */
    s_check_counts(j, 0, 0, 0);
    for (int i = 0; i < 100; i++) /* none was lost */
        CHECK_INT(s_lease(j, 2, &x), i);
    CHECK_INT(s_lease(j, 1, &x), 100);
    jobs_destroy(&j);
}

TEST_NO_LEAK(jobs_tile_of_lease_names_any_issued_epoch)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 16, 8, 8);
    uint64_t a, b;
    CHECK_INT(s_lease(j, 1, &a), 0);
    CHECK_INT(jobs_release(j, a, 1, 0), 1);
    CHECK_INT(s_lease(j, 2, &b), 0);
    CHECK_INT(s_result(j, b, 2), 1);
    CHECK_INT(jobs_tile_of_lease(j, a), 0); /* an old epoch: a late duplicate */
    CHECK_INT(jobs_tile_of_lease(j, b), 0);
    CHECK_INT(jobs_tile_of_lease(j, b + ((uint64_t)1 << 32)), -1); /* not issued yet */
    CHECK_INT(jobs_tile_of_lease(j, a & 0xffffffffu), -1);         /* epoch 0 */
    CHECK_INT(jobs_tile_of_lease(j, (uint64_t)1 << 32 | 2), -1);   /* no such tile */
    CHECK_INT(jobs_tile_of_lease(j, (uint64_t)1 << 32 | 1), -1);   /* never issued */
    jobs_destroy(&j);
}

TEST_NO_LEAK(jobs_mark_done_restores_tiles_without_leases)
{
    struct jobs *j = jobs_new();
    jobs_add_image(j, 0, 0, 16, 8, 8); /* tiles 0, 1 */
    jobs_add_image(j, 0, 1, 8, 8, 8);  /* tile 2 */
    CHECK_INT(jobs_mark_done(j, 1), 0);
    CHECK_INT(jobs_mark_done(j, 1), -1); /* once */
    CHECK_INT(jobs_mark_done(j, 3), -1); /* no such tile */
    s_check_counts(j, 1, 0, 0);
    uint64_t x;
    CHECK_INT(s_lease(j, 1, &x), 0); /* tile 1 is not handed out */
    CHECK_INT(s_lease(j, 1, &x), 2);
    CHECK_INT(jobs_mark_done(j, 2), -1); /* leased: not pending */
    CHECK_INT(s_result(j, x, 1), 1);
    s_check_counts(j, 2, 1, 1);
    jobs_destroy(&j);
}

/* 100,000 frames of 1920x1080 at 16-pixel tiles are 810 million tiles: the table holds
 * records of the frames in work only, releasing each as it is settled; a job past the
 * table's bounds is refused, not laid out. */
TEST_NO_LEAK(jobs_a_long_animation_costs_the_tiles_of_the_frames_in_work)
{
    struct jobs *j = jobs_new();
    for (uint32_t f = 0; f < 100000; f++)
        CHECK_INT(jobs_add_image(j, 0, f, 1920, 1080, 16), f);
    CHECK_INT(jobs_tile_count(j), (uint64_t)100000 * 120 * 68);
    CHECK_INT(jobs_images_in_work(j), 0);
    /* the first three frames, one after another */
    for (uint32_t f = 0; f < 3; f++) {
        const struct jobs_image *im = jobs_image(j, f);
        for (uint32_t k = 0; k < im->ntiles; k++) {
            uint64_t l;
            int64_t t = jobs_lease_span(j, 1, JOBS_MAX_SPAN, FAR, &l);
            REQUIRE(t >= 0);
            CHECK_INT(jobs_tile_image(j, (uint32_t)t), f);
            CHECK(s_result(j, l, 1) > 0);
            k += jobs_lease_tiles(j, l) - 1;
            if (jobs_image(j, f)->tiles_done == im->ntiles)
                break;
        }
        CHECK_INT(jobs_image(j, f)->tiles_done, im->ntiles);
        CHECK_INT(jobs_images_in_work(j), 1);
        jobs_image_release(j, f);
        CHECK_INT(jobs_images_in_work(j), 0);
        CHECK_INT(jobs_tile(j, im->first_tile)->state, JOBS_DONE); /* as seen afterwards */
    }
    CHECK_INT(jobs_images_done(j), 3);
    /* a late result for a released frame is late, and names its tile */
    struct jobs_verdict v;
    jobs_result(j, (uint64_t)1 << 32 | 5, 1, &v);
    CHECK(v.tile == 5 && v.accepted == 0 && !v.foreign);
    CHECK_INT(jobs_tile(j, jobs_image(j, 50000)->first_tile)->state, JOBS_PENDING);
    jobs_destroy(&j);
    /* past JOBS_MAX_TILES: refused (the attack of 100,000 frames of 16384 x 16384) */
    j = jobs_new();
    int64_t got = 0;
    uint32_t f = 0;
    for (; f < 100000 && got >= 0; f++)
        got = jobs_add_image(j, 0, f, 16384, 16384, 64);
    CHECK_INT(got, -1);
    CHECK(jobs_tile_count(j) <= JOBS_MAX_TILES);
    CHECK_INT(jobs_image_count(j), f - 1);
    jobs_destroy(&j);
}

/* ---- the long simulation ------------------------------------------------------------- */

#define SIM_IMAGES 120
#define SIM_WORKERS 8
#define SIM_STEPS 60000
#define SIM_LEASES 200000
#define SIM_NONE UINT32_MAX

/* A lease as the model knows it. */
struct sim_lease {
    uint64_t lease;
    uint32_t tile, worker, n; /* n tiles from `tile` */
    uint32_t epoch;
    double due;
};

/* The model: what the table must say, kept the simplest way. */
struct sim_tile {
    uint8_t state, queued, nfailed;
    uint32_t epoch, cur, cur_epoch, old, old_epoch; /* holders (SIM_NONE: none) */
    uint32_t failed_by[JOBS_MAX_FAILED_WORKERS];
    uint32_t completions;
};

struct sim {
    struct jobs *j;
    uint32_t ntiles, nimages;
    struct sim_tile *t;
    uint32_t *img_left; /* tiles not yet done */
    uint8_t *img_failed;
    uint32_t next_new, images_done;
    uint64_t done, leased;
    struct sim_lease *l; /* every lease issued, by issue order */
    uint32_t nl;
    uint64_t spans, accepted_old, overdue;
    double now;
    struct rng g;
};

static int s_sim_failed_by(const struct sim_tile *t, uint32_t w)
{
    for (uint8_t i = 0; i < t->nfailed; i++)
        if (t->failed_by[i] == w)
            return 1;
    return 0;
}

static void s_sim_fail(struct sim_tile *t, uint32_t w)
{
    if (!s_sim_failed_by(t, w) && t->nfailed < JOBS_MAX_FAILED_WORKERS)
        t->failed_by[t->nfailed++] = w;
}

/* The tile the table must hand out next to worker w: the lowest queued pending one that w
 * has not failed (passing over at most 64 it has), else the next new one whose image has
 * not failed. */
static int64_t s_sim_expected(struct sim *s, uint32_t w)
{
    int passed = 0;
    for (uint32_t k = 0; k < s->next_new; k++) {
        struct sim_tile *t = &s->t[k];
        if (!t->queued || t->state != JOBS_PENDING)
            continue;
        if (!s_sim_failed_by(t, w))
            return k;
        if (++passed == 64)
            return -1;
    }
    for (uint32_t k = s->next_new; k < s->ntiles; k++)
        if (s->t[k].state == JOBS_PENDING)
            return k;
    return -1;
}

static void s_sim_unlease(struct sim *s, struct sim_tile *t)
{
    t->state = JOBS_PENDING;
    t->cur = SIM_NONE;
    t->queued = 1;
    s->leased--;
}

static uint32_t s_sim_holder(const struct sim_tile *t, uint32_t epoch)
{
    if (t->state == JOBS_LEASED && t->cur_epoch == epoch && t->cur != SIM_NONE)
        return t->cur;
    if (t->old != SIM_NONE && t->old_epoch == epoch)
        return t->old;
    return SIM_NONE;
}

static uint32_t s_sim_image_of(const struct sim *s, uint32_t tile)
{
    return jobs_tile_image(s->j, tile);
}

static void s_sim_add_image(struct sim *s, const uint32_t (*dims)[3])
{
    int64_t im = jobs_add_image(s->j, s->nimages % 5, s->nimages, dims[s->nimages][0],
                                dims[s->nimages][1], dims[s->nimages][2]);
    CHECK_INT(im, s->nimages);
    const struct jobs_image *ji = jobs_image(s->j, (uint32_t)im);
    CHECK_INT(ji->first_tile, s->ntiles);
    for (uint32_t k = s->ntiles; k < s->ntiles + ji->ntiles; k++) {
        memset(&s->t[k], 0, sizeof s->t[k]);
        s->t[k].cur = s->t[k].old = SIM_NONE;
    }
    s->img_left[im] = ji->ntiles;
    s->ntiles += ji->ntiles;
    s->nimages++;
}

static void s_sim_lease(struct sim *s)
{
    uint32_t w = rng_below(&s->g, SIM_WORKERS);
    uint32_t max = rng_below(&s->g, 2) ? 1 : 1 + rng_below(&s->g, JOBS_MAX_SPAN + 1);
    double due = s->now + 1.0 + rng_unit(&s->g) * 400.0;
    uint64_t lease = 0;
    int64_t want = s_sim_expected(s, w), got = jobs_lease_span(s->j, w, max, due, &lease);
    CHECK_INT(got, want);
    if (got < 0 || got != want || s->nl == SIM_LEASES)
        return;
    uint32_t t = (uint32_t)got, n = 1;
    struct jobs_rect head;
    jobs_tile_rect(s->j, t, &head);
    if (t >= s->next_new) /* a new tile takes the never-issued pending ones after it in its row */
        while (n < max && n < JOBS_MAX_SPAN && t + n < s->ntiles &&
               s->t[t + n].state == JOBS_PENDING &&
               s_sim_image_of(s, t + n) == s_sim_image_of(s, t)) {
            struct jobs_rect r;
            jobs_tile_rect(s->j, t + n, &r);
            if (r.y != head.y)
                break;
            n++;
        }
    CHECK_INT(jobs_lease_tiles(s->j, lease), n);
    for (uint32_t k = 0; k < n; k++) {
        struct sim_tile *c = &s->t[t + k];
        c->epoch++;
        c->state = JOBS_LEASED;
        c->cur = w;
        c->cur_epoch = c->epoch;
        c->queued = 0;
    }
    CHECK_INT(lease, (uint64_t)s->t[t].epoch << 32 | t);
    if (t + n > s->next_new)
        s->next_new = t + n;
    s->l[s->nl++] = (struct sim_lease){lease, t, w, n, s->t[t].epoch, due};
    s->leased += n;
    s->spans += n > 1;
}

static void s_sim_result(struct sim *s, const struct sim_lease *l, uint32_t from)
{
    uint32_t want = 0, dup = 0;
    int foreign = 0;
    for (uint32_t k = 0; k < l->n; k++) {
        uint32_t h = s_sim_holder(&s->t[l->tile + k], l->epoch);
        foreign |= h != SIM_NONE && h != from && s->t[l->tile + k].state != JOBS_DONE;
    }
    for (uint32_t k = 0; k < l->n && !foreign; k++) {
        struct sim_tile *c = &s->t[l->tile + k];
        if (c->state == JOBS_DONE) {
            dup |= 1u << k;
            continue;
        }
        if (c->state == JOBS_FAILED || s_sim_holder(c, l->epoch) != from)
            continue;
        s->accepted_old += c->cur_epoch != l->epoch || c->state != JOBS_LEASED;
        if (c->state == JOBS_LEASED)
            s->leased--;
        c->state = JOBS_DONE;
        c->cur = c->old = SIM_NONE;
        c->completions++;
        s->done++;
        want |= 1u << k;
        uint32_t im = s_sim_image_of(s, l->tile + k);
        if (--s->img_left[im] == 0 && !s->img_failed[im])
            s->images_done++;
    }
    struct jobs_verdict v;
    jobs_result(s->j, l->lease, from, &v);
    CHECK_INT(v.foreign, foreign);
    if (!foreign) {
        CHECK_INT(v.accepted, want);
        CHECK_INT(v.duplicate, dup);
    }
}

static void s_sim_release(struct sim *s, const struct sim_lease *l, int failed)
{
    uint32_t want = 0;
    for (uint32_t k = 0; k < l->n; k++) {
        struct sim_tile *c = &s->t[l->tile + k];
        if (c->state == JOBS_LEASED && c->cur_epoch == l->epoch && c->cur == l->worker) {
            if (failed)
                s_sim_fail(c, l->worker);
            s_sim_unlease(s, c);
            want++;
        } else if (c->old == l->worker && c->old_epoch == l->epoch) {
            if (failed)
                s_sim_fail(c, l->worker);
            c->old = SIM_NONE;
            want++;
        }
    }
    CHECK_INT(jobs_release(s->j, l->lease, l->worker, failed), want);
}

/* Every lease due by now that still holds a tile alone goes back, its lease kept. */
static void s_sim_overdue(struct sim *s)
{
    uint32_t want = 0, got = 0;
    for (uint32_t i = 0; i < s->nl; i++) {
        struct sim_lease *l = &s->l[i];
        if (l->due > s->now)
            continue;
        int moved = 0;
        for (uint32_t k = 0; k < l->n; k++) {
            struct sim_tile *c = &s->t[l->tile + k];
            if (c->state == JOBS_LEASED && c->cur_epoch == l->epoch && c->cur == l->worker) {
                c->old = l->worker;
                c->old_epoch = l->epoch;
                s_sim_unlease(s, c);
                moved = 1;
            }
        }
        want += (uint32_t)moved;
        l->due = 1e300; /* one deadline per lease */
    }
    uint64_t lease;
    uint32_t w;
    while (jobs_overdue(s->j, s->now, &lease, &w))
        got++;
    CHECK_INT(got, want);
    s->overdue += got;
}

static int s_sim_step(struct sim *s)
{
    int before = test_failures_in_this_test;
    uint32_t op = rng_below(&s->g, 100);
    s->now += rng_unit(&s->g) * 2.0;
    if (op < 45) {
        s_sim_lease(s);
    } else if (op < 75 && s->nl) { /* a result arrives, for a recent lease or an old one */
        uint32_t k = s->nl - 1 - rng_below(&s->g, s->nl < 64 ? s->nl : 64);
        if (rng_below(&s->g, 4) == 0)
            k = rng_below(&s->g, s->nl);
        s_sim_result(s, &s->l[k], s->l[k].worker);
    } else if (op < 80 && s->nl) { /* the same from another worker: foreign, or nothing */
        uint32_t k = rng_below(&s->g, s->nl);
        s_sim_result(s, &s->l[k], (s->l[k].worker + 1) % SIM_WORKERS);
    } else if (op < 88 && s->nl) { /* a worker fails a lease, or gives it back */
        uint32_t k = s->nl - 1 - rng_below(&s->g, s->nl < 64 ? s->nl : 64);
        s_sim_release(s, &s->l[k], (int)rng_below(&s->g, 2));
    } else if (op < 90) { /* a worker is lost, or goes silent */
        uint32_t w = rng_below(&s->g, SIM_WORKERS), n = 0;
        int silent = (int)rng_below(&s->g, 2);
        for (uint32_t k = 0; k < s->ntiles; k++) {
            struct sim_tile *c = &s->t[k];
            if (c->state == JOBS_LEASED && c->cur == w) {
                if (silent) {
                    c->old = w;
                    c->old_epoch = c->cur_epoch;
                }
                s_sim_unlease(s, c);
                n++;
            } else if (!silent && c->old == w) {
                c->old = SIM_NONE;
            }
        }
        CHECK_INT(silent ? jobs_overdue_worker(s->j, w) : jobs_release_worker(s->j, w), n);
    } else if (op < 96) {
        s_sim_overdue(s);
    } else if (op < 99) { /* a forged lease */
        uint64_t v = rng_u64(&s->g);
        if (rng_below(&s->g, 2))
            v = (v & ~(uint64_t)0xffffffffu) | rng_below(&s->g, s->ntiles);
        int genuine = 0;
        for (uint32_t k = 0; k < s->nl && !genuine; k++)
            genuine = s->l[k].lease == v;
        if (!genuine) {
            struct jobs_verdict vd;
            jobs_result(s->j, v, 0, &vd);
            CHECK(vd.accepted == 0);
            CHECK_INT(jobs_release(s->j, v, 0, 0), 0);
        }
    } else if (rng_below(&s->g, 40) == 0) { /* rarely, an image fails */
        uint32_t im = rng_below(&s->g, s->nimages);
        const struct jobs_image *ji = jobs_image(s->j, im);
        if (!s->img_failed[im] && s->img_left[im] > 0) {
            s->img_failed[im] = 1;
            s->images_done++;
            for (uint32_t k = ji->first_tile; k < ji->first_tile + ji->ntiles; k++) {
                struct sim_tile *c = &s->t[k];
                if (c->state == JOBS_LEASED)
                    s->leased--;
                if (c->state == JOBS_PENDING || c->state == JOBS_LEASED)
                    c->state = JOBS_FAILED;
                c->cur = c->old = SIM_NONE;
            }
        }
        jobs_fail_image(s->j, im);
    }
    s_check_counts(s->j, s->done, s->leased, s->images_done);
    return test_failures_in_this_test == before;
}

/* Every tile's state, epoch and holders as the model says. */
static int s_sim_check_tiles(const struct sim *s)
{
    uint32_t bad = 0;
    for (uint32_t k = 0; k < s->ntiles; k++) {
        const struct jobs_tile *t = jobs_tile(s->j, k);
        const struct sim_tile *m = &s->t[k];
        uint32_t was = bad;
        bad += t->state != m->state || t->epoch != m->epoch;
        if (m->state == JOBS_LEASED)
            bad += t->worker != m->cur;
        if (m->old != SIM_NONE)
            bad += t->old_worker != m->old || t->old_epoch != m->old_epoch;
        if (bad != was && bad <= 3)
            fprintf(stderr,
                    "  tile %u: state %d epoch %u holder %u old %u/%u; the model: state %d "
                    "epoch %u holder %u old %u/%u\n",
                    k, t->state, t->epoch, t->worker, t->old_worker, t->old_epoch, m->state,
                    m->epoch, m->cur, m->old, m->old_epoch);
    }
    for (uint32_t im = 0; im < s->nimages; im++)
        bad += jobs_image(s->j, im)->failed != s->img_failed[im];
    CHECK_INT(bad, 0);
    return bad == 0;
}

TEST_NO_LEAK(jobs_random_simulation_agrees_with_a_model_and_every_tile_is_done_once)
{
    uint32_t dims[SIM_IMAGES][3];
    uint32_t max_tiles = 0;
    struct rng g = rng_seed(2024);
    for (int i = 0; i < SIM_IMAGES; i++) {
        dims[i][0] = 1 + rng_below(&g, 400);
        dims[i][1] = 1 + rng_below(&g, 250);
        dims[i][2] = 8 + rng_below(&g, 17);
        max_tiles += ((dims[i][0] + dims[i][2] - 1) / dims[i][2]) *
                     ((dims[i][1] + dims[i][2] - 1) / dims[i][2]);
    }
    struct sim s;
    memset(&s, 0, sizeof s);
    s.g = g;
    s.j = jobs_new();
    s.t = xcalloc(max_tiles, sizeof *s.t);
    s.img_left = xcalloc(SIM_IMAGES, sizeof *s.img_left);
    s.img_failed = xcalloc(SIM_IMAGES, 1);
    s.l = xcalloc(SIM_LEASES, sizeof *s.l);
    while (s.nimages < SIM_IMAGES / 2) /* half up front, the rest while the farm runs */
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
    CHECK(s.spans > 1000);       /* spans were leased, */
    CHECK(s.overdue > 500);      /* leases went overdue, */
    CHECK(s.accepted_old > 100); /* and earlier leases won the race */
    /* drain: the model's workers go, and one that failed nothing renders the rest */
    for (uint32_t w = 0; w < SIM_WORKERS; w++)
        jobs_release_worker(s.j, w);
    CHECK_INT(jobs_leased(s.j), 0);
    uint64_t lease;
    int64_t t;
    while ((t = jobs_lease_span(s.j, SIM_WORKERS, JOBS_MAX_SPAN, FAR, &lease)) >= 0) {
        struct jobs_verdict v;
        jobs_result(s.j, lease, SIM_WORKERS, &v);
        CHECK(v.accepted != 0);
        for (uint32_t k = 0; k < v.n; k++)
            if (v.accepted >> k & 1)
                s.t[t + k].completions++;
    }
    uint32_t failed = 0, bad = 0;
    uint64_t done = 0;
    for (uint32_t im = 0; im < s.nimages; im++) {
        const struct jobs_image *ji = jobs_image(s.j, im);
        failed += ji->failed != 0;
        for (uint32_t k = ji->first_tile; k < ji->first_tile + ji->ntiles; k++) {
            done += s.t[k].completions;
            /* a failed image's tiles: done at most once; all others exactly once */
            bad += ji->failed ? s.t[k].completions > 1 : s.t[k].completions != 1;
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
    free(s.t);
    free(s.img_left);
    free(s.img_failed);
    free(s.l);
    jobs_destroy(&s.j);
}

TEST_MAIN(RUN(jobs_grid_covers_each_image_exactly_once_and_maps_back);
          RUN(jobs_tiles_are_handed_out_in_image_order);
          RUN(jobs_a_result_is_accepted_exactly_once);
          RUN(jobs_a_released_lease_is_stale_and_the_new_one_accepted);
          RUN(jobs_every_reissue_gets_a_new_lease); RUN(jobs_forged_leases_are_refused);
          RUN(jobs_released_tiles_go_first_lowest_index_first);
          RUN(jobs_many_released_tiles_come_back_sorted);
          RUN(jobs_release_worker_returns_exactly_its_leases);
          RUN(jobs_fail_image_stops_its_tiles_and_counts_it_done);
          RUN(jobs_finished_only_when_every_image_is_settled);
          RUN(jobs_span_leases_adjacent_tiles_of_a_row_as_one);
          RUN(jobs_an_overdue_lease_is_issued_again_and_the_first_result_wins);
          RUN(jobs_a_tile_is_not_given_back_to_a_worker_that_failed_it);
          RUN(jobs_passing_over_many_failed_tiles_keeps_them_queued);
          RUN(jobs_tile_of_lease_names_any_issued_epoch);
          RUN(jobs_mark_done_restores_tiles_without_leases);
          RUN(jobs_a_long_animation_costs_the_tiles_of_the_frames_in_work);
          RUN(jobs_random_simulation_agrees_with_a_model_and_every_tile_is_done_once))
