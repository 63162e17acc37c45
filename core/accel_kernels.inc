/* core/accel_kernels.inc: the ray-query kernels, compiled once per instruction
 * set. Included by accel_sse2.c (baseline x86-64), accel_avx2.c (built with
 * -mavx2 -mfma) and accel_avx512.c, each of which defines ACCEL_KERNELS_NAME and the exported
 * table name before including this file.
 *
 * Node test: the slab test on 8 boxes at once, near/far planes picked per ray
 * by direction sign (Williams et al., "An efficient and robust ray-box
 * intersection algorithm", JGT 2005), with t = box * (1/d) - o * (1/d) as one
 * fused multiply-subtract. Children are visited nearest first (ordered
 * traversal); entries farther than the closest hit so far are skipped on pop.
 *
 * Triangle test: Moeller-Trumbore ("Fast, minimum storage ray/triangle
 * intersection", JGT 1997) in the division-free form with the geometric
 * normal Ng = e1 x e2: with C = v0 - o, R = d x C and den = Ng . d,
 *   u = -(e2 . R) / den,  v = (e1 . R) / den,  t = (C . Ng) / den,
 * compared in the scaled space of |den| so only a hit pays for a division.
 * Edges are inclusive (u >= 0, v >= 0, u + v <= 1), so a ray through a shared
 * edge finds at least one of its triangles. With ACCEL_CULL_BACK a triangle
 * whose winding normal points along the ray (den > 0) is skipped; in object
 * space this is the same test as in world space, because normals map by the
 * inverse transpose. Spheres and planes are never culled. */

#include <immintrin.h>
#include <math.h>
#include <string.h>

#include "core/accel_impl.h"

/* ---- 8-wide floats: one AVX register, or two SSE registers ------------- */
#if defined(__AVX2__)
typedef __m256 s_v8;
static inline s_v8 s_v8_load(const float *p) { return _mm256_load_ps(p); }
static inline s_v8 s_v8_set1(float x) { return _mm256_set1_ps(x); }
static inline s_v8 s_v8_min(s_v8 a, s_v8 b) { return _mm256_min_ps(a, b); }
static inline s_v8 s_v8_max(s_v8 a, s_v8 b) { return _mm256_max_ps(a, b); }
static inline s_v8 s_v8_msub(s_v8 a, s_v8 b, s_v8 c) { return _mm256_fmsub_ps(a, b, c); }
static inline s_v8 s_v8_mul(s_v8 a, s_v8 b) { return _mm256_mul_ps(a, b); }
static inline s_v8 s_v8_sub(s_v8 a, s_v8 b) { return _mm256_sub_ps(a, b); }
static inline unsigned s_v8_le(s_v8 a, s_v8 b)
{
    return (unsigned)_mm256_movemask_ps(_mm256_cmp_ps(a, b, _CMP_LE_OQ));
}
static inline void s_v8_store(float *p, s_v8 a) { _mm256_store_ps(p, a); }
#else
typedef struct {
    __m128 a, b;
} s_v8;
static inline s_v8 s_v8_load(const float *p)
{
    s_v8 r = {_mm_load_ps(p), _mm_load_ps(p + 4)};
    return r;
}
static inline s_v8 s_v8_set1(float x)
{
    s_v8 r = {_mm_set1_ps(x), _mm_set1_ps(x)};
    return r;
}
static inline s_v8 s_v8_min(s_v8 x, s_v8 y)
{
    s_v8 r = {_mm_min_ps(x.a, y.a), _mm_min_ps(x.b, y.b)};
    return r;
}
static inline s_v8 s_v8_max(s_v8 x, s_v8 y)
{
    s_v8 r = {_mm_max_ps(x.a, y.a), _mm_max_ps(x.b, y.b)};
    return r;
}
static inline s_v8 s_v8_msub(s_v8 x, s_v8 y, s_v8 z)
{
    s_v8 r = {_mm_sub_ps(_mm_mul_ps(x.a, y.a), z.a), _mm_sub_ps(_mm_mul_ps(x.b, y.b), z.b)};
    return r;
}
static inline s_v8 s_v8_mul(s_v8 x, s_v8 y)
{
    s_v8 r = {_mm_mul_ps(x.a, y.a), _mm_mul_ps(x.b, y.b)};
    return r;
}
static inline s_v8 s_v8_sub(s_v8 x, s_v8 y)
{
    s_v8 r = {_mm_sub_ps(x.a, y.a), _mm_sub_ps(x.b, y.b)};
    return r;
}
static inline unsigned s_v8_le(s_v8 x, s_v8 y)
{
    return (unsigned)_mm_movemask_ps(_mm_cmple_ps(x.a, y.a)) |
           ((unsigned)_mm_movemask_ps(_mm_cmple_ps(x.b, y.b)) << 4);
}
static inline void s_v8_store(float *p, s_v8 x)
{
    _mm_store_ps(p, x.a);
    _mm_store_ps(p + 4, x.b);
}
#endif

