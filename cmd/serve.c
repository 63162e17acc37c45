/* cmd/serve.c: `tessera serve`: the farm as a service that stays up. */
#include <getopt.h>
#include <signal.h>
#include <sodium.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zmq.h>

#include "base/log.h"
#include "cmd/cmd.h"
#include "coordinator/service.h"
#include "proto/security.h"

#define SERVE_MAX_BINDS 16
#define SERVE_DEFAULT_BIND "tcp://127.0.0.1:5555"

static void s_help(FILE *f)
{
    fprintf(f,
            "usage: tessera serve --data DIR [OPTIONS]\n"
            "\n"
            "Runs the farm as a service until SIGINT or SIGTERM: clients submit jobs\n"
            "(tessera submit), workers connect as to a coordinator (tessera worker), and the\n"
            "jobs share the workers by priority. DIR holds the queue, the scenes by content\n"
            "hash, each job's journal and images; a service started again on it carries on.\n"
            "\n"
            "options:\n"
            "  --data DIR            the service's folder (required)\n"
            "  --bind EP             endpoint to listen on, repeatable (default %s)\n"
            "  --key FILE            this service's CURVE key pair (tessera keygen)\n"
            "  --allow FILE          worker keys allowed to take tiles (with --key)\n"
            "  --submitters FILE     keys allowed to submit and control jobs, one per line:\n"
            "                        KEY [NAME] [admin] (admin: may control every job)\n"
            "  --insecure            accept plain text on an endpoint other machines can reach\n"
            "  --heartbeat-ms N      heartbeat interval (default 1000)\n"
            "  --timeout-ms N        a worker silent this long loses its tiles (default 10000)\n"
            "  --max-submit-bytes N  bytes of one job's files (default %llu)\n"
            "  --max-files N         scene and PLY files of one job (default %d)\n"
            "  --max-queued N        unfinished jobs of one submitter (default %d)\n"
            "  --max-disk N          bytes the scene store may hold (default %llu)\n"
            "  -v, --verbose         say what every worker does\n",
            SERVE_DEFAULT_BIND, (unsigned long long)SERVICE_MAX_SUBMIT_BYTES, SERVICE_MAX_FILES,
            SERVICE_MAX_QUEUED, (unsigned long long)SERVICE_MAX_DISK);
}

static int s_usage(const char *fmt, const char *arg)
{
    fprintf(stderr, "tessera serve: ");
    fprintf(stderr, fmt, arg);
    fprintf(stderr, " (see tessera serve --help)\n");
    return 2;
}

/* The submitters file: "KEY [NAME] [admin]" per line ('# ' and empty lines are comments). */
static int s_read_submitters(const char *path, struct service_submitter **out, int *n)
{
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, "tessera serve: cannot read %s: %m\n", path);
        return 2;
    }
    char line[1024];
    int lineno = 0;
    *out = NULL;
    *n = 0;
    while (fgets(line, sizeof line, f)) {
        lineno++;
        char key[128] = "", name[128] = "", flag[128] = "";
        int k = sscanf(line, "%127s %127s %127s", key, name, flag);
        if (k <= 0 || key[0] == '#')
            continue;
        char z[SECURITY_Z85_LEN + 1];
        struct diag d;
        diag_clear(&d);
        if (strlen(key) != SECURITY_Z85_LEN || security_read_public(key, z, &d) != 0) {
            fprintf(stderr, "tessera serve: %s:%d: not a CURVE public key (40 Z85 characters)\n",
                    path, lineno);
            fclose(f);
            free(*out);
            return 2;
        }
        int admin = !strcmp(name, "admin") || !strcmp(flag, "admin");
        *out = realloc(*out, (size_t)(*n + 1) * sizeof **out);
        struct service_submitter *s = &(*out)[(*n)++];
        memset(s, 0, sizeof *s);
        snprintf(s->key, sizeof s->key, "%.40s", z);
        snprintf(s->name, sizeof s->name, "%.63s", k >= 2 && strcmp(name, "admin") ? name : key);
        if (!strcmp(s->name, key))
            s->name[8] = '\0'; /* a short form of the key */
        s->admin = admin;
    }
    fclose(f);
    return 0;
}

struct s_opts {
    const char *data, *key, *allow, *submitters;
    const char *binds[SERVE_MAX_BINDS];
    int nbinds, insecure, verbose;
    long heartbeat_ms, timeout_ms, max_files, max_queued;
    long long max_submit, max_disk;
};

