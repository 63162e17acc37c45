/* core/accel.c: instance table, top-level build, kernel dispatch and surface
 * reconstruction; see accel.h. The traversal kernels are in
 * accel_kernels.inc. */
#include "core/accel.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "base/xmalloc.h"
#include "core/accel_impl.h"

/* Instances per top-level leaf. An instance test costs a ray transform and a
 * bottom-level traversal, far more than a node visit, so leaves hold one. */
#define ACCEL_TLAS_MAX_LEAF 1

static const struct accel_kernels *s_kernels;
static pthread_once_t s_once = PTHREAD_ONCE_INIT;

static int s_has_avx2(void)
{
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
           __builtin_cpu_supports("bmi") && __builtin_cpu_supports("bmi2");
}

static int s_has_avx512(void)
{
    return s_has_avx2() && __builtin_cpu_supports("avx512f") &&
           __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq") &&
           __builtin_cpu_supports("avx512bw");
}

/* The kernel set by name if this CPU can run it, else NULL. */
static const struct accel_kernels *s_by_name(const char *name)
{
    if (!strcmp(name, "sse2"))
        return &accel_kernels_sse2;
    if (!strcmp(name, "avx2") && s_has_avx2())
        return &accel_kernels_avx2;
    if (!strcmp(name, "avx512") && s_has_avx512())
        return &accel_kernels_avx512;
    return NULL;
}

static void s_choose_kernels(void)
{
    __builtin_cpu_init();
    s_kernels = s_has_avx512() ? &accel_kernels_avx512
                : s_has_avx2() ? &accel_kernels_avx2
                               : &accel_kernels_sse2;
    /* TESSERA_ISA=sse2|avx2|avx512 caps the choice (tests, benchmarks) */
    const char *force = getenv("TESSERA_ISA");
    const struct accel_kernels *k = force ? s_by_name(force) : NULL;
    if (k)
        s_kernels = k;
}

static const struct accel_kernels *s_get(void)
{
    pthread_once(&s_once, s_choose_kernels);
    return s_kernels;
}

const char *accel_isa(void) { return s_get()->name; }

int accel_force_isa(const char *name)
{
    s_get();
    const struct accel_kernels *k = s_by_name(name);
    if (!k)
        return -1;
    s_kernels = k;
    return 0;
}

static aabb s_world_box(aabb local, mat4 m)
{
    aabb w = aabb_empty();
    for (int c = 0; c < 8; c++) {
        vec3 p = vec3_make(c & 1 ? local.hi.x : local.lo.x, c & 2 ? local.hi.y : local.lo.y,
                           c & 4 ? local.hi.z : local.lo.z);
        w = aabb_extend(w, xform_point(m, p));
    }
    return w;
}

struct accel *accel_new(const struct accel_inst_desc *insts, uint32_t n,
                        const struct accel_plane *planes, uint32_t nplanes, int nthreads,
                        uint32_t *bad)
{
    s_get();
    struct accel *a = xcalloc(1, sizeof *a);
    a->insts = xaligned(n ? n : 1, sizeof *a->insts);
    a->ninsts = n;
    a->bounds = aabb_empty();
    aabb *boxes = xmallocarray(n ? n : 1, sizeof *boxes);
    for (uint32_t i = 0; i < n; i++) {
        const struct accel_inst_desc *d = &insts[i];
        struct accel_inst *in = &a->insts[i];
        memset(in, 0, sizeof *in);
        mat4 inv;
        if (xform_invert(d->world_from_object, &inv) != 0) {
            if (bad)
                *bad = i;
            free(boxes);
            accel_destroy(&a);
            return NULL;
        }
        in->kind = d->kind;
        in->owner = d->owner;
        in->mesh = d->mesh;
        in->identity = xform_is_identity(d->world_from_object);
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 4; c++)
                in->object_from_world[r][c] = (float)inv.m[r][c];
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++)
                in->normal_to_world[r][c] = (float)inv.m[c][r];
        aabb local;
        if (d->kind == ACCEL_MESH)
            local = d->mesh->bvh->bounds;
        else
            local = (aabb){{-1.0f, -1.0f, -1.0f}, {1.0f, 1.0f, 1.0f}};
        in->world_bounds = aabb_is_empty(local) ? local : s_world_box(local, d->world_from_object);
        boxes[i] = in->world_bounds;
        if (!aabb_is_empty(in->world_bounds))
            a->bounds = aabb_union(a->bounds, in->world_bounds);
    }
    a->tlas = bvh_build_boxes(boxes, n, ACCEL_TLAS_MAX_LEAF, nthreads);
    free(boxes);
    a->nplanes = nplanes;
    a->planes = xmallocarray(nplanes ? nplanes : 1, sizeof *a->planes);
    if (nplanes)
        memcpy(a->planes, planes, nplanes * sizeof *planes);
    a->direct = n == 1 && a->insts[0].kind == ACCEL_MESH;
    return a;
}

