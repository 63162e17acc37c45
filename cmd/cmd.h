/* cmd/cmd.h: the subcommands of the tessera command.
 *
 * Owns: the entry point of each subcommand (argument parsing, user-facing
 * messages, exit status). Each returns the process exit status: 0 success,
 * 2 bad input or usage, 1 any other failure. Only main() exits.
 *
 * Not here: rendering, networking (core/, worker/, coordinator/). */
#ifndef TESSERA_CMD_CMD_H
#define TESSERA_CMD_CMD_H

int cmd_render(int argc, char **argv);
int cmd_coordinator(int argc, char **argv);
int cmd_worker(int argc, char **argv);
int cmd_keygen(int argc, char **argv);
int cmd_convert(int argc, char **argv);

/* Number of CPUs this process may run on (at least 1). */
int cmd_cpu_count(void);
/* Parses a decimal integer in [lo, hi]; 0 on success. */
int cmd_parse_int(const char *s, long lo, long hi, long *out);

#endif
