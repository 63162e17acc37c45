/* bench/plain.c: the baseline for the single-process mode's overhead: a plain
 * multi-threaded renderer with no ZeroMQ, no protocol, no coordinator.
 *
 *   plain [-j THREADS] [--tile N] -o OUTDIR SCENE.xml...
 *
 * Loads and commits each scene, then THREADS threads take tiles from an
 * atomic counter, call integrator_render_tile and store the quantised tile in
 * the image; each image is written when the threads are done. It does what
 * `tessera render` does minus the messaging, so bench/farm.sh can compare the
 * two (the images must be byte-identical). Prints one line per scene:
 *   PLAIN file=F wall_ms=X */
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "base/xmalloc.h"
#include "core/film.h"
#include "core/integrator.h"
#include "core/scene.h"
#include "core/scene_file.h"

struct s_tile {
    int camera, x, y, w, h;
};

struct s_job {
    const struct scene *s;
    struct s_tile *tiles;
    int ntiles, tile;
    atomic_int next;
    struct film **films;
    pthread_mutex_t mu;
};

static double s_now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

static void *s_thread(void *arg)
{
    struct s_job *j = arg;
    float *buf = xmallocarray((size_t)j->tile * j->tile, 3 * sizeof(float));
    struct integrator_stats st = {0, 0, 0};
    for (;;) {
        int i = atomic_fetch_add(&j->next, 1);
        if (i >= j->ntiles)
            break;
        const struct s_tile *t = &j->tiles[i];
        struct integrator_tile it = {t->camera, t->x, t->y, t->w, t->h, INTEGRATOR_CULL_BACK};
        integrator_render_tile(j->s, &it, buf, &st);
        /* tiles are disjoint; the film's bookkeeping is not thread-safe */
        pthread_mutex_lock(&j->mu);
        film_put_tile(j->films[t->camera], t->x, t->y, t->w, t->h, buf);
        pthread_mutex_unlock(&j->mu);
    }
    free(buf);
    return NULL;
}

int main(int argc, char **argv)
{
    int threads = 2, tile = 32, first = 0;
    const char *outdir = ".";
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "-j") && i + 1 < argc)
            threads = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--tile") && i + 1 < argc)
            tile = atoi(argv[++i]);
        else if (!strcmp(argv[i], "-o") && i + 1 < argc)
            outdir = argv[++i];
        else {
            first = i;
            break;
        }
    }
    if (!first || threads < 1 || threads > 256 || tile < 1) {
        fprintf(stderr, "usage: plain [-j THREADS] [--tile N] -o OUTDIR SCENE.xml...\n");
        return 2;
    }
    int status = 0;
    for (int a = first; a < argc; a++) {
        double t0 = s_now_ms();
        struct diag d;
        diag_clear(&d);
        struct scene *s = scene_file_load(argv[a], &d);
        if (!s || scene_commit(s, threads, &d) != 0) {
            char msg[DIAG_FILE_MAX + DIAG_MSG_MAX];
            diag_format(&d, msg, sizeof msg);
            fprintf(stderr, "plain: %s\n", msg);
            scene_destroy(&s);
            status = 2;
            continue;
        }
        struct s_job j;
        memset(&j, 0, sizeof j);
        j.s = s;
        j.tile = tile;
        pthread_mutex_init(&j.mu, NULL);
        j.films = xcalloc((size_t)s->ncameras, sizeof *j.films);
        for (int c = 0; c < s->ncameras; c++) {
            const struct camera *cam = &s->cameras[c];
            j.films[c] = film_new(cam->width, cam->height, FILM_TRUNCATE);
            for (int y = 0; y < cam->height; y += tile)
                for (int x = 0; x < cam->width; x += tile) {
                    j.tiles = xreallocarray(j.tiles, (size_t)j.ntiles + 1, sizeof *j.tiles);
                    struct s_tile *t = &j.tiles[j.ntiles++];
                    t->camera = c, t->x = x, t->y = y;
                    t->w = cam->width - x < tile ? cam->width - x : tile;
                    t->h = cam->height - y < tile ? cam->height - y : tile;
                }
        }
        pthread_t th[256];
        for (int i = 1; i < threads; i++)
            pthread_create(&th[i], NULL, s_thread, &j);
        s_thread(&j);
        for (int i = 1; i < threads; i++)
            pthread_join(th[i], NULL);
        for (int c = 0; c < s->ncameras; c++) {
            char path[4096];
            snprintf(path, sizeof path, "%s/%s", outdir, s->cameras[c].image_name);
            if (film_write_png(j.films[c], path, &d) != 0)
                status = 1;
            film_destroy(&j.films[c]);
        }
        printf("PLAIN file=%s wall_ms=%.3f\n", argv[a], s_now_ms() - t0);
        free(j.films);
        free(j.tiles);
        pthread_mutex_destroy(&j.mu);
        scene_destroy(&s);
    }
    return status;
}
