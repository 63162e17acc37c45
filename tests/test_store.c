/* tests/test_store.c: a service's blobs on disk (coordinator/store.c): uploads in
 * order, chunk by chunk, a chunk out of order not taken (the answer says where to go
 * on), a blob whose bytes do not match its hash dropped with nothing left, the disk
 * bound refusing before a byte is written, a stored blob read back whole, the bytes
 * counted again at the next open, and partial uploads of a stopped service removed
 * at the next open. Each test works in a fresh mkdtemp directory. */
#include <dirent.h>
#include <sys/stat.h>

#include "coordinator/store.h"
#include "tests/test.h"

/* Files under dir/incoming (partial uploads). */
static int s_partials(const char *dir)
{
    char p[512];
    snprintf(p, sizeof p, "%s/incoming", dir);
    DIR *d = opendir(p);
    if (!d)
        return -1;
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)))
        n += e->d_name[0] != '.';
    closedir(d);
    return n;
}

static uint8_t *s_bytes(size_t n, unsigned seed)
{
    uint8_t *b = malloc(n);
    for (size_t i = 0; i < n; i++)
        b[i] = (uint8_t)(seed * 131u + i * 7u + (i >> 9));
    return b;
}

TEST_NO_LEAK(store_takes_an_upload_in_order_and_reads_it_back)
{
    char *dir = test_tmpdir("store");
    struct diag d;
    diag_clear(&d);
    struct store *s = store_open(dir, &d);
    CHECK(s != NULL);
    size_t n = 3 * 1000 + 17;
    uint8_t *b = s_bytes(n, 1), h[PROTO_HASH_SIZE];
    msg_hash(b, n, h);
    CHECK(!store_has(s, h, NULL));
    CHECK_INT(store_put(s, h, (uint32_t)n, 0, b, 1000, 0, &d), 1000);
    CHECK_INT(s_partials(dir), 1);
    /* a chunk that is not the next one is not taken: the answer is where to go on */
    CHECK_INT(store_put(s, h, (uint32_t)n, 2000, b + 2000, 1000, 0, &d), 1000);
    CHECK_INT(store_put(s, h, (uint32_t)n, 0, b, 1000, 0, &d), 1000);
    CHECK(!store_has(s, h, NULL));
    CHECK_INT(store_put(s, h, (uint32_t)n, 1000, b + 1000, 1000, 0, &d), 2000);
    CHECK_INT(store_put(s, h, (uint32_t)n, 2000, b + 2000, 1017, 0, &d), (int64_t)n);
    CHECK_INT(d.code, 0);
    uint64_t size = 0;
    CHECK(store_has(s, h, &size));
    CHECK_INT(size, n);
    CHECK_INT(s_partials(dir), 0);
    CHECK_INT(store_bytes(s), n);
    /* a stored blob is stored: another upload of it is answered at once */
    CHECK_INT(store_put(s, h, (uint32_t)n, 0, b, 10, 0, &d), (int64_t)n);
    size_t len = 0;
    uint8_t *back = store_read(s, h, 1 << 20, &len, &d);
    CHECK(back && len == n && !memcmp(back, b, n));
    free(back);
    store_close(&s);
    /* the next open counts what is stored */
    s = store_open(dir, &d);
    CHECK_INT(store_bytes(s), n);
    store_close(&s);
    free(b);
    test_rmtree(&dir);
}

TEST_NO_LEAK(store_drops_a_blob_that_does_not_match_its_hash)
{
    char *dir = test_tmpdir("store");
    struct diag d;
    diag_clear(&d);
    struct store *s = store_open(dir, &d);
    uint8_t *b = s_bytes(500, 2), h[PROTO_HASH_SIZE];
    msg_hash(b, 500, h);
    b[499] ^= 1;
    CHECK_INT(store_put(s, h, 500, 0, b, 500, 0, &d), DIAG_EINPUT);
    CHECK_CONTAINS(d.msg, "does not match");
    CHECK(!store_has(s, h, NULL));
    CHECK_INT(s_partials(dir), 0);
    CHECK_INT(store_bytes(s), 0);
    /* sent again, right, it is stored */
    b[499] ^= 1;
    diag_clear(&d);
    CHECK_INT(store_put(s, h, 500, 0, b, 500, 0, &d), 500);
    CHECK(store_has(s, h, NULL));
    store_close(&s);
    free(b);
    test_rmtree(&dir);
}