void accel_destroy(struct accel **a)
{
    if (!a || !*a)
        return;
    bvh_destroy(&(*a)->tlas);
    free((*a)->insts);
    free((*a)->planes);
    free(*a);
    *a = NULL;
}

int accel_intersect(const struct accel *a, const ray *r, int flags, struct hit *h)
{
    return s_kernels->intersect(a, r, flags, h);
}

int accel_occluded(const struct accel *a, const ray *r) { return s_kernels->occluded(a, r); }

static vec3 s_mul33(const float m[3][3], vec3 v)
{
    return vec3_make(m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z,
                     m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
                     m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z);
}

void accel_surface_at(const struct accel *a, const ray *r, const struct hit *h,
                      struct accel_surface *s)
{
    s->p = vec3_madd(r->o, r->d, h->t);
    if (h->inst & ACCEL_PLANE_BIT) {
        const struct accel_plane *pl = &a->planes[h->inst & ~ACCEL_PLANE_BIT];
        s->ng = s->ns = pl->normal;
        s->owner = pl->owner;
        return;
    }
    const struct accel_inst *in = &a->insts[h->inst];
    if (in->kind == ACCEL_SPHERE) {
        const float(*m)[4] = in->object_from_world;
        vec3 po = vec3_make(m[0][0] * s->p.x + m[0][1] * s->p.y + m[0][2] * s->p.z + m[0][3],
                            m[1][0] * s->p.x + m[1][1] * s->p.y + m[1][2] * s->p.z + m[1][3],
                            m[2][0] * s->p.x + m[2][1] * s->p.y + m[2][2] * s->p.z + m[2][3]);
        s->ng = s->ns = vec3_normalize(s_mul33(in->normal_to_world, po));
        s->owner = in->owner;
        return;
    }
    const struct accel_mesh *mesh = in->mesh;
    vec3 ng = h->ng; /* e1 x e2, as from the vertices */
    uint32_t owner = mesh->tri_owner ? mesh->tri_owner[h->prim] : in->owner;
    vec3 ns = ng;
    /* the flag first: a flat mesh's normals may be made meanwhile for another
     * scene that shares the mesh (mesh.h) */
    if ((owner & ACCEL_OWNER_SMOOTH) && mesh->normals) {
        const uint32_t *tri = &mesh->tris[3 * (size_t)h->prim];
        float w0 = 1.0f - h->u - h->v;
        vec3 n0 = mesh->normals[tri[0]], n1 = mesh->normals[tri[1]], n2 = mesh->normals[tri[2]];
        ns = vec3_add(vec3_add(vec3_scale(n0, w0), vec3_scale(n1, h->u)), vec3_scale(n2, h->v));
    }
    if (!in->identity) {
        ng = s_mul33(in->normal_to_world, ng);
        ns = s_mul33(in->normal_to_world, ns);
    }
    s->ng = vec3_normalize(ng);
    s->ns = vec3_dot(ns, ns) > 0.0f ? vec3_normalize(ns) : s->ng;
    s->owner = owner & ~ACCEL_OWNER_SMOOTH;
}

size_t accel_bytes(const struct accel *a)
{
    return (a->tlas ? bvh_bytes(a->tlas) : 0) + (size_t)a->ninsts * sizeof *a->insts +
           (size_t)a->nplanes * sizeof *a->planes;
}

uint32_t accel_instance_count(const struct accel *a) { return a->ninsts; }

aabb accel_bounds(const struct accel *a) { return a->bounds; }
