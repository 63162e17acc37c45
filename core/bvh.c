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

#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "core/xmalloc.h"

/* SAH constants, relative: the cost of visiting one 8-wide node against the
 * cost of one 4-wide triangle (or one instance) test. Embree uses 1:1 with leaf
 * cost counted in blocks; values 0.5..2 for the node cost are reasonable. */
#define BVH_SAH_NODE_COST 1.0f
#define BVH_SAH_LEAF_COST 1.0f
/* Subtrees with at least this many primitives are handed to other threads;
 * smaller ones are cheaper to build than to hand over. */
#define BVH_TASK_MIN_PRIMS 8192

struct s_prim {
    float lo[3];
    uint32_t id;
    float hi[3];
    uint32_t pad;
};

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

struct s_build {
    struct s_prim *prims;
    struct s_bnode *nodes;
    atomic_uint nnodes;
    uint32_t pack;     /* primitives per leaf block: 4 (triangles) or 1 (boxes) */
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

static inline float s_blocks(uint32_t n, uint32_t pack) { return (float)((n + pack - 1) / pack); }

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
    aabb box;
    uint32_t count;
};

/* Binned SAH. Returns the split position or 0 when no split beats the best
 * leaf (in which case *make_leaf is set) or binning cannot separate. */
static uint32_t s_sah_split(struct s_build *B, uint32_t begin, uint32_t end, aabb box, aabb cbox,
                            int *make_leaf)
{
    struct s_prim *p = B->prims;
    uint32_t n = end - begin;
    struct s_bin bins[3][BVH_BINS];
    float k[3], lo[3] = {cbox.lo.x, cbox.lo.y, cbox.lo.z};
    vec3 ext = vec3_sub(cbox.hi, cbox.lo);
    for (int a = 0; a < 3; a++) {
        float e = vec3_comp(ext, a);
        k[a] = e > 0.0f ? (float)BVH_BINS * (1.0f - 1e-6f) / e : 0.0f;
        for (int i = 0; i < BVH_BINS; i++) {
            bins[a][i].box = aabb_empty();
            bins[a][i].count = 0;
        }
    }
    for (uint32_t i = begin; i < end; i++) {
        vec3 c = s_prim_centroid2(&p[i]);
        aabb pb = s_prim_box(&p[i]);
        for (int a = 0; a < 3; a++) {
            int bi = (int)((vec3_comp(c, a) - lo[a]) * k[a]);
            bi = bi < 0 ? 0 : bi >= BVH_BINS ? BVH_BINS - 1 : bi;
            bins[a][bi].box = aabb_union(bins[a][bi].box, pb);
            bins[a][bi].count++;
        }
    }
    float best = INFINITY;
    int best_axis = -1, best_bin = -1;
    for (int a = 0; a < 3; a++) {
        if (k[a] == 0.0f)
            continue;
        float rcost[BVH_BINS];
        aabb acc = aabb_empty();
        uint32_t cnt = 0;
        for (int i = BVH_BINS - 1; i > 0; i--) {
            acc = aabb_union(acc, bins[a][i].box);
            cnt += bins[a][i].count;
            rcost[i] = aabb_half_area(acc) * s_blocks(cnt, B->pack);
        }
        acc = aabb_empty();
        cnt = 0;
        for (int i = 0; i < BVH_BINS - 1; i++) {
            acc = aabb_union(acc, bins[a][i].box);
            cnt += bins[a][i].count;
            if (cnt == 0 || cnt == n)
                continue;
            float c = aabb_half_area(acc) * s_blocks(cnt, B->pack) + rcost[i + 1];
            if (c < best) {
                best = c;
                best_axis = a;
                best_bin = i;
            }
        }
    }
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
    uint32_t i = begin, j = end;
    int a = best_axis;
    while (i < j) {
        float c = p[i].lo[a] + p[i].hi[a];
        int bi = (int)((c - lo[a]) * k[a]);
        bi = bi < 0 ? 0 : bi >= BVH_BINS ? BVH_BINS - 1 : bi;
        if (bi <= best_bin) {
            i++;
        } else {
            j--;
            struct s_prim t = p[i];
            p[i] = p[j];
            p[j] = t;
        }
    }
    return i > begin && i < end ? i : 0;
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
        if (!leaf) {
            if (t.depth < BVH_MAX_DEPTH && !flat)
                mid = s_sah_split(B, t.begin, t.end, t.box, t.cbox, &leaf);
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
        struct s_task l = {ci, t.begin, mid, t.depth + 1, aabb_empty(), aabb_empty()};
        struct s_task r = {ci + 1, mid, t.end, t.depth + 1, aabb_empty(), aabb_empty()};
        s_bounds_of(B->prims, l.begin, l.end, &l.box, &l.cbox);
        s_bounds_of(B->prims, r.begin, r.end, &r.box, &r.cbox);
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
    B->nodes = xmallocarray(2 * (size_t)n, sizeof *B->nodes);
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

static uint32_t s_collapse_node(struct s_collapse *C, uint32_t bi, int depth)
{
    const struct s_bnode *nodes = C->B->nodes;
    const struct s_bnode *bn = &nodes[bi];
    if (bn->b & S_BLEAF)
        return s_emit_leaf(C, bn);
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
    uint32_t ni = o->nnodes++;
    if (depth > o->depth)
        o->depth = depth;
    struct bvh_node *n = &o->nodes[ni];
    for (int k = 0; k < BVH_WIDTH; k++) {
        for (int r = 0; r < 3; r++) {
            n->box[r][k] = INFINITY;
            n->box[r + 3][k] = -INFINITY;
        }
        n->child[k] = 0;
        n->pad[k] = 0;
    }
    for (int k = 0; k < nk; k++)
        s_set_slot(n, k, &nodes[kids[k]]);
    for (int k = 0; k < nk; k++) {
        uint32_t ref = s_collapse_node(C, kids[k], depth + 1);
        o->nodes[ni].child[k] = ref; /* nodes never move: capacity preallocated */
    }
    return ni;
}

static void s_collapse(struct s_build *B, uint32_t nbin, struct bvh *out, const vec3 *pos,
                       const uint32_t *tris)
{
    /* an 8-wide tree has at most as many nodes as the binary tree has inner nodes */
    uint32_t inner = nbin / 2 + 1;
    out->nodes = xaligned(inner, sizeof *out->nodes);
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
            n->child[k] = 0;
            n->pad[k] = 0;
        }
        s_set_slot(n, 0, root);
        n->child[0] = s_emit_leaf(&C, root);
    } else {
        s_collapse_node(&C, 0, 1);
    }
    out->bounds.lo = vec3_make(root->lo[0], root->lo[1], root->lo[2]);
    out->bounds.hi = vec3_make(root->hi[0], root->hi[1], root->hi[2]);
}

