/* tests/test_fileio.c: whole-file reads (exact bytes, the NUL terminator, missing files,
 * directories, the size cap, FIFOs and devices refused without a byte read or a wait,
 * /proc files read to their end, a symbolic link loop), the temporary-then-
 * rename protocol (the final name appears only at commit; abort and failures leave
 * nothing), fileio_mkdirs and fileio_dirname. Files go to a fresh mkdtemp directory that
 * each test removes. */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdint.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>

#include "base/fileio.h"
#include "tests/test.h"

/* Seconds a FIFO or device test may take before it counts as a hang. */
#define PIPE_TEST_TIMEOUT_S 20

/* ------------------------------------------------------------------ helpers */

static void s_join(char *out, size_t n, const char *dir, const char *name)
{
    if (snprintf(out, n, "%s/%s", dir, name) >= (int)n)
        abort();
}

/* Entries in dir other than . and ..; *dotfiles counts names starting with '.'. */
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

static int s_write_bytes(const char *path, const void *p, size_t n)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return -1;
    int ok = fwrite(p, 1, n, f) == n;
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

static int s_exists(const char *path)
{
    struct stat st;
    return lstat(path, &st) == 0;
}

static int s_is_dir(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISDIR(st.st_mode);
}

/* The byte at offset i of the FIFO test stream. */
static unsigned char s_pattern(size_t i) { return (unsigned char)(i * 7 + (i >> 8) + 1); }

/* Forks a process that opens the FIFO at path, writes n pattern bytes and exits. */
static pid_t s_fifo_writer(const char *path, size_t n)
{
    pid_t pid = fork();
    if (pid != 0)
        return pid;
    int fd = open(path, O_WRONLY);
    if (fd < 0)
        _exit(2);
    unsigned char buf[4096];
    for (size_t off = 0; off < n;) {
        size_t k = n - off < sizeof buf ? n - off : sizeof buf;
        for (size_t i = 0; i < k; i++)
            buf[i] = s_pattern(off + i);
        ssize_t w = write(fd, buf, k);
        if (w <= 0)
            _exit(3); /* the reader gave up (EPIPE): fine */
        off += (size_t)w;
    }
    close(fd);
    _exit(0);
}

static void s_reap(pid_t pid)
{
    if (pid > 0) {
        kill(pid, SIGKILL);
        waitpid(pid, NULL, 0);
    }
}

/* Reads a FIFO fed with n bytes through fileio_read_all(max); returns its rc. */
static int s_read_fifo(size_t n, size_t max, char **buf, size_t *len, struct diag *d)
{
    char *dir = test_tmpdir("fileio");
    if (!dir)
        return 99;
    char path[4096];
    s_join(path, sizeof path, dir, "fifo");
    int rc = 98;
    if (mkfifo(path, 0600) == 0) {
        pid_t w = s_fifo_writer(path, n);
        rc = fileio_read_all(path, max, buf, len, d);
        s_reap(w);
    }
    test_rmtree(&dir);
    return rc;
}

/* ------------------------------------------------------------------ fileio_read_all */

TEST(fileio_read_all_reads_exact_bytes_and_terminates)
{
    char *dir = test_tmpdir("fileio");
    REQUIRE(dir);
    char path[4096];
    s_join(path, sizeof path, dir, "data.bin");
    const unsigned char bytes[] = {'a', 0, 0xFF, '\n', 0x80, 'z', 0x0D};
    CHECK_INT(s_write_bytes(path, bytes, sizeof bytes), 0);
    struct diag d;
    diag_clear(&d);
    char *buf = NULL;
    size_t len = 0;
    CHECK_INT(fileio_read_all(path, FILEIO_MAX_READ, &buf, &len, &d), 0);
    CHECK_INT(len, sizeof bytes);
    CHECK(buf && memcmp(buf, bytes, sizeof bytes) == 0);
    CHECK(buf && buf[sizeof bytes] == '\0');
    CHECK_INT(d.code, DIAG_OK);
    free(buf);
    /* an empty file: a buffer holding just the terminator */
    s_join(path, sizeof path, dir, "empty");
    CHECK_INT(s_write_bytes(path, "", 0), 0);
    buf = NULL;
    len = 99;
    CHECK_INT(fileio_read_all(path, FILEIO_MAX_READ, &buf, &len, &d), 0);
    CHECK_INT(len, 0);
    CHECK(buf && buf[0] == '\0');
    free(buf);
    test_rmtree(&dir);
}

