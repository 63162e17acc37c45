/* cmd/cmd.h: the subcommands of the tessera command.
 *
 * Owns: the entry point of each subcommand (argument parsing, user-facing
 * messages, exit status). Each returns the process exit status: 0 success,
 * 2 bad input or usage, 1 any other failure. Only main() exits.
 *
 * Not here: rendering, networking (core/, worker/, coordinator/). cmd.c
 * holds the helpers declared here; each subcommand has its own file. */
#ifndef TESSERA_CMD_CMD_H
#define TESSERA_CMD_CMD_H

#include <stdatomic.h>

int cmd_render(int argc, char **argv);
int cmd_coordinator(int argc, char **argv);
int cmd_worker(int argc, char **argv);
int cmd_keygen(int argc, char **argv);
int cmd_convert(int argc, char **argv);
int cmd_serve(int argc, char **argv);
/* the client commands of a service (submit.c, jobs.c) */
int cmd_submit(int argc, char **argv);
int cmd_fetch(int argc, char **argv);
int cmd_jobs(int argc, char **argv);
int cmd_job(int argc, char **argv);
int cmd_cancel(int argc, char **argv);
int cmd_pause(int argc, char **argv);
int cmd_resume(int argc, char **argv);
int cmd_priority(int argc, char **argv);
int cmd_workers(int argc, char **argv);

/* Tile side: 64 keeps the per-tile messaging cost (one TILE and one RESULT)
 * a small part of a tile's render time, which smaller tiles would not, and
 * still gives an 800x800 image 169 tiles to balance. */
#define CMD_DEFAULT_TILE 64

/* Set (lock-free) by SIGINT or SIGTERM once cmd_catch_signals has run: a
 * command stops, keeping what is finished. SIGPIPE is ignored from then on. */
extern atomic_int cmd_stop;
void cmd_catch_signals(void);

/* Number of CPUs this process may run on (at least 1). */
int cmd_cpu_count(void);
/* Parses a decimal integer in [lo, hi]; 0 on success. */
int cmd_parse_int(const char *s, long lo, long hi, long *out);
/* Prints "tessera CMD: MESSAGE (see tessera CMD --help)" as one line on
 * stderr and returns 2, the exit status of a usage error. */
int cmd_usage_error(const char *cmd, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

#endif
