/* worker/cache.c: see cache.h. */
#include "worker/cache.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "base/fileio.h"
#include "base/hashmap.h"
#include "base/xmalloc.h"
#include "core/mesh.h"
#include "core/ply.h"
#include "core/scene_file.h"

struct s_blob {
    uint8_t hash[PROTO_HASH_SIZE];
    const uint8_t *data; /* NULL once parsed into `mesh`, or when only on disk */
    size_t size;
    void (*release)(void *owner); /* how `data` goes (cache_put_blob) */
    void *owner;
    int unverified;    /* `data` not yet checked against the hash (s_verify, on a loader) */
    int checking;      /* a loader is hashing it; another waits (cache.cv) */
    int on_disk;       /* its file is there (its content is checked when read: s_bytes) */
    int dirty;         /* held in memory, not yet written to disk (s_persist, on a loader) */
    int readers;       /* holds of `data` (s_bytes): it is freed only when none is left */
    int drop_data;     /* parsed: free `data` when the last reader lets go */
    int parsing;       /* a loader is parsing it into `mesh`; another waits (cache.cv) */
    struct mesh *mesh; /* parsed PLY, shared by the scenes that use it */
};

struct s_scene {
    uint8_t hash[PROTO_HASH_SIZE];
    struct scene *scene;
    int refs;
    uint64_t last_use;
};

struct s_baked {
    uint8_t key[32];
    struct mesh *mesh;
    uint64_t last_use;
};

struct cache {
    pthread_mutex_t mu;
    pthread_cond_t cv; /* a blob's parse or check ended (s_blob.parsing, .checking) */
    struct s_baked baked[CACHE_MAX_BAKED];
    int nbaked;
    struct scene_bake_cache bake_iface;
    char *dir;
    struct s_blob **blobs; /* each allocated once: a pointer to one stays valid */
    size_t n;
    struct hashmap *blob_of; /* hash -> index in blobs */
    struct s_scene *scenes;
    int nscenes;
    uint64_t clock;
    uint64_t bytes;
};

static void s_hash(void *ctx, const void *p, size_t n, uint8_t out[32])
{
    (void)ctx;
    msg_hash(p, n, out);
}

static struct mesh *s_baked_get(void *ctx, const uint8_t key[32])
{
    struct cache *c = ctx;
    struct mesh *m = NULL;
    pthread_mutex_lock(&c->mu);
    for (int i = 0; i < c->nbaked; i++)
        if (!memcmp(c->baked[i].key, key, 32)) {
            m = mesh_retain(c->baked[i].mesh);
            c->baked[i].last_use = ++c->clock;
        }
    pthread_mutex_unlock(&c->mu);
    return m;
}

static void s_baked_put(void *ctx, const uint8_t key[32], struct mesh *m)
{
    struct cache *c = ctx;
    pthread_mutex_lock(&c->mu);
    int slot = c->nbaked;
    if (c->nbaked == CACHE_MAX_BAKED) {
        slot = 0;
        for (int i = 1; i < c->nbaked; i++)
            if (c->baked[i].last_use < c->baked[slot].last_use)
                slot = i;
        mesh_destroy(&c->baked[slot].mesh);
    } else {
        c->nbaked++;
    }
    memcpy(c->baked[slot].key, key, 32);
    c->baked[slot].mesh = mesh_retain(m);
    c->baked[slot].last_use = ++c->clock;
    pthread_mutex_unlock(&c->mu);
}

struct cache *cache_new(const char *dir, struct diag *d)
{
    if (dir && fileio_mkdirs(dir, d) != 0)
        return NULL;
    struct cache *c = xcalloc(1, sizeof *c);
    pthread_mutex_init(&c->mu, NULL);
    pthread_cond_init(&c->cv, NULL);
    c->dir = dir ? xstrdup(dir) : NULL;
    c->blob_of = hashmap_new();
    c->bake_iface.ctx = c;
    c->bake_iface.hash = s_hash;
    c->bake_iface.get = s_baked_get;
    c->bake_iface.put = s_baked_put;
    return c;
}

