/* proto/msg.c: the codec of PROTOCOL.md. Every decoder reads the whole body
 * through the latching bounded reader, checks the field rules, and leaves by
 * the one `malformed:` exit on any failure. */
#include "proto/msg.h"

#include <assert.h>
#include <math.h>
#include <sodium.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/xmalloc.h"

const char *msg_type_name(int type)
{
    switch (type) {
#define MSG_X_NAME(name, value, text) \
    case value:                       \
        return text;
        MSG_TYPES(MSG_X_NAME)
#undef MSG_X_NAME
    }
    return "UNKNOWN";
}

void msg_hash(const void *p, size_t n, uint8_t out[PROTO_HASH_SIZE])
{
    crypto_generichash(out, PROTO_HASH_SIZE, p, n, NULL, 0);
}

void msg_hash_hex(const uint8_t hash[PROTO_HASH_SIZE], char out[2 * PROTO_HASH_SIZE + 1])
{
    static const char hex[] = "0123456789abcdef";
    for (int i = 0; i < PROTO_HASH_SIZE; i++) {
        out[2 * i] = hex[hash[i] >> 4];
        out[2 * i + 1] = hex[hash[i] & 15];
    }
    out[2 * PROTO_HASH_SIZE] = '\0';
}

int msg_name_ok(const char *p, size_t n) { return n > 0 && memchr(p, '\0', n) == NULL; }

static int s_little_endian(void)
{
    const uint16_t one = 1;
    uint8_t b;
    memcpy(&b, &one, 1);
    return b == 1;
}

/* ---- field rules: file lists (MANIFEST, SUBMIT) and the client messages (PROTOCOL.md,
 * "Clients of a service"). The decoder checks them on input; the encoder asserts the client
 * messages' on what it is given, so the two cannot disagree. Each returns NULL, or which
 * rule is broken ---- */

static int s_cmp_path(const void *a, const void *b)
{
    const struct msg_str *x = *(const struct msg_str *const *)a;
    const struct msg_str *y = *(const struct msg_str *const *)b;
    if (x->len != y->len)
        return x->len < y->len ? -1 : 1;
    return memcmp(x->p, y->p, x->len);
}

/* Sorting, not comparing all pairs: a 65536-file manifest must not cost 2^31
 * comparisons. */
static int s_has_duplicate_path(const struct msg_file *f, uint32_t n)
{
    if (n < 2)
        return 0;
    const struct msg_str **v = xmallocarray(n, sizeof *v);
    for (uint32_t i = 0; i < n; i++)
        v[i] = &f[i].path;
    qsort(v, n, sizeof *v, s_cmp_path);
    int dup = 0;
    for (uint32_t i = 1; i < n && !dup; i++)
        dup = s_cmp_path(&v[i - 1], &v[i]) == 0;
    free(v);
    return dup;
}

/* A list of file entries (a MANIFEST's, a SUBMIT scene's): every name non-empty without
 * NUL bytes, and no name twice. */
static const char *s_files_bad(const struct msg_file *f, uint32_t n)
{
    for (uint32_t i = 0; i < n; i++)
        if (!msg_name_ok(f[i].path.p, f[i].path.len))
            return "a file name is empty or holds a NUL byte";
    return s_has_duplicate_path(f, n) ? "a file name appears twice" : NULL;
}

static int s_priority_ok(int32_t p) { return p >= PROTO_PRIORITY_MIN && p <= PROTO_PRIORITY_MAX; }

static int s_tile_side_ok(uint32_t side) { return side >= 1 && side <= PROTO_MAX_TILE; }

/* SUBMIT before its scenes. */
static const char *s_submit_bad(const struct msg *m)
{
    if (!s_priority_ok(m->u.submit.priority))
        return "priority out of range";
    if (!s_tile_side_ok(m->u.submit.tile))
        return "tile side out of range";
    if (m->u.submit.flags & ~PROTO_TILE_FLAGS_ALL)
        return "unknown tile flags";
    if (m->u.submit.nscenes < 1 || m->u.submit.nscenes > PROTO_MAX_SCENES)
        return "scene count out of range";
    return NULL;
}

/* A scene's name is a file name (its basename): non-empty, no NUL byte, no '/'. */
static const char *s_scene_bad(const struct msg_scene *sc)
{
    if (!msg_name_ok(sc->name.p, sc->name.len) || memchr(sc->name.p, '/', sc->name.len))
        return "a scene name is empty or holds a '/'";
    if (sc->nfiles > PROTO_MAX_FILES)
        return "file count out of range";
    return NULL;
}

static const char *s_query_bad(const struct msg *m)
{
    uint8_t what = m->u.query.what;
    if (what < 1 || what > PROTO_QUERY_MAX)
        return "unknown query";
    int of_one_job = what == PROTO_QUERY_JOB || what == PROTO_QUERY_IMAGES;
    if (of_one_job && m->u.query.job == 0)
        return "a query of one job names job 0";
    if (!of_one_job && m->u.query.job != 0)
        return "a query of every job or worker names a job";
    return NULL;
}

static const char *s_job_bad(const struct msg_job *j)
{
    if (j->id == 0)
        return "a job record of job 0";
    if (j->state < 1 || j->state > PROTO_JOB_STATE_MAX)
        return "a job state out of range";
    if (!s_priority_ok(j->priority))
        return "a job priority out of range";
    if ((uint64_t)j->images_done + j->images_failed > j->images_total)
        return "a job's images done and failed exceed its images";
    if (j->tiles_done > j->tiles_total)
        return "a job's tiles done exceed its tiles";
    if (!s_tile_side_ok(j->tile))
        return "a job's tile side out of range";
    return NULL;
}

static const char *s_worker_bad(const struct msg_worker *wk)
{
    if (wk->threads < 1 || wk->threads > PROTO_MAX_THREADS)
        return "a worker's thread count out of range";
    if (wk->state < 1 || wk->state > PROTO_WORKER_SILENT)
        return "a worker state out of range";
    return NULL;
}

static const char *s_image_bad(const struct msg_image *im)
{
    if (!msg_name_ok(im->name.p, im->name.len))
        return "an image name is empty or holds a NUL byte";
    if (im->state < 1 || im->state > PROTO_IMAGE_FAILED)
        return "an image state out of range";
    if (im->size != 0 && im->state != PROTO_IMAGE_WRITTEN)
        return "a size for an image not written";
    return NULL;
}

