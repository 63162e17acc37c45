/* tests/test_remote_args.c: cmd/remote_args.h, the arguments every client
 * command of a service shares: defaults, options anywhere and positional
 * arguments in order, negative numbers as values and as positional
 * arguments, the key and plain-text rules, and every usage error as exactly
 * one line with exit status 2. cmd/ is not in libtessera, so the files under
 * test are compiled in here. */
#include <fcntl.h>

#include "cmd/cmd.c"
#include "cmd/remote.c"
#include "cmd/remote_args.c"
#include "tests/test.h"

static void s_help(FILE *f) { fputs("usage: tessera test\n", f); }

struct s_own {
    const char *name;
    long priority;
    int calls;
};

static int s_own_opt(void *ctx, int c, const char *arg)
{
    struct s_own *o = ctx;
    o->calls++;
    if (c == 'n') {
        o->name = arg;
        return -1;
    }
    if (cmd_parse_int(arg, -1000, 1000, &o->priority))
        return cmd_usage_error("test", "--priority takes -1000..1000, not '%s'", arg);
    return -1;
}

static const struct option s_own_opts[] = {
    {"name", required_argument, NULL, 'n'},
    {"priority", required_argument, NULL, 300},
    {NULL, 0, NULL, 0},
};

/* argv from a NULL-terminated list of strings (argv[0] = "test"). */
#define ARGV(...)                                \
    char *argv_[] = {"test", __VA_ARGS__, NULL}; \
    int argc_ = (int)(sizeof argv_ / sizeof argv_[0]) - 1

/* Runs the parse with stderr into a file; *lines: how many lines it wrote. */
static int s_parse(struct remote_args_cmd *cmd, int argc, char **argv, struct remote_args *a,
                   int *lines)
{
    fflush(stderr);
    int saved = dup(2);
    FILE *tmp = tmpfile();
    dup2(fileno(tmp), 2);
    int rc = remote_args_parse(cmd, argc, argv, a);
    fflush(stderr);
    dup2(saved, 2);
    close(saved);
    rewind(tmp);
    *lines = 0;
    for (int ch; (ch = fgetc(tmp)) != EOF;)
        *lines += ch == '\n';
    fclose(tmp);
    return rc;
}

static struct remote_args_cmd s_cmd(struct s_own *own, int min_pos, int max_pos)
{
    struct remote_args_cmd c = {"test", s_own_opts, "n:",    s_own_opt, own,
                                s_help, min_pos,    max_pos, "an ID"};
    return c;
}

TEST(defaults_come_from_the_environment_then_loopback)
{
    struct s_own own = {0};
    struct remote_args_cmd cmd = s_cmd(&own, 0, 0);
    struct remote_args a;
    int lines;
    ARGV("--json");
    unsetenv(REMOTE_ARGS_ENV);
    REQUIRE(s_parse(&cmd, argc_, argv_, &a, &lines) == -1);
    CHECK(!strcmp(a.endpoint, "tcp://127.0.0.1:5555"));
    CHECK_INT(a.timeout_ms, 5000);
    CHECK(a.json && !a.insecure && !a.key_path);
    remote_args_free(&a);
    setenv(REMOTE_ARGS_ENV, "ipc:///tmp/tessera-test", 1);
    REQUIRE(s_parse(&cmd, argc_, argv_, &a, &lines) == -1);
    CHECK(!strcmp(a.endpoint, "ipc:///tmp/tessera-test"));
    remote_args_free(&a);
    setenv(REMOTE_ARGS_ENV, "", 1); /* empty is unset */
    REQUIRE(s_parse(&cmd, argc_, argv_, &a, &lines) == -1);
    CHECK(!strcmp(a.endpoint, "tcp://127.0.0.1:5555"));
    remote_args_free(&a);
}

TEST(options_anywhere_and_positional_arguments_in_order)
{
    struct s_own own = {0};
    struct remote_args_cmd cmd = s_cmd(&own, 1, -1);
    struct remote_args a;
    int lines;
    ARGV("one", "--to", "tcp://127.0.0.1:7000", "two", "-n", "job", "--timeout-ms=250", "three");
    REQUIRE(s_parse(&cmd, argc_, argv_, &a, &lines) == -1);
    REQUIRE(a.npos == 3);
    CHECK(!strcmp(a.pos[0], "one") && !strcmp(a.pos[1], "two") && !strcmp(a.pos[2], "three"));
    CHECK(!strcmp(a.endpoint, "tcp://127.0.0.1:7000"));
    CHECK_INT(a.timeout_ms, 250);
    CHECK(own.name && !strcmp(own.name, "job"));
    CHECK_INT(lines, 0);
    remote_args_free(&a);
}

TEST(negative_numbers_are_values_and_positional_arguments)
{
    struct s_own own = {0};
    struct remote_args_cmd cmd = s_cmd(&own, 2, 2);
    struct remote_args a;
    int lines;
    ARGV("12", "-5", "--priority", "-7");
    REQUIRE(s_parse(&cmd, argc_, argv_, &a, &lines) == -1);
    REQUIRE(a.npos == 2);
    CHECK(!strcmp(a.pos[0], "12") && !strcmp(a.pos[1], "-5"));
    CHECK_INT(own.priority, -7);
    remote_args_free(&a);
}

