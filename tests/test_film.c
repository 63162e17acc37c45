/* tests/test_film.c: the radiance-to-8-bit conversion (both rounding modes, at and around
 * every level boundary, special values), tile assembly (any tile size and order gives the
 * same bytes), completion bookkeeping, and PNG output: a byte-identical round trip through
 * image_png_read, and failed writes that leave neither a file under the final name nor a
 * temporary behind. Files go to a fresh mkdtemp directory that each test removes. */
#include <dirent.h>
#include <errno.h>
#include <stdint.h>
#include <sys/resource.h>
#include <sys/stat.h>

#include "core/film.h"
#include "core/image_png.h"
#include "tests/test.h"

/* ------------------------------------------------------------------ helpers */

static uint64_t s_rng_state = 0x1234ABCD5678EF01ull;

static uint64_t s_rand_u64(void)
{
    s_rng_state ^= s_rng_state >> 12;
    s_rng_state ^= s_rng_state << 25;
    s_rng_state ^= s_rng_state >> 27;
    return s_rng_state * 0x2545F4914F6CDD1Dull;
}

static double s_rand01(void) { return (double)(s_rand_u64() >> 11) / 9007199254740992.0; }

/* A w x h radiance image (3 floats a pixel): mostly [-20, 280) with fractions, and a few
 * NaN, infinities, exact levels and halves so that every quantizer branch is hit. */
static float *s_synthetic_image(int w, int h)
{
    float *p = malloc((size_t)w * h * 3 * sizeof *p);
    if (!p)
        abort();
    for (size_t i = 0; i < (size_t)w * h * 3; i++) {
        switch (s_rand_u64() % 16) {
        case 0:
            p[i] = NAN;
            break;
        case 1:
            p[i] = (s_rand_u64() & 1) ? INFINITY : -INFINITY;
            break;
        case 2:
            p[i] = (float)(s_rand_u64() % 256) + 0.5f;
            break;
        case 3:
            p[i] = (float)(s_rand_u64() % 256);
            break;
        default:
            p[i] = (float)(s_rand01() * 300.0 - 20.0);
        }
    }
    return p;
}

/* Number of entries in dir other than . and ..; *dotfiles counts names starting with '.'. */
static int s_count_entries(const char *dir, int *dotfiles)
{
    DIR *d = opendir(dir);
    if (!d)
        return -1;
    int n = 0;
    *dotfiles = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, ".."))
            continue;
        n++;
        if (e->d_name[0] == '.')
            (*dotfiles)++;
    }
    closedir(d);
    return n;
}

static void s_join(char *out, size_t n, const char *dir, const char *name)
{
    if (snprintf(out, n, "%s/%s", dir, name) >= (int)n)
        abort();
}

static int s_write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return -1;
    size_t n = strlen(text);
    int ok = fwrite(text, 1, n, f) == n;
    return fclose(f) == 0 && ok ? 0 : -1;
}

/* 1 when path holds exactly `text`. */
static int s_file_is(const char *path, const char *text)
{
    char buf[256];
    FILE *f = fopen(path, "rb");
    if (!f)
        return 0;
    size_t n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    return n == strlen(text) && memcmp(buf, text, n) == 0;
}

/* Film of w x h filled from img as tiles of tw x th, put in a shuffled order. */
static struct film *s_film_from_tiles(const float *img, int w, int h, int tw, int th, int rounding)
{
    struct film *f = film_new(w, h, rounding);
    int ntx = (w + tw - 1) / tw, nty = (h + th - 1) / th, nt = ntx * nty;
    int *order = malloc((size_t)nt * sizeof *order);
    float *tile = malloc((size_t)tw * th * 3 * sizeof *tile);
    if (!order || !tile)
        abort();
    for (int i = 0; i < nt; i++)
        order[i] = i;
    for (int i = nt - 1; i > 0; i--) { /* Fisher-Yates */
        int j = (int)(s_rand_u64() % (uint64_t)(i + 1));
        int t = order[i];
        order[i] = order[j];
        order[j] = t;
    }
    for (int k = 0; k < nt; k++) {
        int x = (order[k] % ntx) * tw, y = (order[k] / ntx) * th;
        int cw = w - x < tw ? w - x : tw, ch = h - y < th ? h - y : th;
        for (int j = 0; j < ch; j++)
            memcpy(&tile[(size_t)j * cw * 3], &img[((size_t)(y + j) * w + x) * 3],
                   (size_t)cw * 3 * sizeof *tile);
        film_put_tile(f, x, y, cw, ch, tile);
    }
    free(order);
    free(tile);
    return f;
}