/* Under c->mu (or at the end): a blob's bytes go (their owner's release). */
static void s_free_data(struct cache *c, struct s_blob *b)
{
    if (b->data) {
        c->bytes -= b->size;
        b->release(b->owner);
    }
    b->data = NULL;
    b->owner = NULL;
}

/* 1 if the bytes are those of `hash`. */
static int s_hash_is(const uint8_t *p, size_t n, const uint8_t *hash)
{
    uint8_t h[PROTO_HASH_SIZE];
    msg_hash(p, n, h);
    return !memcmp(h, hash, PROTO_HASH_SIZE);
}

void cache_destroy(struct cache **cp)
{
    if (!cp || !*cp)
        return;
    struct cache *c = *cp;
    for (size_t i = 0; i < c->n; i++) {
        s_free_data(c, c->blobs[i]);
        mesh_destroy(&c->blobs[i]->mesh);
        free(c->blobs[i]);
    }
    free(c->blobs);
    hashmap_destroy(&c->blob_of);
    for (int i = 0; i < c->nscenes; i++)
        scene_destroy(&c->scenes[i].scene);
    free(c->scenes);
    for (int i = 0; i < c->nbaked; i++)
        mesh_destroy(&c->baked[i].mesh);
    free(c->dir);
    pthread_mutex_destroy(&c->mu);
    pthread_cond_destroy(&c->cv);
    free(c);
    *cp = NULL;
}

static struct s_blob *s_find(struct cache *c, const uint8_t *hash)
{
    uint64_t i;
    return hashmap_get(c->blob_of, hash, PROTO_HASH_SIZE, &i) ? c->blobs[i] : NULL;
}

static struct s_blob *s_insert(struct cache *c, const uint8_t *hash)
{
    struct s_blob *b = xcalloc(1, sizeof *b);
    memcpy(b->hash, hash, PROTO_HASH_SIZE);
    c->blobs = xreallocarray(c->blobs, c->n + 1, sizeof *c->blobs);
    c->blobs[c->n] = b;
    hashmap_put(c->blob_of, hash, PROTO_HASH_SIZE, c->n);
    c->n++;
    return b;
}

static void s_disk_path(const struct cache *c, const uint8_t *hash, char *out, size_t n)
{
    char hex[2 * PROTO_HASH_SIZE + 1];
    msg_hash_hex(hash, hex);
    snprintf(out, n, "%s/%s.blob", c->dir, hex);
}

int cache_has_blob(struct cache *c, const uint8_t hash[PROTO_HASH_SIZE])
{
    pthread_mutex_lock(&c->mu);
    struct s_blob *b = s_find(c, hash);
    int have = b && (b->data || b->mesh || b->on_disk);
    pthread_mutex_unlock(&c->mu);
    if (have || !c->dir)
        return have;
    /* a blob kept on disk by an earlier run: its content is checked by the
     * loader that reads it (s_bytes), not here on the worker's loop */
    char path[4096];
    s_disk_path(c, hash, path, sizeof path);
    struct stat st;
    if (stat(path, &st) != 0 || !S_ISREG(st.st_mode) || (uint64_t)st.st_size > PROTO_MAX_BLOB)
        return 0;
    pthread_mutex_lock(&c->mu);
    b = s_find(c, hash);
    if (!b)
        b = s_insert(c, hash);
    b->on_disk = 1;
    pthread_mutex_unlock(&c->mu);
    return 1;
}

void cache_put_blob(struct cache *c, const uint8_t hash[PROTO_HASH_SIZE], const uint8_t *data,
                    size_t size, void (*release)(void *owner), void *owner)
{
    pthread_mutex_lock(&c->mu);
    struct s_blob *b = s_find(c, hash);
    if (!b)
        b = s_insert(c, hash);
    int take = !b->data && !b->mesh;
    if (take) {
        b->data = data;
        b->size = size;
        b->release = release;
        b->owner = owner;
        b->unverified = 1;
        b->drop_data = 0;
        b->dirty = c->dir && !b->on_disk; /* written by the loader that builds with it */
        c->bytes += size;
    }
    pthread_mutex_unlock(&c->mu);
    if (!take)
        release(owner);
}