static const char *s_control_bad(const struct msg *m)
{
    if (m->u.control.job == 0)
        return "job 0";
    if (m->u.control.action < 1 || m->u.control.action > PROTO_ACT_MAX)
        return "unknown action";
    if (m->u.control.action == PROTO_ACT_PRIORITY ? !s_priority_ok(m->u.control.value)
                                                  : m->u.control.value != 0)
        return "value out of range for the action";
    return NULL;
}

static const char *s_get_bad(const struct msg *m)
{
    if (m->u.get.job == 0)
        return "job 0";
    if (!msg_name_ok(m->u.get.name.p, m->u.get.name.len))
        return "an image name is empty or holds a NUL byte";
    return NULL;
}

static const char *s_need_bad(const struct msg *m)
{
    if (m->u.need.count < 1 || m->u.need.count > PROTO_MAX_NEED)
        return "hash count out of range";
    return NULL;
}

static const char *s_stored_bad(const struct msg *m)
{
    return m->u.stored.have > PROTO_MAX_BLOB ? "more bytes stored than the largest blob" : NULL;
}

/* A PUT chunk: within the blob (64-bit sum), at most PROTO_MAX_CHUNK, and empty only as the
 * whole of an empty blob. */
static const char *s_put_bad(const struct msg *m)
{
    uint32_t total = m->u.put.total, len = m->u.put.len;
    if (total > PROTO_MAX_BLOB)
        return "blob size exceeds the limit";
    if (len > PROTO_MAX_CHUNK)
        return "a chunk larger than the 1 MiB limit";
    if ((uint64_t)m->u.put.offset + len > total)
        return "the chunk runs past the blob's size";
    if (len == 0 && total != 0)
        return "an empty chunk of a non-empty blob";
    return NULL;
}

/* A DATA chunk: within the image (no overflow of offset + len), at most PROTO_MAX_CHUNK,
 * and empty only at the end. */
static const char *s_data_bad(const struct msg *m)
{
    uint64_t total = m->u.data.total, offset = m->u.data.offset;
    uint32_t len = m->u.data.len;
    if (len > PROTO_MAX_CHUNK)
        return "a chunk larger than the 1 MiB limit";
    if (offset > total || len > total - offset)
        return "the chunk runs past the image's size";
    if (len == 0 && offset != total)
        return "an empty chunk before the end of the image";
    return NULL;
}

/* ---- encoding -------------------------------------------------------------- */

/* Two pixels (3 floats each) with the same bits. */
static int s_same_pixel(const uint8_t *a, const uint8_t *b) { return memcmp(a, b, 12) == 0; }

static void s_put_floats(struct wire_w *w, const float *p, size_t n)
{
    if (s_little_endian()) {
        wire_put_bytes(w, p, n * sizeof(float));
        return;
    }
    for (size_t i = 0; i < n; i++)
        wire_put_f32(w, p[i]);
}

/* A RESULT's n pixels as packets, in the one canonical form: the pixels cut
 * into maximal groups of bit-identical neighbours; a group of PROTO_RUN_MIN
 * or more is a run, and the groups between runs are one literal. */
static void s_put_pixels(struct wire_w *w, const float *px, uint32_t n)
{
    const uint8_t *b = (const uint8_t *)px;
    uint32_t lit = 0, i = 0; /* the pending literal starts at lit */
    while (i < n) {
        uint32_t j = i + 1;
        while (j < n && s_same_pixel(b + 12 * (size_t)i, b + 12 * (size_t)j))
            j++;
        if (j - i >= PROTO_RUN_MIN) {
            if (lit < i) {
                wire_put_u32(w, i - lit);
                s_put_floats(w, px + 3 * (size_t)lit, 3 * (size_t)(i - lit));
            }
            wire_put_u32(w, PROTO_RUN_BIT | (j - i));
            s_put_floats(w, px + 3 * (size_t)i, 3);
            lit = j;
        }
        i = j;
    }
    if (lit < n) {
        wire_put_u32(w, n - lit);
        s_put_floats(w, px + 3 * (size_t)lit, 3 * (size_t)(n - lit));
    }
}

static void s_put_str(struct wire_w *w, struct msg_str s)
{
    assert(s.len <= PROTO_MAX_STRING);
    wire_put_str(w, s.p, s.len);
}

static void s_put_i32(struct wire_w *w, int32_t v) { wire_put_u32(w, (uint32_t)v); }

static void s_put_files(struct wire_w *w, const struct msg_file *f, uint32_t n)
{
    for (uint32_t i = 0; i < n; i++) {
        s_put_str(w, f[i].path);
        wire_put_bytes(w, f[i].hash, PROTO_HASH_SIZE);
    }
}

/* One scene of a SUBMIT: its files are its slice of the message's flat list (of nfiles). */
static void s_put_scene(struct wire_w *w, const struct msg *m, const struct msg_scene *sc)
{
    assert(s_scene_bad(sc) == NULL);
    wire_put_bytes(w, sc->xml, PROTO_HASH_SIZE);
    s_put_str(w, sc->name);
    wire_put_u32(w, sc->nfiles);
    if (sc->nfiles == 0)
        return;
    assert((uint64_t)sc->first_file + sc->nfiles <= m->u.submit.nfiles);
    const struct msg_file *f = m->u.submit.files + sc->first_file;
    assert(s_files_bad(f, sc->nfiles) == NULL);
    s_put_files(w, f, sc->nfiles);
}

static void s_put_submit(struct wire_w *w, const struct msg *m)
{
    assert(s_submit_bad(m) == NULL);
    wire_put_u32(w, m->u.submit.request);
    wire_put_bytes(w, m->u.submit.token, PROTO_HASH_SIZE);
    s_put_str(w, m->u.submit.name);
    s_put_str(w, m->u.submit.owner);
    s_put_i32(w, m->u.submit.priority);
    wire_put_u32(w, m->u.submit.tile);
    wire_put_u32(w, m->u.submit.flags);
    wire_put_u32(w, m->u.submit.nscenes);
    for (uint32_t i = 0; i < m->u.submit.nscenes; i++)
        s_put_scene(w, m, &m->u.submit.scenes[i]);
}

static void s_put_need(struct wire_w *w, const struct msg *m)
{
    assert(s_need_bad(m) == NULL);
    wire_put_u32(w, m->u.need.request);
    wire_put_u32(w, m->u.need.count);
    wire_put_bytes(w, m->u.need.hashes, (size_t)m->u.need.count * PROTO_HASH_SIZE);
}

