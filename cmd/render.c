/* cmd/render.c: `tessera render`, `tessera coordinator` and `tessera worker`.
 *
 * `render` is the single-process mode: the coordinator runs in this thread
 * and one worker with N render threads in another, talking over inproc://
 * through the same coordinator, worker and codec code as a farm does. With
 * --bind, remote workers can join the same render. `coordinator` and
 * `worker` are the two halves as processes of their own. */
#include <getopt.h>
#include <pthread.h>
#include <signal.h>
#include <sodium.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <zmq.h>

#include "base/diag.h"
#include "base/fileio.h"
#include "base/log.h"
#include "base/xmalloc.h"
#include "cmd/cmd.h"
#include "cmd/inputs.h"
#include "cmd/progress.h"
#include "cmd/video.h"
#include "coordinator/coordinator.h"
#include "core/accel.h"
#include "core/film.h"
#include "proto/msg.h"
#include "worker/worker.h"

#define RENDER_MAX_TILE 4096
#define RENDER_MAX_THREADS 1024
#define RENDER_MAX_BINDS 16
#define COORD_DEFAULT_BIND "tcp://127.0.0.1:5555"

/* Options shared by render and coordinator. */
struct s_job_opts {
    const char *outdir, *stats_path, *status_path, *video_path;
    long fps;
    int fps_given;
    int resume;
    const char *binds[RENDER_MAX_BINDS];
    int nbinds;
    long threads, tile;
    int quiet, verbose, rounding, cull;
    const char *key_path, *allow_path;
    int insecure;
    long heartbeat_ms, timeout_ms;
    long min_workers;
};

static int s_usage_error(const char *cmd, const char *fmt, const char *arg)
{
    fprintf(stderr, "tessera %s: ", cmd);
    fprintf(stderr, fmt, arg);
    fprintf(stderr, " (see tessera %s --help)\n", cmd);
    return 2;
}

enum {
    O_TILE = 256,
    O_STATS,
    O_ROUND,
    O_BACKFACES,
    O_BIND,
    O_STATUS,
    O_CONNECT,
    O_NAME,
    O_CACHE,
    O_RESUME,
    O_VIDEO,
    O_FPS,
    O_KEY,
    O_ALLOW,
    O_INSECURE,
    O_HEARTBEAT,
    O_TIMEOUT,
    O_SERVER_KEY,
    O_MIN_WORKERS,
    O_PATIENCE
};
#define RENDER_MAX_INTERVAL_MS 3600000
#define RENDER_MAX_FPS 240
#define RENDER_MAX_MIN_WORKERS COORD_MAX_SESSIONS
#define RENDER_MAX_PATIENCE_S 86400

/* Parses the options of render/coordinator; returns -1 to go on, else an
 * exit status (help printed, or a usage error). */
