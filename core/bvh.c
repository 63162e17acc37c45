/* core/bvh.c: binned SAH build of 8-wide BVHs; see bvh.h for the layout and
 * the sources of the method.
 *
 * The build works on 32-byte primitive references (box + id) that are
 * partitioned in place, so every pass over a node's primitives is a sequential
 * scan. A binary tree is built first (in parallel: subtrees above
 * BVH_TASK_MIN_PRIMS become tasks for a small pool of threads), then collapsed
 * into 8-wide nodes in depth-first order, so a parent and its first children
 * are close in memory. */
#include "core/bvh.h"

#include <emmintrin.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "base/xmalloc.h"

/* SAH constants, relative: the cost of visiting one 8-wide node against the
 * cost of one 4-wide triangle (or one instance) test. Embree uses 1:1 with leaf
 * cost counted in blocks; values 0.5..2 for the node cost are reasonable. */
#define BVH_SAH_NODE_COST 1.0f
#define BVH_SAH_LEAF_COST 1.0f
/* Subtrees with at least this many primitives are handed to other threads;
 * smaller ones are cheaper to build than to hand over. */
#define BVH_TASK_MIN_PRIMS 8192

/* A primitive reference: exactly two SSE registers (the id and pad ride in
 * the unused fourth lanes). */
struct s_prim {
    float lo[3];
    uint32_t id;
    float hi[3];
    uint32_t pad;
} __attribute__((aligned(16)));

#define S_BLEAF 0x80000000u

/* Binary node: inner: a = first of two adjacent children; leaf: a = first prim,
 * b = count | S_BLEAF. */
struct s_bnode {
    float lo[3], hi[3];
    uint32_t a, b;
};

struct s_task {
    uint32_t node, begin, end;
    int depth;
    aabb box, cbox;
};

/* The builder's own arrays (primitive references, binary nodes) are xbig
 * blocks: in a fresh worker process they are new memory, and the first write
 * to each 4 KiB page can cost more than the build itself (base/xmalloc.h). */
struct s_build {
    struct s_prim *prims;
    uint32_t cap_prims; /* xbig_free needs it */
    struct s_bnode *nodes;
    atomic_uint nnodes;
    uint32_t pack;     /* log2 of primitives per leaf block: 2 (triangles) or 0 (boxes) */
    uint32_t max_leaf; /* primitives */
    int nthreads;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    struct s_task *tasks;
    int ntasks, cap_tasks, active, idle;
};

static inline aabb s_prim_box(const struct s_prim *p)
{
    aabb b = {{p->lo[0], p->lo[1], p->lo[2]}, {p->hi[0], p->hi[1], p->hi[2]}};
    return b;
}

static inline vec3 s_prim_centroid2(const struct s_prim *p)
{
    /* twice the centroid: binning only needs a consistent scale */
    return vec3_make(p->lo[0] + p->hi[0], p->lo[1] + p->hi[1], p->lo[2] + p->hi[2]);
}

/* Leaf blocks for n primitives, packs being 1 << shift wide (a shift, not a
 * division: this runs in the innermost loop of the SAH sweep). */
static inline float s_blocks(uint32_t n, uint32_t shift)
{
    return (float)((n + (1u << shift) - 1) >> shift);
}

static void s_set_leaf(struct s_bnode *nd, aabb box, uint32_t begin, uint32_t n)
{
    nd->lo[0] = box.lo.x, nd->lo[1] = box.lo.y, nd->lo[2] = box.lo.z;
    nd->hi[0] = box.hi.x, nd->hi[1] = box.hi.y, nd->hi[2] = box.hi.z;
    nd->a = begin;
    nd->b = n | S_BLEAF;
}

/* Quickselect on doubled centroid along `axis` so that [begin, mid) <= [mid, end). */
static void s_select(struct s_prim *p, uint32_t begin, uint32_t end, uint32_t mid, int axis)
{
    while (end - begin > 1) {
        uint32_t a = begin, b = end - 1;
        float pivot = p[begin + (end - begin) / 2].lo[axis] + p[begin + (end - begin) / 2].hi[axis];
        while (a <= b) {
            while (p[a].lo[axis] + p[a].hi[axis] < pivot)
                a++;
            while (p[b].lo[axis] + p[b].hi[axis] > pivot)
                b--;
            if (a <= b) {
                struct s_prim t = p[a];
                p[a] = p[b];
                p[b] = t;
                a++;
                if (b == 0)
                    break;
                b--;
            }
        }
        if (mid <= b)
            end = b + 1;
        else if (mid >= a)
            begin = a;
        else
            return;
    }
}

