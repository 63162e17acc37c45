/* bench/bvh.c: Tessera's BVH build time and ray throughput on a PLY mesh,
 * measured on exactly the rays that ../shared/tools/embree-bench traces, so
 * the two can be run side by side and compared (bench/bvh-vs-embree.sh).
 *
 *   bvh FILE.ply [--res WxH] [--threads 1,2] [--passes 5] [--build-reps 3]
 *       [--cam px py pz gx gy gz ux uy uz fovy] [--light x y z] [--isa sse2|avx2]
 *
 * The ray definitions follow embree-bench's README and source (written again
 * here, not copied):
 *   camera   pinhole; --cam takes position, gaze POINT, up and vertical FoV in
 *            degrees. Default: on +z looking at the bounding-box centre, +y up,
 *            FoV 45, framing the box front face with a 5% margin.
 *   primary  one closest-hit ray per pixel centre, t in [0, inf).
 *   shadow   for every primary hit p, one any-hit ray towards the light with
 *            t in [eps, |light - p| - eps]; count = rays occluded.
 *   diffuse  for every primary hit, one closest-hit ray in a cosine-weighted
 *            direction about the geometric normal facing the ray, from a fixed
 *            per-pixel hash, t in [eps, inf); count = hits.
 *   eps      1e-4 x half the bounding-box diagonal; light default: camera
 *            position + 0.7 d (right + up), d = camera-target distance.
 * Threads take image rows from an atomic counter; FTZ/DAZ are set in every
 * thread as embree-bench does. Each kernel runs one untimed warm-up pass and
 * --passes timed passes; the median is reported.
 *
 * Output, one line per figure:
 *   RESULT mesh=NAME tris=N threads=T build_ms=X bytes_per_tri=Y ...
 *   RESULT mesh=NAME threads=T kernel=primary|shadow|diffuse rays=N mrays=X
 *          count=N checksum=X                  (checksum = sum of hit distances) */
#include <math.h>
#include <pmmintrin.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <xmmintrin.h>

#include "base/xmalloc.h"
#include "core/accel.h"
#include "core/bvh.h"
#include "core/mesh.h"
#include "core/ply.h"

#define BENCH_MAX_THREADS 64

static double s_now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

struct s_cam {
    int w, h;
    vec3 pos, fwd, right, up; /* right and up scaled by tan(fov/2) (and aspect) */
    vec3 target;
};

static void s_cam_setup(struct s_cam *c, int w, int h, vec3 pos, vec3 target, vec3 up,
                        float fovy_deg)
{
    c->w = w;
    c->h = h;
    c->pos = pos;
    c->target = target;
    c->fwd = vec3_normalize(vec3_sub(target, pos));
    vec3 r = vec3_normalize(vec3_cross(c->fwd, up));
    vec3 u = vec3_cross(r, c->fwd);
    float th = tanf(fovy_deg * (float)M_PI / 360.0f);
    c->right = vec3_scale(r, th * (float)w / (float)h);
    c->up = vec3_scale(u, th);
}

static vec3 s_cam_dir(const struct s_cam *c, int x, int y)
{
    float u = (((float)x + 0.5f) / (float)c->w) * 2.0f - 1.0f;
    float v = 1.0f - (((float)y + 0.5f) / (float)c->h) * 2.0f;
    return vec3_normalize(
        vec3_add(c->fwd, vec3_add(vec3_scale(c->right, u), vec3_scale(c->up, v))));
}

/* A 32-bit integer hash with good avalanche (the "lowbias32" constants of
 * C. Wellons' hash-prospector), the per-pixel seed of the diffuse rays. */
static uint32_t s_hash32(uint32_t x)
{
    x ^= x >> 16;
    x *= 0x7feb352dU;
    x ^= x >> 15;
    x *= 0x846ca68bU;
    x ^= x >> 16;
    return x;
}

