/* coordinator/assets.c: see assets.h. */
#include "coordinator/assets.h"

#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "base/fileio.h"
#include "base/hashmap.h"
#include "base/xmalloc.h"
#include "core/mesh.h"
#include "core/ply.h"
#include "core/scene.h"
#include "core/scene_file.h"

/* Largest scene XML or PLY a coordinator ships (a blob's limit). */
#define ASSETS_MAX_FILE ((size_t)PROTO_MAX_BLOB)

struct s_blob {
    struct assets_blob b;
    uint8_t *owned;
    struct mesh *mesh; /* parsed once, for validation and reuse (PLY blobs) */
    uint32_t refs;     /* scenes that reference it (assets_release_scenes) */
};

/* The blobs a scene references, each once (its XML and its PLY files). */
struct s_refs {
    uint32_t *blob;
    uint32_t n;
};

struct assets {
    struct assets_scene *scenes;
    int nscenes;
    struct hashmap *scene_of; /* scene hash -> index of its latest scene */
    struct s_refs *refs;      /* per scene */
    struct s_blob **blobs;    /* each allocated once: pointers to them stay valid; NULL
                                 once released */
    size_t nblobs;
    struct hashmap *blob_of; /* content hash -> index in blobs */
    struct hashmap *path_of; /* a file read from disk, by full path -> index in blobs (a
                                 later scene naming the same file does not read it again) */
    uint64_t blob_bytes;
};

struct assets *assets_new(void)
{
    struct assets *a = xcalloc(1, sizeof(struct assets));
    a->scene_of = hashmap_new();
    a->blob_of = hashmap_new();
    a->path_of = hashmap_new();
    return a;
}

void assets_destroy(struct assets **ap)
{
    if (!ap || !*ap)
        return;
    struct assets *a = *ap;
    for (int i = 0; i < a->nscenes; i++) {
        free(a->scenes[i].file);
        free(a->scenes[i].manifest);
        free(a->scenes[i].cameras);
        free(a->refs[i].blob);
    }
    free(a->scenes);
    free(a->refs);
    for (size_t i = 0; i < a->nblobs; i++) {
        if (!a->blobs[i])
            continue;
        free(a->blobs[i]->owned);
        mesh_destroy(&a->blobs[i]->mesh);
        free(a->blobs[i]);
    }
    free(a->blobs);
    hashmap_destroy(&a->scene_of);
    hashmap_destroy(&a->blob_of);
    hashmap_destroy(&a->path_of);
    free(a);
    *ap = NULL;
}

static struct s_blob *s_find(const struct assets *a, const uint8_t hash[PROTO_HASH_SIZE])
{
    uint64_t i;
    return hashmap_get(a->blob_of, hash, PROTO_HASH_SIZE, &i) ? a->blobs[i] : NULL;
}

/* Adds bytes (taking ownership) unless the same content is stored; returns
 * the stored blob. */
static struct s_blob *s_add_blob(struct assets *a, uint8_t *data, size_t size)
{
    uint8_t hash[PROTO_HASH_SIZE];
    msg_hash(data, size, hash);
    struct s_blob *old = s_find(a, hash);
    if (old) {
        free(data);
        return old;
    }
    struct s_blob *b = xcalloc(1, sizeof *b);
    memcpy(b->b.hash, hash, PROTO_HASH_SIZE);
    b->b.data = data;
    b->b.size = (uint32_t)size;
    b->owned = data;
    a->blobs = xreallocarray(a->blobs, a->nblobs + 1, sizeof *a->blobs);
    a->blobs[a->nblobs] = b;
    hashmap_put(a->blob_of, hash, PROTO_HASH_SIZE, a->nblobs);
    a->nblobs++;
    a->blob_bytes += size;
    return b;
}

/* The new scene (index a->nscenes) holds its XML blob and its files' blobs. */
static void s_take_refs(struct assets *a, struct s_blob *xml, const struct msg_file *files,
                        uint32_t nfiles)
{
    a->refs = xreallocarray(a->refs, (size_t)a->nscenes + 1, sizeof *a->refs);
    struct s_refs *r = &a->refs[a->nscenes];
    r->blob = xmallocarray((size_t)nfiles + 1, sizeof *r->blob);
    r->n = 0;
    for (uint32_t i = 0; i <= nfiles; i++) {
        uint64_t bi;
        const uint8_t *h = i == 0 ? xml->b.hash : files[i - 1].hash;
        if (!hashmap_get(a->blob_of, h, PROTO_HASH_SIZE, &bi))
            continue;
        int seen = 0;
        for (uint32_t k = 0; k < r->n && !seen; k++)
            seen = r->blob[k] == (uint32_t)bi;
        if (seen)
            continue;
        r->blob[r->n++] = (uint32_t)bi;
        a->blobs[bi]->refs++;
    }
}