/* ------------------------------------------------------------------ quantize */

TEST(film_quantize_truncate_floors_and_clamps)
{
    CHECK_INT(film_quantize(254.999f, FILM_TRUNCATE), 254);
    CHECK_INT(film_quantize(255.0f, FILM_TRUNCATE), 255);
    CHECK_INT(film_quantize(255.5f, FILM_TRUNCATE), 255);
    CHECK_INT(film_quantize(1e9f, FILM_TRUNCATE), 255);
    CHECK_INT(film_quantize(INFINITY, FILM_TRUNCATE), 255);
    CHECK_INT(film_quantize(-3.0f, FILM_TRUNCATE), 0);
    CHECK_INT(film_quantize(-INFINITY, FILM_TRUNCATE), 0);
    CHECK_INT(film_quantize(NAN, FILM_TRUNCATE), 0);
    CHECK_INT(film_quantize(-NAN, FILM_TRUNCATE), 0);
    CHECK_INT(film_quantize(0.0f, FILM_TRUNCATE), 0);
    CHECK_INT(film_quantize(0.999f, FILM_TRUNCATE), 0);
    CHECK_INT(film_quantize(1.0f, FILM_TRUNCATE), 1);
    CHECK_INT(film_quantize(127.5f, FILM_TRUNCATE), 127);
}

TEST(film_quantize_nearest_rounds_halves_up_and_clamps)
{
    CHECK_INT(film_quantize(127.5f, FILM_NEAREST), 128);
    CHECK_INT(film_quantize(127.49f, FILM_NEAREST), 127);
    CHECK_INT(film_quantize(254.5f, FILM_NEAREST), 255);
    CHECK_INT(film_quantize(254.49f, FILM_NEAREST), 254);
    CHECK_INT(film_quantize(0.5f, FILM_NEAREST), 1);
    CHECK_INT(film_quantize(0.4f, FILM_NEAREST), 0);
    CHECK_INT(film_quantize(300.0f, FILM_NEAREST), 255);
    CHECK_INT(film_quantize(INFINITY, FILM_NEAREST), 255);
    CHECK_INT(film_quantize(-0.2f, FILM_NEAREST), 0);
    CHECK_INT(film_quantize(NAN, FILM_NEAREST), 0);
}

TEST(film_quantize_truncate_around_every_level)
{
    for (int k = 1; k <= 255; k++) {
        float at = (float)k, below = nextafterf(at, 0.0f);
        if (film_quantize(at, FILM_TRUNCATE) != k || film_quantize(below, FILM_TRUNCATE) != k - 1) {
            fprintf(stderr, "  level %d: %.9g -> %d, %.9g -> %d\n", k, at,
                    film_quantize(at, FILM_TRUNCATE), below, film_quantize(below, FILM_TRUNCATE));
            test_failures_in_this_test++;
        }
    }
}

/* round(v) with halves up: k + 0.5 -> k + 1, and the float just below k + 0.5 -> k.
 * (v + 0.5f in float rounds 0.5 - 2^-25 up to exactly 1.0, which is not round(v).) */
TEST(film_quantize_nearest_around_every_half)
{
    for (int k = 0; k <= 254; k++) {
        float half = (float)k + 0.5f, below = nextafterf(half, 0.0f);
        int got_half = film_quantize(half, FILM_NEAREST);
        int got_below = film_quantize(below, FILM_NEAREST);
        if (got_half != k + 1 || got_below != k) {
            fprintf(stderr, "  %.9g -> %d (want %d), %.9g -> %d (want %d)\n", half, got_half, k + 1,
                    below, got_below, k);
            test_failures_in_this_test++;
        }
    }
}