static void s_bounds_of(const struct s_prim *p, uint32_t begin, uint32_t end, aabb *box, aabb *cbox)
{
    aabb b = aabb_empty(), c = aabb_empty();
    for (uint32_t i = begin; i < end; i++) {
        b = aabb_union(b, s_prim_box(&p[i]));
        c = aabb_extend(c, s_prim_centroid2(&p[i]));
    }
    *box = b;
    *cbox = c;
}

/* Split [begin,end) in two by the object median of the widest centroid axis. */
static uint32_t s_median_split(struct s_prim *p, uint32_t begin, uint32_t end, aabb cbox)
{
    vec3 e = vec3_sub(cbox.hi, cbox.lo);
    int axis = e.x >= e.y && e.x >= e.z ? 0 : e.y >= e.z ? 1 : 2;
    uint32_t mid = begin + (end - begin) / 2;
    if (vec3_comp(e, axis) > 0.0f)
        s_select(p, begin, end, mid, axis);
    return mid;
}

struct s_bin {
    __m128 lo, hi;
};

static inline __m128 s_load_lo(const struct s_prim *p) { return _mm_load_ps(p->lo); }
static inline __m128 s_load_hi(const struct s_prim *p) { return _mm_load_ps(p->hi); }

static inline aabb s_aabb_of(__m128 lo, __m128 hi)
{
    float l[4] __attribute__((aligned(16))), h[4] __attribute__((aligned(16)));
    _mm_store_ps(l, lo);
    _mm_store_ps(h, hi);
    aabb b = {{l[0], l[1], l[2]}, {h[0], h[1], h[2]}};
    return b;
}

static inline float s_half_area4(__m128 lo, __m128 hi)
{
    float e[4] __attribute__((aligned(16)));
    _mm_store_ps(e, _mm_sub_ps(hi, lo));
    if (!(e[0] >= 0.0f))
        return 0.0f; /* empty */
    return e[0] * e[1] + e[1] * e[2] + e[2] * e[0];
}

/* Bin coordinates of a doubled centroid: (c - lo) * k, clamped to the bins. */
static inline __m128i s_bin_of(__m128 c, __m128 lo, __m128 k, int nbins)
{
    __m128 f = _mm_mul_ps(_mm_sub_ps(c, lo), k);
    f = _mm_min_ps(_mm_max_ps(f, _mm_setzero_ps()), _mm_set1_ps((float)(nbins - 1)));
    return _mm_cvttps_epi32(f);
}

/* Binned SAH, 4-wide over the three axes at once. Returns the split position
 * (with the children's boxes and centroid boxes in *l and *r), or 0 when a
 * leaf is cheaper (*make_leaf set) or binning cannot separate the centroids.
 *
 * Both passes over the primitives are written for the pipeline, not only for
 * the operation count (most of a build's time is spent here):
 * - binning keeps two sets of bins, even and odd primitives: neighbours in a
 *   mesh's order fall in the same bin, and with one set every update would
 *   wait for the last one's store;
 * - the partition has no branch on the side (a Lomuto pass that always swaps
 *   and advances the boundary by the predicate: a right primitive swapped with
 *   the boundary's is still right of it), which half the primitives of a
 *   mixed node would mispredict; the children's boxes are the unions of their
 *   bins (the same floats: min and max do not depend on order), and only the
 *   centroid boxes are gathered on the way, by masks. */
/* A node's primitives binned by centroid along each axis: two bin sets (even
 * and odd primitives, merged into set 0), so that consecutive updates of one
 * bin do not wait on each other. */
struct s_binned {
    struct s_bin bins[2][3][BVH_BINS];
    uint32_t counts[2][3][BVH_BINS];
    float k[4] __attribute__((aligned(16))); /* bins per unit of centroid extent, 0: flat */
    int nb;                                  /* bins used */
};