/* ---- 4-wide helpers ---------------------------------------------------- */
static inline __m128 s_mul_sub(__m128 a, __m128 b, __m128 c) /* a*b - c */
{
#if defined(__FMA__)
    return _mm_fmsub_ps(a, b, c);
#else
    return _mm_sub_ps(_mm_mul_ps(a, b), c);
#endif
}
static inline __m128 s_mul_add(__m128 a, __m128 b, __m128 c) /* a*b + c */
{
#if defined(__FMA__)
    return _mm_fmadd_ps(a, b, c);
#else
    return _mm_add_ps(_mm_mul_ps(a, b), c);
#endif
}
static inline __m128 s_dot4(__m128 ax, __m128 ay, __m128 az, __m128 bx, __m128 by, __m128 bz)
{
    return s_mul_add(ax, bx, s_mul_add(ay, by, _mm_mul_ps(az, bz)));
}

static inline unsigned s_ctz(unsigned m) { return (unsigned)__builtin_ctz(m); }

/* ---- per-ray precomputation --------------------------------------------- */
/* Scalars only: cheap to build per ray and per instance, and inside the
 * traversal loops the compiler keeps their broadcasts in registers. */
struct s_pre {
    float rdx, rdy, rdz, ordx, ordy, ordz; /* 1/d and o/d (exact form: o) */
    float ox, oy, oz, dx, dy, dz;
    int cull;                   /* ignore triangles whose front faces away from the ray */
    int nx, ny, nz, fx, fy, fz; /* box rows of the near and far slab per axis */
    int exact;                  /* a direction component is (near) zero: see below */
    float tmin;
};

#ifdef ACCEL_COUNT
/* traversal statistics for tuning (bench builds with -DACCEL_COUNT only) */
extern __thread unsigned long long accel_cnt_nodes, accel_cnt_tris;
#define S_COUNT(x) (x)
#else
#define S_COUNT(x) ((void)0)
#endif

/* Direction components below this (in magnitude) take the exact slab test. */
#define ACCEL_MIN_DIR 1e-18f

/* Two forms of the slab test. The fast one computes t = box * (1/d) - o/d with
 * one fused multiply-subtract per plane. It is wrong for a ray that lies in a
 * box face with a zero direction component (the rounding residual of o/d can
 * exclude it: a ray along the shared edge of two quads would miss both),
 * and o/d overflows for tiny components. Such rays (rare: axis-aligned ones)
 * take the exact form t = (box - o) * (1/d), where 1/0 = inf and a ray in a
 * face gives 0 * inf = NaN, which the min/max order below treats as "no
 * constraint on this axis": inclusive, and never a false miss. */
