/* tests/test_pool.c: worker/pool.h: jobs pushed come back popped, rendered
 * exactly as integrator_render_tile renders them; a job without a buffer
 * renders into its thread's own, which `after` sees, which the next job on
 * that thread reuses (no buffer per queued job), and which is NULL again when
 * the job is popped. */
#include <stdio.h>
#include <string.h>

#include "core/integrator.h"
#include "core/scene.h"
#include "core/scene_file.h"
#include "tests/test.h"
#include "worker/pool.h"

static const char s_xml[] =
    "<Scene><MaxRecursionDepth>2</MaxRecursionDepth><BackgroundColor>10 20 30</BackgroundColor>"
    "<Cameras><Camera id=\"1\"><Position>0 0 3</Position><Gaze>0 0 -1</Gaze><Up>0 1 0</Up>"
    "<NearPlane>-1 1 -1 1</NearPlane><NearDistance>1</NearDistance>"
    "<ImageResolution>40 30</ImageResolution><ImageName>p.png</ImageName></Camera></Cameras>"
    "<Lights><AmbientLight>20 20 20</AmbientLight><PointLight id=\"1\"><Position>2 3 3</Position>"
    "<Intensity>9000 9000 9000</Intensity></PointLight></Lights><Materials>"
    "<Material id=\"1\"><AmbientReflectance>1 1 1</AmbientReflectance>"
    "<DiffuseReflectance>0.7 0.4 0.2</DiffuseReflectance><SpecularReflectance>0.3 0.3 0.3"
    "</SpecularReflectance><PhongExponent>10</PhongExponent></Material></Materials>"
    "<VertexData>0 0 0</VertexData><Objects><Sphere id=\"1\"><Material>1</Material>"
    "<Center>1</Center><Radius>0.8</Radius></Sphere></Objects></Scene>";

#define NJOBS 6
#define W 40
#define H 5 /* six bands of the 40x30 image */

struct s_seen {
    const float *buf;      /* the buffer `after` was given */
    float copy[3 * W * H]; /* what was in it */
};

static void s_after(struct pool_job *j)
{
    struct s_seen *seen = j->user;
    seen->buf = j->rgb;
    memcpy(seen->copy, j->rgb, sizeof seen->copy);
}

/* The test scene, committed; NULL (with a message) on failure. */
static struct scene *s_scene(void)
{
    struct diag d;
    diag_clear(&d);
    struct scene *s = scene_file_parse(s_xml, sizeof s_xml - 1, "test", NULL, NULL, &d);
    if (s && scene_commit(s, 1, &d) != 0)
        scene_destroy(&s);
    if (!s)
        fprintf(stderr, "  test scene: %s\n", d.msg);
    return s;
}

TEST(jobs_without_a_buffer_use_the_threads_own)
{
    struct scene *s = s_scene();
    REQUIRE(s != NULL);
    struct pool *p = pool_new(1); /* one thread: every job runs on it */
    REQUIRE(p != NULL);
    struct pool_job jobs[NJOBS];
    static struct s_seen seen[NJOBS];
    memset(jobs, 0, sizeof jobs);
    for (int k = 0; k < NJOBS; k++) {
        jobs[k].scene = s;
        jobs[k].tile = (struct integrator_tile){0, 0, k * H, W, H, INTEGRATOR_CULL_BACK};
        jobs[k].after = s_after;
        jobs[k].user = &seen[k];
        pool_push(p, &jobs[k]); /* all queued at once */
    }
    for (int k = 0; k < NJOBS; k++) {
        struct pool_job *j = pool_pop(p, 10000);
        REQUIRE(j != NULL);
        CHECK(j->rgb == NULL); /* the thread's buffer is not the job's */
    }
    static float want[3 * W * H];
    for (int k = 0; k < NJOBS; k++) {
        CHECK(seen[k].buf != NULL);
        CHECK(seen[k].buf == seen[0].buf); /* one buffer, reused */
        struct integrator_stats st = {0, 0, 0};
        integrator_render_tile(s, &jobs[k].tile, want, &st);
        CHECK(memcmp(want, seen[k].copy, sizeof want) == 0);
    }
    pool_destroy(&p);
    scene_destroy(&s);
}

TEST(a_callers_buffer_is_kept)
{
    struct scene *s = s_scene();
    REQUIRE(s != NULL);
    struct pool *p = pool_new(2);
    REQUIRE(p != NULL);
    static float mine[3 * W * H], want[3 * W * H];
    struct pool_job j;
    memset(&j, 0, sizeof j);
    j.scene = s;
    j.tile = (struct integrator_tile){0, 0, 10, W, H, INTEGRATOR_CULL_BACK};
    j.rgb = mine;
    pool_push(p, &j);
    REQUIRE(pool_pop(p, 10000) == &j);
    CHECK(j.rgb == mine);
    struct integrator_stats st = {0, 0, 0};
    integrator_render_tile(s, &j.tile, want, &st);
    CHECK(memcmp(want, mine, sizeof want) == 0);
    pool_destroy(&p);
    scene_destroy(&s);
}

TEST_MAIN(RUN(jobs_without_a_buffer_use_the_threads_own); RUN(a_callers_buffer_is_kept))
