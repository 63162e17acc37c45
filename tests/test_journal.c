/* tests/test_journal.c: the coordinator's crash journal. Records come back from a replay
 * exactly as appended, in order; a journal cut at any byte (a write torn by a crash) gives
 * back every record before the cut and none after; a flipped byte ends the replay at its
 * record; another job's journal (other fingerprint), one of an older format and files that
 * are not journals replay nothing; a journal appears under its name only when committed
 * (synced or not); a rewrite replaces the old journal only on commit; and closing removes
 * only the file the journal wrote, never one put under its name by someone else. */
#include "coordinator/journal.h"

#include <fcntl.h>
#include <stdint.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "base/fileio.h"
#include "base/xmalloc.h"
#include "tests/test.h"

#define MAXREC 64

struct got {
    int n;
    struct journal_entry e[MAXREC];
    uint8_t *rgb[MAXREC];
};

static int s_collect(void *ctx, const struct journal_entry *e)
{
    struct got *g = ctx;
    if (g->n == MAXREC)
        return 1;
    g->e[g->n] = *e;
    g->rgb[g->n] = NULL;
    if (e->type == JOURNAL_TILE) {
        size_t n = (size_t)e->w * e->h * 3;
        g->rgb[g->n] = xmalloc(n);
        memcpy(g->rgb[g->n], e->rgb, n);
    }
    g->n++;
    return 0;
}

static void s_got_free(struct got *g)
{
    for (int i = 0; i < g->n; i++)
        free(g->rgb[i]);
    g->n = 0;
}

static void s_dir(char *out, size_t n)
{
    snprintf(out, n, "/tmp/tessera-test-journal.XXXXXX");
    REQUIRE(mkdtemp(out) != NULL);
}

static void s_fp(uint8_t fp[JOURNAL_FINGERPRINT_SIZE], uint8_t seed)
{
    for (int i = 0; i < JOURNAL_FINGERPRINT_SIZE; i++)
        fp[i] = (uint8_t)(seed + 7 * i);
}

/* The records the tests write: tiles of two images, then an image record. */
static struct journal_entry s_rec[5];
static uint8_t s_px[5][16 * 9 * 3];

static void s_make_records(void)
{
    static const uint32_t r[5][6] = {
        {0, 0, 0, 0, 16, 9}, {0, 0, 16, 0, 4, 9}, {2, 1, 0, 0, 1, 1},
        {0, 0, 0, 9, 16, 2}, {0, 0, 0, 0, 0, 0},
    };
    for (int i = 0; i < 5; i++) {
        memset(&s_rec[i], 0, sizeof s_rec[i]);
        s_rec[i].type = i == 4 ? JOURNAL_IMAGE : JOURNAL_TILE;
        s_rec[i].scene = r[i][0], s_rec[i].camera = r[i][1];
        s_rec[i].x = r[i][2], s_rec[i].y = r[i][3], s_rec[i].w = r[i][4], s_rec[i].h = r[i][5];
        for (size_t k = 0; k < sizeof s_px[i]; k++)
            s_px[i][k] = (uint8_t)(31 * i + 3 * k);
        s_rec[i].rgb = i == 4 ? NULL : s_px[i];
    }
}

static void s_write_journal(const char *path, const uint8_t *fp, int nrec)
{
    struct diag d;
    diag_clear(&d);
    struct journal *j = journal_create(path, fp, &d);
    REQUIRE(j != NULL);
    for (int i = 0; i < nrec; i++)
        CHECK_INT(journal_append(j, &s_rec[i], &d), 0);
    CHECK_INT(journal_commit(j, 1, &d), 0);
    journal_close(&j, 0);
}

static int s_same(const struct journal_entry *a, const uint8_t *rgb, const struct journal_entry *b)
{
    if (a->type != b->type || a->scene != b->scene || a->camera != b->camera)
        return 0;
    if (a->type == JOURNAL_IMAGE)
        return 1;
    return a->x == b->x && a->y == b->y && a->w == b->w && a->h == b->h &&
           !memcmp(rgb, b->rgb, (size_t)a->w * a->h * 3);
}

