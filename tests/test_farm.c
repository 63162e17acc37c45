/* tests/test_farm.c: the farm in one process: coord_run and worker_run over inproc://,
 * as `tessera render` runs them, but with the workers, tile sizes and stops a test
 * chooses. The images are the same bytes with one worker or three and at every tile
 * size; every tile is accepted exactly once; a job stopped half way keeps its journal
 * and --resume finishes it with the same bytes; a bad scene among good ones is left out
 * with its status while the others render. */
#include "coordinator/coordinator.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdint.h>
#include <zmq.h>

#include "base/fileio.h"
#include "base/log.h"
#include "base/xmalloc.h"
#include "coordinator/journal.h"
#include "tests/test.h"
#include "worker/worker.h"

/* Two cameras over a sphere, a triangle and a plane: a few hundred tiles. */
static const char s_scene[] =
    "<Scene><MaxRecursionDepth>2</MaxRecursionDepth><BackgroundColor>10 20 30</BackgroundColor>"
    "<Cameras><Camera id=\"1\"><Position>0 1 4</Position><Gaze>0 -0.2 -1</Gaze><Up>0 1 0</Up>"
    "<NearPlane>-1 1 -0.75 0.75</NearPlane><NearDistance>1</NearDistance>"
    "<ImageResolution>160 120</ImageResolution><ImageName>front.png</ImageName></Camera>"
    "<Camera id=\"2\"><Position>3 1 2</Position><Gaze>-0.8 -0.2 -0.6</Gaze><Up>0 1 0</Up>"
    "<NearPlane>-1 1 -1 1</NearPlane><NearDistance>1</NearDistance>"
    "<ImageResolution>96 96</ImageResolution><ImageName>side.png</ImageName></Camera></Cameras>"
    "<Lights><AmbientLight>20 20 20</AmbientLight><PointLight id=\"1\"><Position>2 4 3</Position>"
    "<Intensity>30000 30000 30000</Intensity></PointLight></Lights><Materials>"
    "<Material id=\"1\"><AmbientReflectance>1 1 1</AmbientReflectance><DiffuseReflectance>0.7 0.3 "
    "0.2</DiffuseReflectance><SpecularReflectance>0.5 0.5 0.5</SpecularReflectance>"
    "<PhongExponent>30</PhongExponent></Material><Material id=\"2\" type=\"mirror\">"
    "<AmbientReflectance>0.1 0.1 0.1</AmbientReflectance><DiffuseReflectance>0.2 0.2 0.2"
    "</DiffuseReflectance><SpecularReflectance>0.3 0.3 0.3</SpecularReflectance>"
    "<MirrorReflectance>0.6 0.6 0.6</MirrorReflectance></Material></Materials>"
    "<VertexData>0 0.5 0 -5 -0.5 -5 5 -0.5 -5 5 -0.5 5 -5 -0.5 5</VertexData><Objects>"
    "<Sphere id=\"1\"><Material>1</Material><Center>1</Center><Radius>0.7</Radius></Sphere>"
    "<Mesh id=\"1\"><Material>2</Material><Faces>2 3 4 2 4 5</Faces></Mesh></Objects></Scene>";

struct s_wthread {
    pthread_t th;
    void *zctx;
    char endpoint[64];
    char name[16];
    int threads;
    atomic_int stop;
    int rc;
};

static void *s_worker_main(void *arg)
{
    struct s_wthread *t = arg;
    struct worker_opts o;
    memset(&o, 0, sizeof o);
    o.endpoint = t->endpoint;
    o.threads = t->threads;
    o.name = t->name;
    o.stop = &t->stop;
    struct diag d;
    diag_clear(&d);
    t->rc = worker_run(t->zctx, &o, &d);
    return NULL;
}

/* A job of `scenes` into outdir with `nworkers` in-process workers; *stop, when
 * not NULL, is the job's stop flag. Returns coord_run's result; *rep is filled. */