static int s_parse_job_opts(const char *cmd, int argc, char **argv, struct s_job_opts *jo,
                            void (*help)(FILE *))
{
    static const struct option opts[] = {
        {"output", required_argument, NULL, 'o'},
        {"threads", required_argument, NULL, 'j'},
        {"tile", required_argument, NULL, O_TILE},
        {"stats", required_argument, NULL, O_STATS},
        {"round", required_argument, NULL, O_ROUND},
        {"backfaces", required_argument, NULL, O_BACKFACES},
        {"bind", required_argument, NULL, O_BIND},
        {"status", required_argument, NULL, O_STATUS},
        {"quiet", no_argument, NULL, 'q'},
        {"verbose", no_argument, NULL, 'v'},
        {"resume", no_argument, NULL, O_RESUME},
        {"video", required_argument, NULL, O_VIDEO},
        {"fps", required_argument, NULL, O_FPS},
        {"help", no_argument, NULL, 'h'},
        {"key", required_argument, NULL, O_KEY},
        {"allow", required_argument, NULL, O_ALLOW},
        {"insecure", no_argument, NULL, O_INSECURE},
        {"heartbeat-ms", required_argument, NULL, O_HEARTBEAT},
        {"timeout-ms", required_argument, NULL, O_TIMEOUT},
        {"min-workers", required_argument, NULL, O_MIN_WORKERS},
        {NULL, 0, NULL, 0},
    };
    int c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":o:j:qvh", opts, NULL)) != -1) {
        switch (c) {
        case 'o':
            if (!*optarg)
                return s_usage_error(cmd, "-o takes a folder name, and '' is none%s", "");
            jo->outdir = optarg;
            break;
        case 'j':
            if (cmd_parse_int(optarg, 1, RENDER_MAX_THREADS, &jo->threads))
                return s_usage_error(cmd, "-j takes a thread count 1..1024, not '%s'", optarg);
            break;
        case O_TILE:
            if (cmd_parse_int(optarg, 1, RENDER_MAX_TILE, &jo->tile))
                return s_usage_error(cmd, "--tile takes a size 1..4096, not '%s'", optarg);
            break;
        case O_STATS:
            if (!*optarg)
                return s_usage_error(cmd, "--stats takes a file name, and '' is none%s", "");
            jo->stats_path = optarg;
            break;
        case O_STATUS:
            if (!*optarg)
                return s_usage_error(cmd, "--status takes a file name, and '' is none%s", "");
            jo->status_path = optarg;
            break;
        case O_ROUND:
            if (!strcmp(optarg, "down"))
                jo->rounding = FILM_TRUNCATE;
            else if (!strcmp(optarg, "nearest"))
                jo->rounding = FILM_NEAREST;
            else
                return s_usage_error(cmd, "--round takes 'down' or 'nearest', not '%s'", optarg);
            break;
        case O_BACKFACES:
            if (!strcmp(optarg, "cull"))
                jo->cull = 1;
            else if (!strcmp(optarg, "keep"))
                jo->cull = 0;
            else
                return s_usage_error(cmd, "--backfaces takes 'cull' or 'keep', not '%s'", optarg);
            break;
        case O_BIND:
            if (jo->nbinds >= RENDER_MAX_BINDS)
                return s_usage_error(cmd, "at most 16 --bind endpoints%s", "");
            jo->binds[jo->nbinds++] = optarg;
            break;
        case O_RESUME:
            jo->resume = 1;
            break;
        case O_VIDEO:
            if (!*optarg)
                return s_usage_error(cmd, "--video takes a file name, and '' is none%s", "");
            jo->video_path = optarg;
            break;
        case O_FPS:
            if (cmd_parse_int(optarg, 1, RENDER_MAX_FPS, &jo->fps))
                return s_usage_error(cmd, "--fps takes a frame rate 1..240, not '%s'", optarg);
            jo->fps_given = 1;
            break;
        case O_KEY:
            jo->key_path = optarg;
            break;
        case O_ALLOW:
            jo->allow_path = optarg;
            break;
        case O_INSECURE:
            jo->insecure = 1;
            break;
        case O_HEARTBEAT:
            if (cmd_parse_int(optarg, 10, RENDER_MAX_INTERVAL_MS, &jo->heartbeat_ms))
                return s_usage_error(cmd, "--heartbeat-ms takes 10..3600000, not '%s'", optarg);
            break;
        case O_TIMEOUT:
            if (cmd_parse_int(optarg, 10, RENDER_MAX_INTERVAL_MS, &jo->timeout_ms))
                return s_usage_error(cmd, "--timeout-ms takes 10..3600000, not '%s'", optarg);
            break;
        case O_MIN_WORKERS:
            if (cmd_parse_int(optarg, 1, RENDER_MAX_MIN_WORKERS, &jo->min_workers))
                return s_usage_error(cmd, "--min-workers takes a worker count 1..4096, not '%s'",
                                     optarg);
            break;
        case 'q':
            jo->quiet = 1;
            break;
        case 'v':
            jo->verbose = 1;
            break;
        case 'h':
            help(stdout);
            return 0;
        case ':':
            return s_usage_error(cmd, "option '%s' needs a value", argv[optind - 1]);
        default:
            return s_usage_error(cmd, "unknown option '%s'", argv[optind - 1]);
        }
    }
    if (optind >= argc)
        return s_usage_error(cmd, "no scene given%s", "");
    if (jo->timeout_ms <= jo->heartbeat_ms)
        return s_usage_error(cmd, "--timeout-ms must be longer than --heartbeat-ms%s", "");
    if (!jo->key_path != !jo->allow_path)
        return s_usage_error(cmd, "--key and --allow go together%s", "");
    if (jo->fps_given && !jo->video_path)
        return s_usage_error(cmd, "--fps is the frame rate of --video, which is not given%s", "");
    return -1;
}