TEST(journal_replay_gives_back_every_record_in_order)
{
    s_make_records();
    char dir[64], path[128];
    s_dir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/%s", dir, JOURNAL_NAME);
    uint8_t fp[JOURNAL_FINGERPRINT_SIZE];
    s_fp(fp, 1);
    s_write_journal(path, fp, 5);
    struct got g = {0};
    struct journal_replay r;
    struct diag d;
    diag_clear(&d);
    CHECK_INT(journal_replay(path, fp, s_collect, &g, &r, &d), 0);
    CHECK_INT(r.found, 1);
    CHECK_INT(r.mismatch, 0);
    CHECK_INT(r.records, 5);
    CHECK_INT(r.dropped, 0);
    REQUIRE(g.n == 5);
    for (int i = 0; i < 5; i++)
        CHECK(s_same(&g.e[i], g.rgb[i], &s_rec[i]));
    /* the file is exactly the header plus the records' sizes */
    struct stat st;
    REQUIRE(stat(path, &st) == 0);
    uint64_t want = 8 + JOURNAL_FINGERPRINT_SIZE;
    for (int i = 0; i < 5; i++)
        want += journal_record_bytes(&s_rec[i]);
    CHECK_INT((uint64_t)st.st_size, want);
    s_got_free(&g);
    unlink(path);
    rmdir(dir);
}

/* What a kill -9 leaves: a process that appended and called journal_sync and then
 * died (without journal_close) leaves every synced record; records appended after the
 * last journal_sync (the coordinator's current loop turn) may be lost, never torn. */
TEST(journal_records_synced_before_a_kill_survive_it)
{
    s_make_records();
    char dir[64], path[128];
    s_dir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/%s", dir, JOURNAL_NAME);
    uint8_t fp[JOURNAL_FINGERPRINT_SIZE];
    s_fp(fp, 1);
    pid_t pid = fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
        struct diag d;
        diag_clear(&d);
        struct journal *j = journal_create(path, fp, &d);
        if (!j || journal_commit(j, 1, &d) != 0)
            _exit(2);
        for (int i = 0; i < 3; i++)
            if (journal_append(j, &s_rec[i], &d) != 0)
                _exit(3);
        if (journal_sync(j, 0.0, 0, &d) != 0) /* not due for fdatasync: writes only */
            _exit(4);
        journal_append(j, &s_rec[3], &d); /* this turn's record: the kill may lose it */
        _exit(0);                         /* no journal_close: as kill -9 */
    }
    int st = 0;
    REQUIRE(waitpid(pid, &st, 0) == pid);
    CHECK(WIFEXITED(st) && WEXITSTATUS(st) == 0);
    struct got g = {0};
    struct journal_replay r;
    struct diag d;
    diag_clear(&d);
    CHECK_INT(journal_replay(path, fp, s_collect, &g, &r, &d), 0);
    CHECK_INT(r.records, 3);
    CHECK_INT(r.dropped, 0);
    for (int i = 0; i < 3 && i < g.n; i++)
        CHECK(s_same(&g.e[i], g.rgb[i], &s_rec[i]));
    s_got_free(&g);
    unlink(path);
    rmdir(dir);
}

TEST(journal_cut_at_any_byte_replays_the_records_before_the_cut)
{
    s_make_records();
    char dir[64], path[128];
    s_dir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/%s", dir, JOURNAL_NAME);
    uint8_t fp[JOURNAL_FINGERPRINT_SIZE];
    s_fp(fp, 2);
    s_write_journal(path, fp, 5);
    char *full;
    size_t n;
    struct diag d;
    diag_clear(&d);
    REQUIRE(fileio_read_all(path, 1 << 20, &full, &n, &d) == 0);
    /* record boundaries */
    uint64_t end[6];
    end[0] = 8 + JOURNAL_FINGERPRINT_SIZE;
    for (int i = 0; i < 5; i++)
        end[i + 1] = end[i] + journal_record_bytes(&s_rec[i]);
    REQUIRE(end[5] == n);
    int bad = 0;
    for (size_t cut = 0; cut < n; cut++) {
        int fd = open(path, O_WRONLY | O_TRUNC);
        REQUIRE(fd >= 0);
        REQUIRE(write(fd, full, cut) == (ssize_t)cut);
        close(fd);
        struct got g = {0};
        struct journal_replay r;
        CHECK_INT(journal_replay(path, fp, s_collect, &g, &r, &d), 0);
        int whole = 0;
        while (whole < 5 && end[whole + 1] <= cut)
            whole++;
        int want_mismatch = cut < end[0];
        if (r.mismatch != want_mismatch ||
            (!want_mismatch && (g.n != whole || r.dropped != cut - end[whole]))) {
            fprintf(stderr, "  cut at %zu: %d records, want %d\n", cut, g.n, whole);
            bad++;
        }
        for (int i = 0; i < g.n; i++)
            bad += !s_same(&g.e[i], g.rgb[i], &s_rec[i]);
        s_got_free(&g);
        if (bad)
            break;
    }
    CHECK_INT(bad, 0);
    free(full);
    unlink(path);
    rmdir(dir);
}

