/* cmd/render.c: `tessera render`: every camera of every scene to PNG.
 *
 * Scenes are rendered one after another; a scene that fails (bad XML, a
 * missing PLY, an unwritable output) is reported in one line and the next
 * scene still renders. The tiles of all cameras of a scene go through one
 * render pool, at most RENDER_TILES_IN_FLIGHT per thread at a time, and each
 * image is written as soon as its last tile is in. */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cmd/cmd.h"
#include "cmd/progress.h"
#include "core/accel.h"
#include "core/diag.h"
#include "core/fileio.h"
#include "core/film.h"
#include "core/integrator.h"
#include "core/scene.h"
#include "core/scene_xml.h"
#include "core/xmalloc.h"
#include "worker/pool.h"

#define RENDER_DEFAULT_TILE 32
#define RENDER_MAX_TILE 4096
#define RENDER_MAX_THREADS 1024
/* Tiles queued per render thread: enough that no thread waits for the main
 * thread, few enough that buffers stay small. */
#define RENDER_TILES_IN_FLIGHT 4

static void s_help(FILE *f)
{
    fprintf(f,
            "usage: tessera render [-o OUTDIR] [-j THREADS] [--tile N] [--stats FILE] SCENE.xml...\n"
            "\n"
            "Renders every camera of every scene given, one PNG per camera, named by the\n"
            "camera's ImageName, into OUTDIR. A scene that fails is reported and the\n"
            "others still render.\n"
            "\n"
            "options:\n"
            "  -o, --output DIR   output folder (default: the current folder; created if missing)\n"
            "  -j, --threads N    render threads (default: all cores, here %d)\n"
            "      --tile N       tile side in pixels, 1..%d (default %d); the image is the same\n"
            "                     for every tile size\n"
            "      --stats FILE   write JSON timings per scene: parse, build and render ms,\n"
            "                     triangles, rays traced\n"
            "      --round MODE   8-bit conversion: 'down' (default; truncation, as the official\n"
            "                     reference images do) or 'nearest' (as the HW1 text says)\n"
            "      --backfaces M  'cull' (default; as the official reference images were made:\n"
            "                     camera, reflection and refraction rays skip triangles seen\n"
            "                     from behind, except inside a dielectric; shadow rays never)\n"
            "                     or 'keep' (every triangle is two-sided)\n"
            "  -q, --quiet        no progress bar\n"
            "  -h, --help         this text\n"
            "\n"
            "exit status: 0 all scenes rendered, 2 bad input or usage, 1 other failure\n",
            cmd_cpu_count(), RENDER_MAX_TILE, RENDER_DEFAULT_TILE);
}

struct s_image {
    struct film *film;
    char path[4096];
    int tiles_left;
    int written;
};

struct s_scene_stats {
    const char *file;
    int ok;
    double parse_ms, build_ms, render_ms;
    uint64_t triangles, unique_triangles;
    uint64_t accel_bytes;
    struct integrator_stats rays;
    int images;
};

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

static int s_write_stats(const char *path, const struct s_scene_stats *st, int n, int threads,
                         struct diag *d)
{
    struct fileio_tmp t;
    if (fileio_tmp_open(&t, path, d))
        return -1;
    FILE *f = t.f;
    fprintf(f, "{\n  \"threads\": %d,\n  \"isa\": \"%s\",\n  \"scenes\": [\n", threads, accel_isa());
    for (int i = 0; i < n; i++) {
        const struct s_scene_stats *s = &st[i];
        fprintf(f, "    {\"file\": ");
        s_json_str(f, s->file);
        fprintf(f,
                ", \"ok\": %s, \"parse_ms\": %.3f, \"build_ms\": %.3f, \"render_ms\": %.3f, "
                "\"total_ms\": %.3f, \"images\": %d, \"triangles\": %llu, "
                "\"unique_triangles\": %llu, \"accel_bytes\": %llu, \"rays\": {\"primary\": %llu, "
                "\"secondary\": %llu, \"shadow\": %llu, \"total\": %llu}}%s\n",
                s->ok ? "true" : "false", s->parse_ms, s->build_ms, s->render_ms,
                s->parse_ms + s->build_ms + s->render_ms, s->images,
                (unsigned long long)s->triangles, (unsigned long long)s->unique_triangles,
                (unsigned long long)s->accel_bytes, (unsigned long long)s->rays.primary_rays,
                (unsigned long long)s->rays.secondary_rays,
                (unsigned long long)s->rays.shadow_rays,
                (unsigned long long)(s->rays.primary_rays + s->rays.secondary_rays +
                                     s->rays.shadow_rays),
                i + 1 < n ? "," : "");
    }
    fprintf(f, "  ]\n}\n");
    return fileio_tmp_commit(&t, d);
}