static inline void s_pre_init(struct s_pre *p, vec3 o, vec3 d, float tmin, int cull)
{
    p->cull = cull;
    float rx = 1.0f / d.x, ry = 1.0f / d.y, rz = 1.0f / d.z;
    p->exact = !(fabsf(d.x) >= ACCEL_MIN_DIR && fabsf(d.y) >= ACCEL_MIN_DIR &&
                 fabsf(d.z) >= ACCEL_MIN_DIR);
    p->rdx = rx, p->rdy = ry, p->rdz = rz;
    if (p->exact)
        p->ordx = o.x, p->ordy = o.y, p->ordz = o.z;
    else
        p->ordx = o.x * rx, p->ordy = o.y * ry, p->ordz = o.z * rz;
    p->ox = o.x, p->oy = o.y, p->oz = o.z;
    p->dx = d.x, p->dy = d.y, p->dz = d.z;
    /* signbit, not rx < 0: d = -0 gives rx = -inf, whose near plane is hi */
    p->nx = signbit(rx) ? 3 : 0;
    p->ny = signbit(ry) ? 4 : 1;
    p->nz = signbit(rz) ? 5 : 2;
    p->fx = 3 - p->nx;
    p->fy = 5 - p->ny;
    p->fz = 7 - p->nz;
    p->tmin = tmin;
}

/* The slab constants of a ray, broadcast once per traversal rather than at
 * every node (built inside the loop, the compiler broadcasts all seven each time). */
struct s_vray {
    s_v8 rdx, rdy, rdz, ordx, ordy, ordz, tmin;
};

static inline __attribute__((always_inline)) void s_vray_init(struct s_vray *v,
                                                              const struct s_pre *p)
{
    v->rdx = s_v8_set1(p->rdx), v->rdy = s_v8_set1(p->rdy), v->rdz = s_v8_set1(p->rdz);
    v->ordx = s_v8_set1(p->ordx), v->ordy = s_v8_set1(p->ordy), v->ordz = s_v8_set1(p->ordz);
    v->tmin = s_v8_set1(p->tmin);
}

/* Slab test of the 8 children of n on the ray's broadcast constants; returns
 * the hit mask, near distances in dist. max/min return their second operand
 * when either is NaN; the operand order below makes a NaN term widen the
 * slab, never narrow it. */
static inline __attribute__((always_inline)) unsigned s_node_test_v(const struct bvh_node *n,
                                                                    const struct s_pre *p,
                                                                    const struct s_vray *v,
                                                                    s_v8 tmax, float *dist,
                                                                    int exact)
{
    S_COUNT(accel_cnt_nodes++);
    s_v8 tnx, tny, tnz, tfx, tfy, tfz;
    if (exact) {
        tnx = s_v8_mul(s_v8_sub(s_v8_load(n->box[p->nx]), v->ordx), v->rdx);
        tny = s_v8_mul(s_v8_sub(s_v8_load(n->box[p->ny]), v->ordy), v->rdy);
        tnz = s_v8_mul(s_v8_sub(s_v8_load(n->box[p->nz]), v->ordz), v->rdz);
        tfx = s_v8_mul(s_v8_sub(s_v8_load(n->box[p->fx]), v->ordx), v->rdx);
        tfy = s_v8_mul(s_v8_sub(s_v8_load(n->box[p->fy]), v->ordy), v->rdy);
        tfz = s_v8_mul(s_v8_sub(s_v8_load(n->box[p->fz]), v->ordz), v->rdz);
    } else {
        tnx = s_v8_msub(s_v8_load(n->box[p->nx]), v->rdx, v->ordx);
        tny = s_v8_msub(s_v8_load(n->box[p->ny]), v->rdy, v->ordy);
        tnz = s_v8_msub(s_v8_load(n->box[p->nz]), v->rdz, v->ordz);
        tfx = s_v8_msub(s_v8_load(n->box[p->fx]), v->rdx, v->ordx);
        tfy = s_v8_msub(s_v8_load(n->box[p->fy]), v->rdy, v->ordy);
        tfz = s_v8_msub(s_v8_load(n->box[p->fz]), v->rdz, v->ordz);
    }
    /* a NaN in tny/tnz drops both their constraints (first operand of the
     * outer max), one in tnx only its own: a NaN can add a box, never lose one */
    s_v8 tn = s_v8_max(s_v8_max(tny, tnz), s_v8_max(tnx, v->tmin));
    s_v8 tf = s_v8_min(s_v8_min(tfy, tfz), s_v8_min(tfx, tmax));
    s_v8_store(dist, tn);
    return s_v8_le(tn, tf);
}

