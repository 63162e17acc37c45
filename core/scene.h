/* core/scene.h: a scene as plain data, then committed for tracing.
 *
 * Owns: the cameras, lights, materials, meshes and placed objects of one scene
 * file, filled in through scene_add_* by a loader (scene_file.c) or a test,
 * and scene_commit, which turns them into ray-query structures:
 *   - loose triangles, meshes placed once, and meshes placed several times
 *     while the total stays within SCENE_BAKE_MAX_TRIANGLES, are baked into
 *     one world-space mesh with one BVH (the fastest layout for static
 *     geometry);
 *   - other meshes (many copies: MeshInstance) keep one object-space BVH,
 *     placed by each instance's transform;
 *   - spheres become unit spheres under their full transform (ellipsoids);
 *   - planes stay out of the BVH.
 * After commit the scene is immutable and shared by all render threads.
 *
 * Not here: the XML format (scene_file.c), shading (integrator.c). */
#ifndef TESSERA_CORE_SCENE_H
#define TESSERA_CORE_SCENE_H

#include <stdint.h>

#include "base/diag.h"
#include "core/accel.h"
#include "core/camera.h"
#include "core/material.h"
#include "core/mesh.h"
#include "core/xform.h"

/* Most triangles baked into the world-space mesh, counting every placement.
 * Memory is ~60 bytes per baked triangle for the BVH plus the mesh itself, so
 * 2M bounds it near 200 MB; instanced copies cost almost nothing each. */
#define SCENE_BAKE_MAX_TRIANGLES (2u << 20)
/* MaxRecursionDepth of a scene that does not give one: the course's official
 * images show mirror bounces in such scenes, and 6 is the depth every staged
 * scene with reflective materials sets. */
#define SCENE_DEFAULT_MAX_DEPTH 6

enum scene_shape { SCENE_MESH, SCENE_TRIANGLE, SCENE_SPHERE, SCENE_PLANE };

struct scene_light {
    int id;
    vec3 pos;       /* world space, transforms applied */
    vec3 intensity; /* I; irradiance at distance d is I / d^2 */
};

struct scene_object {
    int shape;    /* enum scene_shape */
    int id;       /* id in the scene file, for messages */
    int material; /* index into scene.materials */
    int smooth;   /* SCENE_MESH: interpolate vertex normals */
    int mesh;     /* SCENE_MESH: index into scene.meshes */
    mat4 world_from_object;
    vec3 p[3];    /* triangle corners / sphere centre / plane point (object space) */
    vec3 normal;  /* plane normal (object space) */
    float radius; /* sphere */
};

struct scene_stats {
    uint64_t triangles;        /* placed, counting every instance */
    uint64_t unique_triangles; /* stored */
    uint32_t instances;        /* top-level entries */
    uint64_t accel_bytes;      /* BVH nodes and triangle packs */
    uint64_t mesh_bytes;       /* positions, indices, normals */
};

/* A cache of baked world-space meshes (with their BVHs) by content, so that
 * consecutive frames of an animation whose geometry does not move (camera and
 * light animations) build their baked BVH once. Provided by the caller (a
 * worker), borrowed by scene_commit. The key is a 32-byte hash, computed with
 * the caller's function over everything the baked mesh is made of (each
 * mesh's content, transforms, owners, shading), so equal keys mean equal
 * geometry and the images stay byte-identical with or without the cache. */
struct scene_bake_cache {
    void *ctx;
    void (*hash)(void *ctx, const void *p, size_t n, uint8_t out[32]);
    /* a new reference to the cached mesh of that key, or NULL */
    struct mesh *(*get)(void *ctx, const uint8_t key[32]);
    /* stores m under key (the cache takes its own reference) */
    void (*put)(void *ctx, const uint8_t key[32], struct mesh *m);
};

struct scene {
    vec3 background;  /* primary rays that miss */
    vec3 ambient;     /* AmbientLight */
    float shadow_eps; /* ShadowRayEpsilon */
    float isect_eps;  /* IntersectionTestEpsilon */
    int max_depth;    /* MaxRecursionDepth */
    /* Most triangles scene_commit bakes into the world-space mesh (every
     * placement counted; meshes placed once are always baked). Default
     * SCENE_BAKE_MAX_TRIANGLES; 0 keeps every multiply-placed mesh instanced. */
    uint64_t bake_budget;
    /* optional: where scene_commit looks for (and leaves) the baked mesh */
    const struct scene_bake_cache *bake_cache;

    struct camera *cameras;
    int ncameras;
    struct scene_light *lights;
    int nlights;
    struct material *materials;
    int nmaterials;
    struct mesh **meshes;
    int nmeshes;
    struct scene_object *objects;
    int nobjects;

    /* filled by scene_commit */
    struct accel *accel;
    struct mesh *baked;
    struct scene_stats stats;
    int committed;
};

/* An empty scene with the format's defaults (ShadowRayEpsilon 1e-3,
 * IntersectionTestEpsilon 1e-6, MaxRecursionDepth 0, black background). */
struct scene *scene_new(void);
void scene_destroy(struct scene **s);

/* Each returns the index of the new element. */
int scene_add_camera(struct scene *s, const struct camera *c);
int scene_add_light(struct scene *s, const struct scene_light *l);
int scene_add_material(struct scene *s, const struct material *m);
/* Takes the caller's reference to m. */
int scene_add_mesh(struct scene *s, struct mesh *m);
int scene_add_object(struct scene *s, const struct scene_object *o);

/* Builds every BVH and the top level on `nthreads` threads. Returns 0, or a
 * DIAG code with *d set (a singular transform is the only input that can fail
 * here; loaders check it first with a file location). */
int scene_commit(struct scene *s, int nthreads, struct diag *d);

#endif