static void s_json_str(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\')
            fprintf(f, "\\%c", c);
        else if (c < 0x20)
            fprintf(f, "\\u%04x", c);
        else
            fputc(c, f);
    }
    fputc('"', f);
}

static int s_write_stats(const char *path, const struct coord_report *rep, int threads,
                         struct diag *d)
{
    struct fileio_tmp t;
    if (fileio_tmp_open(&t, path, d))
        return -1;
    FILE *f = t.f;
    fprintf(f, "{\n  \"threads\": %d,\n  \"isa\": \"%s\",\n  \"scenes\": [\n", threads,
            accel_isa());
    for (int i = 0; i < rep->nscenes; i++) {
        const struct coord_scene_report *s = &rep->scenes[i];
        fprintf(f, "    {\"file\": ");
        s_json_str(f, s->file ? s->file : "");
        fprintf(f,
                ", \"ok\": %s, \"parse_ms\": %.3f, \"build_ms\": %.3f, \"render_ms\": %.3f, "
                "\"total_ms\": %.3f, \"images\": %d, \"triangles\": %llu, "
                "\"rays\": {\"total\": %llu}}%s\n",
                s->ok ? "true" : "false", s->parse_ms, s->build_ms, s->render_ms,
                s->parse_ms + s->build_ms + s->render_ms, s->images,
                (unsigned long long)s->triangles, (unsigned long long)s->rays,
                i + 1 < rep->nscenes ? "," : "");
    }
    fprintf(f,
            "  ],\n  \"farm\": {\"tiles_total\": %llu, \"tiles_restored\": %llu, "
            "\"tiles_rendered\": %llu, \"leases\": %llu, \"tiles_requeued\": %llu, "
            "\"results_dropped\": %llu, \"leases_overdue\": %llu, \"sessions_evicted\": %u, "
            "\"duplicates_differing\": %llu, \"tile_errors\": %llu, \"worker_faults\": %llu, "
            "\"violations\": %llu, \"sessions\": %u, \"workers_blocklisted\": %u, "
            "\"images_failed\": %u, \"images_skipped\": %d, \"auth_refused\": %lu, "
            "\"scene_loads\": %llu, \"io_errors_held\": %llu, \"render_ms\": %.3f}\n}\n",
            (unsigned long long)rep->tiles_total, (unsigned long long)rep->tiles_restored,
            (unsigned long long)rep->tiles_rendered, (unsigned long long)rep->leases,
            (unsigned long long)rep->tiles_requeued, (unsigned long long)rep->results_dropped,
            (unsigned long long)rep->leases_overdue, rep->sessions_evicted,
            (unsigned long long)rep->duplicates_differing, (unsigned long long)rep->tile_errors,
            (unsigned long long)rep->worker_faults, (unsigned long long)rep->violations,
            rep->sessions, rep->workers_blocklisted, rep->images_failed, rep->skipped,
            rep->auth_refused, (unsigned long long)rep->scene_loads,
            (unsigned long long)rep->io_errors_held, rep->render_ms);
    return fileio_tmp_commit(&t, d);
}

static void s_print_diag(const char *cmd, const struct diag *d)
{
    char line[DIAG_MSG_MAX + DIAG_FILE_MAX];
    diag_format(d, line, sizeof line);
    fprintf(stderr, "tessera %s: %s\n", cmd, line);
}

/* ---- render ------------------------------------------------------------------ */