static void s_bin_prims(const struct s_build *B, uint32_t begin, uint32_t end, aabb cbox,
                        struct s_binned *bn)
{
    const struct s_prim *p = B->prims;
    uint32_t n = end - begin;
    vec3 ext = vec3_sub(cbox.hi, cbox.lo);
    const __m128 inf = _mm_set1_ps(INFINITY), ninf = _mm_set1_ps(-INFINITY);
    /* small nodes get fewer bins: the sweep over all of them would cost more
     * than the binning itself (Embree's rule, 4 + n/20 up to BVH_BINS) */
    int nb = 4 + (int)(n / 20);
    if (nb > BVH_BINS)
        nb = BVH_BINS;
    bn->nb = nb;
    bn->k[3] = 0;
    for (int a = 0; a < 3; a++) {
        float e = vec3_comp(ext, a);
        bn->k[a] = e > 0.0f ? (float)nb * (1.0f - 1e-6f) / e : 0.0f;
        for (int h = 0; h < 2; h++)
            for (int i = 0; i < nb; i++) {
                bn->bins[h][a][i].lo = inf;
                bn->bins[h][a][i].hi = ninf;
                bn->counts[h][a][i] = 0;
            }
    }
    const __m128 clo = _mm_setr_ps(cbox.lo.x, cbox.lo.y, cbox.lo.z, 0.0f);
    const __m128 kv = _mm_load_ps(bn->k);
    uint32_t i = begin;
    for (; i + 1 < end; i += 2) {
        __m128 lo0 = s_load_lo(&p[i]), hi0 = s_load_hi(&p[i]);
        __m128 lo1 = s_load_lo(&p[i + 1]), hi1 = s_load_hi(&p[i + 1]);
        int b0[4] __attribute__((aligned(16))), b1[4] __attribute__((aligned(16)));
        _mm_store_si128((__m128i *)b0, s_bin_of(_mm_add_ps(lo0, hi0), clo, kv, nb));
        _mm_store_si128((__m128i *)b1, s_bin_of(_mm_add_ps(lo1, hi1), clo, kv, nb));
        for (int a = 0; a < 3; a++) {
            struct s_bin *x = &bn->bins[0][a][b0[a]], *y = &bn->bins[1][a][b1[a]];
            x->lo = _mm_min_ps(x->lo, lo0), x->hi = _mm_max_ps(x->hi, hi0);
            y->lo = _mm_min_ps(y->lo, lo1), y->hi = _mm_max_ps(y->hi, hi1);
            bn->counts[0][a][b0[a]]++, bn->counts[1][a][b1[a]]++;
        }
    }
    if (i < end) {
        __m128 lo = s_load_lo(&p[i]), hi = s_load_hi(&p[i]);
        int bi[4] __attribute__((aligned(16)));
        _mm_store_si128((__m128i *)bi, s_bin_of(_mm_add_ps(lo, hi), clo, kv, nb));
        for (int a = 0; a < 3; a++) {
            struct s_bin *x = &bn->bins[0][a][bi[a]];
            x->lo = _mm_min_ps(x->lo, lo), x->hi = _mm_max_ps(x->hi, hi);
            bn->counts[0][a][bi[a]]++;
        }
    }
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < nb; b++) {
            bn->bins[0][a][b].lo = _mm_min_ps(bn->bins[0][a][b].lo, bn->bins[1][a][b].lo);
            bn->bins[0][a][b].hi = _mm_max_ps(bn->bins[0][a][b].hi, bn->bins[1][a][b].hi);
            bn->counts[0][a][b] += bn->counts[1][a][b];
        }
}

/* The cheapest split of the binned primitives by the surface area heuristic:
 * its cost (INFINITY: none), axis and last bin on the left. */