/* Under c->mu: a blob's data goes once its mesh replaced it and no one
 * reads it. */
static void s_drop_if_unread(struct cache *c, struct s_blob *b)
{
    if (b->readers == 0 && b->drop_data && b->data) {
        s_free_data(c, b);
        b->drop_data = 0;
    }
}

/* Under c->mu: a reader's hold of a blob's data ends. */
static void s_unhold(struct cache *c, struct s_blob *b)
{
    b->readers--;
    s_drop_if_unread(c, b);
}

/* Checks a blob's bytes that came over the network against its hash, on a
 * loader (hashing a large file would stall the worker's loop): once, while
 * another loader that needs them waits. Bytes that do not match go (the blob
 * is fetched again): 1 then, else 0. */
static int s_verify(struct cache *c, const uint8_t *hash)
{
    pthread_mutex_lock(&c->mu);
    struct s_blob *b = s_find(c, hash);
    while (b && b->checking) {
        pthread_cond_wait(&c->cv, &c->mu);
        b = s_find(c, hash);
    }
    if (!b || !b->data || !b->unverified) {
        pthread_mutex_unlock(&c->mu);
        return 0;
    }
    b->checking = 1;
    const uint8_t *data = b->data;
    size_t size = b->size;
    pthread_mutex_unlock(&c->mu);
    int ok = s_hash_is(data, size, hash);
    pthread_mutex_lock(&c->mu);
    b->checking = 0;
    if (ok) {
        b->unverified = 0;
    } else { /* no one reads unchecked bytes: they go now */
        s_free_data(c, b);
        b->unverified = 0;
        b->dirty = 0;
    }
    pthread_cond_broadcast(&c->cv);
    pthread_mutex_unlock(&c->mu);
    return !ok;
}

/* Writes a blob held only in memory to the cache directory (on a loader
 * thread: a large file's write and fsync would stall the worker's loop). Once
 * per blob; a failed write leaves it in memory only. */
static void s_persist(struct cache *c, const uint8_t *hash)
{
    pthread_mutex_lock(&c->mu);
    struct s_blob *b = s_find(c, hash);
    if (!b || !b->dirty || !b->data || b->unverified) {
        pthread_mutex_unlock(&c->mu);
        return;
    }
    b->dirty = 0; /* claimed */
    b->readers++;
    const uint8_t *data = b->data;
    size_t size = b->size;
    pthread_mutex_unlock(&c->mu);
    char path[4096];
    s_disk_path(c, hash, path, sizeof path);
    struct fileio_tmp t;
    struct diag wd;
    diag_clear(&wd);
    int ok = 0;
    if (fileio_tmp_open(&t, path, &wd) == 0) {
        if (fwrite(data, 1, size, t.f) == size && fileio_tmp_commit(&t, &wd) == 0)
            ok = 1;
        else
            fileio_tmp_abort(&t);
    }
    pthread_mutex_lock(&c->mu);
    b->on_disk |= ok;
    s_unhold(c, b);
    pthread_mutex_unlock(&c->mu);
}

/* The bytes of a blob for the loader: from memory (held until s_bytes_done),
 * else from its file (a new buffer, *owned, checked against its hash: a file
 * that does not hold those bytes is removed). NULL if neither has it: the
 * blob must be fetched again. */