static void s_render_help(FILE *f)
{
    fprintf(f,
            "usage: tessera render [-o OUTDIR] [-j THREADS] [--tile N] [--stats FILE]\n"
            "                      [--round down|nearest] [--backfaces cull|keep]\n"
            "                      [--bind ENDPOINT]... [--status FILE] [-q] [-v] SCENE...\n"
            "\n"
            "Renders every camera of every scene given, one PNG per camera, named by the\n"
            "camera's ImageName, into OUTDIR. A scene that fails is reported and the\n"
            "others still render. Runs a coordinator and a worker in this process (over\n"
            "inproc://); with --bind, workers on other machines can join the render.\n"
            "\n"
            "options:\n"
            "  -o, --output DIR   output folder (default: the current folder; created if missing)\n"
            "  -j, --threads N    render threads (default: all cores, here %d)\n"
            "      --tile N       tile side in pixels, 1..%d (default %d); the image is the same\n"
            "                     for every tile size, thread count and worker count\n"
            "      --stats FILE   write JSON timings per scene: parse, build and render ms,\n"
            "                     triangles, rays traced\n"
            "      --round MODE   8-bit conversion: 'down' (default; truncation, as the official\n"
            "                     reference images do) or 'nearest' (as the HW1 text says)\n"
            "      --backfaces M  'cull' (default; as the official reference images were made:\n"
            "                     camera, reflection and refraction rays skip triangles seen\n"
            "                     from behind, except inside a dielectric; shadow rays never)\n"
            "                     or 'keep' (every triangle is two-sided)\n"
            "      --bind EP      also accept remote workers on EP (e.g. tcp://0.0.0.0:5555)\n"
            "      --key FILE     CURVE key pair of this coordinator (tessera keygen): --bind\n"
            "                     endpoints are encrypted and need --allow\n"
            "      --allow FILE   public keys of the workers let in, one per line\n"
            "      --insecure     allow plain text on a --bind endpoint other machines can\n"
            "                     reach (127.0.0.1, inproc:// and ipc:// need no keys)\n"
            "      --heartbeat-ms N  heartbeat interval told to workers (default %d)\n"
            "      --timeout-ms N    a worker silent this long loses its tiles (default %d)\n"
            "      --min-workers N   hand out no tile before N workers are in, this process's\n"
            "                     own included (default 1)\n"
            "      --status FILE  rewrite a JSON progress status every second\n"
            "      --resume       skip images whose output already exists and is complete, and\n"
            "                     take back the tiles of unfinished images from the journal\n"
            "                     (OUTDIR/.tessera-journal) of an interrupted run\n"
            "      --video FILE   when every frame is done, assemble them in order into FILE\n"
            "                     with ffmpeg (H.264; the container follows the extension)\n"
            "      --fps N        frame rate of the video (default 30)\n"
            "  -q, --quiet        no progress bar\n"
            "  -v, --verbose      log workers joining and leaving\n"
            "  -h, --help         this text\n"
            "\n"
            "SCENE may be a scene file (XML or the course's 2025 JSON, told apart by\n"
            "content), a directory (its *.xml and *.json files; a frame there in both forms\n"
            "renders once, from its .json) or a quoted glob pattern; an animation is one\n"
            "scene file per frame, rendered in natural order of the file names (frame_2\n"
            "before frame_10), each frame written when complete.\n"
            "\n"
            "exit status: 0 all scenes rendered, 2 bad input or usage, 1 other failure\n",
            cmd_cpu_count(), RENDER_MAX_TILE, CMD_DEFAULT_TILE, COORD_HEARTBEAT_MS,
            COORD_TIMEOUT_MS);
}

struct s_worker_thread {
    void *zctx;
    struct worker_opts wo;
    struct diag d;
    int rc;
};

static void *s_worker_main(void *arg)
{
    struct s_worker_thread *t = arg;
    diag_clear(&t->d);
    t->rc = worker_run(t->zctx, &t->wo, &t->d);
    return NULL;
}