static float s_sweep(const struct s_build *B, const struct s_binned *bn, uint32_t n, int *axis,
                     int *bin)
{
    const __m128 inf = _mm_set1_ps(INFINITY), ninf = _mm_set1_ps(-INFINITY);
    const int nb = bn->nb;
    float best = INFINITY;
    *axis = -1, *bin = -1;
    for (int a = 0; a < 3; a++) {
        if (bn->k[a] == 0.0f)
            continue;
        const struct s_bin *ba = bn->bins[0][a];
        const uint32_t *ca = bn->counts[0][a];
        float rcost[BVH_BINS];
        __m128 alo = inf, ahi = ninf;
        uint32_t cnt = 0;
        for (int b = nb - 1; b > 0; b--) {
            alo = _mm_min_ps(alo, ba[b].lo);
            ahi = _mm_max_ps(ahi, ba[b].hi);
            cnt += ca[b];
            rcost[b] = s_half_area4(alo, ahi) * s_blocks(cnt, B->pack);
        }
        alo = inf, ahi = ninf;
        cnt = 0;
        for (int b = 0; b < nb - 1; b++) {
            alo = _mm_min_ps(alo, ba[b].lo);
            ahi = _mm_max_ps(ahi, ba[b].hi);
            cnt += ca[b];
            if (cnt == 0 || cnt == n)
                continue;
            float c = s_half_area4(alo, ahi) * s_blocks(cnt, B->pack) + rcost[b + 1];
            if (c < best) {
                best = c;
                *axis = a;
                *bin = b;
            }
        }
    }
    return best;
}

/* Moves the primitives whose bin along axis a is at most best_bin before the
 * others; returns the first of the others, and each side's bounds. */
static uint32_t s_partition(struct s_build *B, uint32_t begin, uint32_t end, aabb cbox,
                            const struct s_binned *bn, int a, int best_bin, struct s_task *l,
                            struct s_task *r)
{
    struct s_prim *p = B->prims;
    const __m128 inf = _mm_set1_ps(INFINITY), ninf = _mm_set1_ps(-INFINITY);
    const float clo_a = vec3_comp(cbox.lo, a), k_a = bn->k[a], top = (float)(bn->nb - 1);
    uint32_t mid = begin;
    __m128 lclo = inf, lchi = ninf, rclo = inf, rchi = ninf;
    for (uint32_t j = begin; j < end; j++) {
        __m128 lo = s_load_lo(&p[j]), hi = s_load_hi(&p[j]), c = _mm_add_ps(lo, hi);
        /* the bin of s_bin_of, one lane: the same operations on the same floats */
        float f = (p[j].lo[a] + p[j].hi[a] - clo_a) * k_a;
        f = f > 0.0f ? f : 0.0f;
        f = f < top ? f : top;
        uint32_t left = (int)f <= best_bin;
        __m128 m = _mm_castsi128_ps(_mm_set1_epi32(-(int32_t)left));
        __m128 cl = _mm_and_ps(m, c), cr = _mm_andnot_ps(m, c);
        lclo = _mm_min_ps(lclo, _mm_or_ps(cl, _mm_andnot_ps(m, inf)));
        lchi = _mm_max_ps(lchi, _mm_or_ps(cl, _mm_andnot_ps(m, ninf)));
        rclo = _mm_min_ps(rclo, _mm_or_ps(cr, _mm_and_ps(m, inf)));
        rchi = _mm_max_ps(rchi, _mm_or_ps(cr, _mm_and_ps(m, ninf)));
        struct s_prim t = p[j];
        p[j] = p[mid];
        p[mid] = t;
        mid += left;
    }
    if (mid == begin || mid == end)
        return 0;
    __m128 llo = inf, lhi = ninf, rlo = inf, rhi = ninf;
    for (int b = 0; b < bn->nb; b++) {
        const struct s_bin *x = &bn->bins[0][a][b];
        if (b <= best_bin)
            llo = _mm_min_ps(llo, x->lo), lhi = _mm_max_ps(lhi, x->hi);
        else
            rlo = _mm_min_ps(rlo, x->lo), rhi = _mm_max_ps(rhi, x->hi);
    }
    l->box = s_aabb_of(llo, lhi);
    l->cbox = s_aabb_of(lclo, lchi);
    r->box = s_aabb_of(rlo, rhi);
    r->cbox = s_aabb_of(rclo, rchi);
    return mid;
}

static uint32_t s_sah_split(struct s_build *B, uint32_t begin, uint32_t end, aabb box, aabb cbox,
                            int *make_leaf, struct s_task *l, struct s_task *r)
{
    uint32_t n = end - begin;
    struct s_binned bn;
    s_bin_prims(B, begin, end, cbox, &bn);
    int best_axis, best_bin;
    float best = s_sweep(B, &bn, n, &best_axis, &best_bin);
    float area = aabb_half_area(box);
    float leaf_cost = BVH_SAH_LEAF_COST * s_blocks(n, B->pack);
    float split_cost = area > 0.0f ? BVH_SAH_NODE_COST + BVH_SAH_LEAF_COST * best / area
                                   : BVH_SAH_NODE_COST + leaf_cost;
    if (n <= B->max_leaf && leaf_cost <= split_cost) {
        *make_leaf = 1;
        return 0;
    }
    if (best_axis < 0)
        return 0;
    /* partition: bin index <= best_bin goes left */
    return s_partition(B, begin, end, cbox, &bn, best_axis, best_bin, l, r);
}