static void s_put_put(struct wire_w *w, const struct msg *m)
{
    assert(s_put_bad(m) == NULL);
    wire_put_bytes(w, m->u.put.hash, PROTO_HASH_SIZE);
    wire_put_u32(w, m->u.put.total);
    wire_put_u32(w, m->u.put.offset);
    wire_put_bytes(w, m->u.put.data, m->u.put.len);
}

static void s_put_stored(struct wire_w *w, const struct msg *m)
{
    assert(s_stored_bad(m) == NULL);
    wire_put_bytes(w, m->u.stored.hash, PROTO_HASH_SIZE);
    wire_put_u32(w, m->u.stored.have);
}

static void s_put_query(struct wire_w *w, const struct msg *m)
{
    assert(s_query_bad(m) == NULL);
    wire_put_u32(w, m->u.query.request);
    wire_put_u8(w, m->u.query.what);
    wire_put_u64(w, m->u.query.job);
}

static void s_put_job(struct wire_w *w, const struct msg_job *j)
{
    assert(s_job_bad(j) == NULL);
    wire_put_u64(w, j->id);
    s_put_str(w, j->name);
    s_put_str(w, j->owner);
    wire_put_u8(w, j->state);
    s_put_i32(w, j->priority);
    wire_put_u32(w, j->images_done);
    wire_put_u32(w, j->images_failed);
    wire_put_u32(w, j->images_total);
    wire_put_u64(w, j->tiles_done);
    wire_put_u64(w, j->tiles_total);
    wire_put_u32(w, j->eta_s);
    wire_put_u64(w, j->submitted_us);
    wire_put_u32(w, j->tile);
}

static void s_put_jobs(struct wire_w *w, const struct msg *m)
{
    assert(m->u.jobs.count <= PROTO_MAX_LIST);
    wire_put_u32(w, m->u.jobs.request);
    wire_put_u32(w, m->u.jobs.count);
    for (uint32_t i = 0; i < m->u.jobs.count; i++)
        s_put_job(w, &m->u.jobs.jobs[i]);
}

static void s_put_workers(struct wire_w *w, const struct msg *m)
{
    assert(m->u.workers.count <= PROTO_MAX_LIST);
    wire_put_u32(w, m->u.workers.request);
    wire_put_u32(w, m->u.workers.count);
    for (uint32_t i = 0; i < m->u.workers.count; i++) {
        const struct msg_worker *wk = &m->u.workers.workers[i];
        assert(s_worker_bad(wk) == NULL);
        s_put_str(w, wk->name);
        wire_put_u32(w, wk->threads);
        wire_put_u8(w, wk->state);
        wire_put_u64(w, wk->job);
        wire_put_u32(w, wk->tiles_per_s);
        wire_put_u32(w, wk->heard_ms);
    }
}

static void s_put_images(struct wire_w *w, const struct msg *m)
{
    assert(m->u.images.job != 0 && m->u.images.count <= PROTO_MAX_LIST);
    wire_put_u32(w, m->u.images.request);
    wire_put_u64(w, m->u.images.job);
    wire_put_u32(w, m->u.images.count);
    for (uint32_t i = 0; i < m->u.images.count; i++) {
        const struct msg_image *im = &m->u.images.images[i];
        assert(s_image_bad(im) == NULL);
        s_put_str(w, im->name);
        wire_put_u8(w, im->state);
        wire_put_u64(w, im->size);
    }
}

static void s_put_control(struct wire_w *w, const struct msg *m)
{
    assert(s_control_bad(m) == NULL);
    wire_put_u32(w, m->u.control.request);
    wire_put_u64(w, m->u.control.job);
    wire_put_u8(w, m->u.control.action);
    s_put_i32(w, m->u.control.value);
}

static void s_put_get(struct wire_w *w, const struct msg *m)
{
    assert(s_get_bad(m) == NULL);
    wire_put_u32(w, m->u.get.request);
    wire_put_u64(w, m->u.get.job);
    s_put_str(w, m->u.get.name);
    wire_put_u64(w, m->u.get.offset);
}

static void s_put_data(struct wire_w *w, const struct msg *m)
{
    assert(s_data_bad(m) == NULL);
    wire_put_u32(w, m->u.data.request);
    wire_put_u64(w, m->u.data.total);
    wire_put_u64(w, m->u.data.offset);
    wire_put_bytes(w, m->u.data.data, m->u.data.len);
}

size_t msg_encode_bound(const struct msg *m)
{
    if (m->type != MSG_RESULT)
        return 0;
    /* header, the fixed fields, and at most a packet header and a pixel per pixel */
    return 8 + 36 + (size_t)16 * m->u.result.w * m->u.result.h;
}