/* The node test for callers that do not specialise on p->exact. */
static inline unsigned s_node_test(const struct bvh_node *n, const struct s_pre *p, float tmax,
                                   float *dist)
{
    struct s_vray v;
    s_vray_init(&v, p);
    return s_node_test_v(n, p, &v, s_v8_set1(tmax), dist, p->exact);
}

/* 4-wide triangle test. Returns the lane mask of hits in (tmin, tmax); the
 * scaled T, U, V and |den| for each lane go to the out arrays. */
static inline unsigned s_tri4_test(const struct bvh_tri4 *t, const struct s_pre *p, float tmax,
                                   __m128 *T, __m128 *U, __m128 *V, __m128 *A)
{
    const __m128 sign = _mm_set1_ps(-0.0f);
    S_COUNT(accel_cnt_tris++);
    const __m128 pdx = _mm_set1_ps(p->dx), pdy = _mm_set1_ps(p->dy), pdz = _mm_set1_ps(p->dz);
    __m128 cx = _mm_sub_ps(_mm_load_ps(t->v0[0]), _mm_set1_ps(p->ox));
    __m128 cy = _mm_sub_ps(_mm_load_ps(t->v0[1]), _mm_set1_ps(p->oy));
    __m128 cz = _mm_sub_ps(_mm_load_ps(t->v0[2]), _mm_set1_ps(p->oz));
    __m128 e1x = _mm_load_ps(t->e1[0]), e1y = _mm_load_ps(t->e1[1]), e1z = _mm_load_ps(t->e1[2]);
    __m128 e2x = _mm_load_ps(t->e2[0]), e2y = _mm_load_ps(t->e2[1]), e2z = _mm_load_ps(t->e2[2]);
    /* R = d x C */
    __m128 rx = s_mul_sub(pdy, cz, _mm_mul_ps(pdz, cy));
    __m128 ry = s_mul_sub(pdz, cx, _mm_mul_ps(pdx, cz));
    __m128 rz = s_mul_sub(pdx, cy, _mm_mul_ps(pdy, cx));
    /* Ng = e1 x e2 */
    __m128 nx = s_mul_sub(e1y, e2z, _mm_mul_ps(e1z, e2y));
    __m128 ny = s_mul_sub(e1z, e2x, _mm_mul_ps(e1x, e2z));
    __m128 nz = s_mul_sub(e1x, e2y, _mm_mul_ps(e1y, e2x));
    __m128 den = s_dot4(nx, ny, nz, pdx, pdy, pdz);
    __m128 sgn = _mm_and_ps(den, sign);
    __m128 absden = _mm_xor_ps(den, sgn);
    __m128 u = _mm_xor_ps(s_dot4(e2x, e2y, e2z, rx, ry, rz), _mm_xor_ps(sgn, sign));
    __m128 v = _mm_xor_ps(s_dot4(e1x, e1y, e1z, rx, ry, rz), sgn);
    __m128 tt = _mm_xor_ps(s_dot4(cx, cy, cz, nx, ny, nz), sgn);
    __m128 zero = _mm_setzero_ps();
    __m128 ok = _mm_and_ps(_mm_cmpge_ps(u, zero), _mm_cmpge_ps(v, zero));
    ok = _mm_and_ps(ok, _mm_cmple_ps(_mm_add_ps(u, v), absden));
    ok = _mm_and_ps(ok, _mm_cmpgt_ps(tt, _mm_mul_ps(absden, _mm_set1_ps(p->tmin))));
    ok = _mm_and_ps(ok, _mm_cmplt_ps(tt, _mm_mul_ps(absden, _mm_set1_ps(tmax))));
    ok = _mm_and_ps(ok, _mm_cmpneq_ps(den, zero));
    /* back face: the ray runs along the winding normal (den > 0) */
    if (p->cull)
        ok = _mm_andnot_ps(_mm_cmpgt_ps(den, zero), ok);
    *T = tt;
    *U = u;
    *V = v;
    *A = absden;
    return (unsigned)_mm_movemask_ps(ok);
}