/* ------------------------------------------------------------------ tiles */

/* film_put_tile has its own (branch-free) conversion loop: it must give exactly
 * film_quantize's byte for every level boundary, every half, and the special values. */
TEST(film_put_tile_converts_like_film_quantize)
{
    enum { N = 3 * 1040 };
    static float v[N];
    int n = 0;
    const float special[] = {0.0f,   -0.0f,       -1.0f,  -INFINITY, INFINITY,
                             NAN,    -NAN,        1e30f,  255.0f,    nextafterf(255.0f, 0.0f),
                             254.5f, 0.49999997f, 1e-30f, 256.0f};
    for (size_t i = 0; i < sizeof special / sizeof special[0]; i++)
        v[n++] = special[i];
    for (int k = 0; k <= 255; k++) {
        float at = (float)k, half = (float)k + 0.5f;
        v[n++] = at;
        v[n++] = nextafterf(at, 0.0f);
        v[n++] = half;
        v[n++] = nextafterf(half, 0.0f);
    }
    while (n < N)
        v[n++] = (float)(s_rand01() * 300.0 - 20.0);
    for (int mode = 0; mode < 2; mode++) {
        int rounding = mode ? FILM_NEAREST : FILM_TRUNCATE;
        struct film *f = film_new(N / 3, 1, rounding);
        film_put_tile(f, 0, 0, N / 3, 1, v);
        int bad = 0;
        for (int i = 0; i < N; i++)
            if (f->rgb[i] != film_quantize(v[i], rounding) && bad++ < 5)
                fprintf(stderr, "  mode %d: %.9g -> %d, film_quantize %d\n", mode, v[i], f->rgb[i],
                        film_quantize(v[i], rounding));
        CHECK_INT(bad, 0);
        film_destroy(&f);
    }
}

TEST(film_put_tile_stores_each_value_at_its_pixel)
{
    const int W = 9, H = 6;
    float tile[2 * 3 * 3];
    for (int i = 0; i < 18; i++)
        tile[i] = (float)(10 * i) + 0.75f; /* 0.75, 10.75, ... 170.75 */
    struct film *f = film_new(W, H, FILM_TRUNCATE);
    film_put_tile(f, 4, 2, 3, 2, tile);
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++)
            for (int c = 0; c < 3; c++) {
                int in = x >= 4 && x < 7 && y >= 2 && y < 4;
                int want = in ? 10 * (((y - 2) * 3 + (x - 4)) * 3 + c) : 0;
                CHECK_INT(f->rgb[(y * W + x) * 3 + c], want);
            }
    film_destroy(&f);
    CHECK(f == NULL);
    film_destroy(&f); /* safe twice */
}

TEST(film_tiles_of_any_size_and_order_give_same_bytes)
{
    const int W = 37, H = 23; /* not multiples of the tile sizes: edge tiles are partial */
    float *img = s_synthetic_image(W, H);
    static const int sizes[][2] = {{7, 5}, {1, 1}, {16, 16}, {37, 1}, {3, 23}, {64, 64}};
    for (int rounding = FILM_TRUNCATE; rounding <= FILM_NEAREST; rounding++) {
        struct film *whole = film_new(W, H, rounding);
        film_put_tile(whole, 0, 0, W, H, img);
        /* the whole-image put against the quantizer, value by value */
        int mism = 0;
        for (int i = 0; i < W * H * 3; i++)
            mism += whole->rgb[i] != film_quantize(img[i], rounding);
        CHECK_INT(mism, 0);
        for (size_t s = 0; s < sizeof sizes / sizeof sizes[0]; s++) {
            struct film *tiled = s_film_from_tiles(img, W, H, sizes[s][0], sizes[s][1], rounding);
            if (memcmp(whole->rgb, tiled->rgb, (size_t)W * H * 3) != 0) {
                fprintf(stderr, "  rounding %d, tiles %dx%d: bytes differ\n", rounding, sizes[s][0],
                        sizes[s][1]);
                test_failures_in_this_test++;
            }
            CHECK(film_complete(tiled));
            film_destroy(&tiled);
        }
        film_destroy(&whole);
    }
    /* the two modes really differ on this image, so the loop above tested both */
    struct film *a = s_film_from_tiles(img, W, H, 7, 5, FILM_TRUNCATE);
    struct film *b = s_film_from_tiles(img, W, H, 7, 5, FILM_NEAREST);
    CHECK(memcmp(a->rgb, b->rgb, (size_t)W * H * 3) != 0);
    film_destroy(&a);
    film_destroy(&b);
    free(img);
}