void msg_encode(const struct msg *m, struct wire_w *w)
{
    w->len = 0;
    wire_put_u16(w, PROTO_MAGIC);
    wire_put_u8(w, PROTO_VERSION);
    wire_put_u8(w, (uint8_t)m->type);
    wire_put_u32(w, 0); /* body length, patched below */
    switch (m->type) {
    case MSG_HELLO:
        wire_put_u16(w, m->u.hello.version_min);
        wire_put_u16(w, m->u.hello.version_max);
        wire_put_u32(w, m->u.hello.threads);
        s_put_str(w, m->u.hello.name);
        break;
    case MSG_WELCOME:
        wire_put_u16(w, m->u.welcome.version);
        wire_put_u32(w, m->u.welcome.heartbeat_ms);
        wire_put_u32(w, m->u.welcome.timeout_ms);
        wire_put_u64(w, m->u.welcome.session);
        break;
    case MSG_CREDIT:
        wire_put_u32(w, m->u.credit.tiles);
        break;
    case MSG_TILE:
        wire_put_u64(w, m->u.tile.lease);
        wire_put_bytes(w, m->u.tile.scene, PROTO_HASH_SIZE);
        wire_put_u32(w, m->u.tile.camera);
        wire_put_u32(w, m->u.tile.x);
        wire_put_u32(w, m->u.tile.y);
        wire_put_u32(w, m->u.tile.w);
        wire_put_u32(w, m->u.tile.h);
        wire_put_u32(w, m->u.tile.image_w);
        wire_put_u32(w, m->u.tile.image_h);
        wire_put_u32(w, m->u.tile.flags);
        break;
    case MSG_FETCH:
        wire_put_bytes(w, m->u.fetch.hash, PROTO_HASH_SIZE);
        break;
    case MSG_BLOB:
        assert(m->u.blob.size <= PROTO_MAX_BLOB);
        wire_put_bytes(w, m->u.blob.hash, PROTO_HASH_SIZE);
        wire_put_u32(w, m->u.blob.size);
        wire_put_bytes(w, m->u.blob.data, m->u.blob.size);
        break;
    case MSG_RESULT: {
        assert(m->u.result.w <= PROTO_MAX_TILE && m->u.result.h <= PROTO_MAX_TILE);
        wire_put_u64(w, m->u.result.lease);
        wire_put_u32(w, m->u.result.x);
        wire_put_u32(w, m->u.result.y);
        wire_put_u32(w, m->u.result.w);
        wire_put_u32(w, m->u.result.h);
        wire_put_u64(w, m->u.result.rays);
        wire_put_u32(w, m->u.result.render_us);
        s_put_pixels(w, m->u.result.pixels, m->u.result.w * m->u.result.h);
        break;
    }
    case MSG_HEARTBEAT:
        break;
    case MSG_GOODBYE:
        s_put_str(w, m->u.goodbye.reason);
        break;
    case MSG_ERROR:
        wire_put_u64(w, m->u.error.lease);
        wire_put_u32(w, m->u.error.code);
        s_put_str(w, m->u.error.text);
        break;
    case MSG_MANIFEST:
        assert(m->u.manifest.count <= PROTO_MAX_FILES);
        wire_put_bytes(w, m->u.manifest.scene, PROTO_HASH_SIZE);
        wire_put_bytes(w, m->u.manifest.xml, PROTO_HASH_SIZE);
        s_put_str(w, m->u.manifest.name);
        wire_put_u32(w, m->u.manifest.count);
        s_put_files(w, m->u.manifest.files, m->u.manifest.count);
        break;
    case MSG_LOADED:
        wire_put_bytes(w, m->u.loaded.scene, PROTO_HASH_SIZE);
        wire_put_u32(w, m->u.loaded.build_us);
        wire_put_u64(w, m->u.loaded.triangles);
        break;
    case MSG_SUBMIT:
        s_put_submit(w, m);
        break;
    case MSG_NEED:
        s_put_need(w, m);
        break;
    case MSG_PUT:
        s_put_put(w, m);
        break;
    case MSG_STORED:
        s_put_stored(w, m);
        break;
    case MSG_QUERY:
        s_put_query(w, m);
        break;
    case MSG_JOBS:
        s_put_jobs(w, m);
        break;
    case MSG_WORKERS:
        s_put_workers(w, m);
        break;
    case MSG_IMAGES:
        s_put_images(w, m);
        break;
    case MSG_CONTROL:
        s_put_control(w, m);
        break;
    case MSG_GET:
        s_put_get(w, m);
        break;
    case MSG_DATA:
        s_put_data(w, m);
        break;
    default:
        assert(!"msg_encode: unknown message type");
    }
    wire_patch_u32(w, 4, (uint32_t)(w->len - PROTO_HEADER_SIZE));
}

void msg_manifest_hash(const struct msg *m, uint8_t out[PROTO_HASH_SIZE])
{
    struct wire_w w;
    wire_w_init(&w);
    msg_encode(m, &w);
    const size_t skip = PROTO_HEADER_SIZE + PROTO_HASH_SIZE;
    msg_hash(w.buf + skip, w.len - skip, out);
    wire_w_free(&w);
}

/* ---- decoding -------------------------------------------------------------- */

/* Every little-endian f32 finite and >= 0 (+0 or -0): on the bit patterns,
 * sign clear (or the value -0) and exponent not all ones. A branch-free loop
 * over whole words, so that it vectorises. */
static uint32_t s_pixel_bad(uint32_t u)
{
    uint32_t neg = (u >> 31) & (u != 0x80000000u);
    uint32_t nonfinite = (u & 0x7f800000u) == 0x7f800000u;
    return neg | nonfinite;
}

static int s_pixels_ok(const uint8_t *p, size_t n)
{
    uint32_t bad = 0;
    if (s_little_endian()) {
        for (size_t i = 0; i < n; i++) {
            uint32_t u;
            memcpy(&u, p + 4 * i, 4); /* one load: the loop vectorises */
            bad |= s_pixel_bad(u);
        }
    } else {
        for (size_t i = 0; i < n; i++)
            bad |= s_pixel_bad((uint32_t)p[4 * i] | (uint32_t)p[4 * i + 1] << 8 |
                               (uint32_t)p[4 * i + 2] << 16 | (uint32_t)p[4 * i + 3] << 24);
    }
    return !bad;
}

/* A RESULT's pixel packets (PROTOCOL.md): each within the frame, adding up
 * to exactly npx pixels with nothing after them, every float finite and
 * >= 0, and in the canonical form s_put_pixels writes (so whatever decodes
 * re-encodes to the same bytes): no count 0, runs of PROTO_RUN_MIN or more,
 * never two literals in a row, never three equal pixels in a literal, never
 * equal pixels either side of a packet boundary. NULL, or what is wrong. */
static const char *s_packets_bad(const uint8_t *p, size_t len, uint64_t npx)
{
    struct wire_r r;
    wire_r_init(&r, p, len);
    uint64_t got = 0;
    const uint8_t *last = NULL; /* the previous packet's last pixel */
    int last_literal = 0;
    while (got < npx) {
        if (wire_left(&r) < 4)
            return "pixel data ends before the tile's pixels do";
        uint32_t head = wire_get_u32(&r), count = head & ~PROTO_RUN_BIT;
        int run = (head & PROTO_RUN_BIT) != 0;
        if (count == 0)
            return "a pixel packet of 0 pixels";
        if (count > npx - got)
            return "pixel packets hold more pixels than the tile";
        size_t nbytes = run ? 12 : (size_t)count * 12;
        const uint8_t *q = wire_get_bytes(&r, nbytes);
        if (!q)
            return "pixel data ends inside a packet";
        if (!s_pixels_ok(q, nbytes / 4))
            return "a pixel is negative or not finite";
        if (last && s_same_pixel(last, q))
            return "equal pixels either side of a pixel packet boundary (not canonical)";
        if (run) {
            if (count < PROTO_RUN_MIN)
                return "a pixel run shorter than 3 (not canonical)";
            last = q;
        } else {
            if (last_literal)
                return "two literal pixel packets in a row (not canonical)";
            for (uint32_t k = 2; k < count; k++)
                if (s_same_pixel(q + 12 * (size_t)k, q + 12 * (size_t)(k - 1)) &&
                    s_same_pixel(q + 12 * (size_t)(k - 1), q + 12 * (size_t)(k - 2)))
                    return "three equal pixels in a literal pixel packet (not canonical)";
            last = q + 12 * (size_t)(count - 1);
        }
        last_literal = !run;
        got += count;
    }
    if (wire_left(&r))
        return "bytes after the last pixel";
    return NULL;
}

