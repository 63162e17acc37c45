/* cmd/tessera.c: main() of the tessera command: dispatches to a subcommand. */
#include <errno.h>
#include <malloc.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cmd/cmd.h"

static void s_usage(FILE *f)
{
    fprintf(f,
            "usage: tessera COMMAND [OPTIONS]\n"
            "\n"
            "Tessera renders CENG795 scenes (XML or JSON) with its own ray tracer.\n"
            "\n"
            "commands:\n"
            "  render SCENE...       render every camera of every scene to PNG, in this process\n"
            "  coordinator SCENE...  hand the tiles of the scenes to workers over the network\n"
            "  worker --connect EP   render tiles for a coordinator\n"
            "  keygen NAME           make a CURVE key pair for a secure farm\n"
            "  convert IN OUT        rewrite a scene file from XML to JSON or back\n"
            "  help                  this text\n"
            "\n"
            "Run 'tessera COMMAND --help' for the options of a command.\n");
}

int cmd_cpu_count(void)
{
    cpu_set_t set;
    if (sched_getaffinity(0, sizeof set, &set) == 0) {
        int n = CPU_COUNT(&set);
        if (n > 0)
            return n;
    }
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    return n > 0 ? (int)n : 1;
}

int cmd_parse_int(const char *s, long lo, long hi, long *out)
{
    if (!s || !*s)
        return -1;
    char *e;
    errno = 0;
    long v = strtol(s, &e, 10);
    if (*e || errno || v < lo || v > hi)
        return -1;
    *out = v;
    return 0;
}

/* glibc maps every allocation above its mmap threshold (128 KiB, raised to the
 * largest block freed so far) afresh and gives trimmed heap tops back at
 * twice that. ZeroMQ allocates each message it receives: every RESULT of
 * several tiles (up to COORD_MAX_IN_MESSAGE, under 1 MiB) then arrives in
 * fresh pages, and the first write to a page is what costs (base/xmalloc.h).
 * So blocks up to 32 MiB (glibc's largest threshold) come from the heap,
 * whose freed memory up to 64 MiB is kept for the next message, which then
 * arrives in pages already faulted in (docs/BENCHMARKS.md has the figures).
 * Larger blocks (meshes, blobs) are still mapped and given back when freed. */
static void s_tune_malloc(void)
{
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 64 << 20);
}

int main(int argc, char **argv)
{
    s_tune_malloc();
    if (argc < 2) {
        s_usage(stderr);
        return 2;
    }
    const char *cmd = argv[1];
    if (!strcmp(cmd, "render"))
        return cmd_render(argc - 1, argv + 1);
    if (!strcmp(cmd, "coordinator"))
        return cmd_coordinator(argc - 1, argv + 1);
    if (!strcmp(cmd, "worker"))
        return cmd_worker(argc - 1, argv + 1);
    if (!strcmp(cmd, "keygen"))
        return cmd_keygen(argc - 1, argv + 1);
    if (!strcmp(cmd, "convert"))
        return cmd_convert(argc - 1, argv + 1);
    if (!strcmp(cmd, "help") || !strcmp(cmd, "--help") || !strcmp(cmd, "-h")) {
        s_usage(stdout);
        return 0;
    }
    fprintf(stderr, "tessera: unknown command '%s' (see tessera help)\n", cmd);
    return 2;
}
