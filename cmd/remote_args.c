/* cmd/remote_args.c: see remote_args.h. getopt_long does the parsing; a
 * negative number stands in for itself without its '-' while it parses (so
 * that getopt does not take "-5" for an option) and gets it back as a value
 * or a positional argument. */
#include "cmd/remote_args.h"

#include <sodium.h>
#include <stdlib.h>
#include <string.h>

#include "base/log.h"
#include "base/xmalloc.h"
#include "cmd/cmd.h"
#include "proto/security.h"

enum {
    O_TO = REMOTE_ARGS_OPT_BASE,
    O_KEY,
    O_SERVER_KEY,
    O_INSECURE,
    O_TIMEOUT,
    O_JSON,
    O_HELP,
};

static const struct option s_shared[] = {
    {"to", required_argument, NULL, O_TO},
    {"key", required_argument, NULL, O_KEY},
    {"server-key", required_argument, NULL, O_SERVER_KEY},
    {"insecure", no_argument, NULL, O_INSECURE},
    {"timeout-ms", required_argument, NULL, O_TIMEOUT},
    {"json", no_argument, NULL, O_JSON},
    {"help", no_argument, NULL, O_HELP},
};
#define S_NSHARED (sizeof s_shared / sizeof s_shared[0])

/* The command's options and the shared ones, {0}-terminated (free it). */
static struct option *s_all_options(const struct option *own)
{
    size_t n = 0;
    while (own && own[n].name)
        n++;
    struct option *all = xcalloc(n + S_NSHARED + 1, sizeof *all);
    if (n)
        memcpy(all, own, n * sizeof *all);
    memcpy(all + n, s_shared, sizeof s_shared);
    return all;
}

/* "-5", "-12": a negative number, never an option. */
static int s_negative_number(const char *s)
{
    if (s[0] != '-' || !s[1])
        return 0;
    for (const char *p = s + 1; *p; p++)
        if (*p < '0' || *p > '9')
            return 0;
    return 1;
}

/* The arguments getopt sees: negative numbers without their '-'. */
struct s_masked {
    char **v;
    char *const *argv;
    int argc;
    int *masked; /* indices of argv whose '-' is hidden */
    int nmasked;
};

static void s_mask(struct s_masked *m, int argc, char **argv)
{
    m->argv = argv;
    m->argc = argc;
    m->v = xcalloc((size_t)argc + 1, sizeof *m->v);
    m->masked = xcalloc((size_t)argc + 1, sizeof *m->masked);
    m->nmasked = 0;
    for (int i = 0; i < argc; i++) {
        int neg = i > 0 && s_negative_number(argv[i]);
        m->v[i] = neg ? argv[i] + 1 : argv[i];
        if (neg)
            m->masked[m->nmasked++] = i;
    }
}

/* A string getopt gave back, with its '-' again if it had one. */
static const char *s_unmask(const struct s_masked *m, const char *p)
{
    for (int k = 0; p && k < m->nmasked; k++)
        if (p == m->argv[m->masked[k]] + 1)
            return m->argv[m->masked[k]];
    return p;
}

static void s_unmask_free(struct s_masked *m)
{
    free(m->v);
    free(m->masked);
}

/* A shared option: -1 to go on or an exit status. */
static int s_shared_option(const struct remote_args_cmd *cmd, int c, const char *arg,
                           struct remote_args *a)
{
    switch (c) {
    case O_TO:
        if (!*arg)
            return cmd_usage_error(cmd->name, "--to takes an endpoint, and '' is none");
        a->endpoint = arg;
        return -1;
    case O_KEY:
        a->key_path = arg;
        return -1;
    case O_SERVER_KEY:
        a->server_key = arg;
        return -1;
    case O_INSECURE:
        a->insecure = 1;
        return -1;
    case O_TIMEOUT:
        if (cmd_parse_int(arg, 10, REMOTE_ARGS_MAX_TIMEOUT_MS, &a->timeout_ms))
            return cmd_usage_error(cmd->name, "--timeout-ms takes 10..%d, not '%s'",
                                   REMOTE_ARGS_MAX_TIMEOUT_MS, arg);
        return -1;
    case O_JSON:
        a->json = 1;
        return -1;
    default: /* 'h', O_HELP */
        cmd->help(stdout);
        return 0;
    }
}

/* One answer of getopt: -1 to go on or an exit status. */
static int s_option(const struct remote_args_cmd *cmd, int c, const char *arg, const char *opt,
                    struct remote_args *a)
{
    if (c == ':')
        return cmd_usage_error(cmd->name, "option '%s' needs a value", opt);
    if (c == '?')
        return cmd_usage_error(cmd->name, "unknown option '%s'", opt);
    if (c == 'h' || c >= REMOTE_ARGS_OPT_BASE)
        return s_shared_option(cmd, c, arg, a);
    return cmd->fn(cmd->ctx, c, arg);
}