static void s_job_defaults(struct s_job_opts *jo)
{
    memset(jo, 0, sizeof *jo);
    jo->outdir = ".";
    jo->threads = cmd_cpu_count();
    jo->tile = CMD_DEFAULT_TILE;
    jo->rounding = FILM_TRUNCATE;
    jo->cull = 1;
    jo->fps = 30;
    jo->heartbeat_ms = COORD_HEARTBEAT_MS;
    jo->timeout_ms = COORD_TIMEOUT_MS;
    jo->min_workers = 1;
}

/* Keys and the plain-text rule for the endpoints a job binds: -1 to go on,
 * else an exit status. */
static int s_job_security(const char *cmd, const struct s_job_opts *jo, int local,
                          struct security_keypair *key, struct security_allow *allow)
{
    int nb = jo->nbinds;
    for (int i = 0; i < nb; i++)
        if (!jo->key_path && !jo->insecure && !security_endpoint_is_local(jo->binds[i])) {
            fprintf(stderr,
                    "tessera %s: %s can be reached from other machines: give --key and --allow "
                    "(see tessera keygen --help) so only your workers get in, encrypted, or "
                    "--insecure to accept anyone in plain text\n",
                    cmd, jo->binds[i]);
            return 2;
        }
    if (!jo->key_path)
        return -1;
    if (local && nb == 0) {
        fprintf(stderr, "tessera %s: --key is for endpoints given with --bind%s\n", cmd, "");
        return 2;
    }
    struct diag d;
    diag_clear(&d);
    if (security_read_keypair(jo->key_path, key, &d) != 0 ||
        security_read_allow(jo->allow_path, allow, &d) != 0) {
        s_print_diag(cmd, &d);
        return diag_exit_status(d.code);
    }
    return -1;
}

/* The coordinator's options of a job. */
static void s_coord_opts(const struct s_job_opts *jo, const char *const *binds, int nb,
                         const struct security_keypair *key, const struct security_allow *allow,
                         struct coord_opts *co)
{
    memset(co, 0, sizeof *co);
    co->binds = binds;
    co->nbinds = nb;
    co->outdir = jo->outdir;
    co->tile = (int)jo->tile;
    co->rounding = jo->rounding;
    co->tile_flags = jo->cull ? PROTO_TILE_CULL : 0;
    co->status_path = jo->status_path;
    co->on_progress = progress_show;
    co->heartbeat_ms = (uint32_t)jo->heartbeat_ms;
    co->timeout_ms = (uint32_t)jo->timeout_ms;
    co->min_workers = (uint32_t)jo->min_workers;
    co->resume = jo->resume;
    co->stop = &cmd_stop;
    co->server_key = key;
    co->allow = allow;
}

/* After the job: the video and the --stats file. Returns the exit status. */
static int s_after_job(const char *cmd, const struct s_job_opts *jo, const char *ffmpeg,
                       const struct coord_report *rep, int status)
{
    struct diag d;
    if (jo->video_path && status == 0 && !cmd_stop) {
        diag_clear(&d);
        if (video_make(ffmpeg, rep->images, rep->nimages, jo->video_path, jo->fps, &d) != 0) {
            s_print_diag(cmd, &d);
            status = 1;
        }
    }
    if (jo->stats_path) {
        diag_clear(&d);
        if (s_write_stats(jo->stats_path, rep, (int)jo->threads, &d) != 0) {
            s_print_diag(cmd, &d);
            if (!status)
                status = 1;
        }
    }
    return status;
}

