/* tests/test_accel.c: ray queries against a double-precision brute force.
 *
 * Scenes are built without scene.c: meshes by mesh_new + fill + mesh_commit,
 * then accel_new over instance descriptions (identity, translated, rotated,
 * scaled, non-uniform, sheared and mirroring transforms; unit spheres under
 * world_from_object; planes). For every ray the reference intersects every
 * primitive in double (the ray taken to each instance's object space,
 * Moeller-Trumbore on the same float corners and edges the BVH packs hold,
 * the sphere's quadratic, the plane) and keeps each primitive it cannot rule
 * out, marking it "sure" when the hit is clear of edges and of the ray's ends
 * by more than a float error estimate. accel_intersect must then report a kept
 * candidate (same instance and primitive, t within its tolerance, 1e-4
 * relative at least) and may miss only when no candidate is sure;
 * accel_occluded must say 1 when a candidate is sure and 0 when there is none.
 * Every query runs with the SSE2 kernels, then with the AVX2 and AVX-512
 * kernels when the CPU has them (a note says which are skipped), and where the
 * reference is unambiguous they must agree with the SSE2 answer. Hits also go
 * through accel_surface_at, whose normals are checked against the
 * inverse-transpose map of the winding normal and the barycentric blend of
 * vertex normals. */
#include <float.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>

#include "core/accel.h"
#include "core/bvh.h"
#include "core/mesh.h"
#include "core/xform.h"
#include "tests/test.h"

#define NELEM(a) (sizeof(a) / sizeof((a)[0]))

/* Mismatch reports printed per test process (failures are always counted). */
#define MAX_REPORTS 12
static int s_reports;