TEST(fileio_read_all_missing_file_is_enoent_naming_path)
{
    char *dir = test_tmpdir("fileio");
    REQUIRE(dir);
    char path[4096];
    s_join(path, sizeof path, dir, "missing.xml");
    struct diag d;
    diag_clear(&d);
    char *buf = (char *)1;
    size_t len = 5;
    CHECK_INT(fileio_read_all(path, FILEIO_MAX_READ, &buf, &len, &d), DIAG_ENOENT);
    CHECK_INT(d.code, DIAG_ENOENT);
    CHECK_CONTAINS(d.msg, path);
    CHECK_CONTAINS(d.msg, "No such file");
    CHECK(buf == NULL);
    CHECK_INT(len, 0);
    test_rmtree(&dir);
}

TEST(fileio_read_all_directory_is_einput)
{
    char *dir = test_tmpdir("fileio");
    REQUIRE(dir);
    struct diag d;
    diag_clear(&d);
    char *buf = NULL;
    size_t len = 0;
    CHECK_INT(fileio_read_all(dir, FILEIO_MAX_READ, &buf, &len, &d), DIAG_EINPUT);
    CHECK_INT(d.code, DIAG_EINPUT);
    CHECK_CONTAINS(d.msg, dir);
    CHECK(buf == NULL);
    test_rmtree(&dir);
}

TEST(fileio_read_all_regular_file_over_limit_is_elimit)
{
    char *dir = test_tmpdir("fileio");
    REQUIRE(dir);
    char path[4096];
    s_join(path, sizeof path, dir, "ten");
    CHECK_INT(s_write_bytes(path, "0123456789", 10), 0);
    struct diag d;
    diag_clear(&d);
    char *buf = NULL;
    size_t len = 0;
    CHECK_INT(fileio_read_all(path, 9, &buf, &len, &d), DIAG_ELIMIT);
    CHECK_INT(d.code, DIAG_ELIMIT);
    CHECK_CONTAINS(d.msg, path);
    CHECK(buf == NULL);
    /* exactly at the limit is fine */
    diag_clear(&d);
    CHECK_INT(fileio_read_all(path, 10, &buf, &len, &d), 0);
    CHECK_INT(len, 10);
    CHECK(buf && memcmp(buf, "0123456789", 11) == 0);
    free(buf);
    test_rmtree(&dir);
}

TEST(fileio_read_all_refuses_devices_at_once)
{
    alarm(PIPE_TEST_TIMEOUT_S);
    static const char *const paths[] = {"/dev/zero", "/dev/null", "/dev/urandom"};
    for (int i = 0; i < 3; i++) {
        struct diag d;
        diag_clear(&d);
        char *buf = (char *)1;
        size_t len = 7;
        CHECK_INT(fileio_read_all(paths[i], FILEIO_MAX_READ, &buf, &len, &d), DIAG_EINPUT);
        CHECK_CONTAINS(d.msg, paths[i]);
        CHECK_CONTAINS(d.msg, "is a character device, not a regular file");
        CHECK(buf == NULL);
        CHECK_INT(len, 0);
    }
}

TEST(fileio_read_all_refuses_a_fifo_without_waiting_for_a_writer)
{
    /* without a writer, a blocking open would wait forever (the alarm fails the test);
     * with one, the FIFO is still refused and nothing of it is read */
    alarm(PIPE_TEST_TIMEOUT_S);
    char *dir = test_tmpdir("fileio");
    REQUIRE(dir);
    char path[4096];
    s_join(path, sizeof path, dir, "fifo");
    REQUIRE(mkfifo(path, 0600) == 0);
    struct diag d;
    diag_clear(&d);
    char *buf = NULL;
    size_t len = 0;
    CHECK_INT(fileio_read_all(path, FILEIO_MAX_READ, &buf, &len, &d), DIAG_EINPUT);
    CHECK_CONTAINS(d.msg, "is a FIFO, not a regular file");
    CHECK(buf == NULL);
    diag_clear(&d);
    CHECK_INT(s_read_fifo(1000, FILEIO_MAX_READ, &buf, &len, &d), DIAG_EINPUT);
    CHECK(buf == NULL);
    test_rmtree(&dir);
}

TEST(fileio_read_all_reads_a_file_that_reports_size_zero_to_its_end)
{
    /* /proc files report st_size 0 and are made as they are read: read to their end,
     * within the limit like any file */
    struct diag d;
    diag_clear(&d);
    char *buf = NULL;
    size_t len = 0;
    CHECK_INT(fileio_read_all("/proc/self/maps", FILEIO_MAX_READ, &buf, &len, &d), 0);
    CHECK(len > 0);
    CHECK(buf && buf[len] == '\0' && strchr(buf, '\n') != NULL);
    free(buf);
    buf = NULL;
    diag_clear(&d);
    CHECK_INT(fileio_read_all("/proc/self/maps", 16, &buf, &len, &d), DIAG_ELIMIT);
    CHECK_CONTAINS(d.msg, "larger than the limit of 16 bytes");
    CHECK(buf == NULL);
}