TEST(film_complete_only_after_every_pixel)
{
    /* 10x7 in three tiles: 5x7 on the left, 5x6 top right, 4x1 bottom right; then the
     * last pixel alone. Incomplete until that one pixel arrives. */
    const int W = 10, H = 7;
    static const int tiles[4][4] = {{0, 0, 5, 7}, {5, 0, 5, 6}, {5, 6, 4, 1}, {9, 6, 1, 1}};
    float *img = s_synthetic_image(W, H);
    float tile[5 * 7 * 3];
    struct film *f = film_new(W, H, FILM_TRUNCATE);
    for (int k = 0; k < 4; k++) {
        CHECK(!film_complete(f));
        int x = tiles[k][0], y = tiles[k][1], w = tiles[k][2], h = tiles[k][3];
        for (int j = 0; j < h; j++)
            memcpy(&tile[j * w * 3], &img[((y + j) * W + x) * 3], (size_t)w * 3 * sizeof(float));
        film_put_tile(f, x, y, w, h, tile);
    }
    CHECK(film_complete(f));
    film_destroy(&f);
    free(img);
}

/* "1 when every pixel has been stored once": a tile that arrives twice (a re-leased tile
 * from a slow worker) must not stand in for one that never arrived. */
TEST(film_complete_not_fooled_by_a_tile_stored_twice)
{
    float tile[4 * 2 * 3];
    for (int i = 0; i < 24; i++)
        tile[i] = 100.0f;
    struct film *f = film_new(4, 4, FILM_TRUNCATE);
    film_put_tile(f, 0, 0, 4, 2, tile); /* top half */
    film_put_tile(f, 0, 0, 4, 2, tile); /* top half again; bottom half never stored */
    CHECK(!film_complete(f));
    film_put_tile(f, 0, 2, 4, 2, tile);
    CHECK(film_complete(f));
    film_destroy(&f);
}

/* Pixel counting over bit ranges that start and end inside bitmap bytes (odd widths and
 * offsets), and a cleared film: incomplete again, then complete once every pixel is back,
 * with the bytes of the second image. */
TEST(film_clear_forgets_every_pixel_and_counts_again)
{
    const int W = 37, H = 11;
    float *img = s_synthetic_image(W, H);
    struct film *f = film_new(W, H, FILM_TRUNCATE);
    for (int pass = 0; pass < 2; pass++) {
        uint64_t want = 0;
        for (int y = 0; y < H; y += 3)
            for (int x = 0; x < W; x += 5) {
                int w = W - x < 5 ? W - x : 5, h = H - y < 3 ? H - y : 3;
                CHECK(!film_complete(f));
                float tile[5 * 3 * 3];
                for (int j = 0; j < h; j++)
                    memcpy(&tile[3 * j * w], &img[3 * ((y + j) * W + x)],
                           (size_t)3 * w * sizeof *tile);
                film_put_tile(f, x, y, w, h, tile);
                film_put_tile(f, x, y, w, h, tile); /* twice: counted once */
                want += (uint64_t)w * h;
                CHECK_INT(f->pixels_done, want);
            }
        CHECK(film_complete(f));
        for (int i = 0; i < W * H * 3; i++)
            CHECK_INT(f->rgb[i], film_quantize(img[i], FILM_TRUNCATE));
        film_clear(f);
        CHECK(!film_complete(f));
        CHECK_INT(f->pixels_done, 0);
        for (int i = 0; i < W * H * 3; i++)
            img[i] = (float)((i * 13) % 300) - 20.0f; /* the second image */
    }
    film_destroy(&f);
    free(img);
}