void msg_release(struct msg *m)
{
    switch (m->type) {
    case MSG_MANIFEST:
        free(m->u.manifest.files);
        m->u.manifest.files = NULL;
        m->u.manifest.count = 0;
        break;
    case MSG_SUBMIT:
        free(m->u.submit.scenes);
        free(m->u.submit.files);
        m->u.submit.scenes = NULL;
        m->u.submit.files = NULL;
        m->u.submit.nscenes = m->u.submit.nfiles = 0;
        break;
    case MSG_JOBS:
        free(m->u.jobs.jobs);
        m->u.jobs.jobs = NULL;
        m->u.jobs.count = 0;
        break;
    case MSG_WORKERS:
        free(m->u.workers.workers);
        m->u.workers.workers = NULL;
        m->u.workers.count = 0;
        break;
    case MSG_IMAGES:
        free(m->u.images.images);
        m->u.images.images = NULL;
        m->u.images.count = 0;
        break;
    default:
        break;
    }
}

/* A tile rectangle inside an image of iw x ih (64-bit: no overflow). */
static int s_rect_ok(uint32_t x, uint32_t y, uint32_t w, uint32_t h, uint32_t iw, uint32_t ih)
{
    return w >= 1 && h >= 1 && w <= PROTO_MAX_TILE && h <= PROTO_MAX_TILE &&
           (uint64_t)x + w <= iw && (uint64_t)y + h <= ih;
}

static void s_get_hash(struct wire_r *r, uint8_t out[PROTO_HASH_SIZE])
{
    const uint8_t *p = wire_get_bytes(r, PROTO_HASH_SIZE);
    if (p)
        memcpy(out, p, PROTO_HASH_SIZE);
    else
        memset(out, 0, PROTO_HASH_SIZE);
}

/* A string field; on failure the reader is marked bad and *why says which
 * rule the string broke (a frame that merely ends keeps "truncated"). */
static struct msg_str s_get_str(struct wire_r *r, const char **why)
{
    struct msg_str s = {NULL, 0};
    if (!r->bad && wire_left(r) >= 2) {
        uint16_t n = (uint16_t)(r->p[0] | r->p[1] << 8);
        if (n > PROTO_MAX_STRING) {
            *why = "a string is longer than the 4096-byte limit";
            r->bad = 1;
            return s;
        }
    }
    s.p = wire_get_str(r, PROTO_MAX_STRING, &s.len);
    if (s.p && memchr(s.p, '\0', s.len)) {
        *why = "a string holds a NUL byte";
        r->bad = 1;
        s.p = NULL;
        s.len = 0;
    }
    return s;
}

/* ---- decoding: one body reader per type; each returns NULL, or why the body is
 * malformed (the reader's bad flag is checked by msg_decode after it too) ---- */

static const char *s_body_hello(struct wire_r *r, struct msg *m)
{
    const char *why = "truncated";
    m->u.hello.version_min = wire_get_u16(r);
    m->u.hello.version_max = wire_get_u16(r);
    m->u.hello.threads = wire_get_u32(r);
    m->u.hello.name = s_get_str(r, &why);
    if (r->bad)
        return why;
    if (m->u.hello.version_min < 1 || m->u.hello.version_min > m->u.hello.version_max)
        return "version range is empty";
    if (m->u.hello.threads < 1 || m->u.hello.threads > PROTO_MAX_THREADS)
        return "thread count out of range";
    return NULL;
}

static const char *s_body_welcome(struct wire_r *r, struct msg *m)
{
    m->u.welcome.version = wire_get_u16(r);
    m->u.welcome.heartbeat_ms = wire_get_u32(r);
    m->u.welcome.timeout_ms = wire_get_u32(r);
    m->u.welcome.session = wire_get_u64(r);
    if (r->bad)
        return "truncated";
    if (m->u.welcome.version != PROTO_VERSION || m->u.welcome.heartbeat_ms == 0 ||
        m->u.welcome.timeout_ms <= m->u.welcome.heartbeat_ms)
        return "bad version or heartbeat settings";
    return NULL;
}

static const char *s_body_credit(struct wire_r *r, struct msg *m)
{
    m->u.credit.tiles = wire_get_u32(r);
    if (r->bad)
        return "truncated";
    return m->u.credit.tiles > 4 * PROTO_MAX_THREADS ? "credit out of range" : NULL;
}

static const char *s_body_tile(struct wire_r *r, struct msg *m)
{
    m->u.tile.lease = wire_get_u64(r);
    s_get_hash(r, m->u.tile.scene);
    m->u.tile.camera = wire_get_u32(r);
    m->u.tile.x = wire_get_u32(r);
    m->u.tile.y = wire_get_u32(r);
    m->u.tile.w = wire_get_u32(r);
    m->u.tile.h = wire_get_u32(r);
    m->u.tile.image_w = wire_get_u32(r);
    m->u.tile.image_h = wire_get_u32(r);
    m->u.tile.flags = wire_get_u32(r);
    if (r->bad)
        return "truncated";
    if (m->u.tile.image_w < 1 || m->u.tile.image_h < 1 ||
        m->u.tile.image_w > PROTO_MAX_IMAGE_SIDE || m->u.tile.image_h > PROTO_MAX_IMAGE_SIDE)
        return "image size out of range";
    if (!s_rect_ok(m->u.tile.x, m->u.tile.y, m->u.tile.w, m->u.tile.h, m->u.tile.image_w,
                   m->u.tile.image_h))
        return "tile rectangle outside the image or too large";
    if (m->u.tile.flags & ~PROTO_TILE_FLAGS_ALL)
        return "unknown tile flags";
    return NULL;
}