static struct bvh *s_bvh_new(void)
{
    struct bvh *b = xcalloc(1, sizeof *b);
    b->bounds = aabb_empty();
    return b;
}

struct bvh *bvh_build_triangles(const vec3 *pos, const uint32_t *tris, uint32_t ntris,
                                int nthreads)
{
    struct bvh *out = s_bvh_new();
    if (ntris == 0)
        return out;
    struct s_build B;
    memset(&B, 0, sizeof B);
    B.prims = xaligned(ntris, sizeof *B.prims);
    for (uint32_t i = 0; i < ntris; i++) {
        vec3 a = pos[tris[3 * (size_t)i]], b = pos[tris[3 * (size_t)i + 1]],
             c = pos[tris[3 * (size_t)i + 2]];
        vec3 lo = vec3_min(a, vec3_min(b, c)), hi = vec3_max(a, vec3_max(b, c));
        struct s_prim *p = &B.prims[i];
        p->lo[0] = lo.x, p->lo[1] = lo.y, p->lo[2] = lo.z;
        p->hi[0] = hi.x, p->hi[1] = hi.y, p->hi[2] = hi.z;
        p->id = i;
        p->pad = 0;
    }
    B.pack = BVH_PACK;
    B.max_leaf = BVH_PACK * BVH_MAX_LEAF_PACKS;
    B.nthreads = nthreads < 1 ? 1 : nthreads;
    uint32_t nbin = s_build_binary(&B, ntris);
    /* packs: at most one partly filled pack per leaf, leaves <= ntris */
    size_t max_packs = (size_t)ntris / BVH_PACK + (nbin + 1) / 2 + 1;
    out->tris = xaligned(max_packs, sizeof *out->tris);
    s_collapse(&B, nbin, out, pos, tris);
    out->nprims = ntris;
    free(B.prims);
    free(B.nodes);
    return out;
}

struct bvh *bvh_build_boxes(const aabb *boxes, uint32_t n, int max_leaf, int nthreads)
{
    struct bvh *out = s_bvh_new();
    struct s_build B;
    memset(&B, 0, sizeof B);
    B.prims = xaligned(n ? n : 1, sizeof *B.prims);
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
        free(B.prims);
        return out;
    }
    B.pack = 1;
    B.max_leaf = max_leaf < 1 ? 1 : max_leaf > (int)BVH_LEAF_MAX_COUNT ? BVH_LEAF_MAX_COUNT
                                                                       : (uint32_t)max_leaf;
    B.nthreads = nthreads < 1 ? 1 : nthreads;
    uint32_t nbin = s_build_binary(&B, m);
    out->items = xmallocarray(m, sizeof *out->items);
    s_collapse(&B, nbin, out, NULL, NULL);
    out->nprims = m;
    free(B.prims);
    free(B.nodes);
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