static int s_run_job(const char *cmd, struct s_job_opts *jo, int argc, char **argv, int local)
{
    char ffmpeg[4096];
    if (jo->video_path) {
        /* ffmpeg and the video's folder now, not found missing after the frames */
        struct diag vd;
        diag_clear(&vd);
        if (video_prepare(jo->video_path, ffmpeg, sizeof ffmpeg, &vd) != 0) {
            s_print_diag(cmd, &vd);
            return 2;
        }
    }
    struct security_keypair key;
    struct security_allow allow;
    memset(&allow, 0, sizeof allow);
    int rc = s_job_security(cmd, jo, local, &key, &allow);
    if (rc >= 0)
        return rc;
    cmd_catch_signals();
    progress_install(!jo->quiet);
    log_set_level(jo->verbose ? LOG_INFO : LOG_WARN);
    void *zctx = zmq_ctx_new();
    if (!zctx) {
        fprintf(stderr, "tessera %s: cannot create a ZeroMQ context\n", cmd);
        security_allow_free(&allow);
        return 1;
    }
    char inproc[64];
    snprintf(inproc, sizeof inproc, "inproc://tessera-render-%ld", (long)getpid());
    const char *binds[RENDER_MAX_BINDS + 1];
    int nb = 0;
    if (local)
        binds[nb++] = inproc;
    for (int i = 0; i < jo->nbinds; i++)
        binds[nb++] = jo->binds[i];
    if (nb == 0)
        binds[nb++] = COORD_DEFAULT_BIND;
    static atomic_int worker_stop;
    worker_stop = 0;
    struct s_worker_thread wt;
    memset(&wt, 0, sizeof wt);
    pthread_t th;
    int started = 0;
    struct coord_opts co;
    s_coord_opts(jo, binds, nb, jo->key_path ? &key : NULL, jo->key_path ? &allow : NULL, &co);
    struct diag d;
    diag_clear(&d);
    char **scenes = NULL;
    int nscenes = 0;
    int twins = 0;
    if (inputs_expand(argv + optind, argc - optind, &scenes, &nscenes, &twins, &d) != 0) {
        s_print_diag(cmd, &d);
        zmq_ctx_term(zctx);
        return 2;
    }
    if (twins)
        fprintf(stderr,
                "tessera: %d scene%s in a directory as both .xml and .json: rendering the .json, "
                "leaving out the .xml\n",
                twins, twins > 1 ? "s are" : " is");
    struct coord_report rep;
    memset(&rep, 0, sizeof rep);
    rep.scenes = xcalloc((size_t)nscenes, sizeof *rep.scenes);
    int status;
    if (local) {
        wt.zctx = zctx;
        wt.wo.endpoint = inproc;
        wt.wo.threads = (int)jo->threads;
        wt.wo.name = "local";
        wt.wo.once = 1;

        wt.wo.stop = &worker_stop;
        started = pthread_create(&th, NULL, s_worker_main, &wt) == 0;
        if (!started) {
            fprintf(stderr, "tessera %s: cannot start the worker thread\n", cmd);
            free(rep.scenes);
            inputs_free(scenes, nscenes);
            zmq_ctx_term(zctx);
            return 1;
        }
    }
    if (coord_run(zctx, &co, scenes, nscenes, &rep, &d) != 0) {
        s_print_diag(cmd, &d);
        status = diag_exit_status(d.code);
    } else {
        status = rep.status;
    }
    if (started) {
        worker_stop = 1;
        pthread_join(th, NULL);
        if (wt.rc) {
            s_print_diag(cmd, &wt.d);
            if (!status)
                status = 1;
        }
    }
    status = s_after_job(cmd, jo, ffmpeg, &rep, status);
    free(rep.scenes);
    coord_report_release(&rep);
    inputs_free(scenes, nscenes);
    zmq_ctx_term(zctx);
    security_allow_free(&allow);
    sodium_memzero(&key, sizeof key);
    if (cmd_stop && !status)
        status = 1;
    return status;
}

int cmd_render(int argc, char **argv)
{
    struct s_job_opts jo;
    s_job_defaults(&jo);
    int rc = s_parse_job_opts("render", argc, argv, &jo, s_render_help);
    if (rc >= 0)
        return rc;
    return s_run_job("render", &jo, argc, argv, 1);
}

/* ---- coordinator ----------------------------------------------------------------- */

