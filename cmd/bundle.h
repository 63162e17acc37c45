/* cmd/bundle.h: the scenes of a submission and the files they need.
 *
 * Owns: reading each scene file (at most PROTO_MAX_BLOB bytes) and listing its
 * plyFile names (scene_file_list_plys: each distinct name once per scene),
 * resolving each as the coordinator does (coordinator/assets.c: an absolute
 * name as it is, any other relative to the scene file's folder), reading it,
 * and keeping every file as a blob by content (BLAKE2b-256, msg_hash): once,
 * however many scenes name it, and read once per path. The SUBMIT's scene
 * and file records point into the bundle. A scene that cannot be read, whose
 * PLY list does not parse, or that names a file that cannot be read is
 * refused with its file and line, before anything is sent.
 *
 * Not here: parsing the scenes (the service does, and answers ERROR for one
 * that does not render), sending (submit.c, transfer.c). */
#ifndef TESSERA_CMD_BUNDLE_H
#define TESSERA_CMD_BUNDLE_H

#include <stddef.h>
#include <stdint.h>

#include "base/diag.h"
#include "proto/msg.h"

struct bundle_blob {
    uint8_t hash[PROTO_HASH_SIZE];
    uint8_t *data;
    uint32_t size;
    uint32_t sent; /* times it was sent (the caller's count) */
};

struct bundle;

struct bundle *bundle_new(void);
void bundle_destroy(struct bundle **b);

/* Adds the scene file at `path` (its name in the SUBMIT: the file name
 * without folders). 0, or a DIAG code with *d ("x.xml:18: cannot open
 * /data/dragon.ply: No such file or directory (plyFile)"); after a failure
 * the bundle is fit only for bundle_destroy. */
int bundle_add_scene(struct bundle *b, const char *path, struct diag *d);

uint32_t bundle_scene_count(const struct bundle *b);
/* The distinct blobs: scene files and PLY files. */
size_t bundle_blob_count(const struct bundle *b);
struct bundle_blob *bundle_blob_at(struct bundle *b, size_t i);
/* The blob with this hash, or NULL when no scene of the bundle names it. */
struct bundle_blob *bundle_find(struct bundle *b, const uint8_t hash[PROTO_HASH_SIZE]);

/* Fills m->u.submit's scene and file records (nscenes, nfiles, scenes,
 * files: into the bundle, valid while it lives and is not added to). */
void bundle_submit(const struct bundle *b, struct msg *m);

#endif