static const char *s_body_blob(struct wire_r *r, struct msg *m)
{
    s_get_hash(r, m->u.blob.hash);
    m->u.blob.size = wire_get_u32(r);
    if (r->bad)
        return "truncated";
    if (m->u.blob.size > PROTO_MAX_BLOB || m->u.blob.size != wire_left(r))
        return "blob size disagrees with the frame or exceeds the limit";
    m->u.blob.data = wire_get_bytes(r, m->u.blob.size);
    return NULL;
}

static const char *s_body_result(struct wire_r *r, struct msg *m)
{
    m->u.result.lease = wire_get_u64(r);
    m->u.result.x = wire_get_u32(r);
    m->u.result.y = wire_get_u32(r);
    m->u.result.w = wire_get_u32(r);
    m->u.result.h = wire_get_u32(r);
    m->u.result.rays = wire_get_u64(r);
    m->u.result.render_us = wire_get_u32(r);
    if (r->bad)
        return "truncated";
    if (!s_rect_ok(m->u.result.x, m->u.result.y, m->u.result.w, m->u.result.h, PROTO_MAX_IMAGE_SIDE,
                   PROTO_MAX_IMAGE_SIDE))
        return "tile rectangle out of range";
    m->u.result.raw_len = wire_left(r);
    m->u.result.raw = wire_get_bytes(r, m->u.result.raw_len);
    return s_packets_bad(m->u.result.raw, m->u.result.raw_len,
                         (uint64_t)m->u.result.w * m->u.result.h);
}

/* A count of records of at least `min` bytes each: at most `max`, and no more than the bytes
 * left can hold, checked before anything is allocated for them. */
static int s_count_ok(const struct wire_r *r, uint32_t count, uint32_t max, size_t min)
{
    return count <= max && (uint64_t)count * min <= wire_left(r);
}

/* The least bytes of a file entry (a non-empty path and a hash), of a SUBMIT scene (a hash,
 * a non-empty name, nfiles), of a JOBS, WORKERS and IMAGES record (strings empty, or for an
 * image's name one byte): what counts are bounded by. */
#define MSG_MIN_FILE (2 + 1 + PROTO_HASH_SIZE)
#define MSG_MIN_SCENE (PROTO_HASH_SIZE + 2 + 1 + 4)
#define MSG_MIN_JOB (8 + 2 + 2 + 1 + 4 + 3 * 4 + 2 * 8 + 4 + 8 + 4)
#define MSG_MIN_WORKER (2 + 4 + 1 + 8 + 4 + 4)
#define MSG_MIN_IMAGE (2 + 1 + 1 + 8)

/* n file entries into f (room for n), then the rules of a list of them. */
static const char *s_get_files(struct wire_r *r, struct msg_file *f, uint32_t n)
{
    const char *why = "truncated";
    for (uint32_t i = 0; i < n; i++) {
        f[i].path = s_get_str(r, &why);
        s_get_hash(r, f[i].hash);
        if (r->bad)
            return why;
    }
    return s_files_bad(f, n);
}

static const char *s_body_manifest(struct wire_r *r, struct msg *m)
{
    const char *why = "truncated";
    s_get_hash(r, m->u.manifest.scene);
    s_get_hash(r, m->u.manifest.xml);
    m->u.manifest.name = s_get_str(r, &why);
    uint32_t count = wire_get_u32(r);
    if (r->bad)
        return why;
    if (!s_count_ok(r, count, PROTO_MAX_FILES, MSG_MIN_FILE))
        return "file count out of range for the bytes present";
    m->u.manifest.files = count ? xcalloc(count, sizeof *m->u.manifest.files) : NULL;
    m->u.manifest.count = count;
    return s_get_files(r, m->u.manifest.files, count);
}

/* An i32 field: the u32 of its two's complement bits (converted without relying on the
 * implementation-defined conversion of large unsigned values). */
static int32_t s_get_i32(struct wire_r *r)
{
    uint32_t u = wire_get_u32(r);
    return u <= INT32_MAX ? (int32_t)u : (int32_t)(u - 0x80000000u) + INT32_MIN;
}

/* Room in a SUBMIT's flat file list for n more files beyond its nfiles. The capacity doubles,
 * so a SUBMIT of many scenes costs amortised constant time per file; n is bounded by the
 * bytes present before this is called, so the list is too. */
static void s_submit_reserve(struct msg *m, size_t *cap, uint32_t n)
{
    size_t need = (size_t)m->u.submit.nfiles + n;
    if (need <= *cap)
        return;
    size_t c = *cap ? *cap : 16;
    while (c < need)
        c *= 2;
    m->u.submit.files = xreallocarray(m->u.submit.files, c, sizeof *m->u.submit.files);
    *cap = c;
}

/* One scene of a SUBMIT; its files are appended to the message's flat list. */
static const char *s_get_scene(struct wire_r *r, struct msg *m, struct msg_scene *sc, size_t *cap)
{
    const char *why = "truncated";
    s_get_hash(r, sc->xml);
    sc->name = s_get_str(r, &why);
    sc->nfiles = wire_get_u32(r);
    sc->first_file = m->u.submit.nfiles;
    if (r->bad)
        return why;
    if ((why = s_scene_bad(sc)) != NULL)
        return why;
    if (!s_count_ok(r, sc->nfiles, PROTO_MAX_FILES, MSG_MIN_FILE))
        return "file count out of range for the bytes present";
    if (sc->nfiles == 0)
        return NULL;
    s_submit_reserve(m, cap, sc->nfiles);
    m->u.submit.nfiles += sc->nfiles;
    return s_get_files(r, m->u.submit.files + sc->first_file, sc->nfiles);
}

static const char *s_body_submit(struct wire_r *r, struct msg *m)
{
    const char *why = "truncated";
    m->u.submit.request = wire_get_u32(r);
    s_get_hash(r, m->u.submit.token);
    m->u.submit.name = s_get_str(r, &why);
    m->u.submit.owner = s_get_str(r, &why);
    m->u.submit.priority = s_get_i32(r);
    m->u.submit.tile = wire_get_u32(r);
    m->u.submit.flags = wire_get_u32(r);
    m->u.submit.nscenes = wire_get_u32(r);
    if (r->bad)
        return why;
    if ((why = s_submit_bad(m)) != NULL)
        return why;
    if (!s_count_ok(r, m->u.submit.nscenes, PROTO_MAX_SCENES, MSG_MIN_SCENE))
        return "scene count out of range for the bytes present";
    m->u.submit.scenes = xcalloc(m->u.submit.nscenes, sizeof *m->u.submit.scenes);
    size_t cap = 0;
    for (uint32_t i = 0; i < m->u.submit.nscenes; i++)
        if ((why = s_get_scene(r, m, &m->u.submit.scenes[i], &cap)) != NULL)
            return why;
    return NULL;
}