static void s_coord_help(FILE *f)
{
    fprintf(f,
            "usage: tessera coordinator [--bind ENDPOINT]... [-o OUTDIR] [--tile N]\n"
            "                           [--round down|nearest] [--backfaces cull|keep]\n"
            "                           [--status FILE] [--stats FILE] [-q] [-v] SCENE...\n"
            "\n"
            "Splits every camera image of every scene into tiles and hands them to workers\n"
            "(tessera worker --connect ENDPOINT) that ask for them; writes each image as its\n"
            "last tile arrives and exits when all are written. Workers need no shared\n"
            "filesystem: scenes and their PLY files travel with the jobs.\n"
            "\n"
            "options:\n"
            "      --bind EP      endpoint to listen on, repeatable (default %s)\n"
            "  -o, --output DIR   output folder (default: the current folder)\n"
            "      --tile N       tile side in pixels (default %d)\n"
            "      --key FILE     CURVE key pair of this coordinator (tessera keygen); all TCP\n"
            "                     traffic is encrypted and only --allow'ed workers get in\n"
            "      --allow FILE   public keys of the workers let in, one per line\n"
            "      --insecure     plain text on an endpoint other machines can reach\n"
            "                     (without --key, only 127.0.0.1, ipc:// and inproc:// may be\n"
            "                     bound)\n"
            "      --heartbeat-ms N  heartbeat interval told to workers (default %d)\n"
            "      --timeout-ms N    a worker silent this long loses its tiles (default %d)\n"
            "      --min-workers N   hand out no tile before N workers are in (default 1): a\n"
            "                     job starts on the whole farm, not on the first to connect\n"
            "      --resume       skip complete outputs and take back the tiles the journal\n"
            "                     (OUTDIR/.tessera-journal) holds: after a crash, run the same\n"
            "                     command with --resume; workers reconnect by themselves\n"
            "      --round, --backfaces, --stats, --video, --fps, -q, -v:\n"
            "                     as for tessera render\n"
            "      --status FILE  rewrite a JSON progress status every second\n"
            "  -h, --help         this text\n",
            COORD_DEFAULT_BIND, CMD_DEFAULT_TILE, COORD_HEARTBEAT_MS, COORD_TIMEOUT_MS);
}

int cmd_coordinator(int argc, char **argv)
{
    struct s_job_opts jo;
    s_job_defaults(&jo);
    int rc = s_parse_job_opts("coordinator", argc, argv, &jo, s_coord_help);
    if (rc >= 0)
        return rc;
    return s_run_job("coordinator", &jo, argc, argv, 0);
}

/* ---- worker ---------------------------------------------------------------------- */

static void s_worker_help(FILE *f)
{
    fprintf(f,
            "usage: tessera worker --connect ENDPOINT [-j THREADS] [--name NAME]\n"
            "                      [--cache DIR] [--key FILE --server-key KEY] [--insecure] [-v]\n"
            "\n"
            "Renders tiles for a coordinator on all cores. Waits for the coordinator if it is\n"
            "not there yet, reconnects if it goes away, and serves one job after another\n"
            "until stopped with SIGINT or SIGTERM. Exits 1 when the coordinator refuses its\n"
            "key (or --server-key is wrong) three times in a row.\n"
            "\n"
            "options:\n"
            "      --connect EP   the coordinator's endpoint (e.g. tcp://host:5555)\n"
            "  -j, --threads N    render threads (default: all cores, here %d)\n"
            "      --name NAME    shown by the coordinator (default: host:pid)\n"
            "      --cache DIR    keep received scene files under DIR (by content hash) so a\n"
            "                     restarted worker need not fetch them again\n"
            "      --key FILE     this worker's CURVE key pair (tessera keygen); its .pub goes\n"
            "                     on the coordinator's --allow list\n"
            "      --server-key K the coordinator's public key (a .pub file or the key): the\n"
            "                     worker talks to nobody else; all traffic is encrypted\n"
            "      --insecure     plain text to a coordinator on another machine (not needed\n"
            "                     for 127.0.0.1, ipc:// and inproc://)\n"
            "      --patience S   after S seconds with no coordinator (default 30), try to\n"
            "                     connect 2-4 times a second instead of 40\n"
            "  -v, --verbose      log session events\n"
            "  -h, --help         this text\n",
            cmd_cpu_count());
}