static void s_push_task(struct s_build *B, const struct s_task *t)
{
    pthread_mutex_lock(&B->mu);
    if (B->ntasks == B->cap_tasks) {
        B->cap_tasks = B->cap_tasks ? 2 * B->cap_tasks : 64;
        B->tasks = xreallocarray(B->tasks, (size_t)B->cap_tasks, sizeof *B->tasks);
    }
    B->tasks[B->ntasks++] = *t;
    pthread_cond_signal(&B->cv);
    pthread_mutex_unlock(&B->mu);
}

static void s_build_subtree(struct s_build *B, struct s_task t)
{
    for (;;) {
        struct s_bnode *nd = &B->nodes[t.node];
        uint32_t n = t.end - t.begin;
        int leaf = n <= 1;
        uint32_t mid = 0;
        vec3 ce = vec3_sub(t.cbox.hi, t.cbox.lo);
        int flat = !(ce.x > 0.0f || ce.y > 0.0f || ce.z > 0.0f);
        if (!leaf && flat && n <= B->max_leaf)
            leaf = 1;
        struct s_task l, r;
        int have_bounds = 0;
        if (!leaf) {
            if (t.depth < BVH_MAX_DEPTH && !flat)
                mid = s_sah_split(B, t.begin, t.end, t.box, t.cbox, &leaf, &l, &r);
            have_bounds = mid != 0;
            if (!leaf && mid == 0)
                mid = s_median_split(B->prims, t.begin, t.end, t.cbox);
        }
        if (leaf) {
            s_set_leaf(nd, t.box, t.begin, n);
            return;
        }
        nd->lo[0] = t.box.lo.x, nd->lo[1] = t.box.lo.y, nd->lo[2] = t.box.lo.z;
        nd->hi[0] = t.box.hi.x, nd->hi[1] = t.box.hi.y, nd->hi[2] = t.box.hi.z;
        uint32_t ci = atomic_fetch_add_explicit(&B->nnodes, 2, memory_order_relaxed);
        nd->a = ci;
        nd->b = 0;
        l.node = ci, l.begin = t.begin, l.end = mid, l.depth = t.depth + 1;
        r.node = ci + 1, r.begin = mid, r.end = t.end, r.depth = t.depth + 1;
        if (!have_bounds) {
            s_bounds_of(B->prims, l.begin, l.end, &l.box, &l.cbox);
            s_bounds_of(B->prims, r.begin, r.end, &r.box, &r.cbox);
        }
        /* hand the larger side to another thread when it is worth it */
        struct s_task *big = (l.end - l.begin) >= (r.end - r.begin) ? &l : &r;
        struct s_task *small = big == &l ? &r : &l;
        if (B->nthreads > 1 && small->end - small->begin >= BVH_TASK_MIN_PRIMS) {
            s_push_task(B, small);
            t = *big;
        } else {
            s_build_subtree(B, *small);
            t = *big;
        }
    }
}

static void *s_worker(void *arg)
{
    struct s_build *B = arg;
    pthread_setname_np(pthread_self(), "tessera-build");
    pthread_mutex_lock(&B->mu);
    for (;;) {
        while (B->ntasks == 0 && B->active > 0)
            pthread_cond_wait(&B->cv, &B->mu);
        if (B->ntasks == 0)
            break;
        struct s_task t = B->tasks[--B->ntasks];
        B->active++;
        pthread_mutex_unlock(&B->mu);
        s_build_subtree(B, t);
        pthread_mutex_lock(&B->mu);
        B->active--;
        if (B->active == 0 && B->ntasks == 0)
            pthread_cond_broadcast(&B->cv);
    }
    pthread_cond_broadcast(&B->cv);
    pthread_mutex_unlock(&B->mu);
    return NULL;
}