TEST(fileio_open_regular_says_why_it_cannot_open)
{
    char *dir = test_tmpdir("fileio");
    REQUIRE(dir);
    char a[4096], b[4096];
    s_join(a, sizeof a, dir, "loop_a");
    s_join(b, sizeof b, dir, "loop_b");
    REQUIRE(symlink(b, a) == 0 && symlink(a, b) == 0);
    struct diag d;
    diag_clear(&d);
    struct stat st;
    CHECK_INT(fileio_open_regular(a, &st, &d), DIAG_EINPUT); /* exit 2, not 1 */
    CHECK_CONTAINS(d.msg, "Too many levels of symbolic links");
    test_rmtree(&dir);
}

/* ------------------------------------------------------------------ temporary files */

TEST(fileio_tmp_final_name_appears_only_at_commit)
{
    char *dir = test_tmpdir("fileio");
    REQUIRE(dir);
    char final[4096], prefix[4200];
    s_join(final, sizeof final, dir, "out.txt");
    snprintf(prefix, sizeof prefix, "%s/.out.txt.tmp.", dir);
    struct fileio_tmp t;
    struct diag d;
    diag_clear(&d);
    int rc = fileio_tmp_open(&t, final, &d);
    CHECK_INT(rc, 0);
    if (rc == 0) {
        CHECK(strncmp(t.tmp_path, prefix, strlen(prefix)) == 0);
        CHECK(s_exists(t.tmp_path));
        CHECK(!s_exists(final));
        CHECK(fputs("hello", t.f) >= 0);
        CHECK(!s_exists(final));
        int dots = -1;
        CHECK_INT(s_count_entries(dir, &dots), 1);
        CHECK_INT(dots, 1);
        char tmp_path[sizeof t.tmp_path];
        memcpy(tmp_path, t.tmp_path, sizeof tmp_path);
        CHECK_INT(fileio_tmp_commit(&t, &d), 0);
        CHECK(s_file_is(final, "hello"));
        CHECK(!s_exists(tmp_path));
        CHECK_INT(s_count_entries(dir, &dots), 1);
        CHECK_INT(dots, 0);
    }
    test_rmtree(&dir);
}

TEST(fileio_tmp_commit_replaces_old_file_only_at_commit)
{
    char *dir = test_tmpdir("fileio");
    REQUIRE(dir);
    char final[4096];
    s_join(final, sizeof final, dir, "out.txt");
    CHECK_INT(s_write_bytes(final, "old", 3), 0);
    struct fileio_tmp t;
    struct diag d;
    diag_clear(&d);
    int rc = fileio_tmp_open(&t, final, &d);
    CHECK_INT(rc, 0);
    if (rc == 0) {
        CHECK(fputs("new", t.f) >= 0);
        CHECK(fflush(t.f) == 0);
        CHECK(s_file_is(final, "old"));
        CHECK_INT(fileio_tmp_commit(&t, &d), 0);
        CHECK(s_file_is(final, "new"));
    }
    test_rmtree(&dir);
}

TEST(fileio_tmp_abort_leaves_nothing)
{
    char *dir = test_tmpdir("fileio");
    REQUIRE(dir);
    char final[4096], kept[4096];
    s_join(final, sizeof final, dir, "out.txt");
    s_join(kept, sizeof kept, dir, "kept.txt");
    CHECK_INT(s_write_bytes(kept, "keep", 4), 0);
    struct fileio_tmp t;
    struct diag d;
    diag_clear(&d);
    /* a new name: nothing at all remains */
    int rc = fileio_tmp_open(&t, final, &d);
    CHECK_INT(rc, 0);
    if (rc == 0) {
        CHECK(fputs("partial", t.f) >= 0);
        fileio_tmp_abort(&t);
        CHECK(!s_exists(final));
        int dots = -1;
        CHECK_INT(s_count_entries(dir, &dots), 1); /* kept.txt */
        CHECK_INT(dots, 0);
    }
    /* an existing name: the old file is untouched */
    rc = fileio_tmp_open(&t, kept, &d);
    CHECK_INT(rc, 0);
    if (rc == 0) {
        CHECK(fputs("partial", t.f) >= 0);
        fileio_tmp_abort(&t);
        CHECK(s_file_is(kept, "keep"));
        int dots = -1;
        CHECK_INT(s_count_entries(dir, &dots), 1);
        CHECK_INT(dots, 0);
    }
    test_rmtree(&dir);
}