struct s_tri_hit {
    float t, u, v;
    uint32_t prim;
    vec3 ng; /* e1 x e2 of the hit triangle */
};

/* Closest of the hits in a pack; returns 1 and shrinks *tmax if one is closer. */
static inline int s_tri4_closest(const struct bvh_tri4 *t, const struct s_pre *p, float *tmax,
                                 struct s_tri_hit *h)
{
    __m128 T, U, V, A;
    unsigned m = s_tri4_test(t, p, *tmax, &T, &U, &V, &A);
    if (!m)
        return 0;
    __m128 inv = _mm_div_ps(_mm_set1_ps(1.0f), A);
    __m128 tv = _mm_mul_ps(T, inv);
    float ts[4] __attribute__((aligned(16)));
    _mm_store_ps(ts, tv);
    int best = -1;
    float bt = *tmax;
    while (m) {
        unsigned lane = s_ctz(m);
        m &= m - 1;
        if (ts[lane] < bt) {
            bt = ts[lane];
            best = (int)lane;
        }
    }
    if (best < 0)
        return 0;
    float us[4] __attribute__((aligned(16))), vs[4] __attribute__((aligned(16)));
    _mm_store_ps(us, _mm_mul_ps(U, inv));
    _mm_store_ps(vs, _mm_mul_ps(V, inv));
    *tmax = bt;
    h->t = bt;
    h->u = us[best];
    h->v = vs[best];
    h->prim = t->prim[best];
    /* vec3_cross, not the lanes' fused products: bit for bit what
     * accel_surface_at would compute from the vertices (no contraction in
     * ISO C mode), whatever the instruction set */
    vec3 e1 = vec3_make(t->e1[0][best], t->e1[1][best], t->e1[2][best]);
    vec3 e2 = vec3_make(t->e2[0][best], t->e2[1][best], t->e2[2][best]);
    h->ng = vec3_cross(e1, e2);
    return 1;
}

struct s_entry {
    uint32_t ref;
    float dist;
};

/* Sorts the top k stack entries so the nearest is on top (k is 3..8). */
static inline void s_sort_top(struct s_entry *top, int k)
{
    for (int i = 1; i < k; i++) {
        struct s_entry e = top[i];
        int j = i - 1;
        while (j >= 0 && top[j].dist < e.dist) {
            top[j + 1] = top[j];
            j--;
        }
        top[j + 1] = e;
    }
}

/* Closest hit in a bottom-level BVH. The ray constants are copied into a
 * local and tmax lives in a local, so both stay in registers across the loop
 * (through a pointer the compiler must reload them at every node). */
