/* core/mesh.h: triangle meshes in object space and their bottom-level BVHs.
 *
 * Owns: vertex positions, triangle indices, per-vertex normals for smooth
 * shading (the normalised sum of the area-weighted normals of the faces around
 * a vertex), and the mesh's BVH once built. A mesh is shared by every
 * instance that places it, and by every scene that holds a reference to it
 * (a worker keeps meshes across the frames of an animation, and its loaders
 * may commit two such scenes at once). What is made lazily (the normals, the
 * BVH, the content key) is made once, under the mesh's lock; what a committed
 * mesh's readers see never changes after it is set. References are counted:
 * mesh_retain adds one, mesh_destroy drops one and frees the mesh with the
 * last.
 *
 * Not here: transforms and materials (scene.h), PLY decoding (ply.c). */
#ifndef TESSERA_CORE_MESH_H
#define TESSERA_CORE_MESH_H

#include <pthread.h>
#include <stdint.h>

#include "core/accel.h"
#include "core/bvh.h"
#include "core/ply.h"
#include "core/vec3.h"

struct mesh {
    int refs;           /* atomic */
    pthread_mutex_t mu; /* the lazily made parts below */
    uint32_t nverts, ntris;
    vec3 *pos;
    uint32_t *tris;      /* 3 per triangle, each < nverts */
    vec3 *normals;       /* per vertex; NULL until mesh_compute_normals */
    uint32_t *tri_owner; /* optional per-triangle owner ids (merged meshes) */
    struct bvh *bvh;     /* NULL until mesh_commit */
    uint8_t key[32];     /* content hash, valid when has_key (see mesh_content_key) */
    int has_key;
    struct accel_mesh view; /* what accel reads; valid after mesh_commit */
};

/* A mesh with room for nverts vertices and ntris triangles (contents unset). */
struct mesh *mesh_new(uint32_t nverts, uint32_t ntris);
/* Takes the arrays of *pm (left empty). */
struct mesh *mesh_from_ply(struct ply_mesh *pm);
/* Adds a reference; returns m. */
struct mesh *mesh_retain(struct mesh *m);
/* Drops the caller's reference (freeing the mesh with the last) and NULLs *m. */
void mesh_destroy(struct mesh **m);

/* Fills m->normals (allocating them) from the face normals, once. Vertices that
 * touch only degenerate faces get a zero normal; shading then uses the face
 * normal. Thread-safe. */
void mesh_compute_normals(struct mesh *m);

/* Builds the BVH (if not built yet) and fills m->view; a field of the view is
 * written only while it differs (NULL normals become the normals once they
 * are made), so the readers of an earlier commit never see a write.
 * Thread-safe: a second caller waits for the first one's BVH. */
void mesh_commit(struct mesh *m, int nthreads);

/* The mesh's content hash (positions and triangles) with the caller's hash
 * function, computed once and remembered (meshes are immutable). Thread-safe. */
const uint8_t *mesh_content_key(struct mesh *m,
                                void (*hash)(void *ctx, const void *p, size_t n, uint8_t out[32]),
                                void *ctx);

/* Bytes of positions, indices, normals and owners (not the BVH). */
size_t mesh_bytes(const struct mesh *m);

#endif