/* A temporary whose writer was killed is removed by a resumed run; one whose writer still
 * runs, and every other file, is left alone. */
TEST(fileio_remove_stale_tmp_removes_only_dead_writers_temporaries)
{
    char *dir = test_tmpdir("fileio");
    REQUIRE(dir);
    pid_t dead = fork();
    if (dead == 0)
        _exit(0);
    REQUIRE(dead > 0);
    waitpid(dead, NULL, 0);
    char final[4096], p[4096], name[256];
    s_join(final, sizeof final, dir, "frame.png");
    snprintf(name, sizeof name, ".frame.png.tmp.%ld.0", (long)dead);
    s_join(p, sizeof p, dir, name);
    CHECK_INT(s_write_bytes(p, "x", 1), 0);
    snprintf(name, sizeof name, ".frame.png.tmp.%ld.7", (long)getppid()); /* alive */
    s_join(p, sizeof p, dir, name);
    CHECK_INT(s_write_bytes(p, "x", 1), 0);
    s_join(p, sizeof p, dir, ".frame.png.tmp.notapid");
    CHECK_INT(s_write_bytes(p, "x", 1), 0);
    snprintf(name, sizeof name, ".other.png.tmp.%ld.0", (long)dead); /* another output's */
    s_join(p, sizeof p, dir, name);
    CHECK_INT(s_write_bytes(p, "x", 1), 0);
    CHECK_INT(s_write_bytes(final, "png", 3), 0);
    CHECK_INT(fileio_remove_stale_tmp(final), 1);
    CHECK_INT(fileio_remove_stale_tmp(final), 0);
    int dots = -1;
    CHECK_INT(s_count_entries(dir, &dots), 4);
    CHECK_INT(dots, 3);
    CHECK(s_file_is(final, "png"));
    test_rmtree(&dir);
}

TEST(fileio_tmp_names_are_unique_per_open)
{
    char *dir = test_tmpdir("fileio");
    REQUIRE(dir);
    char final[4096];
    s_join(final, sizeof final, dir, "out.png");
    struct fileio_tmp a, b;
    struct diag d;
    diag_clear(&d);
    int ra = fileio_tmp_open(&a, final, &d);
    int rb = fileio_tmp_open(&b, final, &d);
    CHECK_INT(ra, 0);
    CHECK_INT(rb, 0);
    if (ra == 0 && rb == 0) {
        CHECK(strcmp(a.tmp_path, b.tmp_path) != 0);
        int dots = -1;
        CHECK_INT(s_count_entries(dir, &dots), 2);
        CHECK_INT(dots, 2);
    }
    if (ra == 0)
        fileio_tmp_abort(&a);
    if (rb == 0)
        fileio_tmp_abort(&b);
    int dots = -1;
    CHECK_INT(s_count_entries(dir, &dots), 0);
    test_rmtree(&dir);
}

TEST(fileio_tmp_open_in_missing_directory_fails_naming_path)
{
    char *dir = test_tmpdir("fileio");
    REQUIRE(dir);
    char final[4096];
    s_join(final, sizeof final, dir, "nodir/out.png");
    struct fileio_tmp t;
    struct diag d;
    diag_clear(&d);
    int rc = fileio_tmp_open(&t, final, &d);
    CHECK(rc != 0);
    CHECK_INT(rc, d.code);
    CHECK_CONTAINS(d.msg, final);
    int dots = -1;
    CHECK_INT(s_count_entries(dir, &dots), 0);
    if (rc == 0)
        fileio_tmp_abort(&t);
    test_rmtree(&dir);
}

TEST(fileio_tmp_commit_failure_removes_temporary)
{
    /* a directory appears under the final name while the temporary is being written:
     * renaming a file onto it fails (EISDIR) */
    char *dir = test_tmpdir("fileio");
    REQUIRE(dir);
    char final[4096];
    s_join(final, sizeof final, dir, "out");
    struct fileio_tmp t;
    struct diag d;
    diag_clear(&d);
    int rc = fileio_tmp_open(&t, final, &d);
    CHECK_INT(rc, 0);
    if (rc == 0) {
        CHECK(fputs("data", t.f) >= 0);
        CHECK(mkdir(final, 0777) == 0);
        int crc = fileio_tmp_commit(&t, &d);
        CHECK(crc != 0);
        CHECK_INT(crc, DIAG_EIO);
        CHECK_CONTAINS(d.msg, final);
        CHECK(s_is_dir(final));
        int dots = -1;
        CHECK_INT(s_count_entries(dir, &dots), 1);
        CHECK_INT(dots, 0);
    }
    test_rmtree(&dir);
}