int cmd_worker(int argc, char **argv)
{
    static const struct option opts[] = {
        {"connect", required_argument, NULL, O_CONNECT},
        {"threads", required_argument, NULL, 'j'},
        {"name", required_argument, NULL, O_NAME},
        {"cache", required_argument, NULL, O_CACHE},
        {"verbose", no_argument, NULL, 'v'},
        {"help", no_argument, NULL, 'h'},
        {"key", required_argument, NULL, O_KEY},
        {"server-key", required_argument, NULL, O_SERVER_KEY},
        {"insecure", no_argument, NULL, O_INSECURE},
        {"patience", required_argument, NULL, O_PATIENCE},
        {NULL, 0, NULL, 0},
    };
    const char *key_path = NULL, *server_key = NULL;
    int insecure = 0, verbose = 0;
    struct worker_opts wo;
    memset(&wo, 0, sizeof wo);
    long threads = cmd_cpu_count();
    int c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":j:vh", opts, NULL)) != -1) {
        switch (c) {
        case O_CONNECT:
            wo.endpoint = optarg;
            break;
        case 'j':
            if (cmd_parse_int(optarg, 1, RENDER_MAX_THREADS, &threads))
                return s_usage_error("worker", "-j takes a thread count 1..1024, not '%s'", optarg);
            break;
        case O_NAME:
            wo.name = optarg;
            break;
        case O_CACHE:
            wo.cache_dir = optarg;
            break;
        case O_KEY:
            key_path = optarg;
            break;
        case O_SERVER_KEY:
            server_key = optarg;
            break;
        case O_INSECURE:
            insecure = 1;
            break;
        case O_PATIENCE: {
            long sec;
            if (cmd_parse_int(optarg, 1, RENDER_MAX_PATIENCE_S, &sec))
                return s_usage_error("worker", "--patience takes seconds 1..86400, not '%s'",
                                     optarg);
            wo.patient_after_ms = (double)sec * 1e3;
            break;
        }
        case 'v':
            verbose = 1;
            break;
        case 'h':
            s_worker_help(stdout);
            return 0;
        case ':':
            return s_usage_error("worker", "option '%s' needs a value", argv[optind - 1]);
        default:
            return s_usage_error("worker", "unknown option '%s'", argv[optind - 1]);
        }
    }
    if (optind < argc)
        return s_usage_error("worker", "unexpected argument '%s'", argv[optind]);
    if (!wo.endpoint)
        return s_usage_error("worker", "--connect ENDPOINT is required%s", "");
    if (!key_path != !server_key)
        return s_usage_error("worker", "--key and --server-key go together%s", "");
    if (!key_path && !insecure && !security_endpoint_is_local(wo.endpoint)) {
        fprintf(stderr,
                "tessera worker: %s is another machine: give --key and --server-key (see "
                "tessera keygen --help) so the traffic is encrypted and the coordinator "
                "verified, or --insecure for plain text\n",
                wo.endpoint);
        return 2;
    }
    struct security_keypair key;
    char spub[SECURITY_Z85_LEN + 1];
    if (key_path) {
        struct diag kd;
        diag_clear(&kd);
        if (security_read_keypair(key_path, &key, &kd) != 0 ||
            security_read_public(server_key, spub, &kd) != 0) {
            s_print_diag("worker", &kd);
            return diag_exit_status(kd.code);
        }
        wo.key = &key;
        wo.server_key = spub;
    }
    wo.threads = (int)threads;
    wo.stop = &cmd_stop;
    wo.warm = 1; /* a standalone worker: its first job as fast as the rest */
    cmd_catch_signals();
    progress_install(0);
    log_set_level(verbose ? LOG_INFO : LOG_WARN);
    void *zctx = zmq_ctx_new();
    if (!zctx) {
        fprintf(stderr, "tessera worker: cannot create a ZeroMQ context\n");
        return 1;
    }
    struct diag d;
    diag_clear(&d);
    int rc = worker_run(zctx, &wo, &d);
    zmq_ctx_term(zctx);
    if (rc) {
        s_print_diag("worker", &d);
        return diag_exit_status(rc);
    }
    return 0;
}