static const uint8_t *s_bytes(struct cache *c, const uint8_t *hash, size_t *size, uint8_t **owned)
{
    *owned = NULL;
    (void)s_verify(c, hash); /* bytes that came over the network: checked first */
    pthread_mutex_lock(&c->mu);
    struct s_blob *b = s_find(c, hash);
    const uint8_t *p = b && !b->unverified ? b->data : NULL;
    *size = b ? b->size : 0;
    int disk = b && b->on_disk;
    if (p)
        b->readers++;
    pthread_mutex_unlock(&c->mu);
    if (p || !disk || !c->dir)
        return p;
    char path[4096];
    s_disk_path(c, hash, path, sizeof path);
    char *buf = NULL;
    size_t len = 0;
    struct diag d;
    diag_clear(&d);
    int ok = fileio_read_all(path, PROTO_MAX_BLOB, &buf, &len, &d) == 0;
    if (!ok ||
        !s_hash_is((const uint8_t *)buf, len, hash)) { /* gone, or damaged since it was written */
        free(buf);
        (void)unlink(path);
        pthread_mutex_lock(&c->mu);
        b = s_find(c, hash);
        if (b)
            b->on_disk = 0;
        pthread_mutex_unlock(&c->mu);
        return NULL;
    }
    *owned = (uint8_t *)buf;
    *size = len;
    return *owned;
}

/* Ends what s_bytes gave. */
static void s_bytes_done(struct cache *c, const uint8_t *hash, uint8_t *owned, const uint8_t *p)
{
    if (owned) {
        free(owned);
        return;
    }
    if (!p)
        return;
    pthread_mutex_lock(&c->mu);
    struct s_blob *b = s_find(c, hash);
    if (b)
        s_unhold(c, b);
    pthread_mutex_unlock(&c->mu);
}

struct s_resolve {
    struct cache *c;
    const struct msg *manifest;
    int gone; /* a blob was neither in memory nor on disk intact */
};

/* plyFile names resolve through the manifest to cached meshes: no path from
 * a scene is ever opened. */
static struct mesh *s_resolve(void *ctx, const char *name, struct diag *d)
{
    struct s_resolve *R = ctx;
    struct cache *c = R->c;
    const struct msg_file *f = NULL;
    size_t nl = strlen(name);
    for (uint32_t i = 0; i < R->manifest->u.manifest.count && !f; i++) {
        const struct msg_file *e = &R->manifest->u.manifest.files[i];
        if (e->path.len == nl && !memcmp(e->path.p, name, nl))
            f = e;
    }
    if (!f) {
        diag_set(d, DIAG_EINPUT, NULL, 0,
                 "plyFile '%s' is not among the files shipped with the scene", name);
        return NULL;
    }
    /* one loader parses a PLY; one that needs it meanwhile waits for its mesh */
    pthread_mutex_lock(&c->mu);
    struct s_blob *b = s_find(c, f->hash);
    while (b && b->parsing) {
        pthread_cond_wait(&c->cv, &c->mu);
        b = s_find(c, f->hash);
    }
    struct mesh *m = b && b->mesh ? mesh_retain(b->mesh) : NULL;
    if (b && !m)
        b->parsing = 1;
    pthread_mutex_unlock(&c->mu);
    if (m)
        return m;
    size_t size = 0;
    uint8_t *owned = NULL;
    const uint8_t *bytes = b ? s_bytes(c, f->hash, &size, &owned) : NULL;
    if (!bytes) {
        R->gone = 1;
        diag_set(d, DIAG_ENOENT, NULL, 0, "the blob of '%s' is missing from the cache", name);
    } else {
        struct ply_mesh pm;
        if (ply_parse(bytes, size, name, &pm, d) == 0)
            m = mesh_from_ply(&pm);
    }
    s_bytes_done(c, f->hash, owned, bytes);
    pthread_mutex_lock(&c->mu);
    b = s_find(c, f->hash);
    if (b) {
        b->parsing = 0;
        if (m && !b->mesh) {
            b->mesh = mesh_retain(m);
            /* the parsed mesh replaces the bytes in memory, once no one reads them */
            b->drop_data = 1;
            s_drop_if_unread(c, b);
        }
    }
    pthread_cond_broadcast(&c->cv);
    pthread_mutex_unlock(&c->mu);
    return m;
}

static struct s_scene *s_find_scene(struct cache *c, const uint8_t *hash)
{
    for (int i = 0; i < c->nscenes; i++)
        if (!memcmp(c->scenes[i].hash, hash, PROTO_HASH_SIZE))
            return &c->scenes[i];
    return NULL;
}