/* A blob no scene references any more goes: its bytes, its mesh, its names. */
static void s_unref(struct assets *a, uint32_t bi)
{
    struct s_blob *b = a->blobs[bi];
    if (!b || --b->refs > 0)
        return;
    hashmap_remove(a->blob_of, b->b.hash, PROTO_HASH_SIZE, NULL);
    size_t it = 0;
    const void *key;
    size_t klen;
    uint64_t v;
    while (hashmap_next(a->path_of, &it, &key, &klen, &v))
        if (v == bi) {
            char path[8192];
            if (klen < sizeof path) {
                memcpy(path, key, klen);
                hashmap_remove(a->path_of, path, klen, NULL);
                it = 0; /* the table changed: from the start */
            }
        }
    a->blob_bytes -= b->b.size;
    free(b->owned);
    mesh_destroy(&b->mesh);
    free(b);
    a->blobs[bi] = NULL;
}

void assets_release_scenes(struct assets *a, int first, int n)
{
    for (int i = first; i < first + n && i < a->nscenes; i++) {
        struct assets_scene *sc = &a->scenes[i];
        if (!sc->manifest)
            continue;
        uint64_t at;
        if (hashmap_get(a->scene_of, sc->hash, PROTO_HASH_SIZE, &at) && at == (uint64_t)i) {
            /* the hash names another live scene of the same content, if there is one */
            hashmap_remove(a->scene_of, sc->hash, PROTO_HASH_SIZE, NULL);
            for (int k = a->nscenes - 1; k >= 0; k--)
                if (k != i && a->scenes[k].manifest &&
                    !memcmp(a->scenes[k].hash, sc->hash, PROTO_HASH_SIZE) &&
                    !(k >= first && k < first + n)) {
                    hashmap_put(a->scene_of, sc->hash, PROTO_HASH_SIZE, (uint64_t)k);
                    break;
                }
        }
        for (uint32_t k = 0; k < a->refs[i].n; k++)
            s_unref(a, a->refs[i].blob[k]);
        free(a->refs[i].blob);
        a->refs[i].blob = NULL;
        a->refs[i].n = 0;
        free(sc->manifest);
        free(sc->cameras);
        sc->manifest = NULL;
        sc->manifest_len = 0;
        sc->cameras = NULL;
        sc->ncameras = 0;
    }
}

/* The files one scene references while it is being loaded. */
struct s_load {
    struct assets *a;
    char dir[4096];
    struct msg_file *files;
    uint32_t nfiles;
    char **names; /* owned copies of the plyFile strings */
    uint64_t triangles;
    assets_read_fn read; /* NULL: plyFile names are paths from the scene's folder */
    void *read_ctx;
};

static struct mesh *s_resolve_ply(void *ctx, const char *rel, struct diag *d)
{
    struct s_load *L = ctx;
    struct assets *a = L->a;
    char path[8192];
    struct s_blob *b = NULL;
    if (L->read) {
        size_t len;
        uint8_t *bytes = L->read(L->read_ctx, rel, &len, d);
        if (!bytes)
            return NULL;
        b = s_add_blob(a, bytes, len);
        snprintf(path, sizeof path, "%s", rel);
        goto parse;
    }
    if (rel[0] == '/')
        snprintf(path, sizeof path, "%s", rel);
    else
        snprintf(path, sizeof path, "%s/%s", L->dir, rel);
    size_t plen = strlen(path);
    uint64_t at;
    if (hashmap_get(a->path_of, path, plen, &at))
        b = a->blobs[at];
    if (!b) {
        char *buf;
        size_t len;
        if (fileio_read_all(path, ASSETS_MAX_FILE, &buf, &len, d) != 0)
            return NULL;
        b = s_add_blob(a, (uint8_t *)buf, len);
        uint64_t bi;
        hashmap_get(a->blob_of, b->b.hash, PROTO_HASH_SIZE, &bi);
        hashmap_put(a->path_of, path, plen, bi);
    }
parse:
    if (!b->mesh) {
        struct ply_mesh pm;
        if (ply_parse(b->b.data, b->b.size, path, &pm, d) != 0)
            return NULL;
        b->mesh = mesh_from_ply(&pm);
    }
    /* one manifest entry per distinct plyFile name */
    int known = 0;
    for (uint32_t i = 0; i < L->nfiles && !known; i++)
        known = !strcmp(L->names[i], rel);
    if (!known) {
        if (L->nfiles >= PROTO_MAX_FILES) {
            diag_set(d, DIAG_ELIMIT, NULL, 0, "the scene references more than %d PLY files",
                     PROTO_MAX_FILES);
            return NULL;
        }
        size_t rl = strlen(rel);
        if (rl > PROTO_MAX_STRING) {
            diag_set(d, DIAG_ELIMIT, NULL, 0, "plyFile name longer than %d bytes",
                     PROTO_MAX_STRING);
            return NULL;
        }
        L->files = xreallocarray(L->files, L->nfiles + 1, sizeof *L->files);
        L->names = xreallocarray(L->names, L->nfiles + 1, sizeof *L->names);
        L->names[L->nfiles] = xstrdup(rel);
        L->files[L->nfiles].path.p = L->names[L->nfiles];
        L->files[L->nfiles].path.len = (uint16_t)rl;
        memcpy(L->files[L->nfiles].hash, b->b.hash, PROTO_HASH_SIZE);
        L->nfiles++;
    }
    L->triangles += b->mesh->ntris;
    return mesh_retain(b->mesh);
}

