/* core/scene_file.h: the CENG795 scene format, in its XML and its JSON form (with
 * scene_json.c, the only files that include libxml2).
 *
 * Owns: turning the text of a scene file into a struct scene, following
 * the format as docs/FORMAT.md states it, rule by rule: elements in any order, values
 * trimmed, duplicate <Transformations> blocks merged, 1-based vertex ids,
 * 5-value NearPlane, missing PhongExponent, untyped materials whose
 * MirrorReflectance is ignored, look-at cameras with FovY, several cameras,
 * Plane, MeshInstance chains with resetTransform and inherited materials;
 * plus one extension of the project's, <CameraPath> (docs/CAMERA-PATH.md),
 * which expands into one camera per frame of a keyframed camera animation.
 * The form is told by content (docs/FORMAT.md §1): XML is parsed by libxml2, JSON
 * is made into the same element tree by scene_json.c, and one walk of that tree
 * reads both. Every error names the file and line, and in JSON the column:
 * "x.xml:42: Material 7 referenced by Mesh 3 is not defined", "x.json:42:17: ...".
 * Documents with a DOCTYPE are refused: the format never uses one, and entity
 * declarations are how XML bombs and external entity reads get in.
 *
 * The parser reads from a memory buffer. PLY files are obtained through a
 * callback, so a local render reads them from disk beside the scene file while a
 * worker gets them from its content-addressed cache (scene_file_load is
 * the thin adapter for the local case).
 *
 * Not here: committing (scene.c), rendering. */
#ifndef TESSERA_CORE_SCENE_FILE_H
#define TESSERA_CORE_SCENE_FILE_H

#include <stddef.h>

#include "base/diag.h"
#include "core/mesh.h"
#include "core/scene.h"

/* Largest MaxRecursionDepth accepted (recursion is on the C stack). */
#define SCENE_FILE_MAX_DEPTH 64
/* Largest coordinate of any object (in world space after its transforms, and
 * in its own object space), camera or light. The division-free triangle test
 * multiplies three lengths (|v0 - o| |e1| |e2|), which overflows float near
 * 1e13; 1e12 keeps every product finite and is far beyond anything float
 * precision renders meaningfully. */
#define SCENE_FILE_MAX_COORD 1e12
/* Most frames one CameraPath (docs/CAMERA-PATH.md) may expand into. */
#define SCENE_FILE_MAX_PATH_FRAMES 100000
/* Largest vertex or face count in one element. */
#define SCENE_FILE_MAX_ITEMS (1u << 28)

/* Returns a new reference to the mesh of the PLY file that the plyFile
 * attribute `rel_path` names, or NULL with *d set. A missing file must give
 * DIAG_ENOENT with a message naming the path tried. */
typedef struct mesh *(*scene_file_ply_fn)(void *ctx, const char *rel_path, struct diag *d);

/* Parses `len` bytes of XML. `name` is the file name used in diagnostics. On
 * failure returns NULL with *d set. */
struct scene *scene_file_parse(const char *xml, size_t len, const char *name, scene_file_ply_fn ply,
                               void *ply_ctx, struct diag *d);

/* Reads `path` and parses it, resolving plyFile paths against the directory
 * of `path`. */
struct scene *scene_file_load(const char *path, struct diag *d);

/* Calls fn for every plyFile attribute in the XML (in document order), without
 * building a scene: what a coordinator needs to ship a scene's files. Returns
 * 0 or a DIAG code (malformed XML). */
int scene_file_list_plys(const char *xml, size_t len, const char *name,
                         void (*fn)(void *ctx, const char *rel_path, int line), void *ctx,
                         struct diag *d);

/* Rewrites a scene file of either form in the other (to_json: JSON in the course's
 * layout, scene_json.h; otherwise XML, without the course JSON's "_type"
 * defaults). The element tree is kept: a round trip gives the same elements,
 * attributes and values, but siblings of one name come together (JSON has one key
 * per name), XML comments are dropped and white space in values is normalised.
 * Returns 0 with a malloc'ed *out, or a DIAG code. */
int scene_file_convert(const char *text, size_t len, const char *name, int to_json, char **out,
                       size_t *out_len, struct diag *d);

#endif