int cache_build_scene(struct cache *c, const struct msg *manifest, int nthreads, struct diag *d)
{
    const uint8_t *hash = manifest->u.manifest.scene;
    pthread_mutex_lock(&c->mu);
    struct s_scene *found = s_find_scene(c, hash);
    if (found) {
        found->refs++; /* the caller's hold */
        found->last_use = ++c->clock;
    }
    pthread_mutex_unlock(&c->mu);
    if (found)
        return 0;
    char name[PROTO_MAX_STRING + 1];
    snprintf(name, sizeof name, "%.*s", (int)manifest->u.manifest.name.len,
             manifest->u.manifest.name.p);
    /* blobs that came over the network are checked against their hashes, then
     * go to the cache directory, here on the loader (each once) */
    int bad = s_verify(c, manifest->u.manifest.xml);
    for (uint32_t i = 0; i < manifest->u.manifest.count; i++)
        bad |= s_verify(c, manifest->u.manifest.files[i].hash);
    if (bad) {
        diag_set(d, DIAG_EINPUT, name, 0, "a file came with bytes that do not match its hash");
        return CACHE_REFETCH;
    }
    if (c->dir) {
        s_persist(c, manifest->u.manifest.xml);
        for (uint32_t i = 0; i < manifest->u.manifest.count; i++)
            s_persist(c, manifest->u.manifest.files[i].hash);
    }
    size_t size;
    uint8_t *owned;
    const uint8_t *xml = s_bytes(c, manifest->u.manifest.xml, &size, &owned);
    if (!xml) {
        diag_set(d, DIAG_ENOENT, name, 0, "the scene's XML is missing from the cache");
        return CACHE_REFETCH;
    }
    struct s_resolve R = {c, manifest, 0};
    struct scene *s = scene_file_parse((const char *)xml, size, name, s_resolve, &R, d);
    s_bytes_done(c, manifest->u.manifest.xml, owned, xml);
    if (!s)
        return R.gone ? CACHE_REFETCH : d->code;
    s->bake_cache = &c->bake_iface;
    if (scene_commit(s, nthreads, d) != 0) {
        scene_destroy(&s);
        return d->code;
    }
    pthread_mutex_lock(&c->mu);
    if (c->nscenes >= CACHE_MAX_SCENES) {
        /* evict the least recently used scene that no job holds */
        int victim = -1;
        for (int i = 0; i < c->nscenes; i++)
            if (c->scenes[i].refs == 0 &&
                (victim < 0 || c->scenes[i].last_use < c->scenes[victim].last_use))
                victim = i;
        if (victim >= 0) {
            scene_destroy(&c->scenes[victim].scene);
            c->scenes[victim] = c->scenes[--c->nscenes];
        }
    }
    c->scenes = xreallocarray(c->scenes, (size_t)c->nscenes + 1, sizeof *c->scenes);
    struct s_scene *e = &c->scenes[c->nscenes++];
    memcpy(e->hash, hash, PROTO_HASH_SIZE);
    e->scene = s;
    e->refs = 1; /* the caller's hold */
    e->last_use = ++c->clock;
    pthread_mutex_unlock(&c->mu);
    return 0;
}

struct scene *cache_scene_get(struct cache *c, const uint8_t hash[PROTO_HASH_SIZE])
{
    pthread_mutex_lock(&c->mu);
    struct s_scene *e = s_find_scene(c, hash);
    struct scene *s = NULL;
    if (e) {
        e->refs++;
        e->last_use = ++c->clock;
        s = e->scene;
    }
    pthread_mutex_unlock(&c->mu);
    return s;
}

void cache_scene_release(struct cache *c, const uint8_t hash[PROTO_HASH_SIZE])
{
    pthread_mutex_lock(&c->mu);
    struct s_scene *e = s_find_scene(c, hash);
    if (e && e->refs > 0)
        e->refs--;
    pthread_mutex_unlock(&c->mu);
}

uint64_t cache_blob_bytes(const struct cache *c) { return c->bytes; }
int cache_scene_count(const struct cache *c) { return c->nscenes; }