static int s_job(const char *outdir, char *const *scenes, int nscenes, int nworkers, int tile,
                 int resume, atomic_int *stop, struct coord_report *rep)
{
    void *zctx = zmq_ctx_new();
    char ep[64];
    static int jobs;
    snprintf(ep, sizeof ep, "inproc://test-farm-%d", jobs++);
    const char *binds[1] = {ep};
    struct coord_opts co;
    memset(&co, 0, sizeof co);
    co.binds = binds;
    co.nbinds = 1;
    co.outdir = outdir;
    co.tile = tile;
    co.tile_flags = PROTO_TILE_CULL;
    co.heartbeat_ms = COORD_HEARTBEAT_MS;
    co.timeout_ms = COORD_TIMEOUT_MS;
    co.min_workers = (uint32_t)nworkers; /* the job starts on all of them */
    co.resume = resume;
    co.stop = stop;
    struct s_wthread w[4];
    memset(w, 0, sizeof w);
    for (int i = 0; i < nworkers; i++) {
        w[i].zctx = zctx;
        snprintf(w[i].endpoint, sizeof w[i].endpoint, "%s", ep);
        snprintf(w[i].name, sizeof w[i].name, "w%d", i);
        w[i].threads = 1 + i % 2;
        pthread_create(&w[i].th, NULL, s_worker_main, &w[i]);
    }
    memset(rep, 0, sizeof *rep);
    rep->scenes = xcalloc((size_t)nscenes, sizeof *rep->scenes);
    struct diag d;
    diag_clear(&d);
    int rc = coord_run(zctx, &co, scenes, nscenes, rep, &d);
    for (int i = 0; i < nworkers; i++) {
        w[i].stop = 1;
        pthread_join(w[i].th, NULL);
        CHECK_INT(w[i].rc, 0);
    }
    zmq_ctx_term(zctx);
    return rc;
}

static void s_job_done(struct coord_report *rep)
{
    free(rep->scenes);
    coord_report_release(rep);
}

static int s_same_file(const char *a, const char *b)
{
    char *x, *y;
    size_t nx, ny;
    struct diag d;
    diag_clear(&d);
    if (fileio_read_all(a, FILEIO_MAX_READ, &x, &nx, &d) != 0)
        return 0;
    if (fileio_read_all(b, FILEIO_MAX_READ, &y, &ny, &d) != 0) {
        free(x);
        return 0;
    }
    int same = nx == ny && !memcmp(x, y, nx);
    free(x);
    free(y);
    return same;
}

static char *s_write_scene(const char *dir)
{
    char *path = xmalloc(4096);
    snprintf(path, 4096, "%s/farm.xml", dir);
    FILE *f = fopen(path, "w");
    fputs(s_scene, f);
    fclose(f);
    return path;
}

TEST_NO_LEAK(farm_images_are_the_same_bytes_for_any_workers_and_tile_size)
{
    log_set_level(LOG_ERROR);
    char *dir = test_tmpdir("farm");
    REQUIRE(dir);
    char *scene = s_write_scene(dir);
    static const int runs[][2] = {{1, 64}, {3, 7}, {2, 1000}, {3, 1}}; /* workers, tile */
    char first[4096];
    for (int r = 0; r < 4; r++) {
        char out[4096];
        snprintf(out, sizeof out, "%s/out%d", dir, r);
        struct coord_report rep;
        CHECK_INT(s_job(out, &scene, 1, runs[r][0], runs[r][1], 0, NULL, &rep), 0);
        CHECK_INT(rep.status, 0);
        CHECK_INT(rep.scenes[0].images, 2);
        CHECK_INT(rep.tiles_rendered, rep.tiles_total); /* every tile exactly once */
        CHECK_INT(rep.violations, 0);
        CHECK_INT(rep.worker_faults, 0);
        CHECK_INT(rep.sessions, runs[r][0]);
        s_job_done(&rep);
        if (r == 0) {
            snprintf(first, sizeof first, "%s", out);
            continue;
        }
        static const char *const names[2] = {"front.png", "side.png"};
        for (int k = 0; k < 2; k++) {
            char a[8192], b[8192];
            snprintf(a, sizeof a, "%s/%s", first, names[k]);
            snprintf(b, sizeof b, "%s/%s", out, names[k]);
            CHECK(s_same_file(a, b));
        }
    }
    free(scene);
    test_rmtree(&dir);
}

/* The lines said, kept for a test to read. */
static char s_said[4][512];
static int s_nsaid;

static void s_keep_line(void *ctx, int level, const char *line)
{
    (void)ctx, (void)level;
    if (s_nsaid < 4)
        snprintf(s_said[s_nsaid], sizeof s_said[0], "%s", line);
    s_nsaid++;
}

/* A watcher that stops the job once some of it is done. */
struct s_stopper {
    const char *journal;
    atomic_int *stop;
    pthread_t th;
};

static void *s_stopper_main(void *arg)
{
    struct s_stopper *s = arg;
    for (int i = 0; i < 20000 && !*s->stop; i++) {
        if (access(s->journal, F_OK) == 0) { /* a tile is journaled: half way enough */
            *s->stop = 1;
            break;
        }
        usleep(100);
    }
    return NULL;
}

