/* cmd/bundle.c: see bundle.h. */
#include "cmd/bundle.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/fileio.h"
#include "base/hashmap.h"
#include "base/xmalloc.h"
#include "core/scene_file.h"

/* Room in a SUBMIT for what is not a scene or a file record: the header,
 * token, name, owner and the fixed fields (bytes). */
#define BUNDLE_FIXED_BYTES (64 + 2 * (size_t)PROTO_MAX_STRING)

struct bundle {
    struct msg_scene *scenes;
    uint32_t nscenes;
    struct msg_file *files; /* flat: each scene's are files[first_file ..] */
    uint32_t nfiles;
    char **strings; /* the scene and file names the records point to */
    size_t nstrings;
    struct bundle_blob **blobs; /* each allocated once: pointers stay valid */
    size_t nblobs;
    struct hashmap *by_hash; /* content hash -> index in blobs */
    struct hashmap *by_path; /* a file read, by the path it was read from -> index */
    size_t wire;             /* bytes of the SUBMIT's scene and file records */
};

struct bundle *bundle_new(void)
{
    struct bundle *b = xcalloc(1, sizeof *b);
    b->by_hash = hashmap_new();
    b->by_path = hashmap_new();
    return b;
}

void bundle_destroy(struct bundle **bp)
{
    struct bundle *b = *bp;
    if (!b)
        return;
    for (size_t i = 0; i < b->nblobs; i++) {
        free(b->blobs[i]->data);
        free(b->blobs[i]);
    }
    for (size_t i = 0; i < b->nstrings; i++)
        free(b->strings[i]);
    free(b->blobs);
    free(b->strings);
    free(b->scenes);
    free(b->files);
    hashmap_destroy(&b->by_hash);
    hashmap_destroy(&b->by_path);
    free(b);
    *bp = NULL;
}

uint32_t bundle_scene_count(const struct bundle *b) { return b->nscenes; }

size_t bundle_blob_count(const struct bundle *b) { return b->nblobs; }

struct bundle_blob *bundle_blob_at(struct bundle *b, size_t i) { return b->blobs[i]; }

struct bundle_blob *bundle_find(struct bundle *b, const uint8_t hash[PROTO_HASH_SIZE])
{
    uint64_t i;
    return hashmap_get(b->by_hash, hash, PROTO_HASH_SIZE, &i) ? b->blobs[i] : NULL;
}

/* A name the records point to: an owned copy. */
static struct msg_str s_keep(struct bundle *b, const char *s)
{
    b->strings = xreallocarray(b->strings, b->nstrings + 1, sizeof *b->strings);
    char *copy = b->strings[b->nstrings++] = xstrdup(s);
    return (struct msg_str){copy, (uint16_t)strlen(copy)};
}

/* The blob of the file at `path`, read once (the same content under another
 * path is stored once too). NULL and *d when it cannot be read. */
static struct bundle_blob *s_read(struct bundle *b, const char *path, struct diag *d)
{
    uint64_t at;
    size_t plen = strlen(path);
    if (plen <= HASHMAP_KEY_MAX && hashmap_get(b->by_path, path, plen, &at))
        return b->blobs[at];
    char *buf;
    size_t len;
    if (fileio_read_all(path, PROTO_MAX_BLOB, &buf, &len, d) != 0)
        return NULL;
    uint8_t hash[PROTO_HASH_SIZE];
    msg_hash(buf, len, hash);
    if (hashmap_get(b->by_hash, hash, PROTO_HASH_SIZE, &at)) {
        free(buf);
    } else {
        struct bundle_blob *bb = xcalloc(1, sizeof *bb);
        memcpy(bb->hash, hash, PROTO_HASH_SIZE);
        bb->data = (uint8_t *)buf;
        bb->size = (uint32_t)len;
        b->blobs = xreallocarray(b->blobs, b->nblobs + 1, sizeof *b->blobs);
        at = b->nblobs;
        b->blobs[b->nblobs++] = bb;
        hashmap_put(b->by_hash, hash, PROTO_HASH_SIZE, at);
    }
    if (plen <= HASHMAP_KEY_MAX)
        hashmap_put(b->by_path, path, plen, at);
    return b->blobs[at];
}

/* The plyFile names of one scene, each once, with the line of its first use. */
struct s_plys {
    char **names;
    int *lines;
    uint32_t n;
};

static void s_on_ply(void *ctx, const char *rel, int line)
{
    struct s_plys *L = ctx;
    for (uint32_t i = 0; i < L->n; i++)
        if (!strcmp(L->names[i], rel))
            return;
    L->names = xreallocarray(L->names, L->n + 1, sizeof *L->names);
    L->lines = xreallocarray(L->lines, L->n + 1, sizeof *L->lines);
    L->names[L->n] = xstrdup(rel);
    L->lines[L->n++] = line;
}