static void s_report(struct progress *pg, const struct diag *d)
{
    char line[DIAG_FILE_MAX + DIAG_MSG_MAX + 16];
    diag_format(d, line, sizeof line);
    progress_clear(pg);
    fprintf(stderr, "tessera: %s\n", line);
}

/* Renders one scene; returns 0 or a DIAG code (already reported). */
static int s_render_scene(const char *file, const char *outdir, int tile, int rounding,
                          int cull, struct pool *pool,
                          struct progress *pg, struct s_scene_stats *st, char ***written,
                          int *nwritten)
{
    struct diag d;
    diag_clear(&d);
    st->file = file;
    double t0 = progress_now_ms();
    struct scene *s = scene_xml_load_file(file, &d);
    double t1 = progress_now_ms();
    st->parse_ms = t1 - t0;
    if (!s) {
        s_report(pg, &d);
        return d.code;
    }
    s->cull_backfaces = cull;
    if (scene_commit(s, pool_threads(pool), &d) != 0) {
        s_report(pg, &d);
        scene_destroy(&s);
        return d.code;
    }
    double t2 = progress_now_ms();
    st->build_ms = t2 - t1;
    st->triangles = s->stats.triangles;
    st->unique_triangles = s->stats.unique_triangles;
    st->accel_bytes = s->stats.accel_bytes;

    int ncam = s->ncameras;
    struct s_image *img = xcalloc((size_t)ncam, sizeof *img);
    long long total = 0;
    int rc = 0;
    for (int c = 0; c < ncam && !rc; c++) {
        const struct camera *cam = &s->cameras[c];
        snprintf(img[c].path, sizeof img[c].path, "%s/%s", outdir, cam->image_name);
        for (int k = 0; k < *nwritten && !rc; k++)
            if (!strcmp((*written)[k], img[c].path)) {
                /* one line per failing scene: the first clash is reported */
                diag_set(&d, DIAG_EINPUT, file, cam->line,
                         "ImageName '%s' of Camera %d was already written by an earlier scene",
                         cam->image_name, cam->id);
                s_report(pg, &d);
                rc = DIAG_EINPUT;
            }
        int tx = (cam->width + tile - 1) / tile, ty = (cam->height + tile - 1) / tile;
        img[c].tiles_left = tx * ty;
        total += (long long)tx * ty;
    }
    if (rc) {
        free(img);
        scene_destroy(&s);
        return rc;
    }
    for (int c = 0; c < ncam; c++)
        img[c].film = film_new(s->cameras[c].width, s->cameras[c].height, rounding);

    int nslots = pool_threads(pool) * RENDER_TILES_IN_FLIGHT;
    struct pool_job *jobs = xcalloc((size_t)nslots, sizeof *jobs);
    float *bufs = xmallocarray((size_t)nslots * tile * tile, 3 * sizeof(float));
    struct pool_job **free_jobs = xmallocarray((size_t)nslots, sizeof *free_jobs);
    int nfree = nslots;
    for (int i = 0; i < nslots; i++) {
        jobs[i].rgb = &bufs[(size_t)i * tile * tile * 3];
        free_jobs[i] = &jobs[nslots - 1 - i];
    }
    /* next tile to hand out: camera, tile x, tile y */
    int cc = 0, cx = 0, cy = 0;
    long long done = 0;
    char label[64];
    const char *base = strrchr(file, '/');
    snprintf(label, sizeof label, "%.40s", base ? base + 1 : file);
    while (done < total) {
        while (nfree > 0 && cc < ncam) {
            const struct camera *cam = &s->cameras[cc];
            struct pool_job *j = free_jobs[--nfree];
            j->scene = s;
            j->tile.camera = cc;
            j->tile.x = cx * tile;
            j->tile.y = cy * tile;
            j->tile.w = cam->width - j->tile.x < tile ? cam->width - j->tile.x : tile;
            j->tile.h = cam->height - j->tile.y < tile ? cam->height - j->tile.y : tile;
            pool_push(pool, j);
            if (++cx * tile >= cam->width) {
                cx = 0;
                if (++cy * tile >= cam->height) {
                    cy = 0;
                    cc++;
                }
            }
        }
        struct pool_job *j = pool_pop(pool, -1);
        struct s_image *im = &img[j->tile.camera];
        film_put_tile(im->film, j->tile.x, j->tile.y, j->tile.w, j->tile.h, j->rgb);
        st->rays.primary_rays += j->stats.primary_rays;
        st->rays.secondary_rays += j->stats.secondary_rays;
        st->rays.shadow_rays += j->stats.shadow_rays;
        free_jobs[nfree++] = j;
        done++;
        if (--im->tiles_left == 0) {
            if (film_write_png(im->film, im->path, &d) != 0) {
                s_report(pg, &d);
                diag_clear(&d);
                rc = DIAG_EIO;
            } else {
                im->written = 1;
                st->images++;
                *written = xreallocarray(*written, (size_t)*nwritten + 1, sizeof **written);
                (*written)[(*nwritten)++] = xstrdup(im->path);
            }
            film_destroy(&im->film);
        }
        progress_update(pg, label, done, total, "tiles", NULL);
    }
    st->render_ms = progress_now_ms() - t2;
    progress_clear(pg);
    free(jobs);
    free(bufs);
    free(free_jobs);
    for (int c = 0; c < ncam; c++)
        film_destroy(&img[c].film);
    free(img);
    scene_destroy(&s);
    st->ok = rc == 0;
    return rc;
}

