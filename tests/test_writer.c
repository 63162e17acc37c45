/* tests/test_writer.c: the coordinator's image writer thread. Writes come back
 * in the order they were handed over, each file holds exactly its film's bytes
 * (read back with image_png_read), the descriptor is readable exactly while a
 * result waits, a write that fails comes back with its error and leaves no
 * file, and destroying the writer waits for the writes handed over. Files go
 * to a fresh test_tmpdir directory that each test removes. */
#include <poll.h>

#include "coordinator/writer.h"
#include "core/image_png.h"
#include "tests/test.h"

/* A complete w x h film whose pixels depend on seed. */
static struct film *s_film(int w, int h, int seed)
{
    struct film *f = film_new(w, h, FILM_TRUNCATE);
    float *px = malloc((size_t)w * h * 3 * sizeof *px);
    if (!f || !px)
        abort();
    for (int i = 0; i < w * h * 3; i++)
        px[i] = (float)((i * 7 + seed * 31) % 256);
    film_put_tile(f, 0, 0, w, h, px);
    free(px);
    return f;
}

static struct writer *s_writer(void)
{
    struct diag d;
    diag_clear(&d);
    return writer_new(&d);
}

static int s_readable(int fd)
{
    struct pollfd p = {fd, POLLIN, 0};
    return poll(&p, 1, 0) == 1 && (p.revents & POLLIN);
}

static int s_same_as_file(const struct film *f, const char *path)
{
    uint8_t *rgb;
    int w, h;
    struct diag d;
    diag_clear(&d);
    if (image_png_read(path, &rgb, &w, &h, &d) != 0)
        return 0;
    int same = w == f->width && h == f->height && memcmp(rgb, f->rgb, (size_t)3 * w * h) == 0;
    free(rgb);
    return same;
}

TEST(writer_writes_in_order_and_signals_its_fd)
{
    char *dir = test_tmpdir("writer");
    REQUIRE(dir != NULL);
    struct writer *w = s_writer();
    REQUIRE(w != NULL);
    CHECK(!s_readable(writer_fd(w)));
    enum { N = 6 };
    struct film *films[N];
    char paths[N][256];
    for (int i = 0; i < N; i++) {
        films[i] = s_film(97 + i, 61, i);
        snprintf(paths[i], sizeof paths[i], "%s/img%d.png", dir, i);
        writer_submit(w, films[i], paths[i], (uint32_t)(100 + i));
    }
    CHECK_INT(writer_pending(w), N);
    for (int i = 0; i < N; i++) {
        /* the descriptor wakes a poll for every result */
        struct pollfd p = {writer_fd(w), POLLIN, 0};
        CHECK_INT(poll(&p, 1, 10000), 1);
        uint32_t tag = 0;
        int rc = -1;
        struct diag wd;
        CHECK_INT(writer_done(w, 0, &tag, &rc, &wd), 1);
        CHECK_INT(tag, 100 + i);
        CHECK_INT(rc, 0);
        CHECK(s_same_as_file(films[i], paths[i]));
    }
    CHECK_INT(writer_pending(w), 0);
    CHECK(!s_readable(writer_fd(w)));
    uint32_t tag;
    int rc;
    struct diag wd;
    CHECK_INT(writer_done(w, 1, &tag, &rc, &wd), 0); /* nothing pending: no wait */
    writer_destroy(&w);
    CHECK(w == NULL);
    writer_destroy(&w);
    for (int i = 0; i < N; i++)
        film_destroy(&films[i]);
    test_rmtree(&dir);
}

TEST(writer_reports_a_failed_write_and_leaves_no_file)
{
    char *dir = test_tmpdir("writer");
    REQUIRE(dir != NULL);
    struct writer *w = s_writer();
    REQUIRE(w != NULL);
    struct film *f = s_film(16, 16, 1);
    char bad[300], good[300];
    snprintf(bad, sizeof bad, "%s/no/such/dir/x.png", dir);
    snprintf(good, sizeof good, "%s/ok.png", dir);
    writer_submit(w, f, bad, 1);
    writer_submit(w, f, good, 2);
    uint32_t tag;
    int rc;
    struct diag wd;
    REQUIRE(writer_done(w, 1, &tag, &rc, &wd) == 1);
    CHECK_INT(tag, 1);
    CHECK(rc != 0);
    CHECK(wd.code == rc);
    CHECK(access(bad, F_OK) != 0);
    REQUIRE(writer_done(w, 1, &tag, &rc, &wd) == 1);
    CHECK_INT(tag, 2);
    CHECK_INT(rc, 0);
    CHECK(s_same_as_file(f, good));
    writer_destroy(&w);
    film_destroy(&f);
    test_rmtree(&dir);
}

TEST(writer_destroy_finishes_what_was_handed_over)
{
    char *dir = test_tmpdir("writer");
    REQUIRE(dir != NULL);
    struct writer *w = s_writer();
    REQUIRE(w != NULL);
    enum { N = 4 };
    struct film *films[N];
    char paths[N][256];
    for (int i = 0; i < N; i++) {
        films[i] = s_film(400, 300, i);
        snprintf(paths[i], sizeof paths[i], "%s/big%d.png", dir, i);
        writer_submit(w, films[i], paths[i], (uint32_t)i);
    }
    writer_destroy(&w); /* results uncollected: the files are still written */
    for (int i = 0; i < N; i++) {
        CHECK(s_same_as_file(films[i], paths[i]));
        film_destroy(&films[i]);
    }
    test_rmtree(&dir);
}

TEST_MAIN(RUN(writer_writes_in_order_and_signals_its_fd);
          RUN(writer_reports_a_failed_write_and_leaves_no_file);
          RUN(writer_destroy_finishes_what_was_handed_over))