static inline __attribute__((always_inline)) int s_blas_closest_x(const struct bvh *b,
                                                                  const struct s_pre *pp,
                                                                  float *tmax_io,
                                                                  struct s_tri_hit *h, int exact)
{
    const struct s_pre p = *pp;
    const struct bvh_node *nodes = b->nodes;
    const struct bvh_tri4 *tris = b->tris;
    float tmax = *tmax_io;
    struct s_vray v;
    s_vray_init(&v, &p);
    s_v8 vtmax = s_v8_set1(tmax);
    struct s_entry stack[BVH_STACK_SIZE];
    float dist[BVH_WIDTH] __attribute__((aligned(32)));
    int sp = 0, found = 0;
    uint32_t ref = 0;
    for (;;) {
        while (!(ref & BVH_LEAF)) {
            const struct bvh_node *n = &nodes[ref];
            unsigned m = s_node_test_v(n, &p, &v, vtmax, dist, exact);
            if (!m)
                goto pop;
            unsigned c0 = s_ctz(m);
            m &= m - 1;
            if (!m) {
                ref = n->child[c0];
                continue;
            }
            unsigned c1 = s_ctz(m);
            m &= m - 1;
            if (!m) {
                if (dist[c0] <= dist[c1]) {
                    stack[sp].ref = n->child[c1], stack[sp].dist = dist[c1], sp++;
                    ref = n->child[c0];
                } else {
                    stack[sp].ref = n->child[c0], stack[sp].dist = dist[c0], sp++;
                    ref = n->child[c1];
                }
                continue;
            }
            struct s_entry *top = &stack[sp];
            int k = 0;
            top[k].ref = n->child[c0], top[k].dist = dist[c0], k++;
            top[k].ref = n->child[c1], top[k].dist = dist[c1], k++;
            while (m) {
                unsigned c = s_ctz(m);
                m &= m - 1;
                top[k].ref = n->child[c], top[k].dist = dist[c], k++;
            }
            s_sort_top(top, k);
            sp += k - 1;
            ref = top[k - 1].ref;
        }
        {
            const struct bvh_tri4 *t = &tris[bvh_leaf_first(ref)];
            uint32_t cnt = bvh_leaf_count(ref);
            int hit = 0;
            for (uint32_t i = 0; i < cnt; i++)
                hit |= s_tri4_closest(&t[i], &p, &tmax, h);
            if (hit) {
                found = 1;
                vtmax = s_v8_set1(tmax);
            }
        }
    pop:
        for (;;) {
            if (sp == 0) {
                *tmax_io = tmax;
                return found;
            }
            sp--;
            if (stack[sp].dist <= tmax)
                break;
        }
        ref = stack[sp].ref;
    }
}

static int s_blas_closest(const struct bvh *b, vec3 o, vec3 d, float tmin, int cull, float *tmax_io,
                          struct s_tri_hit *h)
{
    if (!b->nnodes)
        return 0;
    struct s_pre p;
    s_pre_init(&p, o, d, tmin, cull);
    return p.exact ? s_blas_closest_x(b, &p, tmax_io, h, 1)
                   : s_blas_closest_x(b, &p, tmax_io, h, 0);
}

/* Any hit in a bottom-level BVH (shadow rays): first hit wins. */
static inline __attribute__((always_inline)) int s_blas_any_x(const struct bvh *b,
                                                              const struct s_pre *pp, float tmax,
                                                              int exact)
{
    const struct s_pre pl = *pp, *p = &pl;
    struct s_vray v;
    s_vray_init(&v, p);
    const s_v8 vtmax = s_v8_set1(tmax);
    uint32_t stack[BVH_STACK_SIZE];
    float dist[BVH_WIDTH] __attribute__((aligned(32)));
    int sp = 0;
    uint32_t ref = 0;
    for (;;) {
        while (!(ref & BVH_LEAF)) {
            const struct bvh_node *n = &b->nodes[ref];
            unsigned m = s_node_test_v(n, p, &v, vtmax, dist, exact);
            if (!m)
                goto pop;
            unsigned c0 = s_ctz(m);
            m &= m - 1;
            ref = n->child[c0];
            while (m) {
                unsigned c = s_ctz(m);
                m &= m - 1;
                stack[sp++] = n->child[c];
            }
        }
        {
            const struct bvh_tri4 *t = &b->tris[bvh_leaf_first(ref)];
            uint32_t cnt = bvh_leaf_count(ref);
            for (uint32_t i = 0; i < cnt; i++) {
                __m128 T, U, V, A;
                if (s_tri4_test(&t[i], p, tmax, &T, &U, &V, &A))
                    return 1;
            }
        }
    pop:
        if (sp == 0)
            return 0;
        ref = stack[--sp];
    }
}

static int s_blas_any(const struct bvh *b, vec3 o, vec3 d, float tmin, float tmax)
{
    if (!b->nnodes)
        return 0;
    struct s_pre p;
    s_pre_init(&p, o, d, tmin, 0);
    return p.exact ? s_blas_any_x(b, &p, tmax, 1) : s_blas_any_x(b, &p, tmax, 0);
}

/* ---- instances ------------------------------------------------------------ */

