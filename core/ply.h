/* core/ply.h: the PLY mesh reader.
 *
 * Owns: turning the bytes of a PLY file (ascii, binary_little_endian,
 * binary_big_endian; every scalar type) into a triangle list: float positions
 * and 0-based uint32 triangle indices. Faces come from the `vertex_indices` or
 * `vertex_index` list of the `face` element; n-gons are fan-triangulated
 * (v0 v1 v2, v0 v2 v3, ...). Every index is checked against the vertex count,
 * every count against the bytes present before anything is allocated from it,
 * and every coordinate for being finite. Other elements and properties are
 * skipped.
 *
 * The reader works on a memory buffer; ply_load_file is a thin adapter that
 * reads the file into memory first (a worker gets PLYs as blobs, not paths).
 *
 * Not here: vertex normals (mesh.c), transforms, resolving paths against the
 * scene file (scene_file.c). */
#ifndef TESSERA_CORE_PLY_H
#define TESSERA_CORE_PLY_H

#include <stddef.h>
#include <stdint.h>

#include "base/diag.h"

/* Limits (named so tests and docs can cite them). A PLY beyond them is refused
 * with DIAG_ELIMIT rather than allowed to exhaust memory. */
#define PLY_MAX_VERTICES (1u << 28)  /* 268M vertices, 3 GiB of positions */
#define PLY_MAX_TRIANGLES (1u << 28) /* after fan triangulation */
#define PLY_MAX_FACE_VERTICES 1024   /* largest polygon accepted */
#define PLY_MAX_HEADER_BYTES (1 << 20)

struct ply_mesh {
    uint32_t nverts;
    uint32_t ntris;
    float *pos;     /* 3 * nverts floats: x y z */
    uint32_t *tris; /* 3 * ntris indices into pos, each < nverts */
};

/* Parses `len` bytes at `buf`. `name` is used only in diagnostics (the file
 * name the user knows). On success fills *out (caller frees with
 * ply_mesh_release) and returns 0. On failure returns a negative DIAG_E* code,
 * fills *d with a one-line message (with the line number for ascii files, the
 * element index for binary ones) and leaves *out empty. Never reads outside
 * [buf, buf+len). */
int ply_parse(const void *buf, size_t len, const char *name, struct ply_mesh *out, struct diag *d);

/* Reads the file at `path` and parses it. A missing file gives DIAG_ENOENT with
 * a message naming `path`. */
int ply_load_file(const char *path, struct ply_mesh *out, struct diag *d);

/* Frees the arrays of *m and zeroes it; safe on an already released mesh. */
void ply_mesh_release(struct ply_mesh *m);

#endif
