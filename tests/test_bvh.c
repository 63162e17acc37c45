/* tests/test_bvh.c: the BVH builder, checked by walking the trees it makes.
 *
 * For random triangle soups of many sizes, for adversarial inputs (identical
 * triangles, one plane, exponentially spaced positions, zero-area triangles, a
 * single triangle) and for box sets with empty and non-finite members, the
 * 8-wide tree is walked from nodes[0] and every structural promise of bvh.h is
 * checked: child boxes contain everything below them (exactly: the boxes come
 * from the same floats), every primitive sits in exactly one leaf, leaf sizes
 * and depth respect their bounds, unused slots carry the empty box and the
 * empty leaf, the packs
 * hold the triangles' own floats. Trees are also queried through accel (the
 * baseline SSE2 kernel, so that a failure here points at the builder; the
 * kernels are test_accel's business) against a double-precision brute force,
 * including trees of one mesh built on 1, 2 and 8 threads. */
#include <float.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>

#include "core/accel.h"
#include "core/bvh.h"
#include "core/xform.h"
#include "tests/test.h"

#define NELEM(a) (sizeof(a) / sizeof((a)[0]))

/* Mismatch reports printed per test process (the count is always checked). */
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

/* ------------------------------------------------------ random numbers */

static vec3 rng_in_cube(struct rng *r, float h)
{
    return vec3_make(rng_range(r, -h, h), rng_range(r, -h, h), rng_range(r, -h, h));
}

/* Uniform on the unit sphere (rejection from the cube). */
static vec3 rng_dir(struct rng *r)
{
    for (;;) {
        vec3 v = rng_in_cube(r, 1.0f);
        float l2 = vec3_dot(v, v);
        if (l2 > 1e-4f && l2 <= 1.0f)
            return vec3_scale(v, 1.0f / sqrtf(l2));
    }
}

/* ------------------------------------------------------ triangle soups */

struct soup {
    vec3 *pos;
    uint32_t *tris;
    uint32_t nverts, ntris;
};

static void soup_init(struct soup *s, uint32_t ntris)
{
    s->nverts = 3 * ntris;
    s->ntris = ntris;
    s->pos = xcalloc_or_die(s->nverts, sizeof *s->pos);
    s->tris = xcalloc_or_die(3 * (size_t)ntris, sizeof *s->tris);
    for (uint32_t i = 0; i < 3 * ntris; i++)
        s->tris[i] = i;
}

static void soup_free(struct soup *s)
{
    free(s->pos);
    free(s->tris);
    memset(s, 0, sizeof *s);
}

static void soup_set(struct soup *s, uint32_t i, vec3 a, vec3 b, vec3 c)
{
    s->pos[3 * i] = a;
    s->pos[3 * i + 1] = b;
    s->pos[3 * i + 2] = c;
}

/* n triangles with centres uniform in [-extent, extent]^3 and corners within
 * `size` of the centre, in random orientations. */
static void soup_random(struct soup *s, uint32_t n, float extent, float size, struct rng *r)
{
    soup_init(s, n);
    for (uint32_t i = 0; i < n; i++) {
        vec3 c = rng_in_cube(r, extent);
        soup_set(s, i, vec3_add(c, rng_in_cube(r, size)), vec3_add(c, rng_in_cube(r, size)),
                 vec3_add(c, rng_in_cube(r, size)));
    }
}

static aabb tri_box(const struct soup *s, uint32_t i)
{
    aabb b = aabb_empty();
    for (int k = 0; k < 3; k++)
        b = aabb_extend(b, s->pos[s->tris[3 * (size_t)i + k]]);
    return b;
}

static aabb soup_bounds(const struct soup *s)
{
    aabb b = aabb_empty();
    for (uint32_t i = 0; i < s->ntris; i++)
        b = aabb_union(b, tri_box(s, i));
    return b;
}

/* ------------------------------------------------------ tree walk */

static int box_valid(aabb b)
{
    return vec3_isfinite(b.lo) && vec3_isfinite(b.hi) && b.lo.x <= b.hi.x && b.lo.y <= b.hi.y &&
           b.lo.z <= b.hi.z;
}

static int box_contains(aabb outer, aabb inner)
{
    return outer.lo.x <= inner.lo.x && outer.lo.y <= inner.lo.y && outer.lo.z <= inner.lo.z &&
           inner.hi.x <= outer.hi.x && inner.hi.y <= outer.hi.y && inner.hi.z <= outer.hi.z;
}

static int slot_is_empty(const struct bvh_node *n, int k)
{
    for (int r = 0; r < 3; r++)
        if (n->box[r][k] != INFINITY || n->box[r + 3][k] != -INFINITY)
            return 0;
    return 1;
}

static aabb slot_box(const struct bvh_node *n, int k)
{
    aabb b = {{n->box[0][k], n->box[1][k], n->box[2][k]},
              {n->box[3][k], n->box[4][k], n->box[5][k]}};
    return b;
}