static void report(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

static void report(const char *fmt, ...)
{
    if (s_reports++ >= MAX_REPORTS)
        return;
    va_list ap;
    va_start(ap, fmt);
    fputs("  ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static void *xcalloc_or_die(size_t n, size_t size)
{
    void *p = calloc(n ? n : 1, size);
    if (!p)
        abort();
    return p;
}

/* ------------------------------------------------------ kernel sets */

#define MAX_ISAS 3
static const char *s_isas[MAX_ISAS];
static int s_nisas;

/* The kernel sets this machine can run: sse2 always, avx2 and avx512 when the
 * CPU has them (a note says which are skipped). */
static void isa_init(void)
{
    static const char *const all[MAX_ISAS] = {"sse2", "avx2", "avx512"};
    s_nisas = 0;
    for (int i = 0; i < MAX_ISAS; i++) {
        if (accel_force_isa(all[i]) == 0)
            s_isas[s_nisas++] = all[i];
        else
            printf("  note: this CPU cannot run the %s kernels; they are not tested\n", all[i]);
    }
}

/* ------------------------------------------------------ random numbers */

static vec3 rng_in_cube(struct rng *r, float h)
{
    return vec3_make(rng_range(r, -h, h), rng_range(r, -h, h), rng_range(r, -h, h));
}

static vec3 rng_dir(struct rng *r)
{
    for (;;) {
        vec3 v = rng_in_cube(r, 1.0f);
        float l2 = vec3_dot(v, v);
        if (l2 > 1e-4f && l2 <= 1.0f)
            return vec3_scale(v, 1.0f / sqrtf(l2));
    }
}

/* ------------------------------------------------------ double vectors */

typedef struct {
    double x, y, z;
} dv3;

static dv3 dv(vec3 a)
{
    dv3 r = {a.x, a.y, a.z};
    return r;
}
static dv3 dv_make(double x, double y, double z)
{
    dv3 r = {x, y, z};
    return r;
}
static dv3 dv_sub(dv3 a, dv3 b) { return dv_make(a.x - b.x, a.y - b.y, a.z - b.z); }
static dv3 dv_add(dv3 a, dv3 b) { return dv_make(a.x + b.x, a.y + b.y, a.z + b.z); }
static dv3 dv_scale(dv3 a, double s) { return dv_make(a.x * s, a.y * s, a.z * s); }
static dv3 dv_cross(dv3 a, dv3 b)
{
    return dv_make(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
static double dv_dot(dv3 a, dv3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static double dv_len(dv3 a) { return sqrt(dv_dot(a, a)); }
static double dv_maxabs(dv3 a) { return fmax(fabs(a.x), fmax(fabs(a.y), fabs(a.z))); }
static dv3 dv_unit(dv3 a)
{
    double l = dv_len(a);
    return l > 0.0 ? dv_scale(a, 1.0 / l) : a;
}

static dv3 m_point(const mat4 *m, dv3 p)
{
    const double(*a)[4] = m->m;
    return dv_make(a[0][0] * p.x + a[0][1] * p.y + a[0][2] * p.z + a[0][3],
                   a[1][0] * p.x + a[1][1] * p.y + a[1][2] * p.z + a[1][3],
                   a[2][0] * p.x + a[2][1] * p.y + a[2][2] * p.z + a[2][3]);
}
static dv3 m_vector(const mat4 *m, dv3 v)
{
    const double(*a)[4] = m->m;
    return dv_make(a[0][0] * v.x + a[0][1] * v.y + a[0][2] * v.z,
                   a[1][0] * v.x + a[1][1] * v.y + a[1][2] * v.z,
                   a[2][0] * v.x + a[2][1] * v.y + a[2][2] * v.z);
}
/* (inv^T) n: a normal to world space given object_from_world. */
static dv3 m_normal(const mat4 *inv, dv3 n)
{
    const double(*a)[4] = inv->m;
    return dv_make(a[0][0] * n.x + a[1][0] * n.y + a[2][0] * n.z,
                   a[0][1] * n.x + a[1][1] * n.y + a[2][1] * n.z,
                   a[0][2] * n.x + a[1][2] * n.y + a[2][2] * n.z);
}
/* Float error estimate of m*(p, w) computed in float: eps * max row sum of |m||p|. */
static double m_noise(const mat4 *m, dv3 p, double w)
{
    double worst = 0.0;
    for (int r = 0; r < 3; r++) {
        const double *a = m->m[r];
        double s = fabs(a[0] * p.x) + fabs(a[1] * p.y) + fabs(a[2] * p.z) + fabs(a[3] * w);
        worst = fmax(worst, s);
    }
    return worst;
}

static vec3 fv(dv3 a) { return vec3_make((float)a.x, (float)a.y, (float)a.z); }

/* ------------------------------------------------------ meshes */

static void mesh_tri(struct mesh *m, uint32_t i, vec3 a, vec3 b, vec3 c)
{
    m->pos[3 * i] = a;
    m->pos[3 * i + 1] = b;
    m->pos[3 * i + 2] = c;
    m->tris[3 * i] = 3 * i;
    m->tris[3 * i + 1] = 3 * i + 1;
    m->tris[3 * i + 2] = 3 * i + 2;
}

/* n independent triangles, centres in [-extent, extent]^3, corners within size. */
static struct mesh *mesh_soup(uint32_t n, float extent, float size, struct rng *g)
{
    struct mesh *m = mesh_new(3 * n, n);
    for (uint32_t i = 0; i < n; i++) {
        vec3 c = rng_in_cube(g, extent);
        mesh_tri(m, i, vec3_add(c, rng_in_cube(g, size)), vec3_add(c, rng_in_cube(g, size)),
                 vec3_add(c, rng_in_cube(g, size)));
    }
    mesh_commit(m, 1);
    return m;
}

/* A closed mesh: the cube [-1,1]^3 with n x n quads per face, wound so that
 * e1 x e2 points out; with `round` every vertex is pushed onto the unit sphere
 * (a convex "cube sphere"). Vertices on shared edges are computed from the same
 * integers, so neighbouring faces meet exactly. Scaled by radius. */
static struct mesh *mesh_cube(int n, int round, float radius)
{
    static const float F[6][3][3] = {
        {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, {{-1, 0, 0}, {0, 0, 1}, {0, 1, 0}},
        {{0, 1, 0}, {0, 0, 1}, {1, 0, 0}}, {{0, -1, 0}, {1, 0, 0}, {0, 0, 1}},
        {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}}, {{0, 0, -1}, {0, 1, 0}, {1, 0, 0}},
    };
    uint32_t vpf = (uint32_t)((n + 1) * (n + 1));
    struct mesh *m = mesh_new(6 * vpf, (uint32_t)(6 * 2 * n * n));
    uint32_t t = 0;
    for (int f = 0; f < 6; f++) {
        for (int j = 0; j <= n; j++)
            for (int i = 0; i <= n; i++) {
                float a = (float)(2 * i - n) / (float)n, b = (float)(2 * j - n) / (float)n;
                float p[3];
                for (int k = 0; k < 3; k++) {
                    if (F[f][0][k] != 0.0f)
                        p[k] = F[f][0][k];
                    else
                        p[k] = F[f][1][k] != 0.0f ? a * F[f][1][k] : b * F[f][2][k];
                }
                vec3 v = vec3_make(p[0], p[1], p[2]);
                if (round)
                    v = vec3_normalize(v);
                m->pos[f * vpf + (uint32_t)(j * (n + 1) + i)] = vec3_scale(v, radius);
            }
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) {
                uint32_t p00 = f * vpf + (uint32_t)(j * (n + 1) + i), p10 = p00 + 1;
                uint32_t p01 = p00 + (uint32_t)(n + 1), p11 = p01 + 1;
                uint32_t *q = &m->tris[3 * (size_t)t];
                q[0] = p00, q[1] = p10, q[2] = p11;
                q[3] = p00, q[4] = p11, q[5] = p01;
                t += 2;
            }
    }
    mesh_commit(m, 1);
    return m;
}

/* The mesh's own bounds, from its positions (not from its BVH). */
static aabb mesh_box(const struct mesh *m)
{
    aabb b = aabb_empty();
    for (uint32_t i = 0; i < 3 * m->ntris; i++)
        b = aabb_extend(b, m->pos[m->tris[i]]);
    return b;
}

/* ------------------------------------------------------ scenes */

struct scn {
    struct accel_inst_desc *desc;
    const struct mesh **mesh; /* NULL for spheres */
    mat4 *inv;                /* object_from_world */
    aabb *lbox;               /* object-space bounds */
    uint32_t n, cap;
    struct accel_plane planes[4];
    uint32_t nplanes;
    struct accel *a;
};

static uint32_t scn_add(struct scn *s, uint32_t kind, const struct mesh *m, mat4 wfo,
                        uint32_t owner)
{
    if (s->n == s->cap) {
        s->cap = s->cap ? 2 * s->cap : 16;
        s->desc = realloc(s->desc, s->cap * sizeof *s->desc);
        s->mesh = realloc(s->mesh, s->cap * sizeof *s->mesh);
        s->inv = realloc(s->inv, s->cap * sizeof *s->inv);
        s->lbox = realloc(s->lbox, s->cap * sizeof *s->lbox);
        if (!s->desc || !s->mesh || !s->inv || !s->lbox)
            abort();
    }
    uint32_t i = s->n++;
    s->desc[i] = (struct accel_inst_desc){kind, owner, m ? &m->view : NULL, wfo};
    s->mesh[i] = m;
    s->inv[i] = xform_identity();
    if (xform_invert(wfo, &s->inv[i]) != 0)
        abort(); /* tests only place invertible transforms */
    s->lbox[i] = m ? mesh_box(m) : (aabb){{-1, -1, -1}, {1, 1, 1}};
    return i;
}

static void scn_plane(struct scn *s, vec3 p, vec3 n, uint32_t owner)
{
    if (s->nplanes == NELEM(s->planes))
        abort();
    s->planes[s->nplanes++] = (struct accel_plane){p, vec3_normalize(n), owner};
}

static int scn_build(struct scn *s, int nthreads)
{
    uint32_t bad = 0;
    s->a = accel_new(s->desc, s->n, s->planes, s->nplanes, nthreads, &bad);
    return s->a ? 0 : -1;
}

static void scn_free(struct scn *s)
{
    accel_destroy(&s->a);
    free(s->desc);
    free(s->mesh);
    free(s->inv);
    free(s->lbox);
    memset(s, 0, sizeof *s);
}

/* World-space bounds of instance i (from its object-space box). */
static aabb scn_world_box(const struct scn *s, uint32_t i)
{
    aabb w = aabb_empty(), l = s->lbox[i];
    for (int c = 0; c < 8; c++) {
        dv3 p = dv_make(c & 1 ? l.hi.x : l.lo.x, c & 2 ? l.hi.y : l.lo.y, c & 4 ? l.hi.z : l.lo.z);
        w = aabb_extend(w, fv(m_point(&s->desc[i].world_from_object, p)));
    }
    return w;
}

/* ------------------------------------------------------ the reference */

#define EPS_F 5.9604644775390625e-08 /* 2^-24, float rounding */
#define ERR_K 16.0                   /* slack on every float error estimate */
#define T_REL 1e-4                   /* relative tolerance on hit distances */

struct cand {
    double t, tol; /* hit distance and how far the tracer's may be from it */
    double u, v;   /* barycentrics (triangles) */
    double btol;   /* tolerance on u, v */
    uint32_t inst, prim;
    int sure, kept;
};

struct ref {
    struct cand *c;
    int n, cap, nsure, nkept;
};

static void ref_push(struct ref *r, const struct cand *c)
{
    if (r->n == r->cap) {
        r->cap = r->cap ? 2 * r->cap : 64;
        r->c = realloc(r->c, (size_t)r->cap * sizeof *r->c);
        if (!r->c)
            abort();
    }
    r->c[r->n++] = *c;
}

/* One triangle against the object-space ray (o, d). pn: absolute error of o
 * (and of the hit point) from the float ray transform; dn: error of d. Returns
 * 0 when the triangle is clearly missed, culled or degenerate, else fills c. */
static int ref_triangle(dv3 o, dv3 d, double tmin, double tmax, vec3 v0f, vec3 v1f, vec3 v2f,
                        int cull, double pn, double dn, struct cand *c)
{
    dv3 v0 = dv(v0f);
    dv3 e1 = dv(vec3_sub(v1f, v0f)), e2 = dv(vec3_sub(v2f, v0f)); /* the packs' float edges */
    dv3 n = dv_cross(e1, e2);
    double nn = dv_len(n);
    if (nn == 0.0)
        return 0; /* exactly degenerate: never hit */
    double den = dv_dot(n, d);
    if (den == 0.0)
        return 0;
    double ad = fabs(den), dl = dv_len(d), l1 = dv_len(e1), l2 = dv_len(e2);
    dv3 C = dv_sub(v0, o), R = dv_cross(d, C);
    double t = dv_dot(C, n) / den, u = -dv_dot(e2, R) / den, v = dv_dot(e1, R) / den;
    /* float error of the hit point, and of the normal (which cancels in slivers) */
    double delta = ERR_K * (EPS_F * (dv_len(C) + l1 + l2 + fabs(t) * dl) + pn + dn * fabs(t));
    double nerr = ERR_K * (EPS_F * l1 * l2 * dl + nn * dn);
    double btol = (delta * (l1 + l2) * dl + nerr) / ad;
    double ttol = (delta * nn * dl + nerr * (l1 + l2)) / (ad * fmax(dl, 1e-300)) + 1e-300;
    double bmin = fmin(u, fmin(v, 1.0 - u - v));
    if (bmin < -btol || !(t > tmin - ttol) || !(t < tmax + ttol))
        return 0;
    int cull_sure = 0, cull_maybe = 0;
    if (cull) {
        if (den > nerr)
            cull_sure = 1;
        else if (fabs(den) <= nerr)
            cull_maybe = 1;
    }
    if (cull_sure)
        return 0;
    c->t = t;
    c->tol = ttol + T_REL * fabs(t);
    c->u = u;
    c->v = v;
    c->btol = btol;
    c->sure = !cull_maybe && bmin > btol && t > tmin + ttol && t < tmax - ttol;
    return 1;
}

/* The unit sphere against the object-space ray; pushes up to two roots. */
static void ref_sphere(dv3 o, dv3 d, double tmin, double tmax, double pn, double dn, uint32_t inst,
                       struct ref *out)
{
    double a = dv_dot(d, d);
    if (!(a > 0.0))
        return;
    double dl = sqrt(a), s = dv_dot(o, d) / a;
    dv3 l = dv_sub(o, dv_scale(d, s));
    double lq = dv_len(l);
    double tt = fabs(s) + 1.0 / dl; /* the nearest approach is at t = -s */
    double delta = ERR_K * (EPS_F * (dv_len(o) + 1.0 + tt * dl) + pn + dn * tt);
    if (lq > 1.0 + delta)
        return;
    int graze = lq > 1.0 - delta;
    double h = sqrt(fmax(0.0, 1.0 - lq * lq));
    double ttol = graze ? 2.0 * sqrt(2.0 * delta + delta * delta) / dl : delta / (dl * h);
    for (int k = 0; k < 2; k++) {
        double t = -s + (k ? h : -h) / dl;
        struct cand c = {0};
        c.tol = ttol + T_REL * fabs(t);
        if (!(t > tmin - c.tol) || !(t < tmax + c.tol))
            continue;
        c.t = t;
        c.inst = inst;
        c.sure = !graze && t > tmin + c.tol && t < tmax - c.tol;
        ref_push(out, &c);
    }
}

static void ref_plane(const struct accel_plane *pl, uint32_t i, const ray *r, struct ref *out)
{
    dv3 o = dv(r->o), d = dv(r->d), n = dv(pl->normal), p = dv(pl->point);
    double den = dv_dot(d, n);
    if (den == 0.0)
        return;
    double t = dv_dot(dv_sub(p, o), n) / den;
    double delta = ERR_K * EPS_F * (dv_len(p) + dv_len(o) + fabs(t) * dv_len(d));
    struct cand c = {0};
    c.tol = delta / fabs(den) + T_REL * fabs(t);
    if (!(t > r->tmin - c.tol) || !(t < r->tmax + c.tol))
        return;
    c.t = t;
    c.inst = ACCEL_PLANE_BIT | i;
    c.sure = t > r->tmin + c.tol && t < r->tmax - c.tol;
    ref_push(out, &c);
}

/* 1 when the line o + t d may touch box b (grown by margin); conservative. */
static int line_may_touch(dv3 o, dv3 d, aabb b, double margin)
{
    double lo[3] = {b.lo.x - margin, b.lo.y - margin, b.lo.z - margin};
    double hi[3] = {b.hi.x + margin, b.hi.y + margin, b.hi.z + margin};
    double oo[3] = {o.x, o.y, o.z}, dd[3] = {d.x, d.y, d.z};
    double tn = -INFINITY, tf = INFINITY;
    for (int k = 0; k < 3; k++) {
        if (dd[k] == 0.0) {
            if (oo[k] < lo[k] || oo[k] > hi[k])
                return 0;
            continue;
        }
        double t0 = (lo[k] - oo[k]) / dd[k], t1 = (hi[k] - oo[k]) / dd[k];
        if (t0 > t1) {
            double x = t0;
            t0 = t1;
            t1 = x;
        }
        tn = fmax(tn, t0);
        tf = fmin(tf, t1);
    }
    return tn <= tf;
}

/* Everything the ray might hit in s, with culling of back faces when cull. */
static void ref_trace(const struct scn *s, const ray *r, int cull, struct ref *out)
{
    out->n = out->nsure = out->nkept = 0;
    dv3 ow = dv(r->o), dw = dv(r->d);
    for (uint32_t i = 0; i < s->n; i++) {
        const mat4 *inv = &s->inv[i];
        dv3 o = ow, d = dw;
        double pn = 0.0, dn = 0.0;
        if (!xform_is_identity(s->desc[i].world_from_object)) {
            o = m_point(inv, ow);
            d = m_vector(inv, dw);
            /* the tracer rounds object_from_world to float and transforms in float */
            pn = EPS_F * 2.0 * m_noise(inv, ow, 1.0);
            dn = EPS_F * 2.0 * m_noise(inv, dw, 0.0);
        }
        if (s->desc[i].kind == ACCEL_SPHERE) {
            ref_sphere(o, d, r->tmin, r->tmax, pn, dn, i, out);
            continue;
        }
        const struct mesh *m = s->mesh[i];
        aabb lb = s->lbox[i];
        double size = dv_maxabs(dv_sub(dv(lb.hi), dv(lb.lo)));
        if (!line_may_touch(o, d, lb, 1e-3 * size + 1e3 * (pn + EPS_F * dv_maxabs(o)) + 1e-30))
            continue;
        for (uint32_t k = 0; k < m->ntris; k++) {
            const uint32_t *t = &m->tris[3 * (size_t)k];
            struct cand c;
            if (ref_triangle(o, d, r->tmin, r->tmax, m->pos[t[0]], m->pos[t[1]], m->pos[t[2]], cull,
                             pn, dn, &c)) {
                c.inst = i;
                c.prim = k;
                c.kept = 0;
                ref_push(out, &c);
            }
        }
    }
    for (uint32_t i = 0; i < s->nplanes; i++)
        ref_plane(&s->planes[i], i, r, out);
    /* keep what could be the closest: everything not surely behind the nearest sure hit */
    double best = INFINITY, best_tol = 0.0;
    for (int i = 0; i < out->n; i++)
        if (out->c[i].sure && out->c[i].t < best)
            best = out->c[i].t, best_tol = out->c[i].tol;
    for (int i = 0; i < out->n; i++) {
        struct cand *c = &out->c[i];
        c->kept = c->t - c->tol <= best + best_tol;
        out->nkept += c->kept;
        out->nsure += c->sure;
    }
}

/* Whether the reference accepts a closest-hit answer; *match: the candidate. */
static int ref_accepts(const struct ref *rf, const ray *r, int got, const struct hit *h,
                       const struct cand **match)
{
    *match = NULL;
    if (!got)
        return rf->nsure == 0;
    if (!isfinite(h->t) || !(h->t > r->tmin && h->t < r->tmax))
        return 0;
    for (int i = 0; i < rf->n; i++) {
        const struct cand *c = &rf->c[i];
        if (c->kept && c->inst == h->inst && c->prim == h->prim && fabs(h->t - c->t) <= c->tol) {
            *match = c;
            return 1;
        }
    }
    return 0;
}

/* The reference allows exactly one answer: nothing, or one sure candidate. */
static const struct cand *ref_unique(const struct ref *rf, int *unique)
{
    *unique = 0;
    if (rf->nkept == 0) {
        *unique = 1;
        return NULL;
    }
    if (rf->nkept != 1)
        return NULL;
    for (int i = 0; i < rf->n; i++)
        if (rf->c[i].kept) {
            *unique = rf->c[i].sure;
            return &rf->c[i];
        }
    return NULL;
}

/* ------------------------------------------------------ checking queries */

enum { Q_CLOSEST = 1, Q_CULL = 2, Q_OCCLUDED = 4, Q_SURFACE = 8, Q_ALL = 15 };

struct tally {
    long rays, hits, fails;
};

static void report_ray(const char *isa, const char *what, const ray *r, int got,
                       const struct hit *h, const struct ref *rf)
{
    const struct cand *c = NULL;
    for (int i = 0; i < rf->n && !c; i++)
        if (rf->c[i].kept)
            c = &rf->c[i];
    report("%s %s: ray o=(%.9g, %.9g, %.9g) d=(%.9g, %.9g, %.9g) t in (%g, %g): got %d t=%.9g "
           "inst=%#x prim=%u; reference %d candidates (%d sure), nearest kept: t=%.9g "
           "inst=%#x prim=%u %s",
           isa, what, r->o.x, r->o.y, r->o.z, r->d.x, r->d.y, r->d.z, r->tmin, r->tmax, got,
           got ? h->t : 0.0f, got ? h->inst : 0u, got ? h->prim : 0u, rf->n, rf->nsure,
           c ? c->t : 0.0, c ? c->inst : 0u, c ? c->prim : 0u,
           c ? (c->sure ? "sure" : "maybe") : "");
}

static double angle_cos(vec3 a, dv3 b) { return dv_dot(dv_unit(dv(a)), dv_unit(b)); }

/* accel_surface_at at a hit the reference accepted. */
static int check_surface(const struct scn *s, const ray *r, const struct hit *h, const char *isa)
{
    struct accel_surface sf;
    accel_surface_at(s->a, r, h, &sf);
    int ok = 1;
    const char *why = "";
    dv3 pexp = dv_add(dv(r->o), dv_scale(dv(r->d), h->t));
    double pscale = dv_len(dv(r->o)) + fabs(h->t) * dv_len(dv(r->d));
    if (dv_len(dv_sub(dv(sf.p), pexp)) > 1e-5 * pscale + 1e-30)
        ok = 0, why = "p is not o + t d";
    if (fabs(dv_len(dv(sf.ng)) - 1.0) > 1e-5 || fabs(dv_len(dv(sf.ns)) - 1.0) > 1e-5)
        ok = 0, why = "normal not unit length";
    if (ok && (h->inst & ACCEL_PLANE_BIT)) {
        const struct accel_plane *pl = &s->planes[h->inst & ~ACCEL_PLANE_BIT];
        if (angle_cos(sf.ng, dv(pl->normal)) < 1.0 - 1e-6 ||
            angle_cos(sf.ns, dv(pl->normal)) < 1.0 - 1e-6)
            ok = 0, why = "plane normal";
        if (sf.owner != pl->owner)
            ok = 0, why = "plane owner";
    } else if (ok) {
        const mat4 *inv = &s->inv[h->inst];
        const struct accel_inst_desc *d = &s->desc[h->inst];
        if (d->kind == ACCEL_SPHERE) {
            dv3 po = m_point(inv, dv(sf.p));
            dv3 n = m_normal(inv, po);
            if (angle_cos(sf.ng, n) < 1.0 - 1e-4)
                ok = 0, why = "sphere normal is not inv^T of the object-space position";
            if (angle_cos(sf.ns, dv(sf.ng)) < 1.0 - 1e-6)
                ok = 0, why = "sphere shading normal differs from ng";
            if (sf.owner != d->owner)
                ok = 0, why = "sphere owner";
        } else {
            const struct mesh *m = s->mesh[h->inst];
            const uint32_t *t = &m->tris[3 * (size_t)h->prim];
            vec3 v0 = m->pos[t[0]];
            dv3 e1 = dv(vec3_sub(m->pos[t[1]], v0)), e2 = dv(vec3_sub(m->pos[t[2]], v0));
            dv3 no = dv_cross(e1, e2);
            double sliver = dv_len(e1) * dv_len(e2) / fmax(dv_len(no), 1e-300);
            dv3 ngw = m_normal(inv, no);
            if (angle_cos(sf.ng, ngw) < 1.0 - 1e-5 - 1e3 * EPS_F * sliver)
                ok = 0, why = "ng is not inv^T (e1 x e2)";
            uint32_t owner = m->tri_owner ? m->tri_owner[h->prim] : d->owner;
            if (sf.owner != (owner & ~ACCEL_OWNER_SMOOTH))
                ok = 0, why = "owner";
            if (m->normals && (owner & ACCEL_OWNER_SMOOTH)) {
                float w0 = 1.0f - h->u - h->v;
                dv3 nb = dv_add(dv_add(dv_scale(dv(m->normals[t[0]]), w0),
                                       dv_scale(dv(m->normals[t[1]]), h->u)),
                                dv_scale(dv(m->normals[t[2]]), h->v));
                dv3 nsw = m_normal(inv, nb);
                if (dv_len(nb) > 1e-3 && angle_cos(sf.ns, nsw) < 1.0 - 1e-4)
                    ok = 0, why = "ns is not the blend of vertex normals";
            } else if (angle_cos(sf.ns, dv(sf.ng)) < 1.0 - 1e-6) {
                ok = 0, why = "flat-shaded ns differs from ng";
            }
        }
    }
    if (!ok)
        report("%s surface_at inst=%#x prim=%u t=%.9g: %s (ng=(%g %g %g) ns=(%g %g %g))", isa,
               h->inst, h->prim, h->t, why, sf.ng.x, sf.ng.y, sf.ng.z, sf.ns.x, sf.ns.y, sf.ns.z);
    return ok;
}

/* Barycentrics of a sure triangle hit agree with the reference's. */
static int check_uv(const struct scn *s, const struct hit *h, const struct cand *c)
{
    if (!c || !c->sure || (h->inst & ACCEL_PLANE_BIT) || s->desc[h->inst].kind != ACCEL_MESH)
        return 1;
    double tol = 2.0 * c->btol + 1e-5;
    return fabs(h->u - c->u) <= tol && fabs(h->v - c->v) <= tol;
}

struct qres {
    int got, gotc, occ;
    struct hit h, hc;
};

static struct ref s_ref0, s_ref1; /* reused between rays */

/* Both ISAs agree where the reference allows one answer only. */
static int isas_agree(const struct ref *rf, int got0, const struct hit *h0, int got1,
                      const struct hit *h1)
{
    int unique;
    const struct cand *c = ref_unique(rf, &unique);
    if (!unique)
        return 1;
    if (got0 != got1)
        return 0;
    if (!got0)
        return 1;
    if (h0->inst != h1->inst || h0->prim != h1->prim)
        return 0;
    double noise = c ? c->tol - T_REL * fabs(c->t) : 0.0;
    return fabs(h0->t - h1->t) <= 2e-5 * fabs(h0->t) + noise;
}

/* Runs the queries `what` for ray r on every ISA and checks them; counts failures. */
static void verify_ray(const struct scn *s, const ray *r, unsigned what, struct tally *ty,
                       struct qres *out)
{
    if (what & (Q_CLOSEST | Q_OCCLUDED))
        ref_trace(s, r, 0, &s_ref0);
    if (what & Q_CULL)
        ref_trace(s, r, 1, &s_ref1);
    struct qres res[MAX_ISAS];
    memset(res, 0, sizeof res);
    ty->rays++;
    for (int k = 0; k < s_nisas; k++) {
        const char *isa = s_isas[k];
        if (accel_force_isa(isa) != 0)
            abort();
        struct qres *q = &res[k];
        const struct cand *c;
        if (what & Q_CLOSEST) {
            q->got = accel_intersect(s->a, r, 0, &q->h);
            ty->hits += q->got;
            if (!ref_accepts(&s_ref0, r, q->got, &q->h, &c)) {
                ty->fails++;
                report_ray(isa, "intersect", r, q->got, &q->h, &s_ref0);
            } else if (!check_uv(s, &q->h, c)) {
                ty->fails++;
                report("%s intersect: u, v = %.9g, %.9g; reference %.9g, %.9g (tol %g)", isa,
                       q->h.u, q->h.v, c->u, c->v, c->btol);
            } else if (q->got && (what & Q_SURFACE) && !check_surface(s, r, &q->h, isa)) {
                ty->fails++;
            }
        }
        if (what & Q_CULL) {
            q->gotc = accel_intersect(s->a, r, ACCEL_CULL_BACK, &q->hc);
            if (!(what & Q_CLOSEST))
                ty->hits += q->gotc;
            if (!ref_accepts(&s_ref1, r, q->gotc, &q->hc, &c)) {
                ty->fails++;
                report_ray(isa, "intersect CULL_BACK", r, q->gotc, &q->hc, &s_ref1);
            }
        }
        if (what & Q_OCCLUDED) {
            q->occ = accel_occluded(s->a, r);
            /* culling never applies to shadow rays: the reference without it */
            if (q->occ ? s_ref0.n == 0 : s_ref0.nsure > 0) {
                ty->fails++;
                report_ray(isa, "occluded", r, q->occ, &q->h, &s_ref0);
            }
        }
    }
    for (int k = 1; k < s_nisas; k++) {
        const struct qres *a = &res[0], *b = &res[k];
        int ok = 1;
        if ((what & Q_CLOSEST) && !isas_agree(&s_ref0, a->got, &a->h, b->got, &b->h))
            ok = 0;
        if ((what & Q_CULL) && !isas_agree(&s_ref1, a->gotc, &a->hc, b->gotc, &b->hc))
            ok = 0;
        if ((what & Q_OCCLUDED) && s_ref0.nsure == s_ref0.n && a->occ != b->occ)
            ok = 0;
        if (!ok) {
            ty->fails++;
            report("%s and %s disagree: ray o=(%.9g %.9g %.9g) d=(%.9g %.9g %.9g): "
                   "got %d/%d t %.9g/%.9g prim %u/%u, culled %d/%d, occluded %d/%d",
                   s_isas[0], s_isas[k], r->o.x, r->o.y, r->o.z, r->d.x, r->d.y, r->d.z, a->got,
                   b->got, a->h.t, b->h.t, a->h.prim, b->h.prim, a->gotc, b->gotc, a->occ, b->occ);
        }
    }
    if (out)
        memcpy(out, res, s_nisas * sizeof *out);
}

/* A ray for s: from around the scene in a random direction, or aimed at a
 * random surface point of a random instance from near or far. */
static ray scene_ray(const struct scn *s, aabb around, struct rng *g)
{
    ray r;
    r.tmin = 0.0f;
    r.tmax = INFINITY;
    vec3 ext = vec3_sub(around.hi, around.lo);
    float size = fmaxf(ext.x, fmaxf(ext.y, ext.z));
    uint32_t kind = rng_below(g, 5);
    if (kind == 0 || s->n == 0) {
        r.o = vec3_add(around.lo, vec3_mul(ext, vec3_make((float)rng_unit(g), (float)rng_unit(g),
                                                          (float)rng_unit(g))));
        r.d = vec3_scale(rng_dir(g), rng_range(g, 0.5f, 2.0f));
        return r;
    }
    uint32_t i = rng_below(g, s->n);
    dv3 po;
    if (s->desc[i].kind == ACCEL_SPHERE) {
        po = dv(rng_dir(g));
    } else {
        const struct mesh *m = s->mesh[i];
        const uint32_t *t = &m->tris[3 * (size_t)rng_below(g, m->ntris)];
        double a = rng_unit(g), b = rng_unit(g);
        if (a + b > 1.0)
            a = 1.0 - a, b = 1.0 - b;
        dv3 v0 = dv(m->pos[t[0]]), v1 = dv(m->pos[t[1]]), v2 = dv(m->pos[t[2]]);
        po = dv_add(v0, dv_add(dv_scale(dv_sub(v1, v0), a), dv_scale(dv_sub(v2, v0), b)));
    }
    vec3 p = fv(m_point(&s->desc[i].world_from_object, po));
    aabb wb = scn_world_box(s, i);
    vec3 we = vec3_sub(wb.hi, wb.lo);
    float isize = fmaxf(we.x, fmaxf(we.y, we.z));
    float dist = kind <= 2 ? rng_range(g, 0.2f, 3.0f) * isize : rng_range(g, 0.2f, 1.0f) * size;
    r.o = vec3_add(p, vec3_scale(rng_dir(g), dist));
    r.d = vec3_scale(vec3_sub(p, r.o), rng_range(g, 0.3f, 3.0f) / dist);
    if (kind == 4) /* a finite interval ending before or after the aimed point */
        r.tmax = rng_range(g, 0.5f, 1.5f) * dist / vec3_length(r.d);
    return r;
}

static aabb grow(aabb b, float f)
{
    vec3 c = aabb_center(b), h = vec3_scale(vec3_sub(b.hi, b.lo), 0.5f * f);
    aabb r = {vec3_sub(c, h), vec3_add(c, h)};
    return r;
}

static aabb scn_bounds(const struct scn *s)
{
    aabb b = aabb_empty();
    for (uint32_t i = 0; i < s->n; i++)
        b = aabb_union(b, scn_world_box(s, i));
    if (aabb_is_empty(b))
        b = (aabb){{-1, -1, -1}, {1, 1, 1}};
    return b;
}

/* nrays scene rays through verify_ray; returns the failure count. */
static long run_rays(const struct scn *s, int nrays, unsigned what, uint64_t seed)
{
    struct rng g = rng_seed(seed);
    aabb around = grow(scn_bounds(s), 1.6f);
    struct tally ty = {0, 0, 0};
    for (int i = 0; i < nrays; i++) {
        ray r = scene_ray(s, around, &g);
        verify_ray(s, &r, what, &ty, NULL);
    }
    /* a suite of rays that all miss would prove little */
    if (ty.hits * 5 < ty.rays * s_nisas && nrays > 50) {
        report("only %ld hits for %ld rays", ty.hits, ty.rays);
        ty.fails++;
    }
    return ty.fails;
}

static mat4 mul3(mat4 a, mat4 b, mat4 c) { return xform_mul(a, xform_mul(b, c)); }

/* ------------------------------------------------------ tests */

TEST(accel_force_isa_selects_kernels)
{
    CHECK_INT(accel_force_isa("sse2"), 0);
    CHECK(!strcmp(accel_isa(), "sse2"));
    CHECK_INT(accel_force_isa("no-such-isa"), -1);
    CHECK(!strcmp(accel_isa(), "sse2")); /* a failed force changes nothing */
    if (accel_force_isa("avx2") == 0)
        CHECK(!strcmp(accel_isa(), "avx2"));
    else
        printf("  note: no AVX2+FMA on this CPU\n");
}

TEST(accel_soup_matches_brute_force)
{
    isa_init();
    struct rng g = rng_seed(1);
    struct mesh *m = mesh_soup(3000, 10.0f, 1.2f, &g);
    struct scn s = {0};
    scn_add(&s, ACCEL_MESH, m, xform_identity(), 3);
    REQUIRE(scn_build(&s, 1) == 0);
    CHECK_INT(run_rays(&s, 4000, Q_ALL, 2), 0);
    scn_free(&s);
    mesh_destroy(&m);
}

TEST(accel_instances_match_brute_force)
{
    /* one soup and one closed mesh placed by every kind of transform, spheres
     * and planes, all overlapping enough to make closest-hit ordering matter */
    isa_init();
    struct rng g = rng_seed(10);
    struct mesh *soup = mesh_soup(400, 1.5f, 0.5f, &g);
    struct mesh *ball = mesh_cube(5, 1, 1.0f);
    const double shear_rows[16] = {1, 0.5, 0, 1, 0, 1, 0.3, -2, 0.2, 0, 1, 0.5, 0, 0, 0, 1};
    mat4 xf[] = {
        xform_identity(),
        xform_translate(4, -3, 1),
        xform_mul(xform_translate(-4, 2, -1), xform_rotate(37, 1, 2, 3)),
        xform_mul(xform_translate(0, 5, 3), xform_scale(2.5, 2.5, 2.5)),
        xform_mul(xform_translate(5, 4, -3), xform_scale(1, 3, 0.2)),
        xform_mul(xform_translate(-5, -5, 2), xform_scale(-1, 1, 1)),
        mul3(xform_translate(-3, 6, -4), xform_rotate(-70, 0.3, -1, 0.2),
             xform_scale(-2, 0.5, 1.3)),
        xform_mul(xform_translate(2, -6, -2), xform_from_rows(shear_rows)),
    };
    struct scn s = {0};
    for (size_t i = 0; i < NELEM(xf); i++) {
        scn_add(&s, ACCEL_MESH, soup, xf[i], (uint32_t)(10 + i));
        scn_add(&s, ACCEL_MESH, ball, xform_mul(xform_translate(1.5, 0.5, -0.5), xf[i]),
                (uint32_t)(20 + i));
    }
    scn_add(&s, ACCEL_SPHERE, NULL, xform_identity(), 30);
    scn_add(&s, ACCEL_SPHERE, NULL, xform_mul(xform_translate(0, -2, 4), xform_scale(2, 1, 0.5)),
            31);
    scn_add(&s, ACCEL_SPHERE, NULL,
            mul3(xform_translate(6, 0, 0), xform_rotate(30, 0, 0, 1), xform_scale(-1.5, 1, 1.5)),
            32);
    scn_plane(&s, vec3_make(0, 0, -9), vec3_make(0, 0, 1), 40);
    scn_plane(&s, vec3_make(0, 12, 0), vec3_make(0.2f, -1, 0.1f), 41);
    REQUIRE(scn_build(&s, 2) == 0);
    CHECK_INT(accel_instance_count(s.a), s.n);
    CHECK(accel_bytes(s.a) > 0);
    aabb ab = accel_bounds(s.a);
    for (uint32_t i = 0; i < s.n; i++) {
        aabb w = scn_world_box(&s, i);
        CHECK(ab.lo.x <= w.lo.x + 1e-4f && ab.lo.y <= w.lo.y + 1e-4f && ab.lo.z <= w.lo.z + 1e-4f &&
              ab.hi.x >= w.hi.x - 1e-4f && ab.hi.y >= w.hi.y - 1e-4f && ab.hi.z >= w.hi.z - 1e-4f);
    }
    CHECK_INT(run_rays(&s, 5000, Q_ALL, 11), 0);
    scn_free(&s);
    mesh_destroy(&soup);
    mesh_destroy(&ball);
}

/* Instances of a closed mesh: rays from outside and from inside. */
TEST(accel_closed_mesh_inside_and_outside)
{
    isa_init();
    struct mesh *ball = mesh_cube(8, 1, 1.0f);
    struct mesh *box = mesh_cube(3, 0, 1.0f);
    mat4 xf[] = {
        xform_identity(),
        mul3(xform_translate(1, 2, 3), xform_rotate(25, 1, 1, 0), xform_scale(3, 1, 0.5)),
        mul3(xform_translate(-2, 0, 1), xform_rotate(-40, 0, 1, 1), xform_scale(-2, 2, 2)),
    };
    struct rng g = rng_seed(20);
    for (size_t k = 0; k < NELEM(xf); k++)
        for (int which = 0; which < 2; which++) {
            const struct mesh *m = which ? box : ball;
            struct scn s = {0};
            scn_add(&s, ACCEL_MESH, m, xf[k], 1);
            REQUIRE(scn_build(&s, 1) == 0);
            struct tally ty = {0, 0, 0};
            long inside_culled_hits = 0, outside_misses = 0, inside_unoccluded = 0;
            for (int i = 0; i < 800; i++) {
                /* inside: a point well within the unit ball, any direction */
                vec3 pin = vec3_scale(rng_dir(&g), rng_range(&g, 0.0f, 0.5f));
                ray r;
                r.o = fv(m_point(&xf[k], dv(pin)));
                r.d = vec3_scale(rng_dir(&g), rng_range(&g, 0.5f, 2.0f));
                r.tmin = 0.0f;
                r.tmax = INFINITY;
                struct qres q[MAX_ISAS];
                verify_ray(&s, &r, Q_ALL, &ty, q);
                for (int j = 0; j < s_nisas; j++) {
                    inside_culled_hits += q[j].gotc; /* every face is seen from behind */
                    inside_unoccluded += !q[j].occ;  /* shadow rays ignore culling */
                }
                /* outside: from a point beyond the bounding sphere, aimed at the centre region */
                vec3 pout = vec3_scale(rng_dir(&g), rng_range(&g, 2.0f, 6.0f));
                vec3 aim = vec3_scale(rng_dir(&g), rng_range(&g, 0.0f, 0.4f));
                r.o = fv(m_point(&xf[k], dv(pout)));
                r.d = vec3_sub(fv(m_point(&xf[k], dv(aim))), r.o);
                verify_ray(&s, &r, Q_ALL, &ty, q);
                for (int j = 0; j < s_nisas; j++) {
                    outside_misses += !q[j].gotc;
                    if (q[j].gotc) {
                        /* the face hit with culling on faces the ray */
                        struct accel_surface sf;
                        accel_surface_at(s.a, &r, &q[j].hc, &sf);
                        if (vec3_dot(sf.ng, r.d) >= 0.0f) {
                            ty.fails++;
                            report("%s: culled query hit a face with ng . d >= 0", s_isas[j]);
                        }
                    }
                }
            }
            if (inside_culled_hits || outside_misses || inside_unoccluded)
                fprintf(stderr,
                        "  transform %zu mesh %d: %ld culled hits from inside, %ld misses "
                        "from outside, %ld unoccluded from inside\n",
                        k, which, inside_culled_hits, outside_misses, inside_unoccluded);
            CHECK_INT(inside_culled_hits, 0);
            CHECK_INT(outside_misses, 0);
            CHECK_INT(inside_unoccluded, 0);
            CHECK_INT(ty.fails, 0);
            scn_free(&s);
        }
    mesh_destroy(&ball);
    mesh_destroy(&box);
}

/* Exactly degenerate triangles: the edges the packs hold are exactly parallel
 * (or zero), so e1 x e2 = 0 in exact arithmetic and there is nothing to hit. */
TEST(accel_degenerate_triangles_never_hit)
{
    isa_init();
    struct rng g = rng_seed(30);
    const uint32_t ndeg = 420;
    struct mesh *room = mesh_cube(2, 0, 100.0f); /* a backdrop every ray ends on */
    struct mesh *m = mesh_new(3 * ndeg + room->nverts, ndeg + room->ntris);
    for (uint32_t i = 0; i < ndeg; i++) {
        /* v0 on a 2^-4 grid, e on a 2^-12 grid: v0 + r e is exact for r in {-1, 2, 3} */
        vec3 v0, e;
        float *pv = &v0.x, *pe = &e.x;
        for (int k = 0; k < 3; k++) {
            pv[k] = (float)((int)rng_below(&g, 257) - 128) / 16.0f;
            pe[k] = (float)((int)rng_below(&g, 16385) - 8192) / 4096.0f;
        }
        vec3 v1 = vec3_add(v0, e), v2 = vec3_add(v0, vec3_scale(e, 2.0f));
        vec3 v3 = vec3_add(v0, vec3_scale(e, 3.0f)), vm = vec3_sub(v0, e);
        switch (i % 7) {
        case 0:
            mesh_tri(m, i, v0, v1, v2);
            break; /* collinear, v2 beyond v1 */
        case 1:
            mesh_tri(m, i, v0, v3, v1);
            break; /* collinear, v2 between */
        case 2:
            mesh_tri(m, i, v1, vm, v0);
            break; /* collinear, v0 in the middle */
        case 3:
            mesh_tri(m, i, v0, v0, v0);
            break; /* a point */
        case 4:
            mesh_tri(m, i, v0, v0, v2);
            break; /* repeated vertex */
        case 5:
            mesh_tri(m, i, v0, v2, v2);
            break;
        default:
            mesh_tri(m, i, v2, v0, v2);
            break;
        }
        dv3 e1 = dv(vec3_sub(m->pos[3 * i + 1], m->pos[3 * i]));
        dv3 e2 = dv(vec3_sub(m->pos[3 * i + 2], m->pos[3 * i]));
        dv3 n = dv_cross(e1, e2);
        REQUIRE(n.x == 0.0 && n.y == 0.0 && n.z == 0.0);
    }
    for (uint32_t i = 0; i < room->nverts; i++)
        m->pos[3 * ndeg + i] = room->pos[i];
    for (uint32_t i = 0; i < 3 * room->ntris; i++)
        m->tris[3 * ndeg + i] = 3 * ndeg + room->tris[i];
    mesh_commit(m, 1);
    struct scn s = {0};
    scn_add(&s, ACCEL_MESH, m, xform_identity(), 1);
    REQUIRE(scn_build(&s, 1) == 0);
    struct tally ty = {0, 0, 0};
    long deg_hits[MAX_ISAS] = {0}, deg_occluded[MAX_ISAS] = {0};
    for (int i = 0; i < 24000; i++) {
        /* aimed at a point of the segment (or at the point) from a random side */
        uint32_t k = rng_below(&g, ndeg);
        dv3 a = dv(m->pos[3 * k]), b = dv(m->pos[3 * k + 1]), c = dv(m->pos[3 * k + 2]);
        dv3 far = dv_len(dv_sub(b, a)) > dv_len(dv_sub(c, a)) ? b : c;
        vec3 p = fv(dv_add(a, dv_scale(dv_sub(far, a), rng_unit(&g))));
        ray r;
        r.o = vec3_add(p, vec3_scale(rng_dir(&g), rng_range(&g, 0.3f, 4.0f)));
        r.d = vec3_sub(p, r.o);
        r.tmin = 0.0f;
        r.tmax = INFINITY;
        struct qres q[MAX_ISAS];
        verify_ray(&s, &r, Q_CLOSEST | Q_CULL | Q_SURFACE, &ty, q);
        /* and a shadow ray that ends just past the segment (so the room is out of reach) */
        ray sh = r;
        sh.tmax = 1.01f;
        ref_trace(&s, &sh, 0, &s_ref0);
        for (int j = 0; j < s_nisas; j++) {
            if (q[j].got && q[j].h.prim < ndeg)
                deg_hits[j]++;
            accel_force_isa(s_isas[j]);
            if (accel_occluded(s.a, &sh) && s_ref0.n == 0)
                deg_occluded[j]++;
        }
    }
    for (int j = 0; j < s_nisas; j++) {
        if (deg_hits[j] || deg_occluded[j])
            fprintf(stderr,
                    "  %s: %ld closest hits on degenerate triangles, %ld shadow rays "
                    "stopped by them (of 24000)\n",
                    s_isas[j], deg_hits[j], deg_occluded[j]);
        CHECK_INT(deg_hits[j], 0);
        CHECK_INT(deg_occluded[j], 0);
    }
    CHECK_INT(ty.fails, 0);
    scn_free(&s);
    mesh_destroy(&m);
    mesh_destroy(&room);
}

/* A grid of axis-aligned quads in the plane `axis` = c over [lo, hi)^2 with
 * step h (coordinates computed from integers, so shared corners are equal). */
static uint32_t grid_quads(struct mesh *m, uint32_t t, int axis, float c, int n0, int n1, float h)
{
    for (int j = n0; j < n1; j++)
        for (int i = n0; i < n1; i++) {
            float a0 = (float)i * h, a1 = (float)(i + 1) * h, b0 = (float)j * h,
                  b1 = (float)(j + 1) * h;
            vec3 q[4];
            float uv[4][2] = {{a0, b0}, {a1, b0}, {a1, b1}, {a0, b1}};
            for (int k = 0; k < 4; k++) {
                float p[3];
                p[axis] = c;
                p[(axis + 1) % 3] = uv[k][0];
                p[(axis + 2) % 3] = uv[k][1];
                q[k] = vec3_make(p[0], p[1], p[2]);
            }
            mesh_tri(m, t++, q[0], q[1], q[2]);
            mesh_tri(m, t++, q[0], q[2], q[3]);
        }
    return t;
}

TEST(accel_axis_aligned_geometry_and_axis_rays)
{
    /* a room of axis-aligned grids (step 0.3, not a power of two) and boxes in
     * it; rays along the axes, in axis planes, and with tiny components */
    isa_init();
    struct mesh *m = mesh_new(3 * 1200, 1200);
    uint32_t t = 0;
    for (int axis = 0; axis < 3; axis++) {
        t = grid_quads(m, t, axis, 0.0f, 0, 10, 0.3f);
        t = grid_quads(m, t, axis, 1.2f, 2, 6, 0.3f); /* an inner wall per axis */
    }
    m->ntris = t;
    mesh_commit(m, 1);
    struct mesh *cube = mesh_cube(2, 0, 0.25f);
    struct scn s = {0};
    scn_add(&s, ACCEL_MESH, m, xform_identity(), 1);
    scn_add(&s, ACCEL_MESH, cube, xform_translate(2.1, 2.1, 2.1), 2);
    scn_add(&s, ACCEL_MESH, cube, xform_translate(0.6, 2.4, 0.9), 3);
    REQUIRE(scn_build(&s, 1) == 0);
    static const float dirs[][3] = {
        {0, 0, -1},         {0, 0, 1},
        {1, 0, 0},          {-1, 0, 0},
        {0, 1, 0},          {0, -1, 0},
        {-0.0f, -0.0f, -1}, {-0.0f, 1, -0.0f},
        {1, 1, 0},          {0, -1, 1},
        {-1, 0, -1},        {1e-35f, 0, -1},
        {0, -1e-33f, 1},    {1e-20f, -1e-20f, -1},
        {-3, 1e-31f, 0},
    };
    struct rng g = rng_seed(40);
    struct tally ty = {0, 0, 0};
    long nan_results = 0;
    for (int i = 0; i < 6000; i++) {
        const float *d = dirs[rng_below(&g, NELEM(dirs))];
        ray r;
        r.o = vec3_make(rng_range(&g, 0.05f, 2.95f), rng_range(&g, 0.05f, 2.95f),
                        rng_range(&g, 0.05f, 2.95f));
        r.d = vec3_scale(vec3_make(d[0], d[1], d[2]), rng_range(&g, 0.5f, 2.0f));
        r.tmin = 0.0f;
        r.tmax = rng_below(&g, 4) ? INFINITY : rng_range(&g, 0.1f, 3.0f);
        struct qres q[MAX_ISAS];
        verify_ray(&s, &r, Q_ALL, &ty, q);
        for (int j = 0; j < s_nisas; j++)
            if (q[j].got && !(isfinite(q[j].h.t) && isfinite(q[j].h.u) && isfinite(q[j].h.v)))
                nan_results++;
    }
    CHECK_INT(nan_results, 0);
    CHECK_INT(ty.fails, 0);
    /* a zero direction hits nothing and stops nothing */
    for (int j = 0; j < s_nisas; j++) {
        accel_force_isa(s_isas[j]);
        ray r = {{1.0f, 1.0f, 1.0f}, {0, 0, 0}, 0.0f, INFINITY};
        struct hit h;
        CHECK(!accel_intersect(s.a, &r, 0, &h));
        CHECK(!accel_occluded(s.a, &r));
    }
    scn_free(&s);
    mesh_destroy(&m);
    mesh_destroy(&cube);
}

/* Rays with a zero direction component running exactly in the plane of a
 * mesh's outer edge (o.x = x0 with d = (0, 0, -1), and so on). The triangle
 * test is exact here (the ray's coordinate is the edge's, and the edge leaves
 * v0, so u or v is exactly 0), edges are inclusive, so the edge is hit and the
 * ray is occluded; only the slab test can lose it. The box face the ray lies
 * on is the slab's near plane or its far plane depending on the sign of the
 * zero (+0: lo is near; -0: hi is). */
TEST(accel_axis_ray_along_mesh_boundary_hits_edge)
{
    isa_init();
    struct rng g = rng_seed(50);
    long misses[MAX_ISAS][2] = {{0}}, unoccluded[MAX_ISAS] = {0}, total[2] = {0, 0};
    for (int q = 0; q < 60; q++) {
        /* one quad [x0, x1] x [y0, y1] at z = z0, corners at multiples of 0.01 */
        float x0 = (float)(int)rng_below(&g, 300) * 0.01f;
        float y0 = (float)(int)rng_below(&g, 300) * 0.01f;
        float x1 = x0 + (float)(1 + (int)rng_below(&g, 100)) * 0.01f;
        float y1 = y0 + (float)(1 + (int)rng_below(&g, 100)) * 0.01f;
        float z0 = (float)(int)rng_below(&g, 100) * 0.01f;
        struct mesh *m = mesh_new(6, 2);
        /* every outer edge leaves v0 of its triangle (u = 0 or v = 0 exactly there) */
        mesh_tri(m, 0, vec3_make(x0, y0, z0), vec3_make(x1, y0, z0), vec3_make(x0, y1, z0));
        mesh_tri(m, 1, vec3_make(x1, y1, z0), vec3_make(x0, y1, z0), vec3_make(x1, y0, z0));
        mesh_commit(m, 1);
        struct scn s = {0};
        scn_add(&s, ACCEL_MESH, m, xform_identity(), 1);
        REQUIRE(scn_build(&s, 1) == 0);
        for (int i = 0; i < 40; i++) {
            int edge = i % 4; /* x = x0, x = x1, y = y0, y = y1 */
            float fx = rng_range(&g, x0, x1), fy = rng_range(&g, y0, y1);
            if (fx <= x0 || fx >= x1)
                fx = 0.5f * (x0 + x1);
            if (fy <= y0 || fy >= y1)
                fy = 0.5f * (y0 + y1);
            vec3 o = edge == 0   ? vec3_make(x0, fy, z0)
                     : edge == 1 ? vec3_make(x1, fy, z0)
                     : edge == 2 ? vec3_make(fx, y0, z0)
                                 : vec3_make(fx, y1, z0);
            int up = (i / 4) % 2;
            float zero = (i / 8) % 2 ? -0.0f : 0.0f;
            int far = (edge & 1) == !signbit(zero); /* hi face with +0, lo face with -0 */
            ray r;
            r.o = vec3_make(o.x, o.y, up ? z0 - 1.0f : z0 + 1.0f);
            r.d = vec3_make(zero, zero, up ? 1.0f : -1.0f);
            r.tmin = 0.0f;
            r.tmax = INFINITY;
            float texp = up ? z0 - (z0 - 1.0f) : (z0 + 1.0f) - z0;
            total[far]++;
            for (int j = 0; j < s_nisas; j++) {
                accel_force_isa(s_isas[j]);
                struct hit h;
                int got = accel_intersect(s.a, &r, 0, &h);
                if (!got || fabsf(h.t - texp) > 1e-5f) {
                    misses[j][far]++;
                    report("%s: edge %d (%s face) of quad [%.9g, %.9g] x [%.9g, %.9g] z=%.9g "
                           "missed by o=(%.9g, %.9g, %.9g) d=(%g, %g, %g)",
                           s_isas[j], edge, far ? "far" : "near", x0, x1, y0, y1, z0, r.o.x, r.o.y,
                           r.o.z, r.d.x, r.d.y, r.d.z);
                }
                unoccluded[j] += !accel_occluded(s.a, &r);
            }
        }
        scn_free(&s);
        mesh_destroy(&m);
    }
    for (int j = 0; j < s_nisas; j++) {
        if (misses[j][0] || misses[j][1] || unoccluded[j])
            fprintf(stderr,
                    "  %s: missed %ld of %ld rays on a near face, %ld of %ld on a far "
                    "face; %ld not occluded\n",
                    s_isas[j], misses[j][0], total[0], misses[j][1], total[1], unoccluded[j]);
        CHECK_INT(misses[j][0], 0);
        CHECK_INT(misses[j][1], 0);
        CHECK_INT(unoccluded[j], 0);
    }
}

/* The same in the middle of a grid: the ray runs in the plane shared by the
 * boxes on both sides of an inner grid line. On the +side the line is the edge
 * v0-v2 of a triangle (u = 0 exactly), on the -side it is the edge v1-v2
 * (u + v = 1, rounded), so the +side must not be lost by the slab test. */
TEST(accel_axis_ray_along_interior_edge_hits)
{
    isa_init();
    struct mesh *m = mesh_new(3 * 2 * 400, 2 * 400);
    uint32_t t = grid_quads(m, 0, 2, 0.5f, 0, 20, 0.07f);
    m->ntris = t;
    mesh_commit(m, 1);
    struct scn s = {0};
    scn_add(&s, ACCEL_MESH, m, xform_identity(), 1);
    REQUIRE(scn_build(&s, 1) == 0);
    struct rng g = rng_seed(55);
    long misses[MAX_ISAS] = {0}, total = 0;
    for (int i = 0; i < 4000; i++) {
        int k = 1 + (int)rng_below(&g, 19); /* an interior line */
        float line = (float)k * 0.07f, other = rng_range(&g, 0.01f, 1.39f);
        ray r;
        r.o = i % 2 ? vec3_make(line, other, 1.5f) : vec3_make(other, line, 1.5f);
        r.d = vec3_make(0, 0, -1);
        r.tmin = 0.0f;
        r.tmax = INFINITY;
        total++;
        for (int j = 0; j < s_nisas; j++) {
            accel_force_isa(s_isas[j]);
            struct hit h;
            if (!accel_intersect(s.a, &r, 0, &h) || fabsf(h.t - 1.0f) > 1e-5f)
                misses[j]++;
        }
    }
    for (int j = 0; j < s_nisas; j++) {
        if (misses[j])
            fprintf(stderr, "  %s: %ld of %ld interior-line rays missed\n", s_isas[j], misses[j],
                    total);
        CHECK_INT(misses[j], 0);
    }
    scn_free(&s);
    mesh_destroy(&m);
}

TEST(accel_rays_from_surface_respect_tmin)
{
    isa_init();
    struct rng g = rng_seed(60);
    struct mesh *soup = mesh_soup(800, 3.0f, 0.8f, &g);
    struct mesh *ball = mesh_cube(6, 1, 1.0f);
    struct mesh *flat = mesh_new(3 * 200, 200);
    flat->ntris = grid_quads(flat, 0, 2, 0.3f, -5, 5, 0.3f);
    mesh_commit(flat, 1);
    struct scn s = {0};
    scn_add(&s, ACCEL_MESH, soup, xform_identity(), 1);
    scn_add(&s, ACCEL_MESH, ball, xform_mul(xform_translate(0.5, 0, 0), xform_scale(2, 1.5, 1)), 2);
    scn_add(&s, ACCEL_MESH, flat, xform_identity(), 3);
    REQUIRE(scn_build(&s, 1) == 0);
    struct tally ty = {0, 0, 0};
    long self_hits = 0;
    for (int i = 0; i < 3000; i++) {
        /* a point on a random triangle of a random instance, computed in float */
        uint32_t inst = rng_below(&g, s.n);
        const struct mesh *m = s.mesh[inst];
        uint32_t k = rng_below(&g, m->ntris);
        const uint32_t *tri = &m->tris[3 * (size_t)k];
        float a = (float)rng_unit(&g), b = (float)rng_unit(&g);
        if (a + b > 1.0f)
            a = 1.0f - a, b = 1.0f - b;
        vec3 v0 = m->pos[tri[0]];
        vec3 po = vec3_add(v0, vec3_add(vec3_scale(vec3_sub(m->pos[tri[1]], v0), a),
                                        vec3_scale(vec3_sub(m->pos[tri[2]], v0), b)));
        ray r;
        r.o = fv(m_point(&s.desc[inst].world_from_object, dv(po)));
        r.d = vec3_scale(rng_dir(&g), rng_range(&g, 0.5f, 2.0f));
        r.tmax = INFINITY;
        r.tmin = 0.0f;
        verify_ray(&s, &r, Q_ALL, &ty, NULL);
        r.tmin = 1e-4f;
        struct qres q[MAX_ISAS];
        verify_ray(&s, &r, Q_ALL, &ty, q);
        /* leaving a flat triangle at a clear angle, it cannot be met past tmin (grazing
         * rays may: the float origin is off the plane by rounding) */
        dv3 nw = m_normal(&s.inv[inst], dv_cross(dv(vec3_sub(m->pos[tri[1]], v0)),
                                                 dv(vec3_sub(m->pos[tri[2]], v0))));
        int clear = fabs(angle_cos(r.d, nw)) > 0.05;
        for (int j = 0; j < s_nisas; j++)
            if (clear && q[j].got && q[j].h.inst == inst && q[j].h.prim == k) {
                self_hits++;
                report("%s: ray from inst %u prim %u met it again at t=%g", s_isas[j], inst, k,
                       q[j].h.t);
            }
    }
    CHECK_INT(self_hits, 0);
    CHECK_INT(ty.fails, 0);
    scn_free(&s);
    mesh_destroy(&soup);
    mesh_destroy(&ball);
    mesh_destroy(&flat);
}

TEST(accel_tmax_just_before_and_after_hit)
{
    isa_init();
    struct rng g = rng_seed(70);
    struct mesh *soup = mesh_soup(1500, 6.0f, 0.9f, &g);
    struct scn s = {0};
    scn_add(&s, ACCEL_MESH, soup, xform_identity(), 1);
    scn_add(&s, ACCEL_MESH, soup, xform_mul(xform_rotate(90, 0, 1, 0), xform_scale(0.5, 1, 2)), 2);
    scn_add(&s, ACCEL_SPHERE, NULL, xform_mul(xform_translate(1, 1, 1), xform_scale(2, 2, 2)), 3);
    scn_plane(&s, vec3_make(0, 0, -7), vec3_make(0, 0, 1), 4);
    REQUIRE(scn_build(&s, 1) == 0);
    aabb around = grow(scn_bounds(&s), 1.5f);
    struct tally ty = {0, 0, 0};
    long wrong_before = 0, wrong_after = 0, tested = 0;
    for (int i = 0; i < 3000; i++) {
        ray r = scene_ray(&s, around, &g);
        r.tmax = INFINITY;
        ref_trace(&s, &r, 0, &s_ref0);
        int unique;
        const struct cand *c = ref_unique(&s_ref0, &unique);
        if (!unique || !c || c->t < 1e-2)
            continue;
        struct cand want = *c;
        tested++;
        ray before = r, after = r;
        before.tmax = (float)(want.t * (1.0 - 1e-3));
        after.tmax = (float)(want.t * (1.0 + 1e-3));
        struct qres qb[MAX_ISAS], qa[MAX_ISAS];
        verify_ray(&s, &before, Q_CLOSEST | Q_OCCLUDED, &ty, qb);
        verify_ray(&s, &after, Q_CLOSEST | Q_OCCLUDED, &ty, qa);
        for (int j = 0; j < s_nisas; j++) {
            if (qb[j].got && qb[j].h.inst == want.inst && qb[j].h.prim == want.prim)
                wrong_before++;
            if (!qa[j].got || qa[j].h.inst != want.inst || qa[j].h.prim != want.prim || !qa[j].occ)
                wrong_after++;
        }
    }
    CHECK(tested > 500);
    CHECK_INT(wrong_before, 0);
    CHECK_INT(wrong_after, 0);
    CHECK_INT(ty.fails, 0);
    scn_free(&s);
    mesh_destroy(&soup);
}

TEST(accel_huge_and_tiny_coordinates)
{
    isa_init();
    static const struct {
        float scale, offset;
    } cases[] = {{1e4f, 0.0f}, {1e-3f, 0.0f}, {1.0f, 1e4f}, {1e-3f, 1.0f}};
    for (size_t k = 0; k < NELEM(cases); k++) {
        struct rng g = rng_seed(80 + k);
        float sc = cases[k].scale, off = cases[k].offset;
        /* baked into the floats, and placed by a transform */
        struct mesh *baked = mesh_soup(1500, 5.0f * sc, 0.8f * sc, &g);
        for (uint32_t i = 0; i < baked->nverts; i++)
            baked->pos[i] = vec3_add(baked->pos[i], vec3_make(off, -off, off));
        bvh_destroy(&baked->bvh);
        mesh_commit(baked, 1);
        struct mesh *unit = mesh_soup(500, 5.0f, 0.8f, &g);
        struct mesh *ball = mesh_cube(4, 1, 1.0f);
        struct scn s = {0};
        scn_add(&s, ACCEL_MESH, baked, xform_identity(), 1);
        mat4 place = xform_mul(xform_translate(off + 2.0 * sc, -off, off), xform_scale(sc, sc, sc));
        scn_add(&s, ACCEL_MESH, unit, xform_mul(place, xform_rotate(20, 1, 0, 1)), 2);
        scn_add(&s, ACCEL_MESH, ball, xform_mul(place, xform_scale(1.5, 1, 0.7)), 3);
        scn_add(&s, ACCEL_SPHERE, NULL, xform_mul(place, xform_translate(-3, 2, 0)), 4);
        REQUIRE(scn_build(&s, 1) == 0);
        long f = run_rays(&s, 2500, Q_ALL, 90 + k);
        if (f)
            fprintf(stderr, "  scale %g offset %g: %ld failures\n", sc, off, f);
        CHECK_INT(f, 0);
        scn_free(&s);
        mesh_destroy(&baked);
        mesh_destroy(&unit);
        mesh_destroy(&ball);
    }
}

TEST(accel_cull_back_follows_winding)
{
    isa_init();
    /* one triangle with winding normal +z */
    struct mesh *m = mesh_new(3, 1);
    mesh_tri(m, 0, vec3_make(0, 0, 0), vec3_make(1, 0, 0), vec3_make(0, 1, 0));
    mesh_commit(m, 1);
    struct scn s = {0};
    scn_add(&s, ACCEL_MESH, m, xform_identity(), 1);
    REQUIRE(scn_build(&s, 1) == 0);
    ray down = {{0.25f, 0.25f, 1.0f}, {0, 0, -1}, 0.0f, INFINITY};
    ray up = {{0.25f, 0.25f, -1.0f}, {0, 0, 1}, 0.0f, INFINITY};
    for (int j = 0; j < s_nisas; j++) {
        accel_force_isa(s_isas[j]);
        struct hit h;
        CHECK(accel_intersect(s.a, &down, ACCEL_CULL_BACK, &h)); /* against the normal: front */
        CHECK(!accel_intersect(s.a, &up, ACCEL_CULL_BACK, &h));  /* along it: back, culled */
        CHECK(accel_intersect(s.a, &up, 0, &h));
        CHECK(accel_occluded(s.a, &up)); /* shadow rays never cull */
        CHECK(accel_occluded(s.a, &down));
    }
    scn_free(&s);
    mesh_destroy(&m);

    /* random soup, culled queries against the reference, direct and instanced */
    struct rng g = rng_seed(100);
    struct mesh *soup = mesh_soup(1000, 4.0f, 1.0f, &g);
    scn_add(&s, ACCEL_MESH, soup, xform_identity(), 1);
    REQUIRE(scn_build(&s, 1) == 0);
    CHECK_INT(run_rays(&s, 3000, Q_CLOSEST | Q_CULL, 101), 0);
    scn_free(&s);
    scn_add(&s, ACCEL_MESH, soup, xform_mul(xform_rotate(50, 1, -1, 0), xform_scale(1, -2, 0.5)),
            1);
    scn_add(&s, ACCEL_MESH, soup, xform_translate(3, 3, 3), 2);
    REQUIRE(scn_build(&s, 1) == 0);
    CHECK_INT(run_rays(&s, 3000, Q_CLOSEST | Q_CULL, 102), 0);
    scn_free(&s);
    mesh_destroy(&soup);
}

/* The mesh baked into world space as scene.c does it: corners transformed,
 * two corners swapped when the transform mirrors, so the winding normal keeps
 * pointing to the same side. */
static struct mesh *bake(const struct mesh *src, mat4 wfo)
{
    struct mesh *m = mesh_new(src->nverts, src->ntris);
    for (uint32_t i = 0; i < src->nverts; i++)
        m->pos[i] = xform_point(wfo, src->pos[i]);
    int flip = xform_det3(wfo) < 0.0;
    for (uint32_t i = 0; i < src->ntris; i++) {
        const uint32_t *t = &src->tris[3 * (size_t)i];
        m->tris[3 * i] = t[0];
        m->tris[3 * i + 1] = flip ? t[2] : t[1];
        m->tris[3 * i + 2] = flip ? t[1] : t[2];
    }
    mesh_commit(m, 1);
    return m;
}

TEST(accel_cull_mirrored_instance_matches_baked)
{
    isa_init();
    /* a triangle in the plane x = 0 with winding normal +x, mirrored in x:
     * its world-space normal (inverse transpose) is -x */
    struct mesh *tri = mesh_new(3, 1);
    mesh_tri(tri, 0, vec3_make(0, 0, 0), vec3_make(0, 1, 0), vec3_make(0, 0, 1));
    mesh_commit(tri, 1);
    struct scn s = {0};
    scn_add(&s, ACCEL_MESH, tri, xform_scale(-1, 1, 1), 1);
    REQUIRE(scn_build(&s, 1) == 0);
    ray along_x = {{-1.0f, 0.25f, 0.25f}, {1, 0, 0}, 0.0f, INFINITY};
    ray against_x = {{1.0f, 0.25f, 0.25f}, {-1, 0, 0}, 0.0f, INFINITY};
    for (int j = 0; j < s_nisas; j++) {
        accel_force_isa(s_isas[j]);
        struct hit h;
        CHECK(accel_intersect(s.a, &along_x, ACCEL_CULL_BACK, &h)); /* meets the -x face */
        if (accel_intersect(s.a, &along_x, 0, &h)) {
            struct accel_surface sf;
            accel_surface_at(s.a, &along_x, &h, &sf);
            CHECK_NEAR(sf.ng.x, -1.0, 1e-6);
        }
        CHECK(!accel_intersect(s.a, &against_x, ACCEL_CULL_BACK, &h));
        CHECK(accel_occluded(s.a, &against_x));
    }
    scn_free(&s);
    mesh_destroy(&tri);

    /* a closed mesh under mirroring (and, for contrast, non-mirroring)
     * transforms against its baked twin, rays from outside and inside */
    struct mesh *ball = mesh_cube(6, 1, 1.0f);
    mat4 xf[] = {
        mul3(xform_translate(1, -2, 0.5), xform_rotate(33, 1, 0, 1), xform_scale(-1.5, 0.8, 1.2)),
        xform_scale(-1, 1, 1),
        xform_mul(xform_rotate(-20, 0, 1, 0), xform_scale(1, -1, -1.5)), /* det > 0, two flips */
        mul3(xform_translate(0, 1, 0), xform_rotate(70, 0, 0, 1), xform_scale(2, 1, 1)),
    };
    struct rng g = rng_seed(110);
    for (size_t k = 0; k < NELEM(xf); k++) {
        struct mesh *twin = bake(ball, xf[k]);
        struct scn si = {0}, sb = {0};
        scn_add(&si, ACCEL_MESH, ball, xf[k], 1);
        scn_add(&sb, ACCEL_MESH, twin, xform_identity(), 1);
        REQUIRE(scn_build(&si, 1) == 0 && scn_build(&sb, 1) == 0);
        struct tally ty = {0, 0, 0};
        long differ = 0, inside_hits = 0, outside_misses = 0;
        for (int i = 0; i < 1500; i++) {
            int inside = i % 2;
            ray r;
            if (inside) {
                r.o = fv(m_point(&xf[k], dv(vec3_scale(rng_dir(&g), rng_range(&g, 0, 0.5f)))));
                r.d = vec3_scale(rng_dir(&g), rng_range(&g, 0.5f, 2.0f));
            } else {
                r.o = fv(m_point(&xf[k], dv(vec3_scale(rng_dir(&g), rng_range(&g, 2, 5)))));
                vec3 aim = fv(m_point(&xf[k], dv(vec3_scale(rng_dir(&g), rng_range(&g, 0, 0.5f)))));
                r.d = vec3_sub(aim, r.o);
            }
            r.tmin = 0.0f;
            r.tmax = INFINITY;
            struct qres qi[MAX_ISAS], qb[MAX_ISAS];
            verify_ray(&si, &r, Q_CULL | Q_CLOSEST | Q_SURFACE, &ty, qi);
            int ui, ub;
            ref_unique(&s_ref1, &ui);
            verify_ray(&sb, &r, Q_CULL | Q_CLOSEST | Q_SURFACE, &ty, qb);
            ref_unique(&s_ref1, &ub);
            for (int j = 0; j < s_nisas; j++) {
                if (ui && ub &&
                    (qi[j].gotc != qb[j].gotc ||
                     (qi[j].gotc && (qi[j].hc.prim != qb[j].hc.prim ||
                                     fabsf(qi[j].hc.t - qb[j].hc.t) > 1e-4f * qb[j].hc.t))))
                    differ++;
                if (inside)
                    inside_hits += qi[j].gotc + qb[j].gotc;
                else
                    outside_misses += !qi[j].gotc + !qb[j].gotc;
            }
        }
        if (differ || inside_hits || outside_misses)
            fprintf(stderr,
                    "  transform %zu: %ld instance/baked differences, %ld culled hits "
                    "from inside, %ld culled misses from outside\n",
                    k, differ, inside_hits, outside_misses);
        CHECK_INT(differ, 0);
        CHECK_INT(inside_hits, 0);
        CHECK_INT(outside_misses, 0);
        CHECK_INT(ty.fails, 0);
        scn_free(&si);
        scn_free(&sb);
        mesh_destroy(&twin);
    }
    mesh_destroy(&ball);
}

TEST(accel_surface_normals)
{
    isa_init();
    struct rng g = rng_seed(120);
    /* smooth: vertex normals far from the face normals, so the blend shows */
    struct mesh *ball = mesh_cube(5, 1, 1.0f);
    ball->normals = xcalloc_or_die(ball->nverts, sizeof *ball->normals);
    for (uint32_t i = 0; i < ball->nverts; i++)
        ball->normals[i] = vec3_normalize(vec3_add(ball->pos[i], vec3_scale(rng_dir(&g), 0.6f)));
    mesh_commit(ball, 1);
    /* per-triangle owners, every other one smooth, normals from the mesh */
    struct mesh *soup = mesh_soup(300, 2.0f, 0.7f, &g);
    mesh_compute_normals(soup);
    soup->tri_owner = xcalloc_or_die(soup->ntris, sizeof *soup->tri_owner);
    for (uint32_t i = 0; i < soup->ntris; i++)
        soup->tri_owner[i] = (100 + i) | (i % 2 ? ACCEL_OWNER_SMOOTH : 0u);
    mesh_commit(soup, 1);
    struct mesh *flat = mesh_cube(3, 1, 1.0f);
    mesh_compute_normals(flat);
    mesh_commit(flat, 1); /* normals present but the owner is not smooth: ns = ng */
    struct scn s = {0};
    scn_add(&s, ACCEL_MESH, ball, xform_identity(), 1 | ACCEL_OWNER_SMOOTH);
    scn_add(&s, ACCEL_MESH, ball, xform_mul(xform_translate(4, 0, 0), xform_scale(1, 2.5, 0.4)),
            2 | ACCEL_OWNER_SMOOTH);
    scn_add(&s, ACCEL_MESH, ball,
            mul3(xform_translate(-4, 0, 0), xform_rotate(45, 1, 1, 1), xform_scale(-1.5, 1, 0.8)),
            3 | ACCEL_OWNER_SMOOTH);
    scn_add(&s, ACCEL_MESH, soup, xform_mul(xform_translate(0, 4, 0), xform_scale(1, 1, -2)), 4);
    scn_add(&s, ACCEL_MESH, flat, xform_mul(xform_translate(0, -4, 0), xform_scale(2, 1, 1)), 5);
    scn_add(&s, ACCEL_SPHERE, NULL, xform_mul(xform_translate(0, 0, 4), xform_scale(1, 3, 0.5)), 6);
    scn_add(&s, ACCEL_SPHERE, NULL, xform_mul(xform_translate(0, 0, -4), xform_scale(-2, 1, 1)), 7);
    scn_plane(&s, vec3_make(0, 0, -8), vec3_make(0.1f, 0.2f, 1), 8);
    REQUIRE(scn_build(&s, 1) == 0);
    CHECK_INT(run_rays(&s, 4000, Q_CLOSEST | Q_SURFACE, 121), 0);
    /* the smooth path is really taken: shading normals differ from geometric ones */
    aabb around = grow(scn_bounds(&s), 1.5f);
    long smooth_differs = 0, flat_differs = 0;
    for (int i = 0; i < 2000; i++) {
        ray r = scene_ray(&s, around, &g);
        struct hit h;
        if (!accel_intersect(s.a, &r, 0, &h) || (h.inst & ACCEL_PLANE_BIT))
            continue;
        struct accel_surface sf;
        accel_surface_at(s.a, &r, &h, &sf);
        int smooth = s.desc[h.inst].owner & ACCEL_OWNER_SMOOTH;
        if (s.mesh[h.inst] == soup)
            smooth = (int)(soup->tri_owner[h.prim] & ACCEL_OWNER_SMOOTH);
        if (vec3_dot(sf.ns, sf.ng) < 0.999f)
            smooth ? smooth_differs++ : flat_differs++;
    }
    CHECK(smooth_differs > 100);
    CHECK_INT(flat_differs, 0);
    scn_free(&s);
    mesh_destroy(&ball);
    mesh_destroy(&soup);
    mesh_destroy(&flat);
}

TEST(accel_tlas_stress_5000_instances)
{
    isa_init();
    struct rng g = rng_seed(130);
    struct mesh *small = mesh_cube(1, 1, 1.0f); /* 12 triangles */
    struct mesh *rock = mesh_soup(16, 0.6f, 0.5f, &g);
    struct scn s = {0};
    for (uint32_t i = 0; i < 5000; i++) {
        mat4 xf = mul3(
            xform_translate(rng_range(&g, -60, 60), rng_range(&g, -60, 60), rng_range(&g, -60, 60)),
            xform_rotate(rng_range(&g, 0, 360), rng_range(&g, -1, 1), rng_range(&g, -1, 1),
                         rng_range(&g, -1, 1)),
            xform_scale(rng_range(&g, 0.3f, 2.0f) * (i % 7 == 3 ? -1.0f : 1.0f),
                        rng_range(&g, 0.3f, 2.0f), rng_range(&g, 0.3f, 2.0f)));
        uint32_t kind = i % 10 == 9 ? ACCEL_SPHERE : ACCEL_MESH;
        scn_add(&s, kind, kind == ACCEL_SPHERE ? NULL : i % 3 ? small : rock, xf, i);
    }
    REQUIRE(scn_build(&s, 4) == 0);
    CHECK_INT(accel_instance_count(s.a), 5000);
    CHECK_INT(run_rays(&s, 1500, Q_CLOSEST | Q_OCCLUDED | Q_SURFACE, 131), 0);
    CHECK_INT(run_rays(&s, 500, Q_CULL, 132), 0);
    scn_free(&s);
    mesh_destroy(&small);
    mesh_destroy(&rock);
}

TEST(accel_empty_and_planes_only)
{
    isa_init();
    struct scn s = {0};
    REQUIRE(scn_build(&s, 1) == 0);
    ray r = {{0, 0, 0}, {0.3f, -0.2f, 1}, 0.0f, INFINITY};
    for (int j = 0; j < s_nisas; j++) {
        accel_force_isa(s_isas[j]);
        struct hit h;
        CHECK(!accel_intersect(s.a, &r, 0, &h));
        CHECK(!accel_occluded(s.a, &r));
    }
    CHECK_INT(accel_instance_count(s.a), 0);
    scn_free(&s);
    /* two planes, hit from both sides: planes are never culled */
    scn_plane(&s, vec3_make(0, 0, 2), vec3_make(0, 0, 1), 1);
    scn_plane(&s, vec3_make(0, 0, -3), vec3_make(0, 0.5f, 1), 2);
    REQUIRE(scn_build(&s, 1) == 0);
    for (int j = 0; j < s_nisas; j++) {
        accel_force_isa(s_isas[j]);
        struct hit h;
        ray upward = {{0, 0, 0}, {0, 0, 1}, 0.0f, INFINITY};
        CHECK(accel_intersect(s.a, &upward, ACCEL_CULL_BACK, &h));
        CHECK_INT(h.inst, ACCEL_PLANE_BIT | 0);
        CHECK_NEAR(h.t, 2.0, 1e-6);
        ray downward = {{0, 0, 0}, {0, 0, -2}, 0.0f, INFINITY};
        CHECK(accel_intersect(s.a, &downward, ACCEL_CULL_BACK, &h));
        CHECK_INT(h.inst, ACCEL_PLANE_BIT | 1);
        CHECK_NEAR(h.t, 1.5, 1e-6);
        ray parallel = {{0, 0, 0}, {0, -1, 0}, 0.0f, INFINITY};
        CHECK(accel_intersect(s.a, &parallel, 0, &h)); /* parallel to z = 2: the tilted one */
        CHECK_INT(h.inst, ACCEL_PLANE_BIT | 1);
        CHECK_NEAR(h.t, 6.0, 1e-5);
        ray in_plane = {{0, 0, 0}, {1, 0, 0}, 0.0f, INFINITY}; /* parallel to both */
        CHECK(!accel_intersect(s.a, &in_plane, 0, &h));
        CHECK(!accel_occluded(s.a, &in_plane));
        ray short_ray = upward;
        short_ray.tmax = 1.99f;
        CHECK(!accel_occluded(s.a, &short_ray));
        short_ray.tmax = 2.01f;
        CHECK(accel_occluded(s.a, &short_ray));
    }
    CHECK_INT(run_rays(&s, 1000, Q_ALL, 140), 0);
    scn_free(&s);
}

TEST(accel_new_rejects_singular_transform)
{
    struct mesh *m = mesh_cube(1, 0, 1.0f);
    struct accel_inst_desc d[3] = {
        {ACCEL_MESH, 0, &m->view, xform_identity()},
        {ACCEL_SPHERE, 1, NULL, xform_translate(1, 2, 3)},
        {ACCEL_MESH, 2, &m->view, xform_scale(1, 0, 1)},
    };
    uint32_t bad = 99;
    struct accel *a = accel_new(d, 3, NULL, 0, 1, &bad);
    CHECK(a == NULL);
    CHECK_INT(bad, 2);
    d[2].world_from_object = xform_scale(1, 1e-3, 1);
    a = accel_new(d, 3, NULL, 0, 1, &bad);
    CHECK(a != NULL);
    accel_destroy(&a);
    CHECK(a == NULL);
    accel_destroy(&a); /* safe twice */
    mesh_destroy(&m);
}

TEST_MAIN(RUN(accel_force_isa_selects_kernels); RUN(accel_soup_matches_brute_force);
          RUN(accel_instances_match_brute_force); RUN(accel_closed_mesh_inside_and_outside);
          RUN(accel_degenerate_triangles_never_hit); RUN(accel_axis_aligned_geometry_and_axis_rays);
          RUN(accel_axis_ray_along_mesh_boundary_hits_edge);
          RUN(accel_axis_ray_along_interior_edge_hits); RUN(accel_rays_from_surface_respect_tmin);
          RUN(accel_tmax_just_before_and_after_hit); RUN(accel_huge_and_tiny_coordinates);
          RUN(accel_cull_back_follows_winding); RUN(accel_cull_mirrored_instance_matches_baked);
          RUN(accel_surface_normals); RUN(accel_tlas_stress_5000_instances);
          RUN(accel_empty_and_planes_only); RUN(accel_new_rejects_singular_transform))