enum { K_PRIMARY, K_SHADOW, K_DIFFUSE, K_COUNT };
static const char *const s_kernel_name[K_COUNT] = {"primary", "shadow", "diffuse"};

struct s_job {
    const struct accel *a;
    struct s_cam cam;
    vec3 light;
    float eps;
    float *t;      /* primary hit distance, INFINITY on a miss */
    vec3 *ng;      /* primary geometric normal (unnormalised) */
    uint8_t *occl; /* shadow result */
    float *t2;     /* diffuse hit distance */
    atomic_int next;
    int kernel;
};

static void s_row(struct s_job *j, int y)
{
    const int W = j->cam.w;
    for (int x = 0; x < W; x++) {
        int idx = y * W + x;
        vec3 d = s_cam_dir(&j->cam, x, y);
        if (j->kernel == K_PRIMARY) {
            ray r = {j->cam.pos, d, 0.0f, INFINITY};
            struct hit h;
            if (accel_intersect(j->a, &r, 0, &h)) {
                /* the hit's own e1 x e2 (from the BVH's copy of the edges, the
                 * bits vec3_cross gives from the mesh), as Embree's Ng: the
                 * renderer does not fetch the index and vertex buffers either */
                j->t[idx] = h.t;
                j->ng[idx] = h.ng;
            } else {
                j->t[idx] = INFINITY;
            }
            continue;
        }
        float t = j->t[idx];
        if (!(t < INFINITY)) {
            j->t2[idx] = INFINITY;
            continue;
        }
        vec3 p = vec3_madd(j->cam.pos, d, t);
        if (j->kernel == K_SHADOW) {
            vec3 L = vec3_sub(j->light, p);
            float dist = vec3_length(L);
            ray r = {p, vec3_scale(L, 1.0f / dist), j->eps, dist - j->eps};
            j->occl[idx] = (uint8_t)accel_occluded(j->a, &r);
            continue;
        }
        vec3 n = vec3_normalize(j->ng[idx]);
        if (vec3_dot(n, d) > 0.0f)
            n = vec3_neg(n);
        uint32_t h1 = s_hash32((uint32_t)idx * 2u + 0x9e3779b9u);
        uint32_t h2 = s_hash32(h1 ^ 0x85ebca6bu);
        float u1 = (float)(h1 >> 8) * (1.0f / 16777216.0f);
        float u2 = (float)(h2 >> 8) * (1.0f / 16777216.0f);
        float rr = sqrtf(u1), phi = 2.0f * (float)M_PI * u2;
        vec3 a = fabsf(n.x) > 0.9f ? vec3_make(0, 1, 0) : vec3_make(1, 0, 0);
        vec3 b1 = vec3_normalize(vec3_cross(n, a)), b2 = vec3_cross(n, b1);
        vec3 rd = vec3_add(vec3_add(vec3_scale(b1, rr * cosf(phi)), vec3_scale(b2, rr * sinf(phi))),
                           vec3_scale(n, sqrtf(fmaxf(0.0f, 1.0f - u1))));
        ray r = {p, rd, j->eps, INFINITY};
        struct hit h;
        j->t2[idx] = accel_intersect(j->a, &r, 0, &h) ? h.t : INFINITY;
    }
}

static void *s_worker(void *arg)
{
    struct s_job *j = arg;
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
    for (;;) {
        int y = atomic_fetch_add(&j->next, 1);
        if (y >= j->cam.h)
            break;
        s_row(j, y);
    }
    return NULL;
}

static double s_run(struct s_job *j, int kernel, int nthreads)
{
    pthread_t th[BENCH_MAX_THREADS];
    j->kernel = kernel;
    atomic_store(&j->next, 0);
    double t0 = s_now_ms();
    for (int i = 1; i < nthreads; i++)
        pthread_create(&th[i], NULL, s_worker, j);
    s_worker(j);
    for (int i = 1; i < nthreads; i++)
        pthread_join(th[i], NULL);
    return s_now_ms() - t0;
}