static inline void s_to_object(const struct accel_inst *in, vec3 o, vec3 d, vec3 *oo, vec3 *od)
{
    const float(*m)[4] = in->object_from_world;
    *oo = vec3_make(m[0][0] * o.x + m[0][1] * o.y + m[0][2] * o.z + m[0][3],
                    m[1][0] * o.x + m[1][1] * o.y + m[1][2] * o.z + m[1][3],
                    m[2][0] * o.x + m[2][1] * o.y + m[2][2] * o.z + m[2][3]);
    *od = vec3_make(m[0][0] * d.x + m[0][1] * d.y + m[0][2] * d.z,
                    m[1][0] * d.x + m[1][1] * d.y + m[1][2] * d.z,
                    m[2][0] * d.x + m[2][1] * d.y + m[2][2] * d.z);
}

/* Unit sphere at the origin, in double (a few spheres per scene; the
 * quadratic loses too much in float for distant grazing rays). Writes the
 * nearest root in (tmin, tmax) to *t. */
static int s_sphere(vec3 o, vec3 d, float tmin, float tmax, float *t)
{
    double ox = o.x, oy = o.y, oz = o.z, dx = d.x, dy = d.y, dz = d.z;
    double a = dx * dx + dy * dy + dz * dz;
    if (!(a > 0.0))
        return 0;
    double b = ox * dx + oy * dy + oz * dz;
    /* b^2 - a c = a (1 - |o - (b/a) d|^2): computed from the closest-approach
     * point, which keeps the precision that b^2 - a c loses to cancellation */
    double s = b / a;
    double lx = ox - s * dx, ly = oy - s * dy, lz = oz - s * dz;
    double disc = a * (1.0 - (lx * lx + ly * ly + lz * lz));
    if (disc < 0.0)
        return 0;
    double q = -(b + copysign(sqrt(disc), b));
    double r0, r1;
    if (q == 0.0) {
        r0 = r1 = -s;
    } else {
        r0 = q / a;
        r1 = (ox * ox + oy * oy + oz * oz - 1.0) / q;
    }
    if (r0 > r1) {
        double tmp = r0;
        r0 = r1;
        r1 = tmp;
    }
    if (r0 > tmin && r0 < tmax) {
        *t = (float)r0;
        return 1;
    }
    if (r1 > tmin && r1 < tmax) {
        *t = (float)r1;
        return 1;
    }
    return 0;
}

static inline int s_inst_closest(const struct accel *a, uint32_t idx, const ray *r, int cull,
                                 float *tmax, struct hit *h)
{
    const struct accel_inst *in = &a->insts[idx];
    vec3 oo = r->o, od = r->d;
    if (!in->identity)
        s_to_object(in, r->o, r->d, &oo, &od);
    if (in->kind == ACCEL_MESH) {
        struct s_tri_hit th;
        if (!s_blas_closest(in->mesh->bvh, oo, od, r->tmin, cull, tmax, &th))
            return 0;
        h->t = th.t;
        h->u = th.u;
        h->v = th.v;
        h->prim = th.prim;
        h->ng = th.ng;
        h->inst = idx;
        return 1;
    }
    float t;
    if (!s_sphere(oo, od, r->tmin, *tmax, &t))
        return 0;
    *tmax = t;
    h->t = t;
    h->u = h->v = 0.0f;
    h->prim = 0;
    h->inst = idx;
    return 1;
}

static inline int s_inst_any(const struct accel *a, uint32_t idx, const ray *r, float tmax)
{
    const struct accel_inst *in = &a->insts[idx];
    vec3 oo = r->o, od = r->d;
    if (!in->identity)
        s_to_object(in, r->o, r->d, &oo, &od);
    if (in->kind == ACCEL_MESH)
        return s_blas_any(in->mesh->bvh, oo, od, r->tmin, tmax);
    float t;
    return s_sphere(oo, od, r->tmin, tmax, &t);
}