/* Builds the binary tree over B->prims[0, n); returns the node count. */
static uint32_t s_build_binary(struct s_build *B, uint32_t n)
{
    B->nodes = xbig(2 * (size_t)n, sizeof *B->nodes);
    atomic_store(&B->nnodes, 1);
    struct s_task root = {0, 0, n, 0, aabb_empty(), aabb_empty()};
    s_bounds_of(B->prims, 0, n, &root.box, &root.cbox);
    if (B->nthreads <= 1 || n < 2 * BVH_TASK_MIN_PRIMS) {
        s_build_subtree(B, root);
        return atomic_load(&B->nnodes);
    }
    pthread_mutex_init(&B->mu, NULL);
    pthread_cond_init(&B->cv, NULL);
    s_push_task(B, &root);
    /* the first task starts before any thread can see an empty idle pool */
    B->active = 0;
    int extra = B->nthreads - 1;
    pthread_t *th = xmallocarray((size_t)extra, sizeof *th);
    int started = 0;
    for (int i = 0; i < extra; i++)
        if (pthread_create(&th[i], NULL, s_worker, B) == 0)
            started++;
        else
            break;
    s_worker(B);
    for (int i = 0; i < started; i++)
        pthread_join(th[i], NULL);
    free(th);
    free(B->tasks);
    pthread_mutex_destroy(&B->mu);
    pthread_cond_destroy(&B->cv);
    return atomic_load(&B->nnodes);
}

/* ---- collapse to 8-wide ------------------------------------------------ */

struct s_collapse {
    const struct s_build *B;
    struct bvh *out;
    uint32_t cap_nodes;
    /* leaf payload writers */
    const vec3 *pos;
    const uint32_t *tris;
};

static float s_bnode_area(const struct s_bnode *n)
{
    float ex = n->hi[0] - n->lo[0], ey = n->hi[1] - n->lo[1], ez = n->hi[2] - n->lo[2];
    return ex * ey + ey * ez + ez * ex;
}

static uint32_t s_emit_leaf(struct s_collapse *C, const struct s_bnode *bn)
{
    uint32_t first = bn->a, count = bn->b & ~S_BLEAF;
    struct bvh *o = C->out;
    const struct s_prim *p = C->B->prims;
    if (!C->tris) {
        uint32_t at = o->nitems;
        for (uint32_t i = 0; i < count; i++)
            o->items[at + i] = p[first + i].id;
        o->nitems += count;
        return bvh_leaf_ref(at, count);
    }
    uint32_t npk = (count + BVH_PACK - 1) / BVH_PACK;
    uint32_t at = o->ntris4;
    for (uint32_t k = 0; k < npk; k++) {
        struct bvh_tri4 *t = &o->tris[at + k];
        for (uint32_t lane = 0; lane < BVH_PACK; lane++) {
            uint32_t i = k * BVH_PACK + lane;
            if (i >= count)
                i = count - 1;
            uint32_t id = p[first + i].id;
            vec3 v0 = C->pos[C->tris[3 * (size_t)id]];
            vec3 v1 = C->pos[C->tris[3 * (size_t)id + 1]];
            vec3 v2 = C->pos[C->tris[3 * (size_t)id + 2]];
            vec3 e1 = vec3_sub(v1, v0), e2 = vec3_sub(v2, v0);
            t->v0[0][lane] = v0.x, t->v0[1][lane] = v0.y, t->v0[2][lane] = v0.z;
            t->e1[0][lane] = e1.x, t->e1[1][lane] = e1.y, t->e1[2][lane] = e1.z;
            t->e2[0][lane] = e2.x, t->e2[1][lane] = e2.y, t->e2[2][lane] = e2.z;
            t->prim[lane] = id;
        }
    }
    o->ntris4 += npk;
    return bvh_leaf_ref(at, npk);
}

static void s_set_slot(struct bvh_node *n, int k, const struct s_bnode *b)
{
    n->box[0][k] = b->lo[0], n->box[1][k] = b->lo[1], n->box[2][k] = b->lo[2];
    n->box[3][k] = b->hi[0], n->box[4][k] = b->hi[1], n->box[5][k] = b->hi[2];
}

/* Fills 8-wide node ni from binary inner node bi. The inner children of a node
 * get consecutive node indices and its leaf children consecutive packs, all
 * reserved before any grandchild: siblings, which a ray often visits one after
 * another, share cache lines and pages. */