static int s_cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void s_usage(void)
{
    fprintf(stderr,
            "usage: bvh FILE.ply [--res WxH] [--threads 1,2] [--passes P] [--build-reps R]\n"
            "           [--cam px py pz gx gy gz ux uy uz fovy] [--light x y z]"
            " [--isa sse2|avx2]\n");
    exit(2);
}

int main(int argc, char **argv)
{
    const char *file = NULL, *isa = NULL;
    int W = 800, H = 800, passes = 5, build_reps = 3;
    int threads[16] = {1, 2}, nthr = 2, have_cam = 0, have_light = 0;
    float cam[10], light[3];
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--res") && i + 1 < argc) {
            if (sscanf(argv[++i], "%dx%d", &W, &H) != 2 || W <= 0 || H <= 0)
                s_usage();
        } else if (!strcmp(a, "--threads") && i + 1 < argc) {
            nthr = 0;
            for (char *s = argv[++i]; *s && nthr < 16;) {
                char *e;
                long v = strtol(s, &e, 10);
                if (e == s || v < 1 || v > BENCH_MAX_THREADS)
                    s_usage();
                threads[nthr++] = (int)v;
                s = *e == ',' ? e + 1 : e;
            }
        } else if (!strcmp(a, "--passes") && i + 1 < argc) {
            passes = atoi(argv[++i]);
            if (passes < 1 || passes > 100)
                s_usage();
        } else if (!strcmp(a, "--build-reps") && i + 1 < argc) {
            build_reps = atoi(argv[++i]);
            if (build_reps < 1 || build_reps > 100)
                s_usage();
        } else if (!strcmp(a, "--cam") && i + 10 < argc) {
            for (int k = 0; k < 10; k++)
                cam[k] = strtof(argv[++i], NULL);
            have_cam = 1;
        } else if (!strcmp(a, "--light") && i + 3 < argc) {
            for (int k = 0; k < 3; k++)
                light[k] = strtof(argv[++i], NULL);
            have_light = 1;
        } else if (!strcmp(a, "--isa") && i + 1 < argc) {
            isa = argv[++i];
        } else if (a[0] == '-' || file) {
            s_usage();
        } else {
            file = a;
        }
    }
    if (!file)
        s_usage();
    if (isa && accel_force_isa(isa) != 0) {
        fprintf(stderr, "bvh: ISA '%s' is not available on this CPU\n", isa);
        return 2;
    }
    struct diag d;
    diag_clear(&d);
    struct ply_mesh pm;
    double tl = s_now_ms();
    if (ply_load_file(file, &pm, &d) != 0) {
        char msg[DIAG_FILE_MAX + DIAG_MSG_MAX];
        diag_format(&d, msg, sizeof msg);
        fprintf(stderr, "bvh: %s\n", msg);
        return 1;
    }
    tl = s_now_ms() - tl;
    struct mesh *m = mesh_from_ply(&pm);
    aabb box = aabb_empty();
    for (uint32_t i = 0; i < m->nverts; i++)
        box = aabb_extend(box, m->pos[i]);
    vec3 ctr = aabb_center(box);
    float radius = 0.5f * vec3_length(vec3_sub(box.hi, box.lo));
    const char *name = strrchr(file, '/') ? strrchr(file, '/') + 1 : file;
    printf("mesh: %s verts=%u tris=%u load_ms=%.1f isa=%s\n", name, m->nverts, m->ntris, tl,
           accel_isa());

    struct s_job job;
    memset(&job, 0, sizeof job);
    if (have_cam) {
        s_cam_setup(&job.cam, W, H, vec3_make(cam[0], cam[1], cam[2]),
                    vec3_make(cam[3], cam[4], cam[5]), vec3_make(cam[6], cam[7], cam[8]), cam[9]);
    } else {
        float fovy = 45.0f, ty = tanf(fovy * (float)M_PI / 360.0f), tx = ty * (float)W / (float)H;
        vec3 e = vec3_scale(vec3_sub(box.hi, box.lo), 0.5f);
        float dist = e.z + 1.05f * fmaxf(e.x / tx, e.y / ty);
        s_cam_setup(&job.cam, W, H, vec3_add(ctr, vec3_make(0, 0, dist)), ctr, vec3_make(0, 1, 0),
                    fovy);
    }
    float cdist = vec3_length(vec3_sub(job.cam.target, job.cam.pos));
    vec3 rn = vec3_normalize(job.cam.right), un = vec3_normalize(job.cam.up);
    job.light = have_light ? vec3_make(light[0], light[1], light[2])
                           : vec3_add(job.cam.pos, vec3_scale(vec3_add(rn, un), 0.7f * cdist));
    job.eps = 1e-4f * radius;
    size_t npix = (size_t)W * H;
    job.t = xmallocarray(npix, sizeof *job.t);
    job.ng = xmallocarray(npix, sizeof *job.ng);
    job.occl = xcalloc(npix, 1);
    job.t2 = xmallocarray(npix, sizeof *job.t2);

    for (int ti = 0; ti < nthr; ti++) {
        int nt = threads[ti];
        double bms[100];
        struct accel *a = NULL;
        for (int r = 0; r < build_reps; r++) {
            accel_destroy(&a);
            bvh_destroy(&m->bvh);
            double t0 = s_now_ms();
            mesh_commit(m, nt);
            struct accel_inst_desc in = {ACCEL_MESH, 0, &m->view, xform_identity()};
            a = accel_new(&in, 1, NULL, 0, nt, NULL);
            bms[r] = s_now_ms() - t0;
        }
        qsort(bms, (size_t)build_reps, sizeof *bms, s_cmp_double);
        double bpt = (double)(bvh_bytes(m->bvh) + accel_bytes(a)) / (double)m->ntris;
        printf("RESULT mesh=%s tris=%u threads=%d build_ms=%.2f build_ms_min=%.2f "
               "build_mtris_s=%.2f bytes_per_tri=%.1f nodes=%u packs=%u depth=%d\n",
               name, m->ntris, nt, bms[build_reps / 2], bms[0],
               m->ntris / (bms[build_reps / 2] * 1e3), bpt, m->bvh->nnodes, m->bvh->ntris4,
               m->bvh->depth);
        fflush(stdout);
        job.a = a;
        long long prim_hits = 0;
        for (int k = 0; k < K_COUNT; k++) {
            double ms[101];
            s_run(&job, k, nt); /* warm-up */
            for (int p = 0; p < passes; p++)
                ms[p] = s_run(&job, k, nt);
            qsort(ms, (size_t)passes, sizeof *ms, s_cmp_double);
            long long cnt = 0;
            double sum = 0.0;
            for (size_t i = 0; i < npix; i++) {
                if (!(job.t[i] < INFINITY))
                    continue;
                if (k == K_PRIMARY)
                    cnt++, sum += job.t[i];
                else if (k == K_SHADOW)
                    cnt += job.occl[i];
                else if (job.t2[i] < INFINITY)
                    cnt++, sum += job.t2[i];
            }
            if (k == K_PRIMARY)
                prim_hits = cnt;
            if (k == K_SHADOW)
                sum = (double)cnt;
            long long rays = k == K_PRIMARY ? (long long)npix : prim_hits;
            double med = ms[passes / 2];
            printf("RESULT mesh=%s threads=%d kernel=%s rays=%lld ms=%.3f ms_best=%.3f mrays=%.3f "
                   "mrays_best=%.3f count=%lld checksum=%.9g\n",
                   name, nt, s_kernel_name[k], rays, med, ms[0], (double)rays / (med * 1e3),
                   (double)rays / (ms[0] * 1e3), cnt, sum);
            fflush(stdout);
        }
        accel_destroy(&a);
    }
    free(job.t);
    free(job.ng);
    free(job.occl);
    free(job.t2);
    mesh_destroy(&m);
    return 0;
}
