/* cmd/remote_args.h: the arguments of the client commands of a service.
 *
 * Owns: the options every client command takes (--to, --key, --server-key,
 * --insecure, --timeout-ms, --json, --help), their defaults ($TESSERA_SERVER,
 * then REMOTE_ARGS_ENDPOINT) and rules (--key and --server-key go together;
 * plain text only where no other machine can listen, or with --insecure, as
 * `tessera worker` has it), one parse of a command's arguments (its own
 * options through a callback, options anywhere, the rest positional in order,
 * a negative number included: "tessera priority 12 -5"), and the connection
 * the options describe.
 *
 * Not here: the conversation (remote.h), what the commands do. */
#ifndef TESSERA_CMD_REMOTE_ARGS_H
#define TESSERA_CMD_REMOTE_ARGS_H

#include <getopt.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>

#include "base/diag.h"
#include "cmd/remote.h"

#define REMOTE_ARGS_ENDPOINT "tcp://127.0.0.1:5555"
#define REMOTE_ARGS_ENV "TESSERA_SERVER"
#define REMOTE_ARGS_TIMEOUT_MS 5000
#define REMOTE_ARGS_MAX_TIMEOUT_MS 3600000
/* getopt values of the shared long options; a command's own are below it */
#define REMOTE_ARGS_OPT_BASE 900

/* The shared options, for a command's --help. */
#define REMOTE_ARGS_HELP                                                                     \
    "      --to EP        the service (default $" REMOTE_ARGS_ENV ", else\n"                 \
    "                     " REMOTE_ARGS_ENDPOINT ")\n"                                       \
    "      --key FILE     this client's CURVE key pair (tessera keygen); its .pub goes on\n" \
    "                     the service's --submitters list\n"                                 \
    "      --server-key K the service's public key (a .pub file or the key): the traffic\n"  \
    "                     is encrypted and goes to nobody else\n"                            \
    "      --insecure     plain text to a service on another machine (not needed for\n"      \
    "                     127.0.0.1, ipc:// and inproc://)\n"                                \
    "      --timeout-ms N no answer this long means no service (default 5000; submit\n"      \
    "                     --wait waits on)\n"                                                \
    "      --json         JSON on stdout, for scripts\n"                                     \
    "  -h, --help         this text\n"

struct remote_args {
    const char *endpoint;
    const char *key_path, *server_key;
    int insecure, json;
    long timeout_ms;
    const char **pos; /* the positional arguments, in order (strings of argv) */
    int npos;
};

/* A command's own option: getopt's value c and its argument (NULL for
 * none). Returns -1 to go on, or an exit status (2 after cmd_usage_error). */
typedef int (*remote_args_fn)(void *ctx, int c, const char *arg);

struct remote_args_cmd {
    const char *name;          /* "submit": for messages */
    const struct option *opts; /* its own long options, {0}-terminated, or NULL */
    const char *shortopts;     /* its own short options ("o:"), or NULL */
    remote_args_fn fn;         /* for its own options; NULL when it has none */
    void *ctx;
    void (*help)(FILE *f);
    int min_pos, max_pos;  /* positional arguments allowed; max_pos < 0: any number */
    const char *pos_usage; /* what they are, for "give ID N" */
};

/* Parses argv[1..argc-1] into *a. Returns -1 to go on (free a with
 * remote_args_free), or an exit status with nothing to free: 0 after --help,
 * 2 after a usage error said in one line. */
int remote_args_parse(const struct remote_args_cmd *cmd, int argc, char **argv,
                      struct remote_args *a);
void remote_args_free(struct remote_args *a);

/* A job ID argument: 1.. ; -1 to go on, or 2 after a usage error. */
int remote_args_job_id(const char *cmd, const char *s, uint64_t *id);

/* Reads the keys and connects (remote_new, with its own ZeroMQ context): a
 * remote, or NULL and *d (a key file's error, a bad endpoint). */
struct remote *remote_args_connect(const struct remote_args *a, int patient, atomic_int *stop,
                                   struct diag *d);

/* Says d in one line on stderr ("tessera: MESSAGE", through base/log.h so
 * that a progress bar is cleared first) and returns its exit status: 2 for
 * bad input or usage (diag_exit_status), else 1. */
int remote_args_report(const struct diag *d);

#endif