int cmd_render(int argc, char **argv)
{
    static const struct option opts[] = {
        {"output", required_argument, NULL, 'o'}, {"threads", required_argument, NULL, 'j'},
        {"tile", required_argument, NULL, 't'},   {"stats", required_argument, NULL, 's'},
        {"quiet", no_argument, NULL, 'q'},        {"help", no_argument, NULL, 'h'},
        {"round", required_argument, NULL, 'r'},  {"backfaces", required_argument, NULL, 'b'},
        {NULL, 0, NULL, 0},
    };
    const char *outdir = ".", *stats_path = NULL;
    long threads = cmd_cpu_count(), tile = RENDER_DEFAULT_TILE;
    int quiet = 0, c, rounding = FILM_TRUNCATE, cull = 1;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":o:j:qh", opts, NULL)) != -1) {
        switch (c) {
        case 'o':
            outdir = optarg;
            break;
        case 'j':
            if (cmd_parse_int(optarg, 1, RENDER_MAX_THREADS, &threads)) {
                fprintf(stderr, "tessera render: -j takes a thread count 1..%d, not '%s'\n",
                        RENDER_MAX_THREADS, optarg);
                return 2;
            }
            break;
        case 't':
            if (cmd_parse_int(optarg, 1, RENDER_MAX_TILE, &tile)) {
                fprintf(stderr, "tessera render: --tile takes a size 1..%d, not '%s'\n",
                        RENDER_MAX_TILE, optarg);
                return 2;
            }
            break;
        case 's':
            stats_path = optarg;
            break;
        case 'b':
            if (!strcmp(optarg, "cull"))
                cull = 1;
            else if (!strcmp(optarg, "keep"))
                cull = 0;
            else {
                fprintf(stderr, "tessera render: --backfaces takes 'cull' or 'keep', not '%s'\n",
                        optarg);
                return 2;
            }
            break;
        case 'r':
            if (!strcmp(optarg, "down"))
                rounding = FILM_TRUNCATE;
            else if (!strcmp(optarg, "nearest"))
                rounding = FILM_NEAREST;
            else {
                fprintf(stderr, "tessera render: --round takes 'down' or 'nearest', not '%s'\n",
                        optarg);
                return 2;
            }
            break;
        case 'q':
            quiet = 1;
            break;
        case 'h':
            s_help(stdout);
            return 0;
        case ':':
            fprintf(stderr, "tessera render: option '%s' needs a value\n", argv[optind - 1]);
            return 2;
        default:
            fprintf(stderr, "tessera render: unknown option '%s' (see tessera render --help)\n",
                    argv[optind - 1]);
            return 2;
        }
    }
    if (optind >= argc) {
        fprintf(stderr, "tessera render: no scene given (see tessera render --help)\n");
        return 2;
    }
    struct diag d;
    diag_clear(&d);
    if (fileio_mkdirs(outdir, &d) != 0) {
        char line[DIAG_MSG_MAX + DIAG_FILE_MAX];
        diag_format(&d, line, sizeof line);
        fprintf(stderr, "tessera render: %s\n", line);
        return 1;
    }
    struct pool *pool = pool_new((int)threads);
    if (!pool) {
        fprintf(stderr, "tessera render: cannot start render threads\n");
        return 1;
    }
    struct progress pg;
    progress_init(&pg, quiet ? -1 : 0);
    int nscenes = argc - optind;
    struct s_scene_stats *st = xcalloc((size_t)nscenes, sizeof *st);
    char **written = NULL;
    int nwritten = 0, status = 0;
    for (int i = 0; i < nscenes; i++) {
        int rc = s_render_scene(argv[optind + i], outdir, (int)tile, rounding, cull, pool, &pg,
                                &st[i], &written, &nwritten);
        if (rc) {
            int es = diag_exit_status(rc);
            status = status == 2 || es == 2 ? 2 : es;
        }
    }
    pool_destroy(&pool);
    if (stats_path && s_write_stats(stats_path, st, nscenes, (int)threads, &d) != 0) {
        char line[DIAG_MSG_MAX + DIAG_FILE_MAX];
        diag_format(&d, line, sizeof line);
        fprintf(stderr, "tessera render: %s\n", line);
        if (!status)
            status = 1;
    }
    for (int i = 0; i < nwritten; i++)
        free(written[i]);
    free(written);
    free(st);
    return status;
}