TEST(a_double_dash_ends_the_options)
{
    struct s_own own = {0};
    struct remote_args_cmd cmd = s_cmd(&own, 0, -1);
    struct remote_args a;
    int lines;
    ARGV("--json", "--", "--to", "-x");
    REQUIRE(s_parse(&cmd, argc_, argv_, &a, &lines) == -1);
    REQUIRE(a.npos == 2);
    CHECK(!strcmp(a.pos[0], "--to") && !strcmp(a.pos[1], "-x"));
    remote_args_free(&a);
}

/* Each usage error: exit status 2 in exactly one line. */
static void s_refused(int min_pos, int max_pos, int argc, char **argv)
{
    struct s_own own = {0};
    struct remote_args_cmd cmd = s_cmd(&own, min_pos, max_pos);
    struct remote_args a;
    int lines = -1;
    CHECK_INT(s_parse(&cmd, argc, argv, &a, &lines), 2);
    CHECK_INT(lines, 1);
}

TEST(usage_errors_are_one_line_and_exit_status_2)
{
    {
        ARGV("--bogus");
        s_refused(0, 0, argc_, argv_);
    }
    {
        ARGV("-q");
        s_refused(0, 0, argc_, argv_);
    }
    {
        ARGV("--to");
        s_refused(0, 0, argc_, argv_);
    }
    {
        ARGV("-n");
        s_refused(0, 0, argc_, argv_);
    }
    {
        ARGV("--timeout-ms", "5");
        s_refused(0, 0, argc_, argv_);
    }
    {
        ARGV("--timeout-ms", "-5");
        s_refused(0, 0, argc_, argv_);
    }
    {
        ARGV("--priority", "1001");
        s_refused(0, 0, argc_, argv_);
    }
    {
        ARGV("extra");
        s_refused(0, 0, argc_, argv_);
    }
    {
        ARGV("--json");
        s_refused(1, 1, argc_, argv_);
    }
    {
        ARGV("--to", "");
        s_refused(0, 0, argc_, argv_);
    }
}

TEST(keys_go_in_pairs_and_plain_text_stays_local)
{
    {
        ARGV("--key", "a.key");
        s_refused(0, 0, argc_, argv_);
    }
    {
        ARGV("--server-key", "s.pub");
        s_refused(0, 0, argc_, argv_);
    }
    {
        ARGV("--to", "tcp://192.0.2.1:5555");
        s_refused(0, 0, argc_, argv_);
    }
    struct s_own own = {0};
    struct remote_args_cmd cmd = s_cmd(&own, 0, 0);
    struct remote_args a;
    int lines;
    ARGV("--to", "tcp://192.0.2.1:5555", "--insecure");
    REQUIRE(s_parse(&cmd, argc_, argv_, &a, &lines) == -1);
    CHECK(a.insecure);
    remote_args_free(&a);
    char *k[] = {"test", "--to", "tcp://192.0.2.1:5555", "--key", "a", "--server-key", "b", NULL};
    REQUIRE(s_parse(&cmd, 7, k, &a, &lines) == -1);
    remote_args_free(&a);
}

TEST(help_exits_0_on_stdout)
{
    struct s_own own = {0};
    struct remote_args_cmd cmd = s_cmd(&own, 1, 1);
    struct remote_args a;
    int lines;
    ARGV("--help", "--bogus");
    fflush(stdout);
    int saved = dup(1), null = open("/dev/null", O_WRONLY);
    dup2(null, 1);
    CHECK_INT(s_parse(&cmd, argc_, argv_, &a, &lines), 0);
    CHECK_INT(lines, 0);
    char *h[] = {"test", "-h", NULL};
    CHECK_INT(s_parse(&cmd, 2, h, &a, &lines), 0);
    fflush(stdout);
    dup2(saved, 1);
    close(null);
    close(saved);
}

TEST(job_ids_are_positive_numbers)
{
    uint64_t id = 0;
    CHECK_INT(remote_args_job_id("test", "12", &id), -1);
    CHECK_INT(id, 12);
    fflush(stderr);
    int saved = dup(2), null = open("/dev/null", O_WRONLY);
    dup2(null, 2);
    CHECK_INT(remote_args_job_id("test", "0", &id), 2);
    CHECK_INT(remote_args_job_id("test", "-3", &id), 2);
    CHECK_INT(remote_args_job_id("test", "12x", &id), 2);
    CHECK_INT(remote_args_job_id("test", "", &id), 2);
    dup2(saved, 2);
    close(null);
    close(saved);
}

TEST(a_missing_key_file_is_said_before_connecting)
{
    struct s_own own = {0};
    struct remote_args_cmd cmd = s_cmd(&own, 0, 0);
    struct remote_args a;
    int lines;
    ARGV("--key", "/nonexistent/a.key", "--server-key", "/nonexistent/s.pub");
    REQUIRE(s_parse(&cmd, argc_, argv_, &a, &lines) == -1);
    struct diag d;
    diag_clear(&d);
    struct remote *r = remote_args_connect(&a, 0, NULL, &d);
    CHECK(r == NULL);
    CHECK(d.code != 0);
    CHECK_CONTAINS(d.msg, "/nonexistent/a.key");
    remote_args_free(&a);
}

TEST_MAIN(RUN(defaults_come_from_the_environment_then_loopback);
          RUN(options_anywhere_and_positional_arguments_in_order);
          RUN(negative_numbers_are_values_and_positional_arguments);
          RUN(a_double_dash_ends_the_options); RUN(usage_errors_are_one_line_and_exit_status_2);
          RUN(keys_go_in_pairs_and_plain_text_stays_local); RUN(help_exits_0_on_stdout);
          RUN(job_ids_are_positive_numbers); RUN(a_missing_key_file_is_said_before_connecting))