TEST_NO_LEAK(farm_a_stopped_job_keeps_its_journal_and_resume_finishes_it_the_same)
{
    log_set_level(LOG_ERROR);
    char *dir = test_tmpdir("farm");
    REQUIRE(dir);
    char *scene = s_write_scene(dir);
    char ref[4096], out[4096], journal[4200];
    snprintf(ref, sizeof ref, "%s/ref", dir);
    snprintf(out, sizeof out, "%s/out", dir);
    snprintf(journal, sizeof journal, "%s/%s", out, JOURNAL_NAME);
    struct coord_report rep;
    CHECK_INT(s_job(ref, &scene, 1, 1, 4, 0, NULL, &rep), 0);
    s_job_done(&rep);
    s_nsaid = 0;
    log_set_sink(s_keep_line, NULL, NULL, NULL);
    atomic_int stop = 0;
    struct s_stopper st = {journal, &stop, 0};
    pthread_create(&st.th, NULL, s_stopper_main, &st);
    CHECK_INT(s_job(out, &scene, 1, 1, 4, 0, &stop, &rep), 0);
    pthread_join(st.th, NULL);
    int stopped_early = rep.status == 1;
    uint64_t total = rep.tiles_total;
    s_job_done(&rep);
    if (stopped_early) { /* (on a fast machine the job may end before the stop) */
        CHECK(access(journal, F_OK) == 0);
        CHECK_INT(s_nsaid, 1);
        CHECK_CONTAINS(s_said[0], "tessera: stopped: ");
    }
    s_nsaid = 0;
    CHECK_INT(s_job(out, &scene, 1, 2, 4, 1, NULL, &rep), 0);
    CHECK_INT(rep.status, 0);
    CHECK_INT(rep.tiles_rendered + rep.tiles_restored, rep.tiles_total); /* the rest, once */
    if (stopped_early)
        CHECK(rep.tiles_restored > 0 || rep.skipped > 0);
    CHECK(rep.tiles_total <= total);
    s_job_done(&rep);
    log_set_sink(NULL, NULL, NULL, NULL);
    CHECK_INT(s_nsaid, 1);
    CHECK_CONTAINS(s_said[0], "tessera: resuming: ");
    CHECK(access(journal, F_OK) != 0); /* a finished job leaves no journal */
    static const char *const names[2] = {"front.png", "side.png"};
    for (int k = 0; k < 2; k++) {
        char a[8192], b[8192];
        snprintf(a, sizeof a, "%s/%s", ref, names[k]);
        snprintf(b, sizeof b, "%s/%s", out, names[k]);
        CHECK(s_same_file(a, b));
    }
    free(scene);
    test_rmtree(&dir);
}

TEST_NO_LEAK(farm_a_bad_scene_is_left_out_and_the_others_render)
{
    log_set_level(LOG_ERROR);
    s_nsaid = 0;
    log_set_sink(s_keep_line, NULL, NULL, NULL);
    char *dir = test_tmpdir("farm");
    REQUIRE(dir);
    char *good = s_write_scene(dir);
    char bad[4096];
    snprintf(bad, sizeof bad, "%s/bad.xml", dir);
    FILE *f = fopen(bad, "w");
    fputs("<Scene><Cameras></Cameras></Scene>", f);
    fclose(f);
    char out[4096];
    snprintf(out, sizeof out, "%s/out", dir);
    char *scenes[2] = {bad, good};
    struct coord_report rep;
    CHECK_INT(s_job(out, scenes, 2, 2, 32, 0, NULL, &rep), 0);
    CHECK_INT(rep.status, 2);
    CHECK_INT(rep.scenes[0].ok, 0);
    CHECK_INT(rep.scenes[1].ok, 1);
    CHECK_INT(rep.scenes[1].images, 2);
    CHECK_INT(rep.tiles_rendered, rep.tiles_total);
    s_job_done(&rep);
    log_set_sink(NULL, NULL, NULL, NULL);
    CHECK_INT(s_nsaid, 1); /* the bad scene, in one line */
    CHECK_CONTAINS(s_said[0], "bad.xml");
    free(good);
    test_rmtree(&dir);
}

TEST_MAIN(RUN(farm_images_are_the_same_bytes_for_any_workers_and_tile_size);
          RUN(farm_a_stopped_job_keeps_its_journal_and_resume_finishes_it_the_same);
          RUN(farm_a_bad_scene_is_left_out_and_the_others_render))
