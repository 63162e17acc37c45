/* coordinator/assets.h: the scenes of a job and the files workers need.
 *
 * Owns: loading each scene file once on the coordinator (so a bad scene is
 * reported with its file and line before any worker sees it), the bytes of the
 * XML and of every PLY it references as content-addressed blobs (BLAKE2b-256),
 * each scene's MANIFEST (plyFile name -> blob hash) and the hash that names
 * the scene, and the cameras (size, output name) the job will render. A blob
 * referenced by several scenes (the meshes of an animation's frames) is
 * stored once.
 *
 * Not here: tiles (jobs.c), sending (coordinator.c). */
#ifndef TESSERA_COORDINATOR_ASSETS_H
#define TESSERA_COORDINATOR_ASSETS_H

#include <stddef.h>
#include <stdint.h>

#include "base/diag.h"
#include "core/camera.h"
#include "proto/msg.h"

struct assets_camera {
    int id;
    uint32_t width, height;
    char image_name[CAMERA_NAME_MAX];
    int line, col; /* of its ImageName (col: JSON only) */
};

struct assets_scene {
    char *file;                    /* as given on the command line */
    uint8_t hash[PROTO_HASH_SIZE]; /* the manifest's hash: the scene's identity */
    uint8_t *manifest;             /* the encoded MANIFEST message */
    size_t manifest_len;
    struct assets_camera *cameras;
    int ncameras;
    uint64_t triangles;
    double parse_ms;
};

struct assets_blob {
    uint8_t hash[PROTO_HASH_SIZE];
    const uint8_t *data;
    uint32_t size;
};

struct assets;

struct assets *assets_new(void);
void assets_destroy(struct assets **a);

/* Loads the scene file at `path` (XML and every PLY, which are parsed to
 * validate them and then dropped). Returns its index, or a negative DIAG code
 * with *d set (the scene is then not added). */
int assets_add_scene(struct assets *a, const char *path, struct diag *d);

/* The bytes of a scene's plyFile `rel` (malloc'd, *len), or NULL and *d. */
typedef uint8_t *(*assets_read_fn)(void *ctx, const char *rel, size_t *len, struct diag *d);
/* The same for a scene given as bytes (xml: malloc'd, taken whatever happens)
 * named `name`, whose PLY files `read` gives. */
int assets_add_scene_bytes(struct assets *a, const char *name, char *xml, size_t len,
                           assets_read_fn read, void *read_ctx, struct diag *d);
/* Scenes first .. first + n - 1 are no longer needed (a service's job left
 * work): their manifests and cameras go, and every blob no other scene
 * references (its bytes, its parsed mesh). Their indices stay, naming nothing
 * (assets_find_scene finds another scene of the same content, if any). */
void assets_release_scenes(struct assets *a, int first, int n);
const struct assets_scene *assets_scene(const struct assets *a, int index);
int assets_scene_count(const struct assets *a);
/* The scene whose identity is `hash`, or -1. */
int assets_find_scene(const struct assets *a, const uint8_t hash[PROTO_HASH_SIZE]);
/* The blob of that hash, or NULL. */
const struct assets_blob *assets_blob(const struct assets *a, const uint8_t hash[PROTO_HASH_SIZE]);
uint64_t assets_blob_bytes(const struct assets *a);

#endif