static const char *s_body_need(struct wire_r *r, struct msg *m)
{
    m->u.need.request = wire_get_u32(r);
    m->u.need.count = wire_get_u32(r);
    if (r->bad)
        return "truncated";
    const char *why = s_need_bad(m);
    if (why)
        return why;
    if ((uint64_t)m->u.need.count * PROTO_HASH_SIZE > wire_left(r))
        return "hash count out of range for the bytes present";
    m->u.need.hashes = wire_get_bytes(r, (size_t)m->u.need.count * PROTO_HASH_SIZE);
    return NULL;
}

static const char *s_body_put(struct wire_r *r, struct msg *m)
{
    s_get_hash(r, m->u.put.hash);
    m->u.put.total = wire_get_u32(r);
    m->u.put.offset = wire_get_u32(r);
    if (r->bad)
        return "truncated";
    if (wire_left(r) > PROTO_MAX_CHUNK)
        return "a chunk larger than the 1 MiB limit";
    m->u.put.len = (uint32_t)wire_left(r);
    m->u.put.data = wire_get_bytes(r, m->u.put.len);
    return s_put_bad(m);
}

static const char *s_body_stored(struct wire_r *r, struct msg *m)
{
    s_get_hash(r, m->u.stored.hash);
    m->u.stored.have = wire_get_u32(r);
    return r->bad ? "truncated" : s_stored_bad(m);
}

static const char *s_body_query(struct wire_r *r, struct msg *m)
{
    m->u.query.request = wire_get_u32(r);
    m->u.query.what = wire_get_u8(r);
    m->u.query.job = wire_get_u64(r);
    return r->bad ? "truncated" : s_query_bad(m);
}

static const char *s_get_job(struct wire_r *r, struct msg_job *j)
{
    const char *why = "truncated";
    j->id = wire_get_u64(r);
    j->name = s_get_str(r, &why);
    j->owner = s_get_str(r, &why);
    j->state = wire_get_u8(r);
    j->priority = s_get_i32(r);
    j->images_done = wire_get_u32(r);
    j->images_failed = wire_get_u32(r);
    j->images_total = wire_get_u32(r);
    j->tiles_done = wire_get_u64(r);
    j->tiles_total = wire_get_u64(r);
    j->eta_s = wire_get_u32(r);
    j->submitted_us = wire_get_u64(r);
    j->tile = wire_get_u32(r);
    return r->bad ? why : s_job_bad(j);
}

static const char *s_body_jobs(struct wire_r *r, struct msg *m)
{
    const char *why = NULL;
    m->u.jobs.request = wire_get_u32(r);
    uint32_t count = wire_get_u32(r);
    if (r->bad)
        return "truncated";
    if (!s_count_ok(r, count, PROTO_MAX_LIST, MSG_MIN_JOB))
        return "job count out of range for the bytes present";
    m->u.jobs.jobs = count ? xcalloc(count, sizeof *m->u.jobs.jobs) : NULL;
    m->u.jobs.count = count;
    for (uint32_t i = 0; i < count && !why; i++)
        why = s_get_job(r, &m->u.jobs.jobs[i]);
    return why;
}

static const char *s_get_worker(struct wire_r *r, struct msg_worker *wk)
{
    const char *why = "truncated";
    wk->name = s_get_str(r, &why);
    wk->threads = wire_get_u32(r);
    wk->state = wire_get_u8(r);
    wk->job = wire_get_u64(r);
    wk->tiles_per_s = wire_get_u32(r);
    wk->heard_ms = wire_get_u32(r);
    return r->bad ? why : s_worker_bad(wk);
}

static const char *s_body_workers(struct wire_r *r, struct msg *m)
{
    const char *why = NULL;
    m->u.workers.request = wire_get_u32(r);
    uint32_t count = wire_get_u32(r);
    if (r->bad)
        return "truncated";
    if (!s_count_ok(r, count, PROTO_MAX_LIST, MSG_MIN_WORKER))
        return "worker count out of range for the bytes present";
    m->u.workers.workers = count ? xcalloc(count, sizeof *m->u.workers.workers) : NULL;
    m->u.workers.count = count;
    for (uint32_t i = 0; i < count && !why; i++)
        why = s_get_worker(r, &m->u.workers.workers[i]);
    return why;
}

static const char *s_get_image(struct wire_r *r, struct msg_image *im)
{
    const char *why = "truncated";
    im->name = s_get_str(r, &why);
    im->state = wire_get_u8(r);
    im->size = wire_get_u64(r);
    return r->bad ? why : s_image_bad(im);
}

static const char *s_body_images(struct wire_r *r, struct msg *m)
{
    const char *why = NULL;
    m->u.images.request = wire_get_u32(r);
    m->u.images.job = wire_get_u64(r);
    uint32_t count = wire_get_u32(r);
    if (r->bad)
        return "truncated";
    if (m->u.images.job == 0)
        return "job 0";
    if (!s_count_ok(r, count, PROTO_MAX_LIST, MSG_MIN_IMAGE))
        return "image count out of range for the bytes present";
    m->u.images.images = count ? xcalloc(count, sizeof *m->u.images.images) : NULL;
    m->u.images.count = count;
    for (uint32_t i = 0; i < count && !why; i++)
        why = s_get_image(r, &m->u.images.images[i]);
    return why;
}

static const char *s_body_control(struct wire_r *r, struct msg *m)
{
    m->u.control.request = wire_get_u32(r);
    m->u.control.job = wire_get_u64(r);
    m->u.control.action = wire_get_u8(r);
    m->u.control.value = s_get_i32(r);
    return r->bad ? "truncated" : s_control_bad(m);
}

static const char *s_body_get(struct wire_r *r, struct msg *m)
{
    const char *why = "truncated";
    m->u.get.request = wire_get_u32(r);
    m->u.get.job = wire_get_u64(r);
    m->u.get.name = s_get_str(r, &why);
    m->u.get.offset = wire_get_u64(r);
    return r->bad ? why : s_get_bad(m);
}