static int vec3_same(vec3 a, vec3 b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

struct walk {
    const struct bvh *b;
    const struct soup *soup; /* bottom level, or NULL */
    const aabb *boxes;       /* top level input */
    uint32_t nin;            /* input primitives (triangles or boxes) */
    uint32_t max_leaf;       /* top level: items per leaf */
    uint32_t *seen;          /* per input primitive: leaves holding it */
    unsigned char *node_seen, *payload_seen;
    int depth;
    long flaws;
};

static void flaw(struct walk *w, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static void flaw(struct walk *w, const char *fmt, ...)
{
    w->flaws++;
    if (s_reports++ >= MAX_REPORTS)
        return;
    va_list ap;
    va_start(ap, fmt);
    fputs("  tree flaw: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static void walk_tri_leaf(struct walk *w, uint32_t ref, aabb slot)
{
    const struct bvh *b = w->b;
    uint32_t first = bvh_leaf_first(ref), cnt = bvh_leaf_count(ref);
    if (cnt < 1 || cnt > BVH_MAX_LEAF_PACKS)
        flaw(w, "leaf with %u packs (1..%d allowed)", cnt, BVH_MAX_LEAF_PACKS);
    if (cnt < 1 || (uint64_t)first + cnt > b->ntris4) {
        flaw(w, "leaf packs [%u, %u) outside the %u packs", first, first + cnt, b->ntris4);
        return;
    }
    uint32_t lanes[BVH_LEAF_MAX_COUNT * BVH_PACK];
    uint32_t m = 0;
    for (uint32_t i = 0; i < cnt; i++) {
        if (w->payload_seen[first + i]++)
            flaw(w, "pack %u referenced by two leaves", first + i);
        const struct bvh_tri4 *t = &b->tris[first + i];
        for (int lane = 0; lane < BVH_PACK; lane++) {
            uint32_t id = t->prim[lane];
            lanes[m++] = id;
            if (id >= w->nin) {
                flaw(w, "pack %u lane %d: triangle %u of %u", first + i, lane, id, w->nin);
                continue;
            }
            const uint32_t *tri = &w->soup->tris[3 * (size_t)id];
            vec3 v0 = w->soup->pos[tri[0]], v1 = w->soup->pos[tri[1]], v2 = w->soup->pos[tri[2]];
            vec3 pv0 = vec3_make(t->v0[0][lane], t->v0[1][lane], t->v0[2][lane]);
            vec3 pe1 = vec3_make(t->e1[0][lane], t->e1[1][lane], t->e1[2][lane]);
            vec3 pe2 = vec3_make(t->e2[0][lane], t->e2[1][lane], t->e2[2][lane]);
            if (!vec3_same(pv0, v0) || !vec3_same(pe1, vec3_sub(v1, v0)) ||
                !vec3_same(pe2, vec3_sub(v2, v0)))
                flaw(w, "pack %u lane %d does not hold triangle %u's v0, e1, e2", first + i, lane,
                     id);
            if (!box_contains(slot, tri_box(w->soup, id)))
                flaw(w, "triangle %u sticks out of its leaf's box", id);
        }
    }
    /* the lanes are distinct triangles followed by repeats of the last one,
     * and only the last pack may be padded */
    uint32_t j = m - 1;
    while (j > 0 && lanes[j - 1] == lanes[m - 1])
        j--;
    uint32_t nreal = j + 1;
    if (m - nreal >= BVH_PACK)
        flaw(w, "leaf of %u packs holds only %u triangles", cnt, nreal);
    for (uint32_t a = 0; a < nreal; a++)
        for (uint32_t c = a + 1; c < nreal; c++)
            if (lanes[a] == lanes[c])
                flaw(w, "triangle %u twice in one leaf (not as trailing padding)", lanes[a]);
    for (uint32_t a = 0; a < nreal; a++)
        if (lanes[a] < w->nin)
            w->seen[lanes[a]]++;
}

static void walk_box_leaf(struct walk *w, uint32_t ref, aabb slot)
{
    const struct bvh *b = w->b;
    uint32_t first = bvh_leaf_first(ref), cnt = bvh_leaf_count(ref);
    if (cnt < 1 || cnt > w->max_leaf)
        flaw(w, "leaf with %u items (1..%u allowed)", cnt, w->max_leaf);
    if (cnt < 1 || (uint64_t)first + cnt > b->nitems) {
        flaw(w, "leaf items [%u, %u) outside the %u items", first, first + cnt, b->nitems);
        return;
    }
    for (uint32_t i = first; i < first + cnt; i++) {
        if (w->payload_seen[i]++)
            flaw(w, "items[%u] referenced by two leaves", i);
        uint32_t id = b->items[i];
        if (id >= w->nin) {
            flaw(w, "items[%u] = %u of %u boxes", i, id, w->nin);
            continue;
        }
        w->seen[id]++;
        if (!box_valid(w->boxes[id]))
            flaw(w, "box %u (empty or not finite) is in the tree", id);
        else if (!box_contains(slot, w->boxes[id]))
            flaw(w, "box %u sticks out of its leaf's box", id);
    }
}

static void walk_node(struct walk *w, uint32_t ni, int depth, aabb parent)
{
    const struct bvh *b = w->b;
    if (ni >= b->nnodes) {
        flaw(w, "child reference %u past the %u nodes", ni, b->nnodes);
        return;
    }
    if (w->node_seen[ni]++) {
        flaw(w, "node %u reached twice", ni);
        return;
    }
    if (depth > w->depth)
        w->depth = depth;
    const struct bvh_node *n = &b->nodes[ni];
    int used = 0;
    for (int k = 0; k < BVH_WIDTH; k++) {
        if (slot_is_empty(n, k)) {
            if (n->child[k] != BVH_EMPTY_SLOT)
                flaw(w, "node %u slot %d: empty box but child %#x, not BVH_EMPTY_SLOT", ni, k,
                     n->child[k]);
            continue;
        }
        used++;
        aabb sb = slot_box(n, k);
        if (!box_valid(sb)) {
            flaw(w, "node %u slot %d: box neither empty nor valid", ni, k);
            continue;
        }
        if (!box_contains(parent, sb))
            flaw(w, "node %u slot %d: box not inside its parent's box", ni, k);
        uint32_t ref = n->child[k];
        if (ref & BVH_LEAF) {
            if (w->soup)
                walk_tri_leaf(w, ref, sb);
            else
                walk_box_leaf(w, ref, sb);
        } else {
            walk_node(w, ref, depth + 1, sb);
        }
    }
    if (!used)
        flaw(w, "node %u has no children", ni);
}

/* Walks the whole tree; must[i] says whether input i must be in it (once). */
static long walk_tree(struct walk *w, size_t payload_count, const unsigned char *must)
{
    const struct bvh *b = w->b;
    w->seen = xcalloc_or_die(w->nin, sizeof *w->seen);
    w->node_seen = xcalloc_or_die(b->nnodes, 1);
    w->payload_seen = xcalloc_or_die(payload_count, 1);
    uint32_t nmust = 0;
    for (uint32_t i = 0; i < w->nin; i++)
        nmust += must[i];
    if (nmust == 0) {
        if (b->nnodes != 0 || b->nodes != NULL)
            flaw(w, "empty input gave %u nodes", b->nnodes);
        if (!aabb_is_empty(b->bounds))
            flaw(w, "empty input gave non-empty bounds");
    } else if (b->nnodes == 0 || !b->nodes) {
        flaw(w, "%u primitives but no nodes", nmust);
    } else {
        if (!box_valid(b->bounds))
            flaw(w, "bounds of a non-empty tree are not a valid box");
        walk_node(w, 0, 1, b->bounds);
        for (uint32_t i = 0; i < b->nnodes; i++)
            if (!w->node_seen[i])
                flaw(w, "node %u is not reachable from the root", i);
        for (size_t i = 0; i < payload_count; i++)
            if (!w->payload_seen[i])
                flaw(w, "leaf payload %zu is not referenced by any leaf", i);
        if (w->depth != b->depth)
            flaw(w, "bvh.depth is %d, the walk found %d levels", b->depth, w->depth);
        if ((long)w->depth * (BVH_WIDTH - 1) > BVH_STACK_SIZE)
            flaw(w, "depth %d needs more than BVH_STACK_SIZE (%d) stack entries", w->depth,
                 BVH_STACK_SIZE);
    }
    for (uint32_t i = 0; i < w->nin; i++)
        if (w->seen[i] != must[i])
            flaw(w, "primitive %u is in %u leaves (expected %u)", i, w->seen[i], must[i]);
    if (b->nprims != nmust)
        flaw(w, "bvh.nprims is %u, expected %u", b->nprims, nmust);
    free(w->seen);
    free(w->node_seen);
    free(w->payload_seen);
    return w->flaws;
}

/* Exactly zero area, computed as the builder does (in double from the floats). */
static int tri_is_degenerate(const struct soup *s, uint32_t i)
{
    vec3 a = s->pos[s->tris[3 * (size_t)i]], b = s->pos[s->tris[3 * (size_t)i + 1]],
         c = s->pos[s->tris[3 * (size_t)i + 2]];
    double e1x = (double)b.x - a.x, e1y = (double)b.y - a.y, e1z = (double)b.z - a.z;
    double e2x = (double)c.x - a.x, e2y = (double)c.y - a.y, e2z = (double)c.z - a.z;
    return e1y * e2z - e1z * e2y == 0.0 && e1z * e2x - e1x * e2z == 0.0 &&
           e1x * e2y - e1y * e2x == 0.0;
}

/* Every structural check of a bottom-level tree over s; returns the flaw count. */
static long check_tri_bvh(const struct bvh *b, const struct soup *s)
{
    struct walk w = {0};
    w.b = b;
    w.soup = s;
    w.nin = s->ntris;
    unsigned char *must = xcalloc_or_die(s->ntris, 1);
    size_t nkept = 0;
    for (uint32_t i = 0; i < s->ntris; i++) {
        /* bvh.h: exactly degenerate (zero-area) triangles are left out */
        must[i] = (unsigned char)!tri_is_degenerate(s, i);
        nkept += must[i];
    }
    walk_tree(&w, b->ntris4, must);
    free(must);
    if (nkept == s->ntris && s->ntris) {
        if (!box_contains(b->bounds, soup_bounds(s)))
            flaw(&w, "bvh.bounds does not contain every triangle");
        if (b->ntris4 < (s->ntris + BVH_PACK - 1) / BVH_PACK || b->ntris4 > s->ntris)
            flaw(&w, "%u packs for %u triangles", b->ntris4, s->ntris);
        if (b->nnodes > s->ntris)
            flaw(&w, "%u nodes for %u triangles", b->nnodes, s->ntris);
    }
    if (b->nitems != 0 || b->items != NULL)
        flaw(&w, "a triangle BVH has top-level items");
    size_t want =
        (size_t)b->nnodes * sizeof(struct bvh_node) + (size_t)b->ntris4 * sizeof(struct bvh_tri4);
    if (bvh_bytes(b) != want || (nkept && bvh_bytes(b) == 0))
        flaw(&w, "bvh_bytes %zu, nodes and packs take %zu", bvh_bytes(b), want);
    return w.flaws;
}

static long check_box_bvh(const struct bvh *b, const aabb *boxes, uint32_t n, int max_leaf)
{
    struct walk w = {0};
    w.b = b;
    w.boxes = boxes;
    w.nin = n;
    w.max_leaf = max_leaf < 1                         ? 1
                 : max_leaf > (int)BVH_LEAF_MAX_COUNT ? BVH_LEAF_MAX_COUNT
                                                      : (uint32_t)max_leaf;
    unsigned char *must = xcalloc_or_die(n, 1);
    aabb all = aabb_empty();
    for (uint32_t i = 0; i < n; i++) {
        must[i] = (unsigned char)box_valid(boxes[i]);
        if (must[i])
            all = aabb_union(all, boxes[i]);
    }
    walk_tree(&w, b->nitems, must);
    free(must);
    if (b->nprims && !box_contains(b->bounds, all))
        flaw(&w, "bvh.bounds does not contain every box");
    if (b->nitems != b->nprims)
        flaw(&w, "%u items for %u boxes", b->nitems, b->nprims);
    if (b->ntris4 != 0 || b->tris != NULL)
        flaw(&w, "a box BVH has triangle packs");
    size_t want =
        (size_t)b->nnodes * sizeof(struct bvh_node) + (size_t)b->nitems * sizeof(uint32_t);
    if (bvh_bytes(b) != want)
        flaw(&w, "bvh_bytes %zu, nodes and items take %zu", bvh_bytes(b), want);
    return w.flaws;
}

/* ------------------------------------------------------ brute force */

/* The reference intersects in double from the same floats and keeps, for each
 * ray, every triangle it cannot rule out: hits sure beyond float noise
 * ("sure") and hits within noise of an edge or of the ray's ends ("maybe").
 * The tracer must report a kept candidate, and may miss only if none is sure. */
#define EPS_F 5.9604644775390625e-08 /* 2^-24, float rounding */
#define ERR_K 16.0                   /* slack on the float error estimate */
#define T_REL 1e-4                   /* relative tolerance on hit distances */

typedef struct {
    double x, y, z;
} dv3;

static dv3 dv(vec3 a)
{
    dv3 r = {a.x, a.y, a.z};
    return r;
}
static dv3 dv_sub(dv3 a, dv3 b)
{
    dv3 r = {a.x - b.x, a.y - b.y, a.z - b.z};
    return r;
}
static dv3 dv_cross(dv3 a, dv3 b)
{
    dv3 r = {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
    return r;
}
static double dv_dot(dv3 a, dv3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static double dv_len(dv3 a) { return sqrt(dv_dot(a, a)); }

struct cand {
    double t, tol, u, v;
    uint32_t prim;
    int sure, kept;
};

struct ref {
    struct cand *c;
    int n, cap, nsure, nkept;
};

static void ref_reset(struct ref *r) { r->n = r->nsure = r->nkept = 0; }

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

/* Classifies one triangle: 0 clearly missed (or degenerate), 1 maybe, 2 sure. */
static int ref_triangle(vec3 of, vec3 df, double tmin, double tmax, vec3 v0f, vec3 v1f, vec3 v2f,
                        struct cand *c)
{
    dv3 o = dv(of), d = dv(df), v0 = dv(v0f);
    dv3 e1 = dv(vec3_sub(v1f, v0f)), e2 = dv(vec3_sub(v2f, v0f)); /* the packs' float edges */
    dv3 n = dv_cross(e1, e2);
    double nn = dv_len(n);
    if (nn == 0.0)
        return 0;
    double den = dv_dot(n, d);
    if (den == 0.0)
        return 0;
    dv3 C = dv_sub(v0, o), R = dv_cross(d, C);
    double t = dv_dot(C, n) / den, u = -dv_dot(e2, R) / den, v = dv_dot(e1, R) / den;
    double ad = fabs(den), dl = dv_len(d), l1 = dv_len(e1), l2 = dv_len(e2);
    /* float error of the hit point (absolute) and of the normal e1 x e2 (which
     * cancels in slivers), carried to barycentrics and t */
    double delta = ERR_K * EPS_F * (dv_len(C) + l1 + l2 + fabs(t) * dl);
    double dn = ERR_K * EPS_F * l1 * l2;
    double btol = (delta * (l1 + l2) + dn) * dl / ad;
    double ttol = (delta * nn + dn * (l1 + l2)) / ad;
    double bmin = fmin(u, fmin(v, 1.0 - u - v));
    if (bmin < -btol || !(t > tmin - ttol) || !(t < tmax + ttol))
        return 0;
    c->t = t;
    c->tol = ttol + T_REL * fabs(t);
    c->u = u;
    c->v = v;
    c->sure = bmin > btol && t > tmin + ttol && t < tmax - ttol;
    return c->sure ? 2 : 1;
}

static void ref_trace(const struct soup *s, const ray *r, struct ref *out)
{
    ref_reset(out);
    for (uint32_t i = 0; i < s->ntris; i++) {
        const uint32_t *t = &s->tris[3 * (size_t)i];
        struct cand c;
        if (ref_triangle(r->o, r->d, r->tmin, r->tmax, s->pos[t[0]], s->pos[t[1]], s->pos[t[2]],
                         &c)) {
            c.prim = i;
            c.kept = 0;
            ref_push(out, &c);
        }
    }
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

/* 1 when the reference accepts the query's answer. */
static int ref_accepts(const struct ref *r, const ray *ry, int got, const struct hit *h)
{
    if (!got) {
        for (int i = 0; i < r->n; i++)
            if (r->c[i].kept && r->c[i].sure)
                return 0;
        return 1;
    }
    if (!(h->t > ry->tmin && h->t < ry->tmax) || h->inst != 0)
        return 0;
    for (int i = 0; i < r->n; i++) {
        const struct cand *c = &r->c[i];
        if (c->kept && c->prim == h->prim && fabs(h->t - c->t) <= c->tol)
            return 1;
    }
    return 0;
}

/* 1 when the reference allows one answer only: no candidate, or one kept and sure. */
static int ref_unique(const struct ref *r)
{
    if (r->nkept == 0)
        return 1;
    if (r->nkept != 1)
        return 0;
    for (int i = 0; i < r->n; i++)
        if (r->c[i].kept)
            return r->c[i].sure;
    return 0;
}

static int ref_accepts_occluded(const struct ref *r, int got)
{
    return got ? r->n > 0 : r->nsure == 0;
}

/* A ray for scene s: uniform from around the scene, or aimed at a random
 * point of a random triangle from near it or from afar. */
static ray make_ray(const struct soup *s, aabb bounds, struct rng *g)
{
    ray r;
    r.tmin = 0.0f;
    r.tmax = INFINITY;
    vec3 ext = vec3_sub(bounds.hi, bounds.lo);
    float size = fmaxf(ext.x, fmaxf(ext.y, ext.z));
    if (size <= 0.0f)
        size = 1.0f;
    uint32_t kind = rng_below(g, 4);
    if (kind == 0 || s->ntris == 0) {
        vec3 c = aabb_center(bounds);
        r.o = vec3_add(c, vec3_scale(rng_in_cube(g, 1.0f), 0.8f * size));
        r.d = vec3_scale(rng_dir(g), rng_range(g, 0.5f, 2.0f));
        return r;
    }
    uint32_t i = rng_below(g, s->ntris);
    const uint32_t *t = &s->tris[3 * (size_t)i];
    float a = (float)rng_unit(g), b = (float)rng_unit(g);
    if (a + b > 1.0f)
        a = 1.0f - a, b = 1.0f - b;
    vec3 v0 = s->pos[t[0]], v1 = s->pos[t[1]], v2 = s->pos[t[2]];
    vec3 p =
        vec3_add(v0, vec3_add(vec3_scale(vec3_sub(v1, v0), a), vec3_scale(vec3_sub(v2, v0), b)));
    aabb tb = tri_box(s, i);
    vec3 te = vec3_sub(tb.hi, tb.lo);
    float tsize = fmaxf(te.x, fmaxf(te.y, te.z));
    float dist = kind == 1 ? rng_range(g, 0.5f, 5.0f) * fmaxf(tsize, 1e-30f)
                           : rng_range(g, 0.1f, 1.0f) * size;
    r.o = vec3_add(p, vec3_scale(rng_dir(g), dist));
    r.d = vec3_scale(vec3_sub(p, r.o), rng_range(g, 0.3f, 3.0f) / dist);
    if (kind == 3) /* a finite interval: about half of these end before the aimed point */
        r.tmax = rng_range(g, 0.5f, 1.5f) * dist / vec3_length(r.d);
    return r;
}

/* Queries `ntrees` trees over s with nrays rays each against the brute force
 * (closest hit and any hit); where the reference is unambiguous the trees must
 * also agree with each other. Returns the number of failures. */
static long rays_vs_brute_force(const struct soup *s, struct bvh *const *trees, int ntrees,
                                int nrays, uint64_t seed)
{
    if (accel_force_isa("sse2") != 0) {
        report("accel_force_isa(\"sse2\") failed");
        return 1;
    }
    struct accel_mesh views[8];
    struct accel *acc[8];
    if (ntrees > (int)NELEM(views))
        abort();
    for (int k = 0; k < ntrees; k++) {
        views[k] = (struct accel_mesh){s->pos, s->tris, NULL, NULL, trees[k]};
        struct accel_inst_desc d = {ACCEL_MESH, 7, &views[k], xform_identity()};
        acc[k] = accel_new(&d, 1, NULL, 0, 1, NULL);
        if (!acc[k])
            abort();
    }
    struct rng g = rng_seed(seed);
    aabb bounds = soup_bounds(s);
    if (aabb_is_empty(bounds))
        bounds = (aabb){{-1, -1, -1}, {1, 1, 1}};
    struct ref ref = {0};
    long fails = 0;
    for (int i = 0; i < nrays; i++) {
        ray r = make_ray(s, bounds, &g);
        ref_trace(s, &r, &ref);
        int got0 = 0;
        struct hit h0 = {0};
        for (int k = 0; k < ntrees; k++) {
            struct hit h = {0};
            int got = accel_intersect(acc[k], &r, 0, &h);
            int occ = accel_occluded(acc[k], &r);
            int ok = ref_accepts(&ref, &r, got, &h) && ref_accepts_occluded(&ref, occ);
            if (k == 0) {
                got0 = got;
                h0 = h;
            } else if (ref_unique(&ref) && (got != got0 || (got && h.prim != h0.prim))) {
                ok = 0;
            }
            if (!ok) {
                fails++;
                report("tree %d ray o=(%.9g %.9g %.9g) d=(%.9g %.9g %.9g) tmax=%g: hit=%d t=%.9g "
                       "prim=%u occluded=%d; reference: %d candidates, %d sure, first t=%.9g "
                       "prim=%u",
                       k, r.o.x, r.o.y, r.o.z, r.d.x, r.d.y, r.d.z, r.tmax, got, h.t, h.prim, occ,
                       ref.n, ref.nsure, ref.n ? ref.c[0].t : 0.0, ref.n ? ref.c[0].prim : 0u);
            }
        }
    }
    free(ref.c);
    for (int k = 0; k < ntrees; k++)
        accel_destroy(&acc[k]);
    return fails;
}

/* Builds s on nthreads, checks the structure, then rays; returns failures. */
static long build_and_check(const struct soup *s, int nthreads, int nrays, uint64_t seed)
{
    struct bvh *b = bvh_build_triangles(s->pos, s->tris, s->ntris, nthreads);
    if (!b)
        return 1;
    long f = check_tri_bvh(b, s);
    if (nrays)
        f += rays_vs_brute_force(s, &b, 1, nrays, seed);
    bvh_destroy(&b);
    if (b)
        f++;
    return f;
}

/* ------------------------------------------------------ tests: triangles */

TEST(bvh_random_soups_keep_tree_invariants)
{
    static const uint32_t sizes[] = {1, 2, 3, 7, 100, 10000, 100000};
    for (size_t i = 0; i < NELEM(sizes); i++) {
        struct rng g = rng_seed(100 + i);
        struct soup s;
        float extent = 10.0f, size = extent * 2.0f / cbrtf((float)sizes[i]);
        soup_random(&s, sizes[i], extent, size, &g);
        int nrays = sizes[i] <= 10000 ? 600 : 0; /* 100k is queried in the parallel test */
        long f = build_and_check(&s, 1, nrays, 200 + i);
        if (f)
            fprintf(stderr, "  %u triangles: %ld failures\n", sizes[i], f);
        CHECK_INT(f, 0);
        soup_free(&s);
    }
}

TEST(bvh_empty_mesh_is_an_empty_tree)
{
    vec3 p = {0, 0, 0};
    uint32_t t[3] = {0, 0, 0};
    struct bvh *b = bvh_build_triangles(&p, t, 0, 4);
    REQUIRE(b != NULL);
    CHECK_INT(b->nnodes, 0);
    CHECK(b->nodes == NULL);
    CHECK_INT(b->ntris4, 0);
    CHECK_INT(b->nprims, 0);
    CHECK(aabb_is_empty(b->bounds));
    CHECK_INT(bvh_bytes(b), 0);
    /* and it answers rays with a miss */
    struct accel_mesh view = {&p, t, NULL, NULL, b};
    struct accel_inst_desc d = {ACCEL_MESH, 0, &view, xform_identity()};
    struct accel *a = accel_new(&d, 1, NULL, 0, 1, NULL);
    REQUIRE(a != NULL);
    ray r = {{0, 0, 1}, {0, 0, -1}, 0.0f, INFINITY};
    struct hit h;
    CHECK(!accel_intersect(a, &r, 0, &h));
    CHECK(!accel_occluded(a, &r));
    accel_destroy(&a);
    bvh_destroy(&b);
    CHECK(b == NULL);
    bvh_destroy(&b); /* safe twice */
}

TEST(bvh_single_triangle_is_one_node_one_pack)
{
    struct soup s;
    soup_init(&s, 1);
    soup_set(&s, 0, vec3_make(0.1f, 0.2f, 0.3f), vec3_make(1.7f, 0.4f, -0.2f),
             vec3_make(0.5f, 1.9f, 0.8f));
    struct bvh *b = bvh_build_triangles(s.pos, s.tris, 1, 8);
    REQUIRE(b != NULL);
    CHECK_INT(check_tri_bvh(b, &s), 0);
    CHECK_INT(b->nnodes, 1);
    CHECK_INT(b->ntris4, 1);
    CHECK_INT(b->depth, 1);
    CHECK_INT(bvh_bytes(b), sizeof(struct bvh_node) + sizeof(struct bvh_tri4));
    REQUIRE(b->nnodes == 1 && b->ntris4 == 1);
    for (int lane = 0; lane < BVH_PACK; lane++)
        CHECK_INT(b->tris[0].prim[lane], 0); /* padding repeats the only triangle */
    int used = 0;
    for (int k = 0; k < BVH_WIDTH; k++)
        used += !slot_is_empty(&b->nodes[0], k);
    CHECK_INT(used, 1);
    aabb tb = tri_box(&s, 0);
    CHECK(vec3_same(b->bounds.lo, tb.lo) && vec3_same(b->bounds.hi, tb.hi));
    CHECK_INT(rays_vs_brute_force(&s, &b, 1, 2000, 7), 0);
    bvh_destroy(&b);
    soup_free(&s);
}

TEST(bvh_identical_triangles_split_by_median)
{
    /* one triangle 10000 times, then 10000 different triangles sharing one centroid */
    for (int variant = 0; variant < 2; variant++) {
        struct rng g = rng_seed(300 + variant);
        struct soup s;
        soup_init(&s, 10000);
        vec3 c = vec3_make(0.25f, -0.5f, 2.0f);
        for (uint32_t i = 0; i < s.ntris; i++) {
            if (variant == 0) {
                soup_set(&s, i, vec3_make(0, 0, 0), vec3_make(1, 0, 0), vec3_make(0, 1, 0.5f));
            } else {
                /* a symmetric box around c: corners c + a, c - a, plus a point inside */
                vec3 a = rng_in_cube(&g, 1.0f);
                vec3 m = vec3_make(-a.x, -a.y, -a.z);
                soup_set(&s, i, vec3_add(c, a), vec3_add(c, m), c);
            }
        }
        CHECK_INT(build_and_check(&s, 1, 300, 400 + variant), 0);
        CHECK_INT(build_and_check(&s, 8, 0, 0), 0);
        soup_free(&s);
    }
}

TEST(bvh_coplanar_triangles_keep_invariants)
{
    /* an axis-aligned plane (flat boxes on z) and a tilted one */
    for (int variant = 0; variant < 2; variant++) {
        struct rng g = rng_seed(500 + variant);
        struct soup s;
        soup_init(&s, 10000);
        for (uint32_t i = 0; i < s.ntris; i++) {
            vec3 p[3];
            float cx = rng_range(&g, -10, 10), cy = rng_range(&g, -10, 10);
            for (int k = 0; k < 3; k++) {
                float x = cx + rng_range(&g, -0.3f, 0.3f), y = cy + rng_range(&g, -0.3f, 0.3f);
                p[k] = vec3_make(x, y, variant == 0 ? 1.5f : 0.5f * x - 0.25f * y);
            }
            soup_set(&s, i, p[0], p[1], p[2]);
        }
        CHECK_INT(build_and_check(&s, 1, 600, 600 + variant), 0);
        soup_free(&s);
    }
}

TEST(bvh_exponentially_spaced_triangles_stay_within_depth_bound)
{
    /* triangles at 2^0 .. 2^60 along each axis, several per position, so SAH
     * peels one position off per level and the depth cap has to take over */
    struct rng g = rng_seed(700);
    const int per = 40, exps = 61;
    struct soup s;
    soup_init(&s, (uint32_t)(per * exps));
    uint32_t i = 0;
    for (int e = 0; e < exps; e++) {
        float x = ldexpf(1.0f, e);
        for (int k = 0; k < per; k++, i++) {
            vec3 c = vec3_make(x, (k % 3 == 1) ? x : 0.0f, (k % 3 == 2) ? -x : 0.0f);
            float h = x * 0.01f;
            soup_set(&s, i, vec3_add(c, rng_in_cube(&g, h)), vec3_add(c, rng_in_cube(&g, h)),
                     vec3_add(c, rng_in_cube(&g, h)));
        }
    }
    struct bvh *b = bvh_build_triangles(s.pos, s.tris, s.ntris, 1);
    REQUIRE(b != NULL);
    CHECK_INT(check_tri_bvh(b, &s), 0);
    CHECK(b->depth >= 2);
    bvh_destroy(&b);
    CHECK_INT(build_and_check(&s, 8, 0, 0), 0);
    /* rays only up to 2^40: beyond that the division-free triangle test's
     * (v0 - o) . (e1 x e2), a length cubed, overflows float */
    s.ntris = (uint32_t)(per * 41);
    CHECK_INT(build_and_check(&s, 1, 1500, 701), 0);
    soup_free(&s);

    /* exponentially spaced sizes too: nested triangles 2^-30 .. 2^30 around one point */
    soup_init(&s, 61 * 20);
    i = 0;
    for (int e = -30; e <= 30; e++)
        for (int k = 0; k < 20; k++, i++) {
            float h = ldexpf(1.0f, e);
            soup_set(&s, i, rng_in_cube(&g, h), rng_in_cube(&g, h), rng_in_cube(&g, h));
        }
    CHECK_INT(build_and_check(&s, 1, 0, 0), 0);
    soup_free(&s);
}

TEST(bvh_zero_area_triangles_keep_invariants)
{
    /* points, segments, repeated vertices, and a few real triangles among them */
    struct rng g = rng_seed(800);
    struct soup s;
    soup_init(&s, 9000);
    for (uint32_t i = 0; i < s.ntris; i++) {
        vec3 a = rng_in_cube(&g, 10.0f), e = rng_in_cube(&g, 0.5f);
        switch (i % 6) {
        case 0:
            soup_set(&s, i, a, a, a);
            break;
        case 1:
            soup_set(&s, i, a, vec3_add(a, e), vec3_add(a, vec3_scale(e, 2.0f)));
            break;
        case 2:
            soup_set(&s, i, a, vec3_add(a, e), a);
            break;
        case 3:
            soup_set(&s, i, a, vec3_add(a, e), vec3_add(a, e));
            break;
        case 4:
            soup_set(&s, i, vec3_add(a, e), a, a);
            break;
        default:
            soup_set(&s, i, a, vec3_add(a, e), vec3_add(a, rng_in_cube(&g, 0.5f)));
            break;
        }
    }
    CHECK_INT(build_and_check(&s, 1, 1000, 801), 0);
    /* nothing but points, all at one place: no split can separate them */
    for (uint32_t i = 0; i < s.ntris; i++)
        soup_set(&s, i, vec3_make(1, 2, 3), vec3_make(1, 2, 3), vec3_make(1, 2, 3));
    CHECK_INT(build_and_check(&s, 1, 200, 802), 0);
    soup_free(&s);
}

TEST(bvh_parallel_builds_answer_rays_alike)
{
    /* above the threading threshold (2 * 8192 triangles) */
    struct rng g = rng_seed(900);
    struct soup s;
    soup_random(&s, 100000, 10.0f, 0.5f, &g);
    static const int threads[] = {1, 2, 8};
    struct bvh *b[NELEM(threads)];
    for (size_t k = 0; k < NELEM(threads); k++) {
        b[k] = bvh_build_triangles(s.pos, s.tris, s.ntris, threads[k]);
        REQUIRE(b[k] != NULL);
        long f = check_tri_bvh(b[k], &s);
        if (f)
            fprintf(stderr, "  %d threads: %ld tree flaws\n", threads[k], f);
        CHECK_INT(f, 0);
        /* sizes of trees from the same input stay close whatever the schedule */
        CHECK(bvh_bytes(b[k]) > 0);
        CHECK(bvh_bytes(b[k]) < 200 * (size_t)s.ntris);
    }
    CHECK_INT(rays_vs_brute_force(&s, b, (int)NELEM(threads), 400, 901), 0);
    for (size_t k = 0; k < NELEM(threads); k++)
        bvh_destroy(&b[k]);
    soup_free(&s);
}

TEST(bvh_bytes_are_plausible)
{
    /* payload: at least ntris/4 packs, nodes about ntris/(4..32); bytes agree with counts */
    struct rng g = rng_seed(1000);
    struct soup s;
    soup_random(&s, 20000, 10.0f, 0.4f, &g);
    struct bvh *b = bvh_build_triangles(s.pos, s.tris, s.ntris, 2);
    REQUIRE(b != NULL);
    size_t bytes = bvh_bytes(b);
    size_t packs_min = (size_t)(s.ntris / BVH_PACK) * sizeof(struct bvh_tri4);
    CHECK(bytes >= packs_min + sizeof(struct bvh_node));
    CHECK(bytes <= 4 * packs_min + (size_t)s.ntris * sizeof(struct bvh_node) / 2);
    CHECK(b->nnodes >= s.ntris / (BVH_PACK * BVH_MAX_LEAF_PACKS * BVH_WIDTH));
    bvh_destroy(&b);
    soup_free(&s);
}

/* ------------------------------------------------------ tests: boxes */

static aabb random_box(struct rng *g, float extent, float size)
{
    vec3 c = rng_in_cube(g, extent), e = rng_in_cube(g, size);
    e = vec3_make(fabsf(e.x), fabsf(e.y), fabsf(e.z));
    aabb b = {vec3_sub(c, e), vec3_add(c, e)};
    return b;
}

/* n boxes, about one in eight of them empty or not finite (which must be left out). */
static aabb *random_boxes(uint32_t n, struct rng *g)
{
    aabb *b = xcalloc_or_die(n, sizeof *b);
    for (uint32_t i = 0; i < n; i++) {
        b[i] = random_box(g, 100.0f, 3.0f);
        switch (rng_below(g, 64)) {
        case 0:
            b[i] = aabb_empty();
            break;
        case 1:
            b[i].lo.x = NAN;
            break;
        case 2:
            b[i].hi.z = INFINITY;
            break;
        case 3:
            b[i].lo.y = -INFINITY;
            break;
        case 4:
            b[i].hi.y = NAN;
            break;
        case 5:
            b[i] = (aabb){{NAN, NAN, NAN}, {NAN, NAN, NAN}};
            break;
        case 6:
            b[i].hi = b[i].lo;
            break; /* a point: not empty, kept */
        case 7:
            b[i] = (aabb){{INFINITY, 0, 0}, {-INFINITY, 1, 1}};
            break;
        default:
            break;
        }
    }
    return b;
}

TEST(bvh_boxes_keep_every_valid_box_once)
{
    static const uint32_t sizes[] = {1, 2, 5, 100, 5000};
    static const int leaves[] = {1, 4, BVH_LEAF_MAX_COUNT};
    for (size_t i = 0; i < NELEM(sizes); i++)
        for (size_t j = 0; j < NELEM(leaves); j++) {
            struct rng g = rng_seed(1100 + 10 * i + j);
            aabb *boxes = random_boxes(sizes[i], &g);
            if (sizes[i] == 1)
                boxes[0] = random_box(&g, 1.0f, 1.0f);
            struct bvh *b = bvh_build_boxes(boxes, sizes[i], leaves[j], 1);
            REQUIRE(b != NULL);
            long f = check_box_bvh(b, boxes, sizes[i], leaves[j]);
            if (f)
                fprintf(stderr, "  %u boxes, max_leaf %d: %ld flaws\n", sizes[i], leaves[j], f);
            CHECK_INT(f, 0);
            bvh_destroy(&b);
            free(boxes);
        }
}

TEST(bvh_boxes_clamp_max_leaf)
{
    struct rng g = rng_seed(1200);
    aabb *boxes = random_boxes(3000, &g);
    /* 0 and negative mean 1; above BVH_LEAF_MAX_COUNT means BVH_LEAF_MAX_COUNT */
    static const int asked[] = {0, -5, 1000};
    for (size_t i = 0; i < NELEM(asked); i++) {
        struct bvh *b = bvh_build_boxes(boxes, 3000, asked[i], 1);
        REQUIRE(b != NULL);
        CHECK_INT(check_box_bvh(b, boxes, 3000, asked[i]), 0);
        bvh_destroy(&b);
    }
    free(boxes);
}

TEST(bvh_boxes_all_left_out_is_empty_tree)
{
    aabb boxes[4] = {
        aabb_empty(), aabb_empty(), {{NAN, 0, 0}, {1, 1, 1}}, {{0, 0, 0}, {INFINITY, 1, 1}}};
    struct bvh *b = bvh_build_boxes(boxes, 4, 1, 1);
    REQUIRE(b != NULL);
    CHECK_INT(b->nnodes, 0);
    CHECK_INT(b->nprims, 0);
    CHECK_INT(b->nitems, 0);
    CHECK_INT(bvh_bytes(b), 0);
    CHECK_INT(check_box_bvh(b, boxes, 4, 1), 0);
    bvh_destroy(&b);
    b = bvh_build_boxes(boxes, 0, 1, 1);
    REQUIRE(b != NULL);
    CHECK_INT(b->nnodes, 0);
    bvh_destroy(&b);
}

TEST(bvh_boxes_adversarial_layouts)
{
    /* all identical; all on one plane; exponentially spaced; all points at one place */
    const uint32_t n = 4000;
    aabb *boxes = xcalloc_or_die(n, sizeof *boxes);
    struct rng g = rng_seed(1300);
    for (int variant = 0; variant < 4; variant++) {
        for (uint32_t i = 0; i < n; i++) {
            switch (variant) {
            case 0:
                boxes[i] = (aabb){{-1, -2, -3}, {1, 2, 3}};
                break;
            case 1:
                boxes[i] = random_box(&g, 50.0f, 1.0f);
                boxes[i].lo.z = boxes[i].hi.z = 4.0f;
                break;
            case 2: {
                float x = ldexpf(1.0f, (int)(i % 61));
                boxes[i] = (aabb){{x, 0, 0}, {x * 1.01f, 1, 1}};
                break;
            }
            default:
                boxes[i] = (aabb){{5, 5, 5}, {5, 5, 5}};
                break;
            }
        }
        for (int leaf = 1; leaf <= 4; leaf += 3) {
            struct bvh *b = bvh_build_boxes(boxes, n, leaf, 1);
            REQUIRE(b != NULL);
            long f = check_box_bvh(b, boxes, n, leaf);
            if (f)
                fprintf(stderr, "  layout %d, max_leaf %d: %ld flaws\n", variant, leaf, f);
            CHECK_INT(f, 0);
            bvh_destroy(&b);
        }
    }
    free(boxes);
}

TEST(bvh_boxes_parallel_build_keeps_invariants)
{
    struct rng g = rng_seed(1400);
    const uint32_t n = 60000;
    aabb *boxes = random_boxes(n, &g);
    static const int threads[] = {1, 2, 8};
    for (size_t k = 0; k < NELEM(threads); k++) {
        struct bvh *b = bvh_build_boxes(boxes, n, 2, threads[k]);
        REQUIRE(b != NULL);
        CHECK_INT(check_box_bvh(b, boxes, n, 2), 0);
        bvh_destroy(&b);
    }
    free(boxes);
}

TEST(bvh_boxes_leave_out_boxes_empty_on_any_axis)
{
    /* lo > hi on y or z alone is as empty as aabb_empty(): such a box holds no
     * point, and its negative "area" would feed the SAH a negative cost */
    aabb boxes[6] = {
        {{0, 0, 0}, {1, 1, 1}}, {{0, 2, 0}, {1, 1, 1}}, /* empty on y */
        {{2, 0, 0}, {3, 1, 1}}, {{0, 0, 5}, {1, 1, 4}}, /* empty on z */
        {{4, 4, 4}, {5, 5, 5}}, {{6, 6, 6}, {7, 6, 7}}, /* flat, kept */
    };
    struct bvh *b = bvh_build_boxes(boxes, 6, 1, 1);
    REQUIRE(b != NULL);
    CHECK_INT(b->nprims, 4);
    CHECK_INT(check_box_bvh(b, boxes, 6, 1), 0);
    bvh_destroy(&b);
}

TEST_MAIN(RUN(bvh_random_soups_keep_tree_invariants); RUN(bvh_empty_mesh_is_an_empty_tree);
          RUN(bvh_single_triangle_is_one_node_one_pack);
          RUN(bvh_identical_triangles_split_by_median); RUN(bvh_coplanar_triangles_keep_invariants);
          RUN(bvh_exponentially_spaced_triangles_stay_within_depth_bound);
          RUN(bvh_zero_area_triangles_keep_invariants); RUN(bvh_parallel_builds_answer_rays_alike);
          RUN(bvh_bytes_are_plausible); RUN(bvh_boxes_keep_every_valid_box_once);
          RUN(bvh_boxes_clamp_max_leaf); RUN(bvh_boxes_all_left_out_is_empty_tree);
          RUN(bvh_boxes_adversarial_layouts); RUN(bvh_boxes_parallel_build_keeps_invariants);
          RUN(bvh_boxes_leave_out_boxes_empty_on_any_axis))
