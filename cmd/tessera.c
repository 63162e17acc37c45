/* cmd/tessera.c: main() of the tessera command: dispatches to a subcommand. */
#include <malloc.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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
            "  worker --connect EP   render tiles for a coordinator or a service\n"
            "  keygen NAME           make a CURVE key pair for a secure farm\n"
            "  convert IN OUT        rewrite a scene file from XML to JSON or back\n"
            "  serve --data DIR      run the farm as a service: jobs from many users, queued\n"
            "                        by priority, sharing the workers; survives a restart\n"
            "\n"
            "commands of a service (tessera serve; --to EP, default $TESSERA_SERVER or\n"
            "tcp://127.0.0.1:5555):\n"
            "  submit SCENE...       send scenes to the service as a job (--wait: and fetch\n"
            "                        its images as they are written)\n"
            "  jobs                  the service's jobs, a table (--json for scripts)\n"
            "  job ID                one job and its images\n"
            "  cancel ID, pause ID, resume ID, priority ID N\n"
            "                        change a job\n"
            "  fetch ID -o DIR       download the images of a job written so far\n"
            "  workers               the service's workers\n"
            "\n"
            "  help                  this text\n"
            "\n"
            "Run 'tessera COMMAND --help' for the options of a command.\n");
}

static const struct {
    const char *name;
    int (*run)(int argc, char **argv);
} s_commands[] = {
    {"render", cmd_render},     {"coordinator", cmd_coordinator},
    {"worker", cmd_worker},     {"keygen", cmd_keygen},
    {"convert", cmd_convert},   {"submit", cmd_submit},
    {"fetch", cmd_fetch},       {"jobs", cmd_jobs},
    {"job", cmd_job},           {"cancel", cmd_cancel},
    {"pause", cmd_pause},       {"resume", cmd_resume},
    {"priority", cmd_priority}, {"workers", cmd_workers},
    {"serve", cmd_serve},
};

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
    for (size_t i = 0; i < sizeof s_commands / sizeof s_commands[0]; i++)
        if (!strcmp(cmd, s_commands[i].name))
            return s_commands[i].run(argc - 1, argv + 1);
    if (!strcmp(cmd, "help") || !strcmp(cmd, "--help") || !strcmp(cmd, "-h")) {
        s_usage(stdout);
        return 0;
    }
    fprintf(stderr, "tessera: unknown command '%s' (see tessera help)\n", cmd);
    return 2;
}