/* The rules between the options and the count of positional arguments. */
static int s_check(const struct remote_args_cmd *cmd, const struct remote_args *a)
{
    if (a->npos < cmd->min_pos)
        return cmd_usage_error(cmd->name, "give %s", cmd->pos_usage);
    if (cmd->max_pos >= 0 && a->npos > cmd->max_pos)
        return cmd_usage_error(cmd->name, "unexpected argument '%s'", a->pos[cmd->max_pos]);
    if (!a->key_path != !a->server_key)
        return cmd_usage_error(cmd->name, "--key and --server-key go together");
    if (!a->key_path && !a->insecure && !security_endpoint_is_local(a->endpoint)) {
        fprintf(stderr,
                "tessera %s: %s is another machine: give --key and --server-key (see tessera "
                "keygen --help) so the traffic is encrypted and the service verified, or "
                "--insecure for plain text\n",
                cmd->name, a->endpoint);
        return 2;
    }
    return -1;
}

static void s_defaults(struct remote_args *a)
{
    memset(a, 0, sizeof *a);
    const char *env = getenv(REMOTE_ARGS_ENV);
    a->endpoint = env && *env ? env : REMOTE_ARGS_ENDPOINT;
    a->timeout_ms = REMOTE_ARGS_TIMEOUT_MS;
}

int remote_args_parse(const struct remote_args_cmd *cmd, int argc, char **argv,
                      struct remote_args *a)
{
    s_defaults(a);
    char shorts[64];
    snprintf(shorts, sizeof shorts, ":h%s", cmd->shortopts ? cmd->shortopts : "");
    struct option *all = s_all_options(cmd->opts);
    struct s_masked m;
    s_mask(&m, argc, argv);
    int rc = -1, c;
    opterr = 0;
    optind = 0; /* glibc starts afresh: a parse before may have stopped inside "-ab" */
    while (rc < 0 && (c = getopt_long(argc, m.v, shorts, all, NULL)) != -1) {
        char opt[8]; /* a short option as itself: inside "-ab", optind is not past it yet */
        snprintf(opt, sizeof opt, "-%c", optopt > 0 && optopt < 256 ? optopt : '?');
        const char *name = (c == '?' || c == ':') && optopt > 0 && optopt < 256
                               ? opt
                               : s_unmask(&m, m.v[optind - 1]);
        rc = s_option(cmd, c, s_unmask(&m, optarg), name, a);
    }
    if (rc < 0) {
        a->pos = xcalloc((size_t)argc + 1, sizeof *a->pos);
        for (int i = optind; i < argc; i++)
            a->pos[a->npos++] = s_unmask(&m, m.v[i]);
        rc = s_check(cmd, a);
    }
    s_unmask_free(&m);
    free(all);
    if (rc >= 0)
        remote_args_free(a);
    return rc;
}

void remote_args_free(struct remote_args *a)
{
    free(a->pos);
    a->pos = NULL;
    a->npos = 0;
}

int remote_args_job_id(const char *cmd, const char *s, uint64_t *id)
{
    long v;
    if (cmd_parse_int(s, 1, INT64_MAX, &v))
        return cmd_usage_error(cmd, "a job ID is a number 1.., not '%s'", s);
    *id = (uint64_t)v;
    return -1;
}

struct remote *remote_args_connect(const struct remote_args *a, int patient, atomic_int *stop,
                                   struct diag *d)
{
    struct security_keypair key;
    char spub[SECURITY_Z85_LEN + 1];
    struct remote_opts ro = {a->endpoint, NULL, NULL, (double)a->timeout_ms, patient, stop};
    if (a->key_path) {
        if (security_read_keypair(a->key_path, &key, d) != 0 ||
            security_read_public(a->server_key, spub, d) != 0)
            return NULL;
        ro.key = &key;
        ro.server_key = spub;
    }
    struct remote *r = remote_new(NULL, &ro, d);
    sodium_memzero(&key, sizeof key); /* the socket has its own copy */
    return r;
}

int remote_args_report(const struct diag *d)
{
    char line[DIAG_MSG_MAX + DIAG_FILE_MAX + 32];
    diag_format(d, line, sizeof line);
    log_msg(LOG_ERROR, "tessera: %s", line);
    int status = diag_exit_status(d->code);
    return status ? status : 1;
}