TEST(journal_a_flipped_byte_ends_the_replay_at_its_record)
{
    s_make_records();
    char dir[64], path[128];
    s_dir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/%s", dir, JOURNAL_NAME);
    uint8_t fp[JOURNAL_FINGERPRINT_SIZE];
    s_fp(fp, 3);
    s_write_journal(path, fp, 5);
    char *full;
    size_t n;
    struct diag d;
    diag_clear(&d);
    REQUIRE(fileio_read_all(path, 1 << 20, &full, &n, &d) == 0);
    uint64_t end[6];
    end[0] = 8 + JOURNAL_FINGERPRINT_SIZE;
    for (int i = 0; i < 5; i++)
        end[i + 1] = end[i] + journal_record_bytes(&s_rec[i]);
    int bad = 0;
    for (size_t at = end[0]; at < n; at += 7) {
        int rec = 0;
        while (end[rec + 1] <= at)
            rec++;
        full[at] ^= 0x40;
        int fd = open(path, O_WRONLY | O_TRUNC);
        REQUIRE(write(fd, full, n) == (ssize_t)n);
        close(fd);
        full[at] ^= 0x40;
        struct got g = {0};
        struct journal_replay r;
        CHECK_INT(journal_replay(path, fp, s_collect, &g, &r, &d), 0);
        if (g.n != rec) {
            fprintf(stderr, "  byte %zu flipped (record %d): %d records replayed\n", at, rec, g.n);
            bad++;
        }
        s_got_free(&g);
        if (bad)
            break;
    }
    CHECK_INT(bad, 0);
    free(full);
    unlink(path);
    rmdir(dir);
}

TEST(journal_of_another_job_or_not_a_journal_replays_nothing)
{
    s_make_records();
    char dir[64], path[128];
    s_dir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/%s", dir, JOURNAL_NAME);
    uint8_t fp[JOURNAL_FINGERPRINT_SIZE], other[JOURNAL_FINGERPRINT_SIZE];
    s_fp(fp, 4);
    s_fp(other, 5);
    struct got g = {0};
    struct journal_replay r;
    struct diag d;
    diag_clear(&d);
    /* missing */
    CHECK_INT(journal_replay(path, fp, s_collect, &g, &r, &d), 0);
    CHECK_INT(r.found, 0);
    CHECK_INT(g.n, 0);
    /* another job's */
    s_write_journal(path, other, 5);
    CHECK_INT(journal_replay(path, fp, s_collect, &g, &r, &d), 0);
    CHECK_INT(r.found, 1);
    CHECK_INT(r.mismatch, 1);
    CHECK_INT(g.n, 0);
    /* this job's, in version 1's format (BLAKE2b-128 checksums) */
    {
        uint8_t h[8 + JOURNAL_FINGERPRINT_SIZE] = {'T', 'S', 'R', 'J', 1, 0, 0, 0};
        memcpy(h + 8, fp, JOURNAL_FINGERPRINT_SIZE);
        FILE *v1 = fopen(path, "wb");
        REQUIRE(v1 != NULL);
        fwrite(h, 1, sizeof h, v1);
        fclose(v1);
        CHECK_INT(journal_replay(path, fp, s_collect, &g, &r, &d), 0);
        CHECK_INT(r.mismatch, 1);
        CHECK_INT(g.n, 0);
    }
    /* text, and a file of zeros */
    FILE *f = fopen(path, "w");
    fputs("TSRJ this is not a journal at all, just some text of some length\n", f);
    fclose(f);
    CHECK_INT(journal_replay(path, fp, s_collect, &g, &r, &d), 0);
    CHECK_INT(r.mismatch, 1);
    CHECK_INT(g.n, 0);
    /* a directory under the name is an error, not an empty journal */
    unlink(path);
    REQUIRE(mkdir(path, 0755) == 0);
    CHECK(journal_replay(path, fp, s_collect, &g, &r, &d) != 0);
    rmdir(path);
    rmdir(dir);
}