static void s_collapse_node(struct s_collapse *C, uint32_t bi, uint32_t ni, int depth)
{
    const struct s_bnode *nodes = C->B->nodes;
    const struct s_bnode *bn = &nodes[bi];
    uint32_t kids[BVH_WIDTH];
    int nk = 2;
    kids[0] = bn->a;
    kids[1] = bn->a + 1;
    while (nk < BVH_WIDTH) {
        int best = -1;
        float best_area = -1.0f;
        for (int k = 0; k < nk; k++) {
            const struct s_bnode *c = &nodes[kids[k]];
            if (!(c->b & S_BLEAF) && s_bnode_area(c) > best_area) {
                best_area = s_bnode_area(c);
                best = k;
            }
        }
        if (best < 0)
            break;
        uint32_t open = kids[best];
        kids[best] = nodes[open].a;
        kids[nk++] = nodes[open].a + 1;
    }
    struct bvh *o = C->out;
    if (depth > o->depth)
        o->depth = depth;
    struct bvh_node *n = &o->nodes[ni];
    for (int k = 0; k < BVH_WIDTH; k++) {
        for (int r = 0; r < 3; r++) {
            n->box[r][k] = INFINITY;
            n->box[r + 3][k] = -INFINITY;
        }
        n->child[k] = BVH_EMPTY_SLOT;
        n->pad[k] = 0;
    }
    uint32_t child_ni[BVH_WIDTH];
    for (int k = 0; k < nk; k++) {
        const struct s_bnode *c = &nodes[kids[k]];
        s_set_slot(n, k, c);
        if (c->b & S_BLEAF) {
            n->child[k] = s_emit_leaf(C, c);
        } else {
            child_ni[k] = o->nnodes++; /* capacity preallocated: nodes never move */
            n->child[k] = child_ni[k];
        }
    }
    for (int k = 0; k < nk; k++)
        if (!(nodes[kids[k]].b & S_BLEAF))
            s_collapse_node(C, kids[k], child_ni[k], depth + 1);
}

static void s_collapse(struct s_build *B, uint32_t nbin, struct bvh *out, const vec3 *pos,
                       const uint32_t *tris)
{
    /* an 8-wide tree has at most as many nodes as the binary tree has inner nodes */
    uint32_t inner = nbin / 2 + 1;
    out->nodes = xhuge(inner, sizeof *out->nodes);
    struct s_collapse C = {B, out, inner, pos, tris};
    const struct s_bnode *root = &B->nodes[0];
    if (root->b & S_BLEAF) {
        /* a tree that is a single leaf still gets a root node */
        out->nnodes = 1;
        out->depth = 1;
        struct bvh_node *n = &out->nodes[0];
        for (int k = 0; k < BVH_WIDTH; k++) {
            for (int r = 0; r < 3; r++) {
                n->box[r][k] = INFINITY;
                n->box[r + 3][k] = -INFINITY;
            }
            n->child[k] = BVH_EMPTY_SLOT;
            n->pad[k] = 0;
        }
        s_set_slot(n, 0, root);
        n->child[0] = s_emit_leaf(&C, root);
    } else {
        out->nnodes = 1;
        s_collapse_node(&C, 0, 0, 1);
    }
    out->bounds.lo = vec3_make(root->lo[0], root->lo[1], root->lo[2]);
    out->bounds.hi = vec3_make(root->hi[0], root->hi[1], root->hi[2]);
}

static void s_build_free(struct s_build *B, uint32_t m)
{
    xbig_free(B->prims, B->cap_prims, sizeof *B->prims);
    if (B->nodes)
        xbig_free(B->nodes, 2 * (size_t)m, sizeof *B->nodes);
}

static struct bvh *s_bvh_new(void)
{
    struct bvh *b = xcalloc(1, sizeof *b);
    b->bounds = aabb_empty();
    return b;
}