/* The journal's path: 8-bit pixels out of one film and into another give the same bytes and
 * the same completeness as the float tiles did. */
TEST(film_rgb8_tiles_round_trip)
{
    const int W = 37, H = 23;
    float *img = s_synthetic_image(W, H);
    struct film *a = s_film_from_tiles(img, W, H, 8, 8, FILM_TRUNCATE);
    struct film *b = film_new(W, H, FILM_TRUNCATE);
    uint8_t tile[8 * 8 * 3];
    for (int y = 0; y < H; y += 8)
        for (int x = 0; x < W; x += 8) {
            int w = W - x < 8 ? W - x : 8, h = H - y < 8 ? H - y : 8;
            CHECK(!film_complete(b));
            film_get_tile_rgb8(a, x, y, w, h, tile);
            for (int j = 0; j < h; j++)
                CHECK(memcmp(&tile[3 * j * w], &a->rgb[3 * ((y + j) * W + x)], (size_t)3 * w) == 0);
            film_put_tile_rgb8(b, x, y, w, h, tile);
        }
    CHECK(film_complete(b));
    CHECK(memcmp(a->rgb, b->rgb, (size_t)W * H * 3) == 0);
    film_destroy(&a);
    film_destroy(&b);
    free(img);
}

/* ------------------------------------------------------------------ PNG output */

TEST(film_png_round_trip_is_byte_identical)
{
    const int W = 37, H = 23;
    char *dir = test_tmpdir("film");
    REQUIRE(dir);
    char path[4096];
    s_join(path, sizeof path, dir, "out.png");
    float *img = s_synthetic_image(W, H);
    struct film *f = s_film_from_tiles(img, W, H, 7, 5, FILM_TRUNCATE);
    struct diag d;
    diag_clear(&d);
    CHECK_INT(film_write_png(f, path, &d), 0);
    CHECK_INT(d.code, DIAG_OK);
    uint8_t *back = NULL;
    int w = 0, h = 0;
    CHECK_INT(image_png_read(path, &back, &w, &h, &d), 0);
    CHECK_INT(w, W);
    CHECK_INT(h, H);
    CHECK(back && w == W && h == H && memcmp(back, f->rgb, (size_t)W * H * 3) == 0);
    free(back);
    film_destroy(&f);
    free(img);
    test_rmtree(&dir);
}