TEST_NO_LEAK(store_refuses_past_its_bound_before_writing)
{
    char *dir = test_tmpdir("store");
    struct diag d;
    diag_clear(&d);
    struct store *s = store_open(dir, &d);
    uint8_t *b = s_bytes(4000, 3), h[PROTO_HASH_SIZE];
    msg_hash(b, 4000, h);
    CHECK_INT(store_put(s, h, 4000, 0, b, 4000, 3999, &d), DIAG_ELIMIT);
    CHECK_CONTAINS(d.msg, "max-disk");
    CHECK_INT(s_partials(dir), 0);
    diag_clear(&d);
    CHECK_INT(store_put(s, h, 4000, 0, b, 4000, 4000, &d), 4000);
    store_close(&s);
    free(b);
    test_rmtree(&dir);
}

TEST_NO_LEAK(store_removes_partial_uploads_at_open)
{
    char *dir = test_tmpdir("store");
    struct diag d;
    diag_clear(&d);
    struct store *s = store_open(dir, &d);
    uint8_t *b = s_bytes(3000, 4), h[PROTO_HASH_SIZE];
    msg_hash(b, 3000, h);
    CHECK_INT(store_put(s, h, 3000, 0, b, 1000, 0, &d), 1000);
    CHECK_INT(s_partials(dir), 1);
    /* a service killed here leaves the partial file; the next one removes it */
    char p[512], q[512];
    snprintf(p, sizeof p, "%s/incoming/x", dir);
    snprintf(q, sizeof q, "%s/incoming", dir);
    DIR *dd = opendir(q);
    struct dirent *e;
    while ((e = readdir(dd)))
        if (e->d_name[0] != '.') {
            char from[1024];
            snprintf(from, sizeof from, "%s/%s", q, e->d_name);
            CHECK(link(from, p) == 0);
            break;
        }
    closedir(dd);
    store_close(&s);
    CHECK_INT(s_partials(dir), 1); /* the copy a killed service would have left */
    s = store_open(dir, &d);
    CHECK_INT(s_partials(dir), 0);
    CHECK(!store_has(s, h, NULL));
    /* the client goes on from where the service says: 0 */
    CHECK_INT(store_put(s, h, 3000, 1000, b + 1000, 1000, 0, &d), 0);
    store_close(&s);
    free(b);
    test_rmtree(&dir);
}

TEST_NO_LEAK(store_keeps_many_uploads_apart_and_ends_the_oldest_past_its_bound)
{
    char *dir = test_tmpdir("store");
    struct diag d;
    diag_clear(&d);
    struct store *s = store_open(dir, &d);
    uint8_t *b[STORE_MAX_UPLOADS + 1], h[STORE_MAX_UPLOADS + 1][PROTO_HASH_SIZE];
    for (int i = 0; i <= STORE_MAX_UPLOADS; i++) {
        b[i] = s_bytes(200, (unsigned)i + 10);
        msg_hash(b[i], 200, h[i]);
        CHECK_INT(store_put(s, h[i], 200, 0, b[i], 100, 0, &d), 100);
    }
    CHECK_INT(s_partials(dir), STORE_MAX_UPLOADS);
    /* the oldest was ended to make room: it starts again from 0 */
    CHECK_INT(store_put(s, h[0], 200, 100, b[0] + 100, 100, 0, &d), 0);
    /* a newer one goes on */
    CHECK_INT(store_put(s, h[STORE_MAX_UPLOADS], 200, 100, b[STORE_MAX_UPLOADS] + 100, 100, 0, &d),
              200);
    CHECK(store_has(s, h[STORE_MAX_UPLOADS], NULL));
    store_close(&s);
    CHECK_INT(s_partials(dir), 0);
    for (int i = 0; i <= STORE_MAX_UPLOADS; i++)
        free(b[i]);
    test_rmtree(&dir);
}

TEST_MAIN(RUN(store_takes_an_upload_in_order_and_reads_it_back);
          RUN(store_drops_a_blob_that_does_not_match_its_hash);
          RUN(store_refuses_past_its_bound_before_writing);
          RUN(store_removes_partial_uploads_at_open);
          RUN(store_keeps_many_uploads_apart_and_ends_the_oldest_past_its_bound))