struct bvh *bvh_build_triangles(const vec3 *pos, const uint32_t *tris, uint32_t ntris, int nthreads)
{
    struct bvh *out = s_bvh_new();
    if (ntris == 0)
        return out;
    struct s_build B;
    memset(&B, 0, sizeof B);
    B.prims = xbig(ntris, sizeof *B.prims);
    B.cap_prims = ntris;
    uint32_t m = 0;
    for (uint32_t i = 0; i < ntris; i++) {
        vec3 a = pos[tris[3 * (size_t)i]], b = pos[tris[3 * (size_t)i + 1]],
             c = pos[tris[3 * (size_t)i + 2]];
        /* degenerate triangles (zero area, exactly) can never be hit; left in,
         * the fused multiply-add of the 4-wide test could report a hit on them
         * from its rounding residual */
        double e1x = (double)b.x - a.x, e1y = (double)b.y - a.y, e1z = (double)b.z - a.z;
        double e2x = (double)c.x - a.x, e2y = (double)c.y - a.y, e2z = (double)c.z - a.z;
        double nx = e1y * e2z - e1z * e2y, ny = e1z * e2x - e1x * e2z, nz = e1x * e2y - e1y * e2x;
        if (nx == 0.0 && ny == 0.0 && nz == 0.0)
            continue;
        vec3 lo = vec3_min(a, vec3_min(b, c)), hi = vec3_max(a, vec3_max(b, c));
        struct s_prim *p = &B.prims[m++];
        p->lo[0] = lo.x, p->lo[1] = lo.y, p->lo[2] = lo.z;
        p->hi[0] = hi.x, p->hi[1] = hi.y, p->hi[2] = hi.z;
        p->id = i;
        p->pad = 0;
    }
    if (m == 0) {
        s_build_free(&B, 0);
        return out;
    }
    B.pack = 2;
    _Static_assert(BVH_PACK == 4, "pack shift assumes 4-wide packs");
    B.max_leaf = BVH_PACK * BVH_MAX_LEAF_PACKS;
    B.nthreads = nthreads < 1 ? 1 : nthreads;
    uint32_t nbin = s_build_binary(&B, m);
    /* packs: at most one partly filled pack per leaf, leaves <= m */
    size_t max_packs = (size_t)m / BVH_PACK + (nbin + 1) / 2 + 1;
    out->tris = xhuge(max_packs, sizeof *out->tris);
    s_collapse(&B, nbin, out, pos, tris);
    out->nprims = m;
    s_build_free(&B, m);
    return out;
}

struct bvh *bvh_build_boxes(const aabb *boxes, uint32_t n, int max_leaf, int nthreads)
{
    struct bvh *out = s_bvh_new();
    struct s_build B;
    memset(&B, 0, sizeof B);
    B.prims = xbig(n ? n : 1, sizeof *B.prims);
    B.cap_prims = n ? n : 1;
    uint32_t m = 0;
    for (uint32_t i = 0; i < n; i++) {
        aabb b = boxes[i];
        if (aabb_is_empty(b) || !vec3_isfinite(b.lo) || !vec3_isfinite(b.hi))
            continue;
        struct s_prim *p = &B.prims[m++];
        p->lo[0] = b.lo.x, p->lo[1] = b.lo.y, p->lo[2] = b.lo.z;
        p->hi[0] = b.hi.x, p->hi[1] = b.hi.y, p->hi[2] = b.hi.z;
        p->id = i;
        p->pad = 0;
    }
    if (m == 0) {
        s_build_free(&B, 0);
        return out;
    }
    B.pack = 0;
    B.max_leaf = max_leaf < 1                         ? 1
                 : max_leaf > (int)BVH_LEAF_MAX_COUNT ? BVH_LEAF_MAX_COUNT
                                                      : (uint32_t)max_leaf;
    B.nthreads = nthreads < 1 ? 1 : nthreads;
    uint32_t nbin = s_build_binary(&B, m);
    out->items = xmallocarray(m, sizeof *out->items);
    s_collapse(&B, nbin, out, NULL, NULL);
    out->nprims = m;
    s_build_free(&B, m);
    return out;
}

size_t bvh_bytes(const struct bvh *b)
{
    return (size_t)b->nnodes * sizeof(struct bvh_node) +
           (size_t)b->ntris4 * sizeof(struct bvh_tri4) + (size_t)b->nitems * sizeof(uint32_t);
}

void bvh_destroy(struct bvh **b)
{
    if (!b || !*b)
        return;
    free((*b)->nodes);
    free((*b)->tris);
    free((*b)->items);
    free(*b);
    *b = NULL;
}