static void s_plys_free(struct s_plys *L)
{
    for (uint32_t i = 0; i < L->n; i++)
        free(L->names[i]);
    free(L->names);
    free(L->lines);
}

/* Reads the PLY file `rel` names, beside the scene at `path`, into the flat
 * file list. 0 or a DIAG code with the scene's file and the line. */
static int s_add_ply(struct bundle *b, const char *path, const char *rel, int line, struct diag *d)
{
    size_t rl = strlen(rel);
    if (!rl)
        return diag_set(d, DIAG_EINPUT, path, line, "empty plyFile name");
    if (rl > PROTO_MAX_STRING)
        return diag_set(d, DIAG_ELIMIT, path, line, "plyFile name longer than %d bytes",
                        PROTO_MAX_STRING);
    char dir[4096], full[8192];
    fileio_dirname(path, dir, sizeof dir);
    if (rel[0] == '/')
        snprintf(full, sizeof full, "%s", rel);
    else
        snprintf(full, sizeof full, "%s/%s", dir, rel);
    struct diag fd;
    diag_clear(&fd);
    const struct bundle_blob *bb = s_read(b, full, &fd);
    if (!bb)
        return diag_set(d, fd.code, path, line, "%s (plyFile)", fd.msg);
    b->files = xreallocarray(b->files, (size_t)b->nfiles + 1, sizeof *b->files);
    struct msg_file *f = &b->files[b->nfiles++];
    f->path = s_keep(b, rel);
    memcpy(f->hash, bb->hash, PROTO_HASH_SIZE);
    b->wire += 2 + rl + PROTO_HASH_SIZE;
    return 0;
}

/* The scene's name in the SUBMIT: its file name without folders. */
static int s_scene_name(const char *path, const char **name, struct diag *d)
{
    const char *slash = strrchr(path, '/');
    *name = slash ? slash + 1 : path;
    size_t len = strlen(*name);
    if (!len || len > PROTO_MAX_STRING)
        return diag_set(d, DIAG_EINPUT, path, 0, "a scene file needs a name of 1..%d bytes",
                        PROTO_MAX_STRING);
    return 0;
}

/* The scene's plyFile names, each read into the file list. */
static int s_add_plys(struct bundle *b, const char *path, const struct bundle_blob *xml,
                      struct diag *d)
{
    struct s_plys L;
    memset(&L, 0, sizeof L);
    int rc = scene_file_list_plys((const char *)xml->data, xml->size, path, s_on_ply, &L, d);
    if (!rc && L.n > PROTO_MAX_FILES)
        rc = diag_set(d, DIAG_ELIMIT, path, 0, "the scene names more than %d PLY files",
                      PROTO_MAX_FILES);
    for (uint32_t i = 0; i < L.n && !rc; i++)
        rc = s_add_ply(b, path, L.names[i], L.lines[i], d);
    s_plys_free(&L);
    return rc;
}

int bundle_add_scene(struct bundle *b, const char *path, struct diag *d)
{
    const char *name;
    if (b->nscenes >= PROTO_MAX_SCENES)
        return diag_set(d, DIAG_ELIMIT, path, 0, "more than %d scenes in one submission",
                        PROTO_MAX_SCENES);
    if (s_scene_name(path, &name, d) != 0)
        return d->code;
    const struct bundle_blob *xml = s_read(b, path, d);
    if (!xml)
        return d->code;
    uint32_t first = b->nfiles;
    int rc = s_add_plys(b, path, xml, d);
    if (rc)
        return rc;
    b->wire += PROTO_HASH_SIZE + 2 + strlen(name) + 4;
    if (b->wire > PROTO_MAX_MESSAGE - BUNDLE_FIXED_BYTES)
        return diag_set(d, DIAG_ELIMIT, path, 0,
                        "the submission names more scenes and files than one message holds");
    b->scenes = xreallocarray(b->scenes, (size_t)b->nscenes + 1, sizeof *b->scenes);
    struct msg_scene *s = &b->scenes[b->nscenes++];
    memcpy(s->xml, xml->hash, PROTO_HASH_SIZE);
    s->name = s_keep(b, name);
    s->first_file = first;
    s->nfiles = b->nfiles - first;
    return 0;
}

void bundle_submit(const struct bundle *b, struct msg *m)
{
    m->u.submit.nscenes = b->nscenes;
    m->u.submit.nfiles = b->nfiles;
    m->u.submit.scenes = b->scenes;
    m->u.submit.files = b->files;
}