TEST(journal_appears_only_when_committed_and_a_rewrite_replaces_it_on_commit)
{
    s_make_records();
    char dir[64], path[128];
    s_dir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/%s", dir, JOURNAL_NAME);
    uint8_t fp[JOURNAL_FINGERPRINT_SIZE];
    s_fp(fp, 6);
    s_write_journal(path, fp, 5);
    struct diag d;
    diag_clear(&d);
    /* a rewrite with two records, abandoned: the old journal stays, no temporary is left */
    struct journal *j = journal_create(path, fp, &d);
    REQUIRE(j != NULL);
    CHECK_INT(journal_append(j, &s_rec[0], &d), 0);
    journal_close(&j, 0);
    struct got g = {0};
    struct journal_replay r;
    CHECK_INT(journal_replay(path, fp, s_collect, &g, &r, &d), 0);
    CHECK_INT(g.n, 5);
    s_got_free(&g);
    /* a rewrite committed: only its records; appends after the commit land in it */
    j = journal_create(path, fp, &d);
    CHECK_INT(journal_append(j, &s_rec[2], &d), 0);
    CHECK_INT(journal_commit(j, 1, &d), 0);
    CHECK_INT(journal_append(j, &s_rec[4], &d), 0);
    CHECK_INT(journal_sync(j, 0.0, 1, &d), 0);
    CHECK_INT(journal_bytes(j), 8 + JOURNAL_FINGERPRINT_SIZE + journal_record_bytes(&s_rec[2]) +
                                    journal_record_bytes(&s_rec[4]));
    journal_forget(j, journal_record_bytes(&s_rec[2]));
    CHECK_INT(journal_live_bytes(j), journal_record_bytes(&s_rec[4]));
    CHECK_INT(journal_replay(path, fp, s_collect, &g, &r, &d), 0);
    REQUIRE(g.n == 2);
    CHECK(s_same(&g.e[0], g.rgb[0], &s_rec[2]));
    CHECK(s_same(&g.e[1], g.rgb[1], &s_rec[4]));
    s_got_free(&g);
    /* closing with remove deletes it (the job finished) */
    journal_close(&j, 1);
    CHECK(access(path, F_OK) != 0);
    /* a first journal committed without a sync (the coordinator's, at a job's first
     * tile): under its name at once, with its records; the sync comes later */
    j = journal_create(path, fp, &d);
    CHECK_INT(journal_append(j, &s_rec[1], &d), 0);
    CHECK_INT(journal_commit(j, 0, &d), 0);
    CHECK_INT(journal_append(j, &s_rec[3], &d), 0);
    CHECK_INT(journal_sync(j, 0.0, 0, &d), 0); /* not due: writes only */
    CHECK_INT(journal_replay(path, fp, s_collect, &g, &r, &d), 0);
    REQUIRE(g.n == 2);
    CHECK(s_same(&g.e[0], g.rgb[0], &s_rec[1]));
    CHECK(s_same(&g.e[1], g.rgb[1], &s_rec[3]));
    s_got_free(&g);
    CHECK_INT(journal_sync(j, 0.0, 1, &d), 0);
    journal_close(&j, 1);
    CHECK(access(path, F_OK) != 0);
    /* the folder holds nothing else: no temporaries */
    CHECK_INT(rmdir(dir), 0);
}

/* A file put under the journal's name (or its temporary's) by anyone else is not the
 * journal's to remove: closing leaves it in place. */
TEST(journal_close_removes_only_the_file_it_wrote)
{
    s_make_records();
    char dir[64], path[128], other[160];
    s_dir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/%s", dir, JOURNAL_NAME);
    snprintf(other, sizeof other, "%s/other", dir);
    uint8_t fp[JOURNAL_FINGERPRINT_SIZE];
    s_fp(fp, 9);
    struct diag d;
    diag_clear(&d);
    struct journal *j = journal_create(path, fp, &d);
    REQUIRE(j != NULL);
    CHECK_INT(journal_append(j, &s_rec[0], &d), 0);
    CHECK_INT(journal_commit(j, 1, &d), 0);
    /* an image renamed onto the journal's name */
    FILE *f = fopen(other, "w");
    REQUIRE(f != NULL);
    fputs("an image\n", f);
    fclose(f);
    REQUIRE(rename(other, path) == 0);
    journal_close(&j, 1);
    CHECK(access(path, F_OK) == 0);
    CHECK_INT(unlink(path), 0);
    /* the same for an uncommitted journal's temporary */
    j = journal_create(path, fp, &d);
    REQUIRE(j != NULL);
    char tmp[200];
    snprintf(tmp, sizeof tmp, "%s.tmp.%ld", path, (long)getpid());
    f = fopen(other, "w");
    REQUIRE(f != NULL);
    fclose(f);
    REQUIRE(rename(other, tmp) == 0);
    journal_close(&j, 0);
    CHECK(access(tmp, F_OK) == 0);
    CHECK_INT(unlink(tmp), 0);
    CHECK_INT(rmdir(dir), 0);
}

TEST_MAIN(RUN(journal_replay_gives_back_every_record_in_order);
          RUN(journal_records_synced_before_a_kill_survive_it);
          RUN(journal_cut_at_any_byte_replays_the_records_before_the_cut);
          RUN(journal_a_flipped_byte_ends_the_replay_at_its_record);
          RUN(journal_of_another_job_or_not_a_journal_replays_nothing);
          RUN(journal_appears_only_when_committed_and_a_rewrite_replaces_it_on_commit);
          RUN(journal_close_removes_only_the_file_it_wrote))
