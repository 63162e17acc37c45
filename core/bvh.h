/* core/bvh.h: 8-wide bounding volume hierarchies, built by binned SAH.
 *
 * Owns: the BVH data layout shared by the bottom level (triangles of one mesh)
 * and the top level (instances), and the one builder that makes both from
 * (bounds, id) records. A BVH is immutable once built and is read by any
 * number of threads without locks.
 *
 * Layout. Every node holds up to 8 children as SoA float boxes (so one AVX
 * instruction tests 8 boxes) and 8 child references. A reference is either an
 * inner node index or a leaf (BVH_LEAF bit, first item, item count). Unused
 * slots carry an empty box (lo = +inf, hi = -inf) that no ray can hit, and an
 * empty leaf (BVH_EMPTY_SLOT), so that even a slab test turned to NaN by
 * overflowing coordinates, which may report a hit, visits nothing. Bottom
 * level leaves point at packs of 4 triangles stored as (v0, e1, e2) in SoA form
 * for a 4-wide intersection test; top level leaves point at ranges of `items`.
 *
 * Build. Binned SAH over primitive centroids (Wald, "On fast Construction of
 * SAH-based Bounding Volume Hierarchies", RT 2007) with leaf cost counted in
 * whole packs of 4 (as Embree does), into a binary tree, then collapsed to 8
 * children per node by repeatedly opening the child with the largest surface
 * area (Wald et al., "Getting rid of packets", RT 2008). Subtrees are built in
 * parallel on `nthreads` threads. Depth is bounded (BVH_MAX_DEPTH) by falling
 * back to median splits, so traversal stacks have a fixed size.
 *
 * Not here: ray traversal (accel_kernels.inc, compiled per instruction set by
 * accel_sse2.c, accel_avx2.c and accel_avx512.c), instance transforms
 * (accel.c). */
#ifndef TESSERA_CORE_BVH_H
#define TESSERA_CORE_BVH_H

#include <stddef.h>
#include <stdint.h>

#include "core/vec3.h"

#define BVH_WIDTH 8
/* SAH bins per axis for large nodes: 32 is the usual sweet spot of build
 * speed and quality; 16 builds faster with slightly worse trees, 64 rarely
 * pays. Small nodes use fewer (bvh.c). */
#define BVH_BINS 32
/* Triangles per pack (the SIMD width of the leaf test). */
#define BVH_PACK 4
/* Largest bottom-level leaf, in packs. More packs per leaf means fewer nodes
 * but more wasted triangle tests; 2 (8 triangles) suits 8-wide nodes. */
#define BVH_MAX_LEAF_PACKS 2
/* Binary-tree depth after which splits fall back to the object median (keeps
 * depth, and so traversal stack size, bounded on adversarial input). */
#define BVH_MAX_DEPTH 48
/* Traversal stack entries needed for any tree this builder makes:
 * (BVH_WIDTH - 1) per level over at most BVH_MAX_DEPTH + 32 levels. */
#define BVH_STACK_SIZE ((BVH_WIDTH - 1) * (BVH_MAX_DEPTH + 34))

#define BVH_LEAF 0x80000000u
#define BVH_LEAF_COUNT_BITS 4
#define BVH_LEAF_MAX_COUNT ((1u << BVH_LEAF_COUNT_BITS) - 1)
#define BVH_LEAF_MAX_FIRST (1u << (31 - BVH_LEAF_COUNT_BITS))

static inline uint32_t bvh_leaf_ref(uint32_t first, uint32_t count)
{
    return BVH_LEAF | (first << BVH_LEAF_COUNT_BITS) | count;
}
/* The reference in unused child slots: a leaf of zero items. */
#define BVH_EMPTY_SLOT BVH_LEAF
static inline uint32_t bvh_leaf_first(uint32_t ref)
{
    return (ref & ~BVH_LEAF) >> BVH_LEAF_COUNT_BITS;
}
static inline uint32_t bvh_leaf_count(uint32_t ref) { return ref & BVH_LEAF_MAX_COUNT; }

/* Box rows: lo x, lo y, lo z, hi x, hi y, hi z; column = child slot. */
struct bvh_node {
    float box[6][BVH_WIDTH];
    uint32_t child[BVH_WIDTH];
    uint32_t pad[BVH_WIDTH]; /* keeps nodes 256 bytes, 4 whole cache lines */
};

/* Four triangles, SoA: vertex 0 and the two edges e1 = v1 - v0, e2 = v2 - v0.
 * Unused lanes repeat the last triangle (a duplicate hit is harmless). */
struct bvh_tri4 {
    float v0[3][BVH_PACK];
    float e1[3][BVH_PACK];
    float e2[3][BVH_PACK];
    uint32_t prim[BVH_PACK];
};

struct bvh {
    struct bvh_node *nodes; /* nodes[0] is the root; NULL when empty */
    uint32_t nnodes;
    aabb bounds;
    /* bottom level: triangle packs referenced by leaves */
    struct bvh_tri4 *tris;
    uint32_t ntris4;
    /* top level: item indices referenced by leaves */
    uint32_t *items;
    uint32_t nitems;
    uint32_t nprims; /* primitives the BVH was built over */
    int depth;       /* deepest 8-wide level (root = 1) */
};

/* Builds a bottom-level BVH over the triangles of a mesh (3 indices per
 * triangle into pos). Triangle data is copied into packs; pos/tris are only
 * read during the call. Degenerate (zero-area) triangles are left out. Returns
 * a new BVH (never NULL); with no triangle left it is empty. */
struct bvh *bvh_build_triangles(const vec3 *pos, const uint32_t *tris, uint32_t ntris,
                                int nthreads);

/* Builds a top-level BVH over n boxes; leaves reference ranges of `items`
 * holding the indices 0..n-1 reordered. Boxes that are empty or not finite are
 * left out. Leaves hold at most `max_leaf` items (1..BVH_LEAF_MAX_COUNT). */
struct bvh *bvh_build_boxes(const aabb *boxes, uint32_t n, int max_leaf, int nthreads);

/* Bytes of nodes plus leaf payload (what a traversal touches). */
size_t bvh_bytes(const struct bvh *b);

void bvh_destroy(struct bvh **b);

#endif