static const char *s_body_data(struct wire_r *r, struct msg *m)
{
    m->u.data.request = wire_get_u32(r);
    m->u.data.total = wire_get_u64(r);
    m->u.data.offset = wire_get_u64(r);
    if (r->bad)
        return "truncated";
    if (wire_left(r) > PROTO_MAX_CHUNK)
        return "a chunk larger than the 1 MiB limit";
    m->u.data.len = (uint32_t)wire_left(r);
    m->u.data.data = wire_get_bytes(r, m->u.data.len);
    return s_data_bad(m);
}

/* The smaller bodies: no rule beyond their fields being present. */
static const char *s_body_plain(struct wire_r *r, struct msg *m)
{
    const char *why = "truncated";
    switch (m->type) {
    case MSG_FETCH:
        s_get_hash(r, m->u.fetch.hash);
        break;
    case MSG_GOODBYE:
        m->u.goodbye.reason = s_get_str(r, &why);
        break;
    case MSG_ERROR:
        m->u.error.lease = wire_get_u64(r);
        m->u.error.code = wire_get_u32(r);
        m->u.error.text = s_get_str(r, &why);
        break;
    case MSG_LOADED:
        s_get_hash(r, m->u.loaded.scene);
        m->u.loaded.build_us = wire_get_u32(r);
        m->u.loaded.triangles = wire_get_u64(r);
        break;
    default: /* HEARTBEAT: empty */
        break;
    }
    return r->bad ? why : NULL;
}

/* The body reader of each message type, by its value. */
static const char *(*const s_bodies[])(struct wire_r *, struct msg *) = {
    [MSG_HELLO] = s_body_hello,       [MSG_WELCOME] = s_body_welcome,
    [MSG_CREDIT] = s_body_credit,     [MSG_TILE] = s_body_tile,
    [MSG_FETCH] = s_body_plain,       [MSG_BLOB] = s_body_blob,
    [MSG_RESULT] = s_body_result,     [MSG_HEARTBEAT] = s_body_plain,
    [MSG_GOODBYE] = s_body_plain,     [MSG_ERROR] = s_body_plain,
    [MSG_MANIFEST] = s_body_manifest, [MSG_LOADED] = s_body_plain,
    [MSG_SUBMIT] = s_body_submit,     [MSG_NEED] = s_body_need,
    [MSG_PUT] = s_body_put,           [MSG_STORED] = s_body_stored,
    [MSG_QUERY] = s_body_query,       [MSG_JOBS] = s_body_jobs,
    [MSG_WORKERS] = s_body_workers,   [MSG_IMAGES] = s_body_images,
    [MSG_CONTROL] = s_body_control,   [MSG_GET] = s_body_get,
    [MSG_DATA] = s_body_data,
};

int msg_decode(const void *buf, size_t len, struct msg *m, struct diag *d)
{
    struct wire_r r;
    const char *why = NULL;
    uint8_t type = 0;
    memset(m, 0, sizeof *m);
    m->type = -1;
    wire_r_init(&r, buf, len);
    if (len < PROTO_HEADER_SIZE) {
        why = "shorter than the 8-byte header";
        goto malformed;
    }
    if (len > PROTO_MAX_MESSAGE) {
        why = "larger than the largest message";
        goto malformed;
    }
    uint16_t magic = wire_get_u16(&r);
    uint8_t version = wire_get_u8(&r);
    type = wire_get_u8(&r);
    uint32_t body = wire_get_u32(&r);
    if (magic != PROTO_MAGIC) {
        why = "bad magic (not a Tessera message)";
        goto malformed;
    }
    if (version != PROTO_VERSION)
        return diag_set(d, DIAG_EINPUT, NULL, 0,
                        "unsupported protocol version %u (this side speaks %d)", version,
                        PROTO_VERSION);
    if (body != len - PROTO_HEADER_SIZE)
        return diag_set(d, DIAG_EINPUT, NULL, 0, "%s: length field says %u bytes, frame has %zu",
                        msg_type_name(type), body, len - PROTO_HEADER_SIZE);
    if (type >= sizeof s_bodies / sizeof s_bodies[0] || !s_bodies[type])
        return diag_set(d, DIAG_EINPUT, NULL, 0, "unknown message type %u", type);
    m->type = type;
    why = s_bodies[type](&r, m);
    if (!why && r.bad)
        why = "truncated";
    if (!why && wire_left(&r) != 0)
        why = "trailing bytes after the body";
    if (!why)
        return 0;
malformed:
    diag_set(d, DIAG_EINPUT, NULL, 0, "malformed %s message: %s", msg_type_name(type), why);
    msg_release(m);
    m->type = -1;
    return DIAG_EINPUT;
}

/* n little-endian floats into out. */
static void s_get_floats(const uint8_t *p, size_t n, float *out)
{
    if (s_little_endian()) {
        memcpy(out, p, n * sizeof(float));
        return;
    }
    struct wire_r r;
    wire_r_init(&r, p, n * sizeof(float));
    for (size_t i = 0; i < n; i++)
        out[i] = wire_get_f32(&r);
}

void msg_pixels_begin(const struct msg *m, struct msg_pixels *p)
{
    memset(p, 0, sizeof *p);
    wire_r_init(&p->r, m->u.result.raw, m->u.result.raw_len); /* packets msg_decode checked */
}

void msg_pixels_read(struct msg_pixels *p, float *out, size_t n)
{
    while (n > 0) {
        if (p->left == 0) {
            uint32_t head = wire_get_u32(&p->r);
            p->left = head & ~PROTO_RUN_BIT;
            p->run = (head & PROTO_RUN_BIT) != 0;
            if (p->run)
                s_get_floats(wire_get_bytes(&p->r, 12), 3, p->px);
            else
                p->lit = wire_get_bytes(&p->r, 12 * (size_t)p->left);
            continue;
        }
        size_t k = p->left < n ? p->left : n;
        if (p->run) {
            for (size_t i = 0; i < k; i++)
                memcpy(out + 3 * i, p->px, sizeof p->px);
        } else {
            s_get_floats(p->lit, 3 * k, out);
            p->lit += 12 * k;
        }
        out += 3 * k;
        n -= k;
        p->left -= (uint32_t)k;
    }
}

void msg_result_pixels(const struct msg *m, float *out)
{
    struct msg_pixels p;
    msg_pixels_begin(m, &p);
    msg_pixels_read(&p, out, (size_t)m->u.result.w * m->u.result.h);
}