static double s_now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

static int s_add_scene(struct assets *a, const char *path, char *xml, size_t len,
                       assets_read_fn read, void *read_ctx, struct diag *d);

int assets_add_scene(struct assets *a, const char *path, struct diag *d)
{
    char *xml;
    size_t len;
    if (fileio_read_all(path, ASSETS_MAX_FILE, &xml, &len, d) != 0)
        return d->code;
    return s_add_scene(a, path, xml, len, NULL, NULL, d);
}

int assets_add_scene_bytes(struct assets *a, const char *name, char *xml, size_t len,
                           assets_read_fn read, void *read_ctx, struct diag *d)
{
    return s_add_scene(a, name, xml, len, read, read_ctx, d);
}

/* Takes xml (malloc'd, len bytes) whatever happens. */
static int s_add_scene(struct assets *a, const char *path, char *xml, size_t len,
                       assets_read_fn read, void *read_ctx, struct diag *d)
{
    double t0 = s_now_ms();
    struct s_load L;
    memset(&L, 0, sizeof L);
    L.a = a;
    L.read = read;
    L.read_ctx = read_ctx;
    fileio_dirname(path, L.dir, sizeof L.dir);
    struct scene *s = scene_file_parse(xml, len, path, s_resolve_ply, &L, d);
    int rc = 0;
    if (!s) {
        free(xml);
        rc = d->code;
        goto out;
    }
    struct s_blob *xb = s_add_blob(a, (uint8_t *)xml, len);
    a->scenes = xreallocarray(a->scenes, (size_t)a->nscenes + 1, sizeof *a->scenes);
    struct assets_scene *sc = &a->scenes[a->nscenes];
    memset(sc, 0, sizeof *sc);
    sc->file = xstrdup(path);
    sc->ncameras = s->ncameras;
    sc->cameras = xcalloc((size_t)s->ncameras, sizeof *sc->cameras);
    for (int i = 0; i < s->ncameras; i++) {
        sc->cameras[i].id = s->cameras[i].id;
        sc->cameras[i].width = (uint32_t)s->cameras[i].width;
        sc->cameras[i].height = (uint32_t)s->cameras[i].height;
        sc->cameras[i].line = s->cameras[i].line;
        sc->cameras[i].col = s->cameras[i].col;
        snprintf(sc->cameras[i].image_name, sizeof sc->cameras[i].image_name, "%s",
                 s->cameras[i].image_name);
    }
    for (int i = 0; i < s->nmeshes; i++)
        if (!s->meshes[i])
            continue;
    sc->triangles = L.triangles;
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_MANIFEST;
    memcpy(m.u.manifest.xml, xb->b.hash, PROTO_HASH_SIZE);
    const char *base = strrchr(path, '/') ? strrchr(path, '/') + 1 : path;
    size_t bl = strlen(base);
    m.u.manifest.name.p = base;
    m.u.manifest.name.len = (uint16_t)(bl > PROTO_MAX_STRING ? PROTO_MAX_STRING : bl);
    m.u.manifest.count = L.nfiles;
    m.u.manifest.files = L.files;
    msg_manifest_hash(&m, sc->hash);
    memcpy(m.u.manifest.scene, sc->hash, PROTO_HASH_SIZE);
    struct wire_w w;
    wire_w_init(&w);
    msg_encode(&m, &w);
    sc->manifest = w.buf;
    sc->manifest_len = w.len;
    sc->parse_ms = s_now_ms() - t0;
    s_take_refs(a, xb, L.files, L.nfiles);
    hashmap_put(a->scene_of, sc->hash, PROTO_HASH_SIZE, (uint64_t)a->nscenes);
    rc = a->nscenes++;
    scene_destroy(&s);
out:
    for (uint32_t i = 0; i < L.nfiles; i++)
        free(L.names[i]);
    free(L.names);
    free(L.files);
    return rc;
}

const struct assets_scene *assets_scene(const struct assets *a, int index)
{
    return &a->scenes[index];
}

int assets_scene_count(const struct assets *a) { return a->nscenes; }

int assets_find_scene(const struct assets *a, const uint8_t hash[PROTO_HASH_SIZE])
{
    uint64_t i;
    return hashmap_get(a->scene_of, hash, PROTO_HASH_SIZE, &i) ? (int)i : -1;
}

const struct assets_blob *assets_blob(const struct assets *a, const uint8_t hash[PROTO_HASH_SIZE])
{
    const struct s_blob *b = s_find(a, hash);
    return b ? &b->b : NULL;
}

uint64_t assets_blob_bytes(const struct assets *a) { return a->blob_bytes; }