TEST(film_successful_write_leaves_no_temporary)
{
    char *dir = test_tmpdir("film");
    REQUIRE(dir);
    char path[4096];
    s_join(path, sizeof path, dir, "out.png");
    float *img = s_synthetic_image(8, 8);
    struct film *f = s_film_from_tiles(img, 8, 8, 3, 3, FILM_NEAREST);
    struct diag d;
    for (int pass = 0; pass < 2; pass++) { /* the second write replaces the first */
        diag_clear(&d);
        CHECK_INT(film_write_png(f, path, &d), 0);
        int dots = -1;
        CHECK_INT(s_count_entries(dir, &dots), 1);
        CHECK_INT(dots, 0);
        struct stat st;
        CHECK(stat(path, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0);
    }
    film_destroy(&f);
    free(img);
    test_rmtree(&dir);
}

TEST(film_write_into_missing_directory_fails_and_leaves_nothing)
{
    char *dir = test_tmpdir("film");
    REQUIRE(dir);
    char path[4096];
    s_join(path, sizeof path, dir, "no/such/dir/out.png");
    struct film *f = film_new(4, 4, FILM_TRUNCATE);
    struct diag d;
    diag_clear(&d);
    int rc = film_write_png(f, path, &d);
    CHECK(rc != 0);
    CHECK_INT(rc, d.code);
    CHECK(d.code != DIAG_OK);
    char msg[2048];
    diag_format(&d, msg, sizeof msg);
    CHECK_CONTAINS(msg, "no/such/dir/out.png");
    struct stat st;
    CHECK(stat(path, &st) != 0 && errno == ENOENT);
    int dots = -1;
    CHECK_INT(s_count_entries(dir, &dots), 0); /* nor were directories created */
    film_destroy(&f);
    test_rmtree(&dir);
}

TEST(film_failed_write_keeps_old_file_and_leaves_no_temporary)
{
    /* A file-size limit makes the PNG write itself fail half way (EFBIG), after the
     * temporary exists. The old file under the final name must survive intact. */
    char *dir = test_tmpdir("film");
    REQUIRE(dir);
    char path[4096];
    s_join(path, sizeof path, dir, "out.png");
    CHECK_INT(s_write_text(path, "old contents"), 0);
    float *img = s_synthetic_image(64, 64); /* noise: the PNG is far above the limit */
    struct film *f = s_film_from_tiles(img, 64, 64, 64, 64, FILM_TRUNCATE);
    signal(SIGXFSZ, SIG_IGN);
    struct rlimit rl;
    CHECK(getrlimit(RLIMIT_FSIZE, &rl) == 0);
    rl.rlim_cur = 1000;
    CHECK(setrlimit(RLIMIT_FSIZE, &rl) == 0);
    struct diag d;
    diag_clear(&d);
    int rc = film_write_png(f, path, &d);
    CHECK(rc != 0);
    CHECK(d.code != DIAG_OK);
    CHECK(s_file_is(path, "old contents"));
    int dots = -1;
    CHECK_INT(s_count_entries(dir, &dots), 1);
    CHECK_INT(dots, 0);
    film_destroy(&f);
    free(img);
    test_rmtree(&dir);
}

TEST(film_write_onto_a_directory_fails_and_leaves_no_temporary)
{
    /* a directory under the final name: the write fails (before writing or at the final
     * rename), the directory stays, and no temporary is left */
    char *dir = test_tmpdir("film");
    REQUIRE(dir);
    char path[4096];
    s_join(path, sizeof path, dir, "out.png");
    CHECK(mkdir(path, 0777) == 0);
    struct film *f = film_new(4, 4, FILM_TRUNCATE);
    struct diag d;
    diag_clear(&d);
    CHECK(film_write_png(f, path, &d) != 0);
    CHECK(d.code != DIAG_OK);
    struct stat st;
    CHECK(stat(path, &st) == 0 && S_ISDIR(st.st_mode));
    int dots = -1;
    CHECK_INT(s_count_entries(dir, &dots), 1);
    CHECK_INT(dots, 0);
    film_destroy(&f);
    test_rmtree(&dir);
}

TEST_MAIN(RUN(film_quantize_truncate_floors_and_clamps);
          RUN(film_quantize_nearest_rounds_halves_up_and_clamps);
          RUN(film_quantize_truncate_around_every_level);
          RUN(film_quantize_nearest_around_every_half);
          RUN(film_put_tile_stores_each_value_at_its_pixel);
          RUN(film_put_tile_converts_like_film_quantize);
          RUN(film_tiles_of_any_size_and_order_give_same_bytes);
          RUN(film_complete_only_after_every_pixel);
          RUN(film_complete_not_fooled_by_a_tile_stored_twice);
          RUN(film_clear_forgets_every_pixel_and_counts_again); RUN(film_rgb8_tiles_round_trip);
          RUN(film_png_round_trip_is_byte_identical);
          RUN(film_successful_write_leaves_no_temporary);
          RUN(film_write_into_missing_directory_fails_and_leaves_nothing);
          RUN(film_failed_write_keeps_old_file_and_leaves_no_temporary);
          RUN(film_write_onto_a_directory_fails_and_leaves_no_temporary))