static inline int s_plane(const struct accel_plane *pl, const ray *r, float tmax, float *t)
{
    float den = vec3_dot(r->d, pl->normal);
    if (den == 0.0f)
        return 0;
    float tt = vec3_dot(vec3_sub(pl->point, r->o), pl->normal) / den;
    if (tt > r->tmin && tt < tmax) {
        *t = tt;
        return 1;
    }
    return 0;
}

static int s_intersect(const struct accel *a, const ray *r, int flags, struct hit *h)
{
    int cull = (flags & ACCEL_CULL_BACK) != 0;
    float tmax = r->tmax;
    int found = 0;
    for (uint32_t i = 0; i < a->nplanes; i++) {
        float t;
        if (s_plane(&a->planes[i], r, tmax, &t)) {
            tmax = t;
            h->t = t;
            h->u = h->v = 0.0f;
            h->prim = 0;
            h->inst = ACCEL_PLANE_BIT | i;
            found = 1;
        }
    }
    if (a->direct)
        return s_inst_closest(a, 0, r, cull, &tmax, h) | found;
    const struct bvh *b = a->tlas;
    if (!b || !b->nnodes)
        return found;
    struct s_pre wp;
    s_pre_init(&wp, r->o, r->d, r->tmin, cull);
    struct s_entry stack[BVH_STACK_SIZE];
    float dist[BVH_WIDTH] __attribute__((aligned(32)));
    int sp = 0;
    uint32_t ref = 0;
    for (;;) {
        while (!(ref & BVH_LEAF)) {
            const struct bvh_node *n = &b->nodes[ref];
            unsigned m = s_node_test(n, &wp, tmax, dist);
            if (!m)
                goto pop;
            int k = 0;
            struct s_entry *top = &stack[sp];
            while (m) {
                unsigned c = s_ctz(m);
                m &= m - 1;
                top[k].ref = n->child[c], top[k].dist = dist[c], k++;
            }
            if (k > 1)
                s_sort_top(top, k);
            sp += k - 1;
            ref = top[k - 1].ref;
        }
        {
            uint32_t first = bvh_leaf_first(ref), cnt = bvh_leaf_count(ref);
            for (uint32_t i = 0; i < cnt; i++)
                found |= s_inst_closest(a, b->items[first + i], r, cull, &tmax, h);
        }
    pop:
        for (;;) {
            if (sp == 0)
                return found;
            sp--;
            if (stack[sp].dist <= tmax)
                break;
        }
        ref = stack[sp].ref;
    }
}

static int s_occluded(const struct accel *a, const ray *r)
{
    for (uint32_t i = 0; i < a->nplanes; i++) {
        float t;
        if (s_plane(&a->planes[i], r, r->tmax, &t))
            return 1;
    }
    if (a->direct)
        return s_inst_any(a, 0, r, r->tmax);
    const struct bvh *b = a->tlas;
    if (!b || !b->nnodes)
        return 0;
    struct s_pre wp;
    s_pre_init(&wp, r->o, r->d, r->tmin, 0);
    uint32_t stack[BVH_STACK_SIZE];
    float dist[BVH_WIDTH] __attribute__((aligned(32)));
    int sp = 0;
    uint32_t ref = 0;
    for (;;) {
        while (!(ref & BVH_LEAF)) {
            const struct bvh_node *n = &b->nodes[ref];
            unsigned m = s_node_test(n, &wp, r->tmax, dist);
            if (!m)
                goto pop;
            unsigned c0 = s_ctz(m);
            m &= m - 1;
            ref = n->child[c0];
            while (m) {
                unsigned c = s_ctz(m);
                m &= m - 1;
                stack[sp++] = n->child[c];
            }
        }
        {
            uint32_t first = bvh_leaf_first(ref), cnt = bvh_leaf_count(ref);
            for (uint32_t i = 0; i < cnt; i++)
                if (s_inst_any(a, b->items[first + i], r, r->tmax))
                    return 1;
        }
    pop:
        if (sp == 0)
            return 0;
        ref = stack[--sp];
    }
}

const struct accel_kernels ACCEL_KERNELS_TABLE = {ACCEL_KERNELS_NAME, s_intersect, s_occluded};
