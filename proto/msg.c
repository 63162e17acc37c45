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
        for (uint32_t i = 0; i < m->u.manifest.count; i++) {
            s_put_str(w, m->u.manifest.files[i].path);
            wire_put_bytes(w, m->u.manifest.files[i].hash, PROTO_HASH_SIZE);
        }
        break;
    case MSG_LOADED:
        wire_put_bytes(w, m->u.loaded.scene, PROTO_HASH_SIZE);
        wire_put_u32(w, m->u.loaded.build_us);
        wire_put_u64(w, m->u.loaded.triangles);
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
    if (m->type == MSG_MANIFEST) {
        free(m->u.manifest.files);
        m->u.manifest.files = NULL;
        m->u.manifest.count = 0;
    }
}

/* A tile rectangle inside an image of iw x ih (64-bit: no overflow). */
static int s_rect_ok(uint32_t x, uint32_t y, uint32_t w, uint32_t h, uint32_t iw, uint32_t ih)
{
    return w >= 1 && h >= 1 && w <= PROTO_MAX_TILE && h <= PROTO_MAX_TILE &&
           (uint64_t)x + w <= iw && (uint64_t)y + h <= ih;
}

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

static const char *s_body_manifest(struct wire_r *r, struct msg *m)
{
    const char *why = "truncated";
    s_get_hash(r, m->u.manifest.scene);
    s_get_hash(r, m->u.manifest.xml);
    m->u.manifest.name = s_get_str(r, &why);
    uint32_t count = wire_get_u32(r);
    if (r->bad)
        return why;
    /* each entry takes at least 2 + 1 + 32 bytes: bound count before allocating */
    if (count > PROTO_MAX_FILES || (uint64_t)count * (2 + 1 + PROTO_HASH_SIZE) > wire_left(r))
        return "file count out of range for the bytes present";
    m->u.manifest.files = count ? xcalloc(count, sizeof *m->u.manifest.files) : NULL;
    m->u.manifest.count = count;
    for (uint32_t i = 0; i < count; i++) {
        struct msg_file *f = &m->u.manifest.files[i];
        f->path = s_get_str(r, &why);
        s_get_hash(r, f->hash);
        if (r->bad)
            return why;
        if (!msg_name_ok(f->path.p, f->path.len))
            return "a file name is empty or holds a NUL byte";
    }
    return s_has_duplicate_path(m->u.manifest.files, count) ? "a file name appears twice" : NULL;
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
    m->type = type;
    switch (type) {
    case MSG_HELLO:
        why = s_body_hello(&r, m);
        break;
    case MSG_WELCOME:
        why = s_body_welcome(&r, m);
        break;
    case MSG_CREDIT:
        why = s_body_credit(&r, m);
        break;
    case MSG_TILE:
        why = s_body_tile(&r, m);
        break;
    case MSG_BLOB:
        why = s_body_blob(&r, m);
        break;
    case MSG_RESULT:
        why = s_body_result(&r, m);
        break;
    case MSG_MANIFEST:
        why = s_body_manifest(&r, m);
        break;
    case MSG_FETCH:
    case MSG_HEARTBEAT:
    case MSG_GOODBYE:
    case MSG_ERROR:
    case MSG_LOADED:
        why = s_body_plain(&r, m);
        break;
    default:
        m->type = -1;
        return diag_set(d, DIAG_EINPUT, NULL, 0, "unknown message type %u", type);
    }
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