static int s_parse(int argc, char **argv, struct s_opts *so)
{
    static const struct option lo[] = {
        {"data", 1, 0, 'd'},         {"bind", 1, 0, 'b'},       {"key", 1, 0, 'k'},
        {"allow", 1, 0, 'a'},        {"submitters", 1, 0, 's'}, {"insecure", 0, 0, 'I'},
        {"heartbeat-ms", 1, 0, 'H'}, {"timeout-ms", 1, 0, 'T'}, {"max-submit-bytes", 1, 0, 'B'},
        {"max-files", 1, 0, 'F'},    {"max-queued", 1, 0, 'Q'}, {"max-disk", 1, 0, 'D'},
        {"verbose", 0, 0, 'v'},      {"help", 0, 0, 'h'},       {0, 0, 0, 0}};
    int c;
    long v;
    optind = 1;
    opterr = 0;
    while ((c = getopt_long(argc, argv, "vh", lo, NULL)) != -1) {
        switch (c) {
        case 'd':
            so->data = optarg;
            break;
        case 'b':
            if (so->nbinds == SERVE_MAX_BINDS)
                return s_usage("at most 16 --bind endpoints%s", "");
            so->binds[so->nbinds++] = optarg;
            break;
        case 'k':
            so->key = optarg;
            break;
        case 'a':
            so->allow = optarg;
            break;
        case 's':
            so->submitters = optarg;
            break;
        case 'I':
            so->insecure = 1;
            break;
        case 'v':
            so->verbose = 1;
            break;
        case 'h':
            s_help(stdout);
            return 0;
        case 'H':
        case 'T':
        case 'F':
        case 'Q':
            if (cmd_parse_int(optarg, 1, 1000000000L, &v) != 0)
                return s_usage("not a positive number: '%s'", optarg);
            *(c == 'H'   ? &so->heartbeat_ms
              : c == 'T' ? &so->timeout_ms
              : c == 'F' ? &so->max_files
                         : &so->max_queued) = v;
            break;
        case 'B':
        case 'D': {
            char *e;
            long long n = strtoll(optarg, &e, 10);
            if (*e || n < 1)
                return s_usage("not a positive number of bytes: '%s'", optarg);
            *(c == 'B' ? &so->max_submit : &so->max_disk) = n;
            break;
        }
        default:
            return s_usage("unknown option or missing value: '%s'", argv[optind - 1]);
        }
    }
    if (optind < argc)
        return s_usage("unexpected argument '%s' (scenes come with tessera submit)", argv[optind]);
    if (!so->data)
        return s_usage("--data DIR is required%s", "");
    if (!so->key != !so->allow || (so->submitters && !so->key))
        return s_usage("--key, --allow and --submitters go together%s", "");
    if (so->heartbeat_ms >= so->timeout_ms)
        return s_usage("--timeout-ms must be larger than --heartbeat-ms%s", "");
    if (so->nbinds == 0)
        so->binds[so->nbinds++] = SERVE_DEFAULT_BIND;
    for (int i = 0; i < so->nbinds; i++)
        if (!so->key && !so->insecure && !security_endpoint_is_local(so->binds[i])) {
            fprintf(stderr,
                    "tessera serve: %s can be reached from other machines: give --key, --allow "
                    "and --submitters, or --insecure to accept anyone in plain text\n",
                    so->binds[i]);
            return 2;
        }
    return -1;
}

int cmd_serve(int argc, char **argv)
{
    struct s_opts so;
    memset(&so, 0, sizeof so);
    so.heartbeat_ms = 1000, so.timeout_ms = 10000;
    so.max_files = SERVICE_MAX_FILES, so.max_queued = SERVICE_MAX_QUEUED;
    so.max_submit = (long long)SERVICE_MAX_SUBMIT_BYTES, so.max_disk = (long long)SERVICE_MAX_DISK;
    int rc = s_parse(argc, argv, &so);
    if (rc >= 0)
        return rc;
    struct security_keypair key;
    struct security_allow workers, all;
    memset(&workers, 0, sizeof workers);
    memset(&all, 0, sizeof all);
    struct service_submitter *subs = NULL;
    int nsubs = 0;
    struct diag d;
    diag_clear(&d);
    if (so.key) {
        if (security_read_keypair(so.key, &key, &d) != 0 ||
            security_read_allow(so.allow, &workers, &d) != 0) {
            char line[DIAG_FILE_MAX + DIAG_MSG_MAX + 16];
            diag_format(&d, line, sizeof line);
            fprintf(stderr, "tessera serve: %s\n", line);
            return diag_exit_status(d.code);
        }
        if (so.submitters && (rc = s_read_submitters(so.submitters, &subs, &nsubs)) != 0) {
            security_allow_free(&workers);
            return rc;
        }
        /* ZeroMQ lets in a worker or a submitter; what each may do is the service's */
        all.n = workers.n + nsubs;
        all.keys = calloc((size_t)all.n + 1, sizeof *all.keys);
        for (int i = 0; i < workers.n; i++)
            memcpy(all.keys[i], workers.keys[i], sizeof *all.keys);
        for (int i = 0; i < nsubs; i++)
            snprintf(all.keys[workers.n + i], sizeof *all.keys, "%.40s", subs[i].key);
    }
    cmd_catch_signals();
    log_set_level(so.verbose ? LOG_INFO : LOG_WARN);
    struct coord_opts co;
    memset(&co, 0, sizeof co);
    co.binds = so.binds;
    co.nbinds = so.nbinds;
    co.heartbeat_ms = (uint32_t)so.heartbeat_ms;
    co.timeout_ms = (uint32_t)so.timeout_ms;
    co.stop = &cmd_stop;
    co.server_key = so.key ? &key : NULL;
    co.allow = so.key ? &all : NULL;
    struct service_opts o;
    memset(&o, 0, sizeof o);
    o.data = so.data;
    o.co = &co;
    o.workers = so.key ? &workers : NULL;
    o.submitters = subs;
    o.nsubmitters = nsubs;
    o.max_submit_bytes = (uint64_t)so.max_submit;
    o.max_disk = (uint64_t)so.max_disk;
    o.max_files = (uint32_t)so.max_files;
    o.max_queued = (uint32_t)so.max_queued;
    o.stop = &cmd_stop;
    void *zctx = zmq_ctx_new();
    rc = 0;
    if (service_run(zctx, &o, &d) != 0) {
        char line[DIAG_FILE_MAX + DIAG_MSG_MAX + 16];
        diag_format(&d, line, sizeof line);
        fprintf(stderr, "tessera serve: %s\n", line);
        rc = diag_exit_status(d.code);
    }
    zmq_ctx_term(zctx);
    security_allow_free(&workers);
    free(all.keys);
    free(subs);
    if (so.key)
        sodium_memzero(&key, sizeof key);
    return rc;
}
