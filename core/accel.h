/* core/accel.h: the ray queries of a committed scene.
 *
 * Owns: the instance table (a mesh BVH or an ellipsoid placed by a transform),
 * the top-level BVH over instances (bounds from the 8 transformed corners of
 * each local box), infinite planes (kept out of the BVH, tested linearly), and
 * the two queries the tracer asks: closest hit and any hit (shadow rays).
 * Kernels exist in a baseline SSE2 build, an AVX2+FMA build and an AVX-512
 * build; the best one the CPU supports is chosen once at first use (CPUID), so
 * one binary runs on every x86-64 machine of a farm.
 *
 * Rays against instances are transformed to object space without normalising
 * the direction, so the hit distance t means the same in both spaces.
 *
 * Not here: building bottom-level BVHs (bvh.c, called by scene.c), shading. */
#ifndef TESSERA_CORE_ACCEL_H
#define TESSERA_CORE_ACCEL_H

#include <stddef.h>
#include <stdint.h>

#include "core/bvh.h"
#include "core/vec3.h"
#include "core/xform.h"

enum accel_kind {
    ACCEL_MESH,   /* triangles of a bottom-level BVH */
    ACCEL_SPHERE, /* the unit sphere at the object-space origin */
};

/* Owner ids carry this bit when the surface is smooth-shaded: the shading
 * normal is then interpolated from accel_mesh.normals. */
#define ACCEL_OWNER_SMOOTH 0x80000000u

/* Geometry a mesh instance needs for shading a hit. All arrays borrowed. */
struct accel_mesh {
    const vec3 *pos;           /* object-space positions */
    const uint32_t *tris;      /* 3 per triangle */
    const vec3 *normals;       /* per-vertex object-space normals, NULL if none */
    const uint32_t *tri_owner; /* per-triangle owner id, NULL: the instance's owner */
    const struct bvh *bvh;
};

struct accel_inst {
    uint32_t kind;     /* enum accel_kind */
    uint32_t owner;    /* caller's id for the surface (scene object index) */
    uint32_t identity; /* world_from_object is the identity: no ray transform */
    uint32_t pad;
    const struct accel_mesh *mesh; /* ACCEL_MESH only, borrowed */
    float object_from_world[3][4];
    float normal_to_world[3][3]; /* transpose of object_from_world's 3x3 */
    aabb world_bounds;
};

struct accel_plane {
    vec3 point, normal; /* world space, normal unit length */
    uint32_t owner;
};

/* The result of a closest-hit query. */
struct hit {
    float t;
    float u, v;    /* barycentrics of vertices 1 and 2 (triangles) */
    uint32_t prim; /* triangle index in its mesh */
    uint32_t inst; /* instance index, or ACCEL_PLANE_BIT | plane index */
    /* triangles: e1 x e2 in object space, unnormalised, from the BVH's own
     * copy of the edges (already in cache), so shading need not fetch the
     * index and vertex buffers for it; the same bits as computed from them */
    vec3 ng;
};
#define ACCEL_PLANE_BIT 0x80000000u

/* What shading needs to know about a hit point. */
struct accel_surface {
    vec3 p;  /* world position */
    vec3 ng; /* unit geometric normal, world space, on the side the winding gives */
    vec3 ns; /* unit shading normal: interpolated vertex normals, else ng */
    uint32_t owner;
};

struct accel;

/* Instance description for accel_new: world_from_object plus what it is. */
struct accel_inst_desc {
    uint32_t kind;
    uint32_t owner;
    const struct accel_mesh *mesh; /* ACCEL_MESH: borrowed, must outlive the accel */
    mat4 world_from_object;        /* must be invertible */
};

/* Builds the top level over `n` instances and `nplanes` planes (both copied).
 * Returns NULL and sets *bad to the first instance whose transform is singular. */
struct accel *accel_new(const struct accel_inst_desc *insts, uint32_t n,
                        const struct accel_plane *planes, uint32_t nplanes, int nthreads,
                        uint32_t *bad);
void accel_destroy(struct accel **a);

/* Query flags. */
#define ACCEL_CULL_BACK 1u /* skip triangles seen from their back (winding) side */

/* Closest hit with t in (r->tmin, r->tmax). Returns 1 and fills *h on a hit. */
int accel_intersect(const struct accel *a, const ray *r, int flags, struct hit *h);
/* 1 when anything is hit with t in (r->tmin, r->tmax). */
int accel_occluded(const struct accel *a, const ray *r);

/* Position and normals at a hit. */
void accel_surface_at(const struct accel *a, const ray *r, const struct hit *h,
                      struct accel_surface *s);

/* Name of the kernel set in use ("avx512", "avx2", "sse2"). */
const char *accel_isa(void);
/* Forces a kernel set by name (for tests and benchmarks); 0 on success. */
int accel_force_isa(const char *name);

/* Bytes of the top level (nodes, items, instances, planes). */
size_t accel_bytes(const struct accel *a);
uint32_t accel_instance_count(const struct accel *a);
aabb accel_bounds(const struct accel *a);

#endif