/* ------------------------------------------------------------------ directories */

TEST(fileio_mkdirs_creates_nested_directories)
{
    char *dir = test_tmpdir("fileio");
    REQUIRE(dir);
    char path[4096], part[4096];
    s_join(path, sizeof path, dir, "a/b/c");
    struct diag d;
    diag_clear(&d);
    CHECK_INT(fileio_mkdirs(path, &d), 0);
    s_join(part, sizeof part, dir, "a");
    CHECK(s_is_dir(part));
    s_join(part, sizeof part, dir, "a/b");
    CHECK(s_is_dir(part));
    CHECK(s_is_dir(path));
    /* again: existing directories are fine */
    CHECK_INT(fileio_mkdirs(path, &d), 0);
    /* a trailing slash and a sibling branch */
    s_join(path, sizeof path, dir, "a/x/y/");
    CHECK_INT(fileio_mkdirs(path, &d), 0);
    s_join(part, sizeof part, dir, "a/x/y");
    CHECK(s_is_dir(part));
    CHECK_INT(d.code, DIAG_OK);
    test_rmtree(&dir);
}

TEST(fileio_mkdirs_fails_cleanly_on_a_file_component)
{
    char *dir = test_tmpdir("fileio");
    REQUIRE(dir);
    char file[4096], path[4096];
    s_join(file, sizeof file, dir, "file");
    CHECK_INT(s_write_bytes(file, "x", 1), 0);
    struct diag d;
    /* the file in the middle of the path */
    diag_clear(&d);
    s_join(path, sizeof path, dir, "file/sub/deeper");
    int rc = fileio_mkdirs(path, &d);
    CHECK(rc != 0);
    CHECK_INT(rc, d.code);
    CHECK_CONTAINS(d.msg, "file");
    /* the file as the last component */
    diag_clear(&d);
    rc = fileio_mkdirs(file, &d);
    CHECK(rc != 0);
    CHECK_INT(rc, d.code);
    CHECK_CONTAINS(d.msg, file);
    /* the file is still the file, and nothing else appeared */
    CHECK(s_file_is(file, "x"));
    int dots = -1;
    CHECK_INT(s_count_entries(dir, &dots), 1);
    test_rmtree(&dir);
}

TEST(fileio_dirname_strips_last_component)
{
    static const char *const cases[][2] = {
        {"a/b/c", "a/b"}, {"c", "."},   {"/c", "/"},
        {"/", "/"},       {"./x", "."}, {"/usr/lib/x.png", "/usr/lib"},
        {"a/b", "a"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char out[64];
        memset(out, 'Z', sizeof out);
        fileio_dirname(cases[i][0], out, sizeof out);
        if (strcmp(out, cases[i][1]) != 0) {
            fprintf(stderr, "  dirname(\"%s\") = \"%s\", want \"%s\"\n", cases[i][0], out,
                    cases[i][1]);
            test_failures_in_this_test++;
        }
    }
    /* a short buffer is still terminated */
    char small[3];
    memset(small, 'Z', sizeof small);
    fileio_dirname("abc/def", small, sizeof small);
    CHECK(memcmp(small, "ab", 3) == 0);
}

TEST_MAIN(RUN(fileio_read_all_reads_exact_bytes_and_terminates);
          RUN(fileio_remove_stale_tmp_removes_only_dead_writers_temporaries);
          RUN(fileio_read_all_missing_file_is_enoent_naming_path);
          RUN(fileio_read_all_directory_is_einput);
          RUN(fileio_read_all_regular_file_over_limit_is_elimit);
          RUN(fileio_read_all_refuses_devices_at_once);
          RUN(fileio_read_all_refuses_a_fifo_without_waiting_for_a_writer);
          RUN(fileio_read_all_reads_a_file_that_reports_size_zero_to_its_end);
          RUN(fileio_open_regular_says_why_it_cannot_open);
          RUN(fileio_tmp_final_name_appears_only_at_commit);
          RUN(fileio_tmp_commit_replaces_old_file_only_at_commit);
          RUN(fileio_tmp_abort_leaves_nothing); RUN(fileio_tmp_names_are_unique_per_open);
          RUN(fileio_tmp_open_in_missing_directory_fails_naming_path);
          RUN(fileio_tmp_commit_failure_removes_temporary);
          RUN(fileio_mkdirs_creates_nested_directories);
          RUN(fileio_mkdirs_fails_cleanly_on_a_file_component);
          RUN(fileio_dirname_strips_last_component))
