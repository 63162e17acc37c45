/* tests/test_msg.c: the protocol codec against PROTOCOL.md. Every message type round-trips
 * with every field set (largest strings, tiles at the corner of the largest image, pixels of
 * known floats, manifests with path-like keys and the most files); TILE, RESULT and HELLO
 * match hand-written bytes; hostile frames (truncated at every offset, bad headers, every
 * field rule broken, 32-bit overflow of rectangles, counts that promise more than the frame
 * holds, random garbage and mutations) are rejected with DIAG_EINPUT and a message naming
 * the problem, and whatever the decoder accepts re-encodes to the same bytes (the codec is
 * canonical). msg_manifest_hash is the spec's BLAKE2b of the body after `scene`. The client
 * messages (SUBMIT ... DATA) are held to the same: SUBMIT, JOBS and the small ones match
 * hand-written bytes, each field rule is broken once in a hand-built frame, every count is
 * bounded by the bytes before anything is allocated, and msg_encode refuses (asserts) what the
 * decoder would reject. A PUT or DATA cut inside its chunk, its length fixed, is the same
 * message with a shorter chunk: those bytes run to the end of the frame. */
#include "proto/msg.h"

#include <float.h>
#include <sodium.h>
#include <stdint.h>
#include <sys/mman.h>
#include <sys/resource.h>

#include "base/xmalloc.h"
#include "tests/test.h"

#if defined(__SANITIZE_ADDRESS__)
#define TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define TEST_ASAN 1
#endif
#endif
#ifndef TEST_ASAN
#define TEST_ASAN 0
#endif

/* Byte offsets of fields inside a frame (8-byte header included), from PROTOCOL.md. */
#define OFF_LENGTH 4
#define OFF_RESULT_PIXELS 48 /* after the first packet's head */
#define OFF_BLOB_SIZE 40
#define OFF_PUT_DATA 48  /* hash, total, offset */
#define OFF_DATA_DATA 28 /* request, total, offset */

#define NSAMPLES_MAX 64

/* ---- helpers ------------------------------------------------------------------------ */

static uint64_t s_rng_state;

static void s_seed(uint64_t seed) { s_rng_state = seed; }

/* splitmix64: a fixed, seeded sequence, so every failure reproduces. */
static uint64_t s_rand(void)
{
    uint64_t z = (s_rng_state += 0x9e3779b97f4a7c15u);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9u;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebu;
    return z ^ (z >> 31);
}

static uint32_t s_below(uint32_t n) { return (uint32_t)(s_rand() % n); }

static void s_put32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static uint32_t s_f32_bits(float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    return u;
}

static struct msg_str s_strn(const char *p, size_t n)
{
    struct msg_str s = {p, (uint16_t)n};
    return s;
}

static struct msg_str s_str(const char *p) { return s_strn(p, strlen(p)); }

static void s_fill_hash(uint8_t h[PROTO_HASH_SIZE], unsigned seed)
{
    for (unsigned i = 0; i < PROTO_HASH_SIZE; i++)
        h[i] = (uint8_t)(seed * 97u + i * 37u + 0x5au);
}

/* Starts a hand-built frame: header with a length patched by s_end. */
static void s_begin(struct wire_w *w, uint8_t type)
{
    w->len = 0;
    wire_put_u16(w, PROTO_MAGIC);
    wire_put_u8(w, PROTO_VERSION);
    wire_put_u8(w, type);
    wire_put_u32(w, 0);
}

/* Sets the header's length field to the bytes that follow it. */
static void s_end(struct wire_w *w) { wire_patch_u32(w, OFF_LENGTH, (uint32_t)(w->len - 8)); }

static void s_encode(const struct msg *m, struct wire_w *w)
{
    wire_w_init(w);
    msg_encode(m, w);
}

/* Re-encodes a decoded message (a RESULT's pixels come from msg_result_pixels). */
static void s_reencode(const struct msg *m, struct wire_w *w)
{
    struct msg c = *m;
    float *px = NULL;
    if (m->type == MSG_RESULT) {
        px = xmallocarray((size_t)3 * m->u.result.w * m->u.result.h, sizeof *px);
        msg_result_pixels(m, px);
        c.u.result.pixels = px;
    }
    s_encode(&c, w);
    free(px);
}

/* A heap copy of exactly len bytes, so AddressSanitizer sees any read past the frame. */
static uint8_t *s_copy(const uint8_t *p, size_t len)
{
    uint8_t *c = xmalloc(len ? len : 1);
    if (len)
        memcpy(c, p, len);
    return c;
}

/* Decodes frame and checks it is rejected: DIAG_EINPUT returned and recorded, no message
 * type left behind, and a diagnostic containing `word` (NULL: any non-empty one). Prints
 * `what` and the diagnostic when it is not. */
static int s_rejects_in_place(const uint8_t *frame, size_t len, const char *word, const char *what)
{
    struct msg m;
    struct diag d;
    diag_clear(&d);
    int rc = msg_decode(frame, len, &m, &d);
    int ok = rc == DIAG_EINPUT && d.code == DIAG_EINPUT && m.type == -1 && d.msg[0] != '\0' &&
             (!word || strstr(d.msg, word));
    if (!ok)
        fprintf(stderr,
                "  %s (%zu bytes): rc %d, type %d, message \"%s\"; expected a rejection"
                " mentioning \"%s\"\n",
                what, len, rc, m.type, d.msg, word ? word : "");
    if (rc == 0)
        msg_release(&m);
    return ok;
}

/* The same on a heap copy of exactly len bytes (AddressSanitizer sees any overread). */
static int s_rejects(const uint8_t *frame, size_t len, const char *word, const char *what)
{
    uint8_t *copy = s_copy(frame, len);
    int ok = s_rejects_in_place(copy, len, word, what);
    free(copy);
    return ok;
}

static int s_rejects_w(const struct wire_w *w, const char *word, const char *what)
{
    return s_rejects(w->buf, w->len, word, what);
}

/* Decodes a copy of frame and checks it is accepted. */
static int s_accepts(const uint8_t *frame, size_t len, const char *what)
{
    uint8_t *copy = s_copy(frame, len);
    struct msg m;
    struct diag d;
    diag_clear(&d);
    int rc = msg_decode(copy, len, &m, &d);
    if (rc != 0)
        fprintf(stderr, "  %s: rejected: %s\n", what, d.msg);
    else
        msg_release(&m);
    free(copy);
    return rc == 0;
}

/* The decoder's contract on any bytes: a rejection is DIAG_EINPUT with a message and no
 * type; an acceptance re-encodes to the identical bytes. Sets *accepted. */
static int s_canonical(const uint8_t *frame, size_t len, int *accepted)
{
    uint8_t *copy = s_copy(frame, len);
    struct msg m;
    struct diag d;
    diag_clear(&d);
    int rc = msg_decode(copy, len, &m, &d);
    int ok;
    *accepted = rc == 0;
    if (rc == 0) {
        struct wire_w w;
        s_reencode(&m, &w);
        ok = w.len == len && memcmp(w.buf, copy, len) == 0;
        if (!ok)
            fprintf(stderr, "  accepted %s of %zu bytes re-encodes to %zu different bytes\n",
                    msg_type_name(m.type), len, w.len);
        wire_w_free(&w);
        msg_release(&m);
    } else {
        ok = rc == DIAG_EINPUT && d.code == DIAG_EINPUT && d.msg[0] && m.type == -1;
        if (!ok)
            fprintf(stderr, "  rejection of %zu bytes: rc %d, type %d, message \"%s\"\n", len, rc,
                    m.type, d.msg);
    }
    free(copy);
    return ok;
}

/* ---- sample messages: every type, every field non-trivial ---------------------------- */

static char s_long[PROTO_MAX_STRING]; /* a string of the largest legal length */
static uint8_t s_blob_bytes[1000];
static float s_pixels[3 * 5 * 3];
static float s_pixel1[3];
static float s_pixels_runs[3 * 7 * 2];
static struct msg_file s_files[7];

static struct msg_scene s_scenes[3];
static struct msg_file s_scene_files[5];
static uint8_t s_need_hashes[3 * PROTO_HASH_SIZE];
static struct msg_job s_jobs[2];
static struct msg_worker s_workers[2];
static struct msg_image s_images[3];

/* The client messages (13-23): every field non-trivial, the edges of every range. */
static int s_client_samples(struct msg *s, int n)
{
    /* SUBMIT: three scenes of 2, 0 and 3 files; a name used in two scenes is two names */
    static const char *const paths[] = {"ply/dragon.ply", "../x/mesh_1.ply", "ply/dragon.ply", "a",
                                        "mesh \xc3\xa9.ply"};
    for (int i = 0; i < 5; i++) {
        s_scene_files[i].path = s_str(paths[i]);
        s_fill_hash(s_scene_files[i].hash, 30 + (unsigned)i);
    }
    static const char *const names[] = {"dragon.xml", "empty scene.xml", "..x"};
    static const uint32_t first[] = {0, 2, 2}, count[] = {2, 0, 3};
    for (int i = 0; i < 3; i++) {
        s_fill_hash(s_scenes[i].xml, 40 + (unsigned)i);
        s_scenes[i].name = s_str(names[i]);
        s_scenes[i].first_file = first[i];
        s_scenes[i].nfiles = count[i];
    }
    s[n].type = MSG_SUBMIT;
    s[n].u.submit.request = 1;
    s_fill_hash(s[n].u.submit.token, 22);
    s[n].u.submit.name = s_str("nightly");
    s[n].u.submit.owner = s_strn(s_long, PROTO_MAX_STRING);
    s[n].u.submit.priority = PROTO_PRIORITY_MIN;
    s[n].u.submit.tile = PROTO_MAX_TILE;
    s[n].u.submit.flags = PROTO_TILE_CULL;
    s[n].u.submit.nscenes = 3;
    s[n].u.submit.nfiles = 5;
    s[n].u.submit.scenes = s_scenes;
    s[n++].u.submit.files = s_scene_files;
    s[n].type = MSG_SUBMIT; /* empty name and owner, one scene of no files */
    s[n].u.submit.request = UINT32_MAX;
    s_fill_hash(s[n].u.submit.token, 23);
    s[n].u.submit.priority = PROTO_PRIORITY_MAX;
    s[n].u.submit.tile = 1;
    s[n].u.submit.nscenes = 1;
    s[n++].u.submit.scenes = &s_scenes[1];

    for (unsigned i = 0; i < 3; i++)
        s_fill_hash(s_need_hashes + i * PROTO_HASH_SIZE, 50 + i);
    s[n].type = MSG_NEED;
    s[n].u.need.request = 2;
    s[n].u.need.count = 3;
    s[n++].u.need.hashes = s_need_hashes;
    s[n].type = MSG_NEED;
    s[n].u.need.request = 0x80000001u;
    s[n].u.need.count = 1;
    s[n++].u.need.hashes = s_need_hashes + PROTO_HASH_SIZE;

    /* PUT and DATA: chunks that end where the blob or image does (so that a byte more runs
     * past it), an empty blob, the end of an image */
    s[n].type = MSG_PUT;
    s_fill_hash(s[n].u.put.hash, 4);
    s[n].u.put.total = sizeof s_blob_bytes;
    s[n].u.put.offset = sizeof s_blob_bytes - 100;
    s[n].u.put.len = 100;
    s[n++].u.put.data = s_blob_bytes + sizeof s_blob_bytes - 100;
    s[n].type = MSG_PUT;
    s_fill_hash(s[n].u.put.hash, 5);
    s[n++].u.put.data = s_blob_bytes;
    s[n].type = MSG_PUT;
    s_fill_hash(s[n].u.put.hash, 6);
    s[n].u.put.total = PROTO_MAX_BLOB;
    s[n].u.put.offset = PROTO_MAX_BLOB - 10;
    s[n].u.put.len = 10;
    s[n++].u.put.data = s_blob_bytes;

    s[n].type = MSG_STORED;
    s_fill_hash(s[n].u.stored.hash, 4);
    s[n++].u.stored.have = 900;
    s[n].type = MSG_STORED;
    s_fill_hash(s[n].u.stored.hash, 6);
    s[n++].u.stored.have = PROTO_MAX_BLOB;
    s[n].type = MSG_STORED;
    s_fill_hash(s[n].u.stored.hash, 7);
    s[n++].u.stored.have = 0;

    static const uint8_t what[] = {PROTO_QUERY_JOBS, PROTO_QUERY_JOB, PROTO_QUERY_WORKERS,
                                   PROTO_QUERY_IMAGES};
    static const uint64_t job[] = {0, UINT64_MAX, 0, 1};
    for (int i = 0; i < 4; i++) {
        s[n].type = MSG_QUERY;
        s[n].u.query.request = 10 + (uint32_t)i;
        s[n].u.query.what = what[i];
        s[n++].u.query.job = job[i];
    }

    s_jobs[0] = (struct msg_job){.id = 12,
                                 .name = s_strn(s_long, PROTO_MAX_STRING),
                                 .owner = s_str(""),
                                 .state = PROTO_JOB_RUNNING,
                                 .priority = -7,
                                 .images_done = 0x7fffffffu,
                                 .images_failed = 0x80000000u,
                                 .images_total = UINT32_MAX,
                                 .tiles_done = 0x0000001234567890u,
                                 .tiles_total = 0x0000001234567891u,
                                 .eta_s = PROTO_NO_ETA,
                                 .submitted_us = 0x0005f0e1d2c3b4a5u,
                                 .tile = 64};
    s_jobs[1] = (struct msg_job){.id = UINT64_MAX,
                                 .name = s_str("anim"),
                                 .owner = s_str("ann@render-07"),
                                 .state = PROTO_JOB_STATE_MAX,
                                 .priority = PROTO_PRIORITY_MAX,
                                 .images_done = 3,
                                 .images_total = 3,
                                 .tiles_done = UINT64_MAX,
                                 .tiles_total = UINT64_MAX,
                                 .eta_s = 0,
                                 .submitted_us = 1,
                                 .tile = PROTO_MAX_TILE};
    s[n].type = MSG_JOBS;
    s[n].u.jobs.request = 14;
    s[n].u.jobs.count = 2;
    s[n++].u.jobs.jobs = s_jobs;
    s[n].type = MSG_JOBS; /* no jobs */
    s[n++].u.jobs.request = 15;

    s_workers[0] = (struct msg_worker){.name = s_str("render-07.farm"),
                                       .threads = PROTO_MAX_THREADS,
                                       .state = PROTO_WORKER_SILENT,
                                       .job = UINT64_MAX,
                                       .tiles_per_s = UINT32_MAX,
                                       .heard_ms = 0xfedcba98u};
    s_workers[1] =
        (struct msg_worker){.name = s_str(""), .threads = 1, .state = PROTO_WORKER_IDLE, .job = 0};
    s[n].type = MSG_WORKERS;
    s[n].u.workers.request = 16;
    s[n].u.workers.count = 2;
    s[n++].u.workers.workers = s_workers;
    s[n].type = MSG_WORKERS;
    s[n++].u.workers.request = 17;

    s_images[0] = (struct msg_image){
        .name = s_str("frame_0001.png"), .state = PROTO_IMAGE_WRITTEN, .size = UINT64_MAX};
    s_images[1] =
        (struct msg_image){.name = s_strn(s_long, PROTO_MAX_STRING), .state = PROTO_IMAGE_PENDING};
    s_images[2] = (struct msg_image){.name = s_str("x"), .state = PROTO_IMAGE_FAILED};
    s[n].type = MSG_IMAGES;
    s[n].u.images.request = 18;
    s[n].u.images.job = 12;
    s[n].u.images.count = 3;
    s[n++].u.images.images = s_images;
    s[n].type = MSG_IMAGES;
    s[n].u.images.request = 19;
    s[n++].u.images.job = UINT64_MAX;

    static const uint8_t action[] = {PROTO_ACT_PAUSE, PROTO_ACT_RESUME, PROTO_ACT_CANCEL,
                                     PROTO_ACT_PRIORITY, PROTO_ACT_PRIORITY};
    static const int32_t value[] = {0, 0, 0, PROTO_PRIORITY_MIN, PROTO_PRIORITY_MAX};
    for (int i = 0; i < 5; i++) {
        s[n].type = MSG_CONTROL;
        s[n].u.control.request = 20 + (uint32_t)i;
        s[n].u.control.job = i ? (uint64_t)i : UINT64_MAX;
        s[n].u.control.action = action[i];
        s[n++].u.control.value = value[i];
    }

    s[n].type = MSG_GET;
    s[n].u.get.request = 25;
    s[n].u.get.job = 12;
    s[n++].u.get.name = s_str("frame_0001.png");
    s[n].type = MSG_GET;
    s[n].u.get.request = 26;
    s[n].u.get.job = UINT64_MAX;
    s[n].u.get.name = s_strn(s_long, PROTO_MAX_STRING);
    s[n++].u.get.offset = UINT64_MAX;

    s[n].type = MSG_DATA;
    s[n].u.data.request = 25;
    s[n].u.data.total = sizeof s_blob_bytes;
    s[n].u.data.offset = sizeof s_blob_bytes - 100;
    s[n].u.data.len = 100;
    s[n++].u.data.data = s_blob_bytes;
    s[n].type = MSG_DATA; /* the end of the largest image */
    s[n].u.data.request = 26;
    s[n].u.data.total = UINT64_MAX;
    s[n].u.data.offset = UINT64_MAX;
    s[n++].u.data.data = s_blob_bytes;
    s[n].type = MSG_DATA;
    s[n].u.data.request = 27;
    s[n].u.data.total = UINT64_MAX;
    s[n].u.data.offset = UINT64_MAX - 100;
    s[n].u.data.len = 100;
    s[n++].u.data.data = s_blob_bytes + 1;
    return n;
}

static int s_samples(struct msg *s)
{
    int n = 0;
    memset(s, 0, NSAMPLES_MAX * sizeof *s);
    for (size_t i = 0; i < sizeof s_long; i++)
        s_long[i] = (char)('a' + i % 26);
    for (size_t i = 0; i < sizeof s_blob_bytes; i++)
        s_blob_bytes[i] = (uint8_t)(i * 131 + 7);
    for (int i = 0; i < 45; i++)
        s_pixels[i] = (float)i * 0.375f + (float)(i % 3) * 1e-3f;
    s_pixels[0] = 0.0f;
    s_pixels[1] = FLT_MIN;
    s_pixels[2] = FLT_MAX;
    s_pixels[3] = 1e-45f; /* the smallest subnormal: finite and positive */
    s_pixel1[0] = 0.0f;
    s_pixel1[1] = 65504.0f;
    s_pixel1[2] = 0.1f;
    /* 7x2 in groups of 4 (over the row end), 1, 2, 3 (a run of exactly 3), 1, 3 */
    static const uint8_t group_of[14] = {0, 0, 0, 0, 1, 2, 2, 3, 3, 3, 4, 5, 5, 5};
    for (int i = 0; i < 14; i++)
        for (int c = 0; c < 3; c++)
            s_pixels_runs[3 * i + c] = (float)group_of[i] * 0.5f + (float)c;

    /* HELLO: the widest version range, the most threads, the longest name */
    s[n].type = MSG_HELLO;
    s[n].u.hello.version_min = 1;
    s[n].u.hello.version_max = 0xffff;
    s[n].u.hello.threads = PROTO_MAX_THREADS;
    s[n++].u.hello.name = s_strn(s_long, PROTO_MAX_STRING);
    s[n].type = MSG_HELLO;
    s[n].u.hello.version_min = 3;
    s[n].u.hello.version_max = 9;
    s[n].u.hello.threads = 1;
    s[n++].u.hello.name = s_str("render-07.farm \xc3\xa9");

    s[n].type = MSG_WELCOME;
    s[n].u.welcome.version = PROTO_VERSION;
    s[n].u.welcome.heartbeat_ms = 2000;
    s[n].u.welcome.timeout_ms = 10000;
    s[n++].u.welcome.session = 0x0123456789abcdefu;
    s[n].type = MSG_WELCOME;
    s[n].u.welcome.version = PROTO_VERSION;
    s[n].u.welcome.heartbeat_ms = 1;
    s[n].u.welcome.timeout_ms = UINT32_MAX;
    s[n++].u.welcome.session = UINT64_MAX;

    s[n].type = MSG_CREDIT;
    s[n++].u.credit.tiles = 48;
    s[n].type = MSG_CREDIT;
    s[n++].u.credit.tiles = 0;

    /* TILE: the largest tile at the far corner of the largest image */
    s[n].type = MSG_TILE;
    s[n].u.tile.lease = 0xfedcba9876543210u;
    s_fill_hash(s[n].u.tile.scene, 1);
    s[n].u.tile.camera = 0xdeadbeefu;
    s[n].u.tile.x = PROTO_MAX_IMAGE_SIDE - PROTO_MAX_TILE;
    s[n].u.tile.y = PROTO_MAX_IMAGE_SIDE - PROTO_MAX_TILE;
    s[n].u.tile.w = PROTO_MAX_TILE;
    s[n].u.tile.h = PROTO_MAX_TILE;
    s[n].u.tile.image_w = PROTO_MAX_IMAGE_SIDE;
    s[n].u.tile.image_h = PROTO_MAX_IMAGE_SIDE;
    s[n++].u.tile.flags = PROTO_TILE_CULL;
    /* TILE: the 1x1 edge tile in the corner of a 33x17 image */
    s[n].type = MSG_TILE;
    s[n].u.tile.lease = (uint64_t)1 << 32 | 7;
    s_fill_hash(s[n].u.tile.scene, 2);
    s[n].u.tile.camera = 0;
    s[n].u.tile.x = 32;
    s[n].u.tile.y = 16;
    s[n].u.tile.w = 1;
    s[n].u.tile.h = 1;
    s[n].u.tile.image_w = 33;
    s[n].u.tile.image_h = 17;
    s[n++].u.tile.flags = 0;

    s[n].type = MSG_FETCH;
    s_fill_hash(s[n++].u.fetch.hash, 3);

    s[n].type = MSG_BLOB;
    s_fill_hash(s[n].u.blob.hash, 4);
    s[n].u.blob.size = sizeof s_blob_bytes;
    s[n++].u.blob.data = s_blob_bytes;
    s[n].type = MSG_BLOB;
    s_fill_hash(s[n].u.blob.hash, 5);
    s[n].u.blob.size = 0;
    s[n++].u.blob.data = s_blob_bytes;

    /* RESULT: a 5x3 tile at the far corner of the largest image, pixels of known floats */
    s[n].type = MSG_RESULT;
    s[n].u.result.lease = 0x8000000100000002u;
    s[n].u.result.x = PROTO_MAX_IMAGE_SIDE - 5;
    s[n].u.result.y = PROTO_MAX_IMAGE_SIDE - 3;
    s[n].u.result.w = 5;
    s[n].u.result.h = 3;
    s[n].u.result.rays = UINT64_MAX;
    s[n].u.result.render_us = 123456789;
    s[n++].u.result.pixels = s_pixels;
    s[n].type = MSG_RESULT;
    s[n].u.result.lease = 1;
    s[n].u.result.w = 1;
    s[n].u.result.h = 1;
    s[n].u.result.rays = 3;
    s[n].u.result.render_us = 0;
    s[n++].u.result.pixels = s_pixel1;
    s[n].type = MSG_RESULT; /* runs and literals */
    s[n].u.result.lease = 7;
    s[n].u.result.x = 100;
    s[n].u.result.w = 7;
    s[n].u.result.h = 2;
    s[n].u.result.rays = 14;
    s[n].u.result.render_us = 1;
    s[n++].u.result.pixels = s_pixels_runs;

    s[n++].type = MSG_HEARTBEAT;

    s[n].type = MSG_GOODBYE;
    s[n++].u.goodbye.reason = s_str("job done");
    s[n].type = MSG_GOODBYE;
    s[n++].u.goodbye.reason = s_strn(s_long, PROTO_MAX_STRING);
    s[n].type = MSG_GOODBYE;
    s[n++].u.goodbye.reason = s_str("");

    s[n].type = MSG_ERROR;
    s[n].u.error.lease = 0;
    s[n].u.error.code = (uint32_t)-DIAG_ENOENT;
    s[n++].u.error.text = s_str("unknown blob");
    s[n].type = MSG_ERROR;
    s[n].u.error.lease = UINT64_MAX;
    s[n].u.error.code = 0xdeadbeefu; /* unknown codes are allowed */
    s[n++].u.error.text = s_strn(s_long, PROTO_MAX_STRING);

    /* MANIFEST: names are lookup keys, so "../x/mesh_1.ply" is as good as any */
    static const char *const names[] = {"ply/dragon.ply",
                                        "../x/mesh_1.ply",
                                        "../windmill/mesh_1.ply",
                                        "a",
                                        "A",
                                        "mesh \xc3\xa9t\xc3\xa9.ply"};
    for (int i = 0; i < 6; i++) {
        s_files[i].path = s_str(names[i]);
        s_fill_hash(s_files[i].hash, 10 + (unsigned)i);
    }
    s_files[6].path = s_strn(s_long, PROTO_MAX_STRING);
    s_fill_hash(s_files[6].hash, 16);
    s[n].type = MSG_MANIFEST;
    s_fill_hash(s[n].u.manifest.scene, 6);
    s_fill_hash(s[n].u.manifest.xml, 7);
    s[n].u.manifest.name = s_str("scenes/dragon/dragon.xml");
    s[n].u.manifest.count = 7;
    s[n++].u.manifest.files = s_files;
    s[n].type = MSG_MANIFEST;
    s_fill_hash(s[n].u.manifest.scene, 8);
    s_fill_hash(s[n].u.manifest.xml, 9);
    s[n].u.manifest.name = s_str("");
    s[n].u.manifest.count = 0;
    s[n++].u.manifest.files = NULL;

    s[n].type = MSG_LOADED;
    s_fill_hash(s[n].u.loaded.scene, 20);
    s[n].u.loaded.build_us = UINT32_MAX;
    s[n++].u.loaded.triangles = 0x0000123456789abcu;
    s[n].type = MSG_LOADED;
    s_fill_hash(s[n].u.loaded.scene, 21);
    s[n].u.loaded.build_us = 0;
    s[n++].u.loaded.triangles = 0;

    n = s_client_samples(s, n);
    if (n > NSAMPLES_MAX)
        abort();
    return n;
}

static void s_check_str(struct msg_str want, struct msg_str got)
{
    CHECK_INT(got.len, want.len);
    if (got.len == want.len && want.len)
        CHECK(got.p && memcmp(got.p, want.p, want.len) == 0);
}

#define CHECK_HASH(a, b) CHECK(memcmp((a), (b), PROTO_HASH_SIZE) == 0)

static void s_check_bytes(const uint8_t *want, const uint8_t *got, size_t n)
{
    if (n)
        CHECK(got && memcmp(got, want, n) == 0);
}

/* The decoded SUBMIT: the same scenes, each with the same files in the same order. */
static void s_check_submit(const struct msg *want, const struct msg *got)
{
    CHECK_INT(got->u.submit.request, want->u.submit.request);
    CHECK_HASH(got->u.submit.token, want->u.submit.token);
    s_check_str(want->u.submit.name, got->u.submit.name);
    s_check_str(want->u.submit.owner, got->u.submit.owner);
    CHECK_INT(got->u.submit.priority, want->u.submit.priority);
    CHECK_INT(got->u.submit.tile, want->u.submit.tile);
    CHECK_INT(got->u.submit.flags, want->u.submit.flags);
    CHECK_INT(got->u.submit.nscenes, want->u.submit.nscenes);
    CHECK_INT(got->u.submit.nfiles, want->u.submit.nfiles);
    if (got->u.submit.nscenes != want->u.submit.nscenes)
        return;
    uint32_t next = 0; /* decoded, the files lie scene after scene */
    for (uint32_t i = 0; i < want->u.submit.nscenes; i++) {
        const struct msg_scene *ws = &want->u.submit.scenes[i], *gs = &got->u.submit.scenes[i];
        CHECK_HASH(gs->xml, ws->xml);
        s_check_str(ws->name, gs->name);
        CHECK_INT(gs->nfiles, ws->nfiles);
        CHECK_INT(gs->first_file, next);
        if (gs->nfiles != ws->nfiles || (uint64_t)next + gs->nfiles > got->u.submit.nfiles)
            return;
        for (uint32_t k = 0; k < ws->nfiles; k++) {
            const struct msg_file *wf = &want->u.submit.files[ws->first_file + k];
            const struct msg_file *gf = &got->u.submit.files[gs->first_file + k];
            s_check_str(wf->path, gf->path);
            CHECK_HASH(gf->hash, wf->hash);
        }
        next += gs->nfiles;
    }
}

static void s_check_job(const struct msg_job *want, const struct msg_job *got)
{
    CHECK(got->id == want->id);
    s_check_str(want->name, got->name);
    s_check_str(want->owner, got->owner);
    CHECK_INT(got->state, want->state);
    CHECK_INT(got->priority, want->priority);
    CHECK_INT(got->images_done, want->images_done);
    CHECK_INT(got->images_failed, want->images_failed);
    CHECK_INT(got->images_total, want->images_total);
    CHECK(got->tiles_done == want->tiles_done);
    CHECK(got->tiles_total == want->tiles_total);
    CHECK_INT(got->eta_s, want->eta_s);
    CHECK(got->submitted_us == want->submitted_us);
    CHECK_INT(got->tile, want->tile);
}

static void s_check_lists(const struct msg *want, const struct msg *got)
{
    switch (want->type) {
    case MSG_JOBS:
        CHECK_INT(got->u.jobs.request, want->u.jobs.request);
        CHECK_INT(got->u.jobs.count, want->u.jobs.count);
        for (uint32_t i = 0; i < want->u.jobs.count && i < got->u.jobs.count; i++)
            s_check_job(&want->u.jobs.jobs[i], &got->u.jobs.jobs[i]);
        break;
    case MSG_WORKERS:
        CHECK_INT(got->u.workers.request, want->u.workers.request);
        CHECK_INT(got->u.workers.count, want->u.workers.count);
        for (uint32_t i = 0; i < want->u.workers.count && i < got->u.workers.count; i++) {
            const struct msg_worker *a = &want->u.workers.workers[i],
                                    *b = &got->u.workers.workers[i];
            s_check_str(a->name, b->name);
            CHECK_INT(b->threads, a->threads);
            CHECK_INT(b->state, a->state);
            CHECK(b->job == a->job);
            CHECK_INT(b->tiles_per_s, a->tiles_per_s);
            CHECK_INT(b->heard_ms, a->heard_ms);
        }
        break;
    default: /* IMAGES */
        CHECK_INT(got->u.images.request, want->u.images.request);
        CHECK(got->u.images.job == want->u.images.job);
        CHECK_INT(got->u.images.count, want->u.images.count);
        for (uint32_t i = 0; i < want->u.images.count && i < got->u.images.count; i++) {
            const struct msg_image *a = &want->u.images.images[i], *b = &got->u.images.images[i];
            s_check_str(a->name, b->name);
            CHECK_INT(b->state, a->state);
            CHECK(b->size == a->size);
        }
        break;
    }
}

/* The client messages without lists. */
static void s_check_client(const struct msg *want, const struct msg *got)
{
    switch (want->type) {
    case MSG_NEED:
        CHECK_INT(got->u.need.request, want->u.need.request);
        CHECK_INT(got->u.need.count, want->u.need.count);
        if (got->u.need.count == want->u.need.count)
            s_check_bytes(want->u.need.hashes, got->u.need.hashes,
                          (size_t)want->u.need.count * PROTO_HASH_SIZE);
        break;
    case MSG_PUT:
        CHECK_HASH(got->u.put.hash, want->u.put.hash);
        CHECK_INT(got->u.put.total, want->u.put.total);
        CHECK_INT(got->u.put.offset, want->u.put.offset);
        CHECK_INT(got->u.put.len, want->u.put.len);
        if (got->u.put.len == want->u.put.len)
            s_check_bytes(want->u.put.data, got->u.put.data, want->u.put.len);
        break;
    case MSG_STORED:
        CHECK_HASH(got->u.stored.hash, want->u.stored.hash);
        CHECK_INT(got->u.stored.have, want->u.stored.have);
        break;
    case MSG_QUERY:
        CHECK_INT(got->u.query.request, want->u.query.request);
        CHECK_INT(got->u.query.what, want->u.query.what);
        CHECK(got->u.query.job == want->u.query.job);
        break;
    case MSG_CONTROL:
        CHECK_INT(got->u.control.request, want->u.control.request);
        CHECK(got->u.control.job == want->u.control.job);
        CHECK_INT(got->u.control.action, want->u.control.action);
        CHECK_INT(got->u.control.value, want->u.control.value);
        break;
    case MSG_GET:
        CHECK_INT(got->u.get.request, want->u.get.request);
        CHECK(got->u.get.job == want->u.get.job);
        s_check_str(want->u.get.name, got->u.get.name);
        CHECK(got->u.get.offset == want->u.get.offset);
        break;
    default: /* DATA */
        CHECK_INT(got->u.data.request, want->u.data.request);
        CHECK(got->u.data.total == want->u.data.total);
        CHECK(got->u.data.offset == want->u.data.offset);
        CHECK_INT(got->u.data.len, want->u.data.len);
        if (got->u.data.len == want->u.data.len)
            s_check_bytes(want->u.data.data, got->u.data.data, want->u.data.len);
        break;
    }
}

/* Every field of a decoded message equals the one that was encoded. */
static void s_check_same(const struct msg *want, const struct msg *got)
{
    CHECK_INT(got->type, want->type);
    if (got->type != want->type)
        return;
    switch (want->type) {
    case MSG_HELLO:
        CHECK_INT(got->u.hello.version_min, want->u.hello.version_min);
        CHECK_INT(got->u.hello.version_max, want->u.hello.version_max);
        CHECK_INT(got->u.hello.threads, want->u.hello.threads);
        s_check_str(want->u.hello.name, got->u.hello.name);
        break;
    case MSG_WELCOME:
        CHECK_INT(got->u.welcome.version, want->u.welcome.version);
        CHECK_INT(got->u.welcome.heartbeat_ms, want->u.welcome.heartbeat_ms);
        CHECK_INT(got->u.welcome.timeout_ms, want->u.welcome.timeout_ms);
        CHECK(got->u.welcome.session == want->u.welcome.session);
        break;
    case MSG_CREDIT:
        CHECK_INT(got->u.credit.tiles, want->u.credit.tiles);
        break;
    case MSG_TILE:
        CHECK(got->u.tile.lease == want->u.tile.lease);
        CHECK_HASH(got->u.tile.scene, want->u.tile.scene);
        CHECK_INT(got->u.tile.camera, want->u.tile.camera);
        CHECK_INT(got->u.tile.x, want->u.tile.x);
        CHECK_INT(got->u.tile.y, want->u.tile.y);
        CHECK_INT(got->u.tile.w, want->u.tile.w);
        CHECK_INT(got->u.tile.h, want->u.tile.h);
        CHECK_INT(got->u.tile.image_w, want->u.tile.image_w);
        CHECK_INT(got->u.tile.image_h, want->u.tile.image_h);
        CHECK_INT(got->u.tile.flags, want->u.tile.flags);
        break;
    case MSG_FETCH:
        CHECK_HASH(got->u.fetch.hash, want->u.fetch.hash);
        break;
    case MSG_BLOB:
        CHECK_HASH(got->u.blob.hash, want->u.blob.hash);
        CHECK_INT(got->u.blob.size, want->u.blob.size);
        if (got->u.blob.size == want->u.blob.size && want->u.blob.size)
            CHECK(got->u.blob.data &&
                  memcmp(got->u.blob.data, want->u.blob.data, want->u.blob.size) == 0);
        break;
    case MSG_RESULT: {
        CHECK(got->u.result.lease == want->u.result.lease);
        CHECK_INT(got->u.result.x, want->u.result.x);
        CHECK_INT(got->u.result.y, want->u.result.y);
        CHECK_INT(got->u.result.w, want->u.result.w);
        CHECK_INT(got->u.result.h, want->u.result.h);
        CHECK(got->u.result.rays == want->u.result.rays);
        CHECK_INT(got->u.result.render_us, want->u.result.render_us);
        if (got->u.result.w != want->u.result.w || got->u.result.h != want->u.result.h)
            break;
        size_t n = (size_t)3 * want->u.result.w * want->u.result.h;
        float *px = xmallocarray(n, sizeof *px);
        msg_result_pixels(got, px);
        for (size_t i = 0; i < n; i++)
            if (s_f32_bits(px[i]) != s_f32_bits(want->u.result.pixels[i])) {
                fprintf(stderr, "  pixel float %zu: %.9g, sent %.9g\n", i, (double)px[i],
                        (double)want->u.result.pixels[i]);
                CHECK(!"pixels differ");
                break;
            }
        free(px);
        break;
    }
    case MSG_HEARTBEAT:
        break;
    case MSG_GOODBYE:
        s_check_str(want->u.goodbye.reason, got->u.goodbye.reason);
        break;
    case MSG_ERROR:
        CHECK(got->u.error.lease == want->u.error.lease);
        CHECK_INT(got->u.error.code, want->u.error.code);
        s_check_str(want->u.error.text, got->u.error.text);
        break;
    case MSG_MANIFEST:
        CHECK_HASH(got->u.manifest.scene, want->u.manifest.scene);
        CHECK_HASH(got->u.manifest.xml, want->u.manifest.xml);
        s_check_str(want->u.manifest.name, got->u.manifest.name);
        CHECK_INT(got->u.manifest.count, want->u.manifest.count);
        if (got->u.manifest.count != want->u.manifest.count)
            break;
        for (uint32_t i = 0; i < want->u.manifest.count; i++) {
            s_check_str(want->u.manifest.files[i].path, got->u.manifest.files[i].path);
            CHECK_HASH(got->u.manifest.files[i].hash, want->u.manifest.files[i].hash);
        }
        break;
    case MSG_LOADED:
        CHECK_HASH(got->u.loaded.scene, want->u.loaded.scene);
        CHECK_INT(got->u.loaded.build_us, want->u.loaded.build_us);
        CHECK(got->u.loaded.triangles == want->u.loaded.triangles);
        break;
    case MSG_SUBMIT:
        s_check_submit(want, got);
        break;
    case MSG_JOBS:
    case MSG_WORKERS:
    case MSG_IMAGES:
        s_check_lists(want, got);
        break;
    case MSG_NEED:
    case MSG_PUT:
    case MSG_STORED:
    case MSG_QUERY:
    case MSG_CONTROL:
    case MSG_GET:
    case MSG_DATA:
        s_check_client(want, got);
        break;
    default:
        CHECK(!"unexpected type");
    }
}

/* encode -> decode (from an exact-size copy and from an odd address) -> every field equal,
 * header bytes as the spec says, and the decoded message re-encodes to the same bytes. */
static void s_round_trip(const struct msg *s, const char *what)
{
    int before = test_failures_in_this_test;
    struct wire_w w;
    s_encode(s, &w);
    REQUIRE(w.len >= 8);
    CHECK_INT(w.buf[0], 0x54);
    CHECK_INT(w.buf[1], 0x53);
    CHECK_INT(w.buf[2], PROTO_VERSION);
    CHECK_INT(w.buf[3], s->type);
    CHECK_INT((uint32_t)w.buf[4] | (uint32_t)w.buf[5] << 8 | (uint32_t)w.buf[6] << 16 |
                  (uint32_t)w.buf[7] << 24,
              w.len - 8);
    for (int odd = 0; odd < 2; odd++) {
        uint8_t *block = xmalloc(w.len + (size_t)odd);
        uint8_t *f = block + odd;
        memcpy(f, w.buf, w.len);
        struct msg m;
        struct diag d;
        diag_clear(&d);
        int rc = msg_decode(f, w.len, &m, &d);
        if (rc)
            fprintf(stderr, "  rejected: %s\n", d.msg);
        CHECK_INT(rc, 0);
        if (rc == 0) {
            s_check_same(s, &m);
            if (m.type == MSG_BLOB) /* zero-copy: the bytes stay in the frame */
                CHECK(m.u.blob.data == f + 8 + PROTO_HASH_SIZE + 4);
            if (m.type == MSG_NEED)
                CHECK(m.u.need.hashes == f + 8 + 8);
            if (m.type == MSG_PUT)
                CHECK(m.u.put.data == f + OFF_PUT_DATA);
            if (m.type == MSG_DATA)
                CHECK(m.u.data.data == f + OFF_DATA_DATA);
            struct wire_w w2;
            s_reencode(&m, &w2);
            CHECK(w2.len == w.len && memcmp(w2.buf, w.buf, w.len) == 0);
            wire_w_free(&w2);
            msg_release(&m);
        }
        free(block);
    }
    wire_w_free(&w);
    if (test_failures_in_this_test != before)
        fprintf(stderr, "  ... in the round trip of %s\n", what);
}

TEST(msg_round_trips_every_type_with_every_field_set)
{
    struct msg s[NSAMPLES_MAX];
    int n = s_samples(s), seen[256] = {0};
    for (int i = 0; i < n; i++) {
        char what[64];
        snprintf(what, sizeof what, "sample %d (%s)", i, msg_type_name(s[i].type));
        s_round_trip(&s[i], what);
        seen[s[i].type] = 1;
    }
#define S_X_SEEN(name, value, text) CHECK(seen[value]);
    MSG_TYPES(S_X_SEEN)
#undef S_X_SEEN
}

TEST(msg_round_trips_manifest_with_the_most_files)
{
    struct msg_file *f = xcalloc(PROTO_MAX_FILES, sizeof *f);
    char *names = xmalloc((size_t)PROTO_MAX_FILES * 32);
    for (uint32_t i = 0; i < PROTO_MAX_FILES; i++) {
        char *p = names + (size_t)i * 32;
        /* same length for all, so the duplicate check really compares bytes */
        int len = snprintf(p, 32, "../m/%05u.ply", i);
        f[i].path = s_strn(p, (size_t)len);
        s_fill_hash(f[i].hash, i);
    }
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_MANIFEST;
    s_fill_hash(m.u.manifest.scene, 1);
    s_fill_hash(m.u.manifest.xml, 2);
    m.u.manifest.name = s_str("big.xml");
    m.u.manifest.count = PROTO_MAX_FILES;
    m.u.manifest.files = f;
    s_round_trip(&m, "MANIFEST of 65536 files");

    /* the same with the last name equal to the first: a duplicate far apart */
    f[PROTO_MAX_FILES - 1].path = f[0].path;
    struct wire_w w;
    s_encode(&m, &w);
    CHECK(s_rejects_w(&w, "twice", "65536 files, first and last the same"));
    wire_w_free(&w);
    free(names);
    free(f);
}

/* m encodes to exactly the n bytes of want, and want decodes to m's fields. */
static void s_check_layout(const struct msg *m, const uint8_t *want, size_t n)
{
    struct wire_w w;
    s_encode(m, &w);
    CHECK_INT(w.len, n);
    CHECK(w.len == n && memcmp(w.buf, want, n) == 0);
    wire_w_free(&w);
    struct msg got;
    struct diag d;
    diag_clear(&d);
    REQUIRE(msg_decode(want, n, &got, &d) == 0);
    s_check_same(m, &got);
    msg_release(&got);
}

TEST(msg_tile_has_the_exact_byte_layout)
{
    static const uint8_t want[] = {
        0x54, 0x53, 0x02, 0x04, 0x48, 0x00, 0x00, 0x00,             /* header: TILE, 72 */
        0x88, 0x77, 0x66, 0x55, 0x44, 0x33, 0x22, 0x11,             /* lease */
        0xa0, 0xa1, 0xa2, 0xa3, 0xa4, 0xa5, 0xa6, 0xa7, 0xa8, 0xa9, /* scene hash */
        0xaa, 0xab, 0xac, 0xad, 0xae, 0xaf, 0xb0, 0xb1, 0xb2, 0xb3, /* */
        0xb4, 0xb5, 0xb6, 0xb7, 0xb8, 0xb9, 0xba, 0xbb, 0xbc, 0xbd, /* */
        0xbe, 0xbf,                                                 /* */
        0x03, 0x00, 0x00, 0x00,                                     /* camera 3 */
        0x00, 0x01, 0x00, 0x00,                                     /* x 256 */
        0x20, 0x00, 0x00, 0x00,                                     /* y 32 */
        0x40, 0x00, 0x00, 0x00,                                     /* w 64 */
        0x30, 0x00, 0x00, 0x00,                                     /* h 48 */
        0x80, 0x07, 0x00, 0x00,                                     /* image_w 1920 */
        0x38, 0x04, 0x00, 0x00,                                     /* image_h 1080 */
        0x01, 0x00, 0x00, 0x00,                                     /* flags CULL */
    };
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_TILE;
    m.u.tile.lease = 0x1122334455667788u;
    for (int i = 0; i < PROTO_HASH_SIZE; i++)
        m.u.tile.scene[i] = (uint8_t)(0xa0 + i);
    m.u.tile.camera = 3;
    m.u.tile.x = 256;
    m.u.tile.y = 32;
    m.u.tile.w = 64;
    m.u.tile.h = 48;
    m.u.tile.image_w = 1920;
    m.u.tile.image_h = 1080;
    m.u.tile.flags = PROTO_TILE_CULL;
    s_check_layout(&m, want, sizeof want);
}

TEST(msg_result_has_the_exact_byte_layout)
{
    static const uint8_t want[] = {
        0x54, 0x53, 0x02, 0x07, 0x40, 0x00, 0x00, 0x00, /* header: RESULT, 64 */
        0x03, 0x00, 0x00, 0x00, 0x05, 0x00, 0x00, 0x00, /* lease 5 << 32 | 3 */
        0x0a, 0x00, 0x00, 0x00,                         /* x 10 */
        0x14, 0x00, 0x00, 0x00,                         /* y 20 */
        0x02, 0x00, 0x00, 0x00,                         /* w 2 */
        0x01, 0x00, 0x00, 0x00,                         /* h 1 */
        0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01, /* rays */
        0xe8, 0x03, 0x00, 0x00,                         /* render_us 1000 */
        0x02, 0x00, 0x00, 0x00,                         /* a literal of 2 pixels */
        0x00, 0x00, 0x00, 0x00,                         /* 0.0 */
        0x00, 0x00, 0x80, 0x3f,                         /* 1.0 */
        0x00, 0x00, 0x00, 0x3f,                         /* 0.5 */
        0x00, 0x00, 0x00, 0x40,                         /* 2.0 */
        0x00, 0x00, 0x80, 0x3e,                         /* 0.25 */
        0x00, 0x00, 0xc8, 0x42,                         /* 100.0 */
    };
    static const float px[6] = {0.0f, 1.0f, 0.5f, 2.0f, 0.25f, 100.0f};
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_RESULT;
    m.u.result.lease = (uint64_t)5 << 32 | 3;
    m.u.result.x = 10;
    m.u.result.y = 20;
    m.u.result.w = 2;
    m.u.result.h = 1;
    m.u.result.rays = 0x0102030405060708u;
    m.u.result.render_us = 1000;
    m.u.result.pixels = px;
    s_check_layout(&m, want, sizeof want);
}

/* A run and a literal, byte by byte: P P P Q is a run of 3 and a literal of 1. */
TEST(msg_result_run_has_the_exact_byte_layout)
{
    static const uint8_t want[] = {
        0x54, 0x53, 0x02, 0x07, 0x44, 0x00, 0x00, 0x00, /* header: RESULT, 68 */
        0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, /* lease 1 */
        0x00, 0x00, 0x00, 0x00,                         /* x 0 */
        0x00, 0x00, 0x00, 0x00,                         /* y 0 */
        0x04, 0x00, 0x00, 0x00,                         /* w 4 */
        0x01, 0x00, 0x00, 0x00,                         /* h 1 */
        0x02, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, /* rays 2 */
        0x07, 0x00, 0x00, 0x00,                         /* render_us 7 */
        0x03, 0x00, 0x00, 0x80,                         /* a run of 3 pixels */
        0x00, 0x00, 0x80, 0x3f,                         /* 1.0 */
        0x00, 0x00, 0x00, 0x3f,                         /* 0.5 */
        0x00, 0x00, 0x00, 0x00,                         /* 0.0 */
        0x01, 0x00, 0x00, 0x00,                         /* a literal of 1 pixel */
        0x00, 0x00, 0x00, 0x40,                         /* 2.0 */
        0x00, 0x00, 0x80, 0x3e,                         /* 0.25 */
        0x00, 0x00, 0xc8, 0x42,                         /* 100.0 */
    };
    static const float px[12] = {1.0f, 0.5f, 0.0f, 1.0f, 0.5f,  0.0f,
                                 1.0f, 0.5f, 0.0f, 2.0f, 0.25f, 100.0f};
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_RESULT;
    m.u.result.lease = 1;
    m.u.result.w = 4;
    m.u.result.h = 1;
    m.u.result.rays = 2;
    m.u.result.render_us = 7;
    m.u.result.pixels = px;
    s_check_layout(&m, want, sizeof want);
}

/* The bytes the canonical encoding of n pixels takes, from its definition: maximal groups of
 * equal neighbours, a group of 3 or more a run (head + 1 pixel), the groups between runs one
 * literal (head + its pixels). */
static size_t s_packets_size(const float *px, uint32_t n)
{
    size_t size = 0;
    int in_literal = 0;
    for (uint32_t i = 0; i < n;) {
        uint32_t j = i + 1;
        while (j < n && memcmp(px + 3 * (size_t)j, px + 3 * (size_t)i, 12) == 0)
            j++;
        if (j - i >= 3) {
            size += 4 + 12;
            in_literal = 0;
        } else {
            size += (in_literal ? 0 : 4) + 12 * (size_t)(j - i);
            in_literal = 1;
        }
        i = j;
    }
    return size;
}

/* Random tiles of a few colours in groups of random lengths (runs across rows, runs of exactly
 * 3, pairs, singles, -0 beside +0): each decodes to the same bits (at once, and read in
 * pieces of any size with msg_pixels_read), re-encodes to the same bytes, and takes exactly the
 * canonical encoding's size, within msg_encode_bound. */
TEST(msg_result_pixels_round_trip_through_runs_and_literals)
{
    static const uint32_t palette[][3] = {
        {0x00000000u, 0x00000000u, 0x00000000u}, {0x80000000u, 0x00000000u, 0x00000000u},
        {0x3f800000u, 0x3f000000u, 0x3e800000u}, {0x00000001u, 0x7f7fffffu, 0x3f800000u},
        {0x3f800000u, 0x3f000000u, 0x3e800001u},
    };
    s_seed(795);
    int bad = 0;
    size_t total_raw = 0, total_packed = 0;
    for (int t = 0; t < 3000 && !bad; t++) {
        uint32_t w = 1 + (uint32_t)(s_rand() % 40), h = 1 + (uint32_t)(s_rand() % 12);
        uint32_t n = w * h, maxrun = 1 + (uint32_t)(s_rand() % 9);
        float *px = xmallocarray((size_t)3 * n, sizeof *px);
        for (uint32_t i = 0; i < n;) {
            uint32_t c = (uint32_t)(s_rand() % 5), len = 1 + (uint32_t)(s_rand() % maxrun);
            for (uint32_t k = 0; k < len && i < n; k++, i++)
                memcpy(px + 3 * (size_t)i, palette[c], 12);
        }
        struct msg m;
        memset(&m, 0, sizeof m);
        m.type = MSG_RESULT;
        m.u.result.lease = (uint64_t)t << 32 | 1;
        m.u.result.w = w;
        m.u.result.h = h;
        m.u.result.pixels = px;
        struct wire_w e;
        s_encode(&m, &e);
        int accepted = 0;
        bad |= !s_canonical(e.buf, e.len, &accepted) || !accepted;
        bad |= e.len != 8 + 36 + s_packets_size(px, n);
        bad |= e.len > msg_encode_bound(&m); /* what link_send sizes its buffer by */
        struct msg got;
        struct diag d;
        diag_clear(&d);
        if (msg_decode(e.buf, e.len, &got, &d) == 0) {
            float *back = xmallocarray((size_t)3 * n, sizeof *back);
            msg_result_pixels(&got, back);
            bad |= memcmp(back, px, (size_t)12 * n) != 0;
            /* and read in pieces of any size (a row, or across rows and packets) */
            memset(back, 0xff, (size_t)12 * n);
            struct msg_pixels rd;
            msg_pixels_begin(&got, &rd);
            for (uint32_t i = 0; i < n;) {
                uint32_t k = t % 2 ? w : 1 + (uint32_t)(s_rand() % 13);
                k = k < n - i ? k : n - i;
                msg_pixels_read(&rd, back + 3 * (size_t)i, k);
                i += k;
            }
            bad |= memcmp(back, px, (size_t)12 * n) != 0;
            free(back);
            msg_release(&got);
        } else {
            bad = 1;
        }
        if (bad)
            fprintf(stderr, "  tile %d: %ux%u, %zu bytes (%s)\n", t, w, h, e.len, d.msg);
        total_raw += 12 * (size_t)n;
        total_packed += e.len - 44;
        wire_w_free(&e);
        free(px);
    }
    CHECK(!bad);
    CHECK(total_packed < total_raw); /* runs of these tiles pay for the heads */
    /* a uniform 64x64 tile is one run */
    static float one[3 * 64 * 64];
    for (size_t i = 0; i < sizeof one / sizeof *one; i++)
        one[i] = 0.25f;
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_RESULT;
    m.u.result.w = m.u.result.h = 64;
    m.u.result.pixels = one;
    struct wire_w e;
    s_encode(&m, &e);
    CHECK_INT(e.len, 8 + 36 + 4 + 12);
    wire_w_free(&e);
}

/* A w x h RESULT at (0, 0) whose pixel data is the given words. */
static void s_result_words(struct wire_w *w, uint32_t rw, uint32_t rh, const uint32_t *words,
                           size_t n)
{
    s_begin(w, MSG_RESULT);
    wire_put_u64(w, (uint64_t)1 << 32);
    wire_put_u32(w, 0);
    wire_put_u32(w, 0);
    wire_put_u32(w, rw);
    wire_put_u32(w, rh);
    wire_put_u64(w, 0);
    wire_put_u32(w, 0);
    for (size_t i = 0; i < n; i++)
        wire_put_u32(w, words[i]);
    s_end(w);
}

#define PK_RUN(n) (PROTO_RUN_BIT | (n))
#define PK_LIT(n) (n)
#define PA 0x3f800000u, 0x3f800000u, 0x3f800000u /* pixel (1, 1, 1) */
#define PB 0x40000000u, 0x3f800000u, 0x3f800000u /* (2, 1, 1) */
#define PC 0x40400000u, 0x3f800000u, 0x3f800000u /* (3, 1, 1) */
#define PNAN 0x7fc00000u, 0x3f800000u, 0x3f800000u

/* Packets: what the encoder writes is accepted, and each rule of the canonical form, the pixel
 * count and the float rule is enforced with a message naming it. */
TEST(msg_result_packets_follow_the_rules)
{
    static const struct {
        uint32_t w, h;
        uint32_t words[24];
        size_t n;
        const char *word; /* NULL: accepted (and canonical) */
    } cases[] = {
        {4, 1, {PK_RUN(3), PA, PK_LIT(1), PB}, 8, NULL},
        {4, 1, {PK_LIT(1), PA, PK_RUN(3), PB}, 8, NULL},
        {4, 1, {PK_LIT(4), PA, PB, PA, PB}, 13, NULL},
        {4, 1, {PK_LIT(4), PA, PA, PB, PB}, 13, NULL},
        {4, 2, {PK_RUN(8), PA}, 4, NULL}, /* a run goes on across rows */
        {6, 1, {PK_RUN(3), PA, PK_RUN(3), PB}, 8, NULL},
        {4, 1, {PK_LIT(0), PK_RUN(4), PA}, 5, "0 pixels"},
        {4, 1, {PK_RUN(0), PA, PK_RUN(4), PA}, 8, "0 pixels"},
        {4, 1, {PK_RUN(2), PA, PK_LIT(2), PB, PC}, 11, "shorter than 3"},
        {4, 1, {PK_RUN(1), PA, PK_LIT(3), PB, PC, PB}, 14, "shorter than 3"},
        {4, 1, {PK_LIT(2), PA, PB, PK_LIT(2), PA, PB}, 14, "two literal"},
        {4, 1, {PK_LIT(4), PA, PA, PA, PB}, 13, "three equal"},
        {4, 1, {PK_LIT(4), PB, PA, PA, PA}, 13, "three equal"},
        {4, 1, {PK_RUN(3), PA, PK_LIT(1), PA}, 8, "either side"},
        {4, 1, {PK_LIT(1), PA, PK_RUN(3), PA}, 8, "either side"},
        {6, 1, {PK_RUN(3), PA, PK_RUN(3), PA}, 8, "either side"},
        {5, 1, {PK_LIT(2), PB, PA, PK_RUN(3), PA}, 11, "either side"},
        {4, 1, {PK_RUN(5), PA}, 4, "more pixels"},
        {4, 1, {PK_LIT(0x7fffffffu), PA}, 4, "more pixels"},
        {4, 1, {PK_RUN(3), PA}, 4, "ends before"},
        {4, 1, {PK_RUN(4), PA, 0}, 5, "bytes after"},
        {4, 1, {PK_RUN(4), PNAN}, 4, "not finite"},
        {4, 1, {PK_LIT(1), PNAN, PK_RUN(3), PA}, 8, "not finite"},
        {4, 1, {PK_LIT(3), PA, PB}, 7, "ends inside"},
        {4, 1, {PK_RUN(4), 0x3f800000u}, 2, "ends inside"},
        {4, 1, {0}, 0, "ends before"},
    };
    struct wire_w w;
    wire_w_init(&w);
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        s_result_words(&w, cases[k].w, cases[k].h, cases[k].words, cases[k].n);
        char what[64];
        snprintf(what, sizeof what, "packet case %zu", k);
        if (cases[k].word) {
            CHECK(s_rejects_w(&w, cases[k].word, what));
        } else {
            int accepted = 0;
            CHECK(s_accepts(w.buf, w.len, what));
            CHECK(s_canonical(w.buf, w.len, &accepted) && accepted);
        }
    }
    wire_w_free(&w);
}

#undef PK_RUN
#undef PK_LIT
#undef PA
#undef PB
#undef PC
#undef PNAN

TEST(msg_hello_has_the_exact_byte_layout)
{
    static const uint8_t want[] = {
        0x54, 0x53, 0x02, 0x01, 0x0c, 0x00, 0x00, 0x00, /* header: HELLO, 12 */
        0x01, 0x00, 0x02, 0x00,                         /* versions 1..2 */
        0x08, 0x00, 0x00, 0x00,                         /* threads 8 */
        0x02, 0x00, 0x61, 0x62,                         /* name "ab" */
    };
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_HELLO;
    m.u.hello.version_min = 1;
    m.u.hello.version_max = 2;
    m.u.hello.threads = 8;
    m.u.hello.name = s_str("ab");
    struct wire_w w;
    s_encode(&m, &w);
    CHECK(w.len == sizeof want && memcmp(w.buf, want, sizeof want) == 0);
    wire_w_free(&w);
}

/* ---- hostile frames ------------------------------------------------------------------ */

/* Where the bytes of a PUT's or DATA's chunk begin (they run to the end of the frame), else 0. */
static size_t s_chunk_at(int type)
{
    return type == MSG_PUT ? OFF_PUT_DATA : type == MSG_DATA ? OFF_DATA_DATA : 0;
}

/* A frame cut inside a PUT's or DATA's chunk, its length field fixed, is the same message with
 * a shorter chunk (the chunk is what the frame holds after the fixed fields): the bare prefix
 * is still rejected by the length field, as for every type. */
static void s_check_shorter_chunk(const struct msg *s, const uint8_t *frame, size_t len)
{
    uint8_t *p = s_copy(frame, len);
    s_put32(p + OFF_LENGTH, (uint32_t)(len - 8));
    struct msg m;
    struct diag d;
    diag_clear(&d);
    int rc = msg_decode(p, len, &m, &d);
    CHECK_INT(rc, 0);
    if (rc == 0) {
        uint32_t got = m.type == MSG_PUT ? m.u.put.len : m.u.data.len;
        CHECK_INT(got, len - s_chunk_at(s->type));
        CHECK(m.type == MSG_PUT ? m.u.put.offset == s->u.put.offset
                                : m.u.data.offset == s->u.data.offset);
        msg_release(&m);
    }
    free(p);
}

TEST(msg_truncated_at_every_offset_is_rejected)
{
    struct msg s[NSAMPLES_MAX];
    int n = s_samples(s);
    for (int i = 0; i < n; i++) {
        struct wire_w w;
        s_encode(&s[i], &w);
        char what[80];
        size_t chunk = s_chunk_at(s[i].type);
        for (size_t len = 0; len < w.len; len++) {
            /* the bare prefix: the header's length no longer matches */
            snprintf(what, sizeof what, "sample %d (%s) cut to %zu", i, msg_type_name(s[i].type),
                     len);
            CHECK(s_rejects(w.buf, len, len < 8 ? "header" : "length", what));
            if (len < 8)
                continue;
            if (chunk && len > chunk) {
                s_check_shorter_chunk(&s[i], w.buf, len);
                continue;
            }
            /* the prefix with its length field fixed: the body decoder meets the end */
            uint8_t *p = s_copy(w.buf, len);
            s_put32(p + OFF_LENGTH, (uint32_t)(len - 8));
            char word[32];
            snprintf(word, sizeof word, "malformed %s", msg_type_name(s[i].type));
            snprintf(what, sizeof what, "sample %d (%s) cut to %zu, length fixed", i,
                     msg_type_name(s[i].type), len);
            CHECK(s_rejects(p, len, word, what));
            free(p);
        }
        wire_w_free(&w);
    }
}

TEST(msg_length_field_not_matching_the_frame_is_rejected)
{
    struct msg s[NSAMPLES_MAX];
    int n = s_samples(s);
    for (int i = 0; i < n; i++) {
        struct wire_w w;
        s_encode(&s[i], &w);
        uint32_t body = (uint32_t)(w.len - 8);
        const uint32_t bad[] = {body + 1,   body - 1,    0,
                                UINT32_MAX, body + 4096, (uint32_t)PROTO_MAX_MESSAGE};
        for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
            if (bad[k] == body)
                continue;
            s_put32(w.buf + OFF_LENGTH, bad[k]);
            char what[80];
            snprintf(what, sizeof what, "sample %d (%s), length %u for %u", i,
                     msg_type_name(s[i].type), bad[k], body);
            CHECK(s_rejects_w(&w, "length", what));
        }
        wire_w_free(&w);
    }
}

TEST(msg_trailing_bytes_are_rejected)
{
    struct msg s[NSAMPLES_MAX];
    int n = s_samples(s);
    for (int i = 0; i < n; i++) {
        for (size_t extra = 1; extra <= 12; extra += 3) {
            struct wire_w w;
            s_encode(&s[i], &w);
            for (size_t k = 0; k < extra; k++)
                wire_put_u8(&w, (uint8_t)(0x41 + k));
            s_end(&w);
            /* a BLOB's or RESULT's extra bytes disagree with its size, a PUT's or DATA's
             * run past the end of its blob or image (every sample's chunk ends there);
             * others trail */
            const char *word = s[i].type == MSG_BLOB     ? "blob size"
                               : s[i].type == MSG_RESULT ? "pixel"
                               : s_chunk_at(s[i].type)   ? "past"
                                                         : "trailing";
            char what[80];
            snprintf(what, sizeof what, "sample %d (%s) + %zu bytes", i, msg_type_name(s[i].type),
                     extra);
            CHECK(s_rejects_w(&w, word, what));
            wire_w_free(&w);
        }
    }
}

TEST(msg_bad_magic_is_rejected)
{
    struct msg s[NSAMPLES_MAX];
    int n = s_samples(s);
    static const uint8_t magic[][2] = {
        {0x53, 0x54}, {0, 0}, {0x54, 0x54}, {0xff, 0xff}, {0x54, 0x52}};
    for (int i = 0; i < n; i++)
        for (size_t k = 0; k < sizeof magic / sizeof magic[0]; k++) {
            struct wire_w w;
            s_encode(&s[i], &w);
            w.buf[0] = magic[k][0];
            w.buf[1] = magic[k][1];
            CHECK(s_rejects_w(&w, "magic", msg_type_name(s[i].type)));
            wire_w_free(&w);
        }
}

TEST(msg_other_protocol_version_is_rejected)
{
    struct msg s[NSAMPLES_MAX];
    int n = s_samples(s);
    static const uint8_t versions[] = {0, 1, 3, 0x82, 255}; /* 1: the raw-float RESULTs */
    for (int i = 0; i < n; i++)
        for (size_t k = 0; k < sizeof versions; k++) {
            struct wire_w w;
            s_encode(&s[i], &w);
            w.buf[2] = versions[k];
            CHECK(s_rejects_w(&w, "version", msg_type_name(s[i].type)));
            wire_w_free(&w);
        }
}

TEST(msg_unknown_type_is_rejected)
{
    static const uint8_t types[] = {0, 24, 25, 100, 200, 255};
    for (size_t k = 0; k < sizeof types; k++)
        for (size_t body = 0; body <= 64; body += 16) {
            struct wire_w w;
            wire_w_init(&w);
            s_begin(&w, types[k]);
            for (size_t b = 0; b < body; b++)
                wire_put_u8(&w, (uint8_t)b);
            s_end(&w);
            char what[64];
            snprintf(what, sizeof what, "type %u, %zu body bytes", types[k], body);
            CHECK(s_rejects_w(&w, "unknown", what));
            wire_w_free(&w);
        }
}

TEST(msg_frame_shorter_than_the_header_is_rejected)
{
    static const uint8_t hb[8] = {0x54, 0x53, 0x02, 0x08, 0, 0, 0, 0};
    CHECK(s_accepts(hb, sizeof hb, "HEARTBEAT"));
    for (size_t len = 0; len < 8; len++)
        CHECK(s_rejects(hb, len, "header", "HEARTBEAT prefix"));
}

static struct msg s_tile(uint32_t x, uint32_t y, uint32_t w, uint32_t h, uint32_t iw, uint32_t ih)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_TILE;
    m.u.tile.lease = (uint64_t)3 << 32 | 9;
    s_fill_hash(m.u.tile.scene, 1);
    m.u.tile.camera = 1;
    m.u.tile.x = x;
    m.u.tile.y = y;
    m.u.tile.w = w;
    m.u.tile.h = h;
    m.u.tile.image_w = iw;
    m.u.tile.image_h = ih;
    return m;
}

static int s_tile_rejects(struct msg m, const char *word, const char *what)
{
    struct wire_w w;
    s_encode(&m, &w);
    int ok = s_rejects_w(&w, word, what);
    wire_w_free(&w);
    return ok;
}

static int s_tile_accepts(struct msg m, const char *what)
{
    struct wire_w w;
    s_encode(&m, &w);
    int ok = s_accepts(w.buf, w.len, what);
    wire_w_free(&w);
    return ok;
}

TEST(msg_tile_outside_the_image_is_rejected)
{
    /* exactly fitting is fine */
    CHECK(s_tile_accepts(s_tile(84, 34, 16, 16, 100, 50), "tile touching the corner"));
    CHECK(s_tile_rejects(s_tile(85, 10, 16, 16, 100, 50), "outside", "x + w = image_w + 1"));
    CHECK(s_tile_rejects(s_tile(10, 35, 16, 16, 100, 50), "outside", "y + h = image_h + 1"));
    CHECK(s_tile_rejects(s_tile(100, 0, 1, 1, 100, 50), "outside", "x = image_w"));
    CHECK(s_tile_rejects(s_tile(0, 50, 1, 1, 100, 50), "outside", "y = image_h"));
    /* x + w wraps to a small number in 32 bits */
    CHECK(s_tile_rejects(s_tile(UINT32_MAX - 9, 0, 16, 16, 100, 50), "outside", "x wraps"));
    CHECK(s_tile_rejects(s_tile(0, UINT32_MAX - 9, 16, 16, 100, 50), "outside", "y wraps"));
    CHECK(s_tile_rejects(s_tile(UINT32_MAX, 0, 1, 1, 100, 50), "outside", "x = UINT32_MAX"));
    CHECK(s_tile_rejects(s_tile(0, UINT32_MAX, 1, 1, 100, 50), "outside", "y = UINT32_MAX"));
    CHECK(s_tile_rejects(s_tile(UINT32_MAX - 4095, UINT32_MAX - 4095, 4096, 4096, 32768, 32768),
                         "outside", "x + w and y + h wrap to exactly 0"));
}

TEST(msg_tile_of_bad_size_is_rejected)
{
    CHECK(s_tile_rejects(s_tile(0, 0, 0, 16, 100, 50), "rectangle", "w = 0"));
    CHECK(s_tile_rejects(s_tile(0, 0, 16, 0, 100, 50), "rectangle", "h = 0"));
    CHECK(s_tile_accepts(s_tile(0, 0, PROTO_MAX_TILE, PROTO_MAX_TILE, 5000, 5000),
                         "the largest tile"));
    CHECK(s_tile_rejects(s_tile(0, 0, PROTO_MAX_TILE + 1, 16, 5000, 5000), "rectangle",
                         "w = PROTO_MAX_TILE + 1"));
    CHECK(s_tile_rejects(s_tile(0, 0, 16, PROTO_MAX_TILE + 1, 5000, 5000), "rectangle",
                         "h = PROTO_MAX_TILE + 1"));
    CHECK(s_tile_rejects(s_tile(0, 0, UINT32_MAX, 1, 100, 50), "rectangle", "w = UINT32_MAX"));
}

TEST(msg_tile_image_size_out_of_range_is_rejected)
{
    CHECK(s_tile_accepts(s_tile(0, 0, 1, 1, 1, 1), "1x1 image"));
    CHECK(s_tile_accepts(s_tile(0, 0, 1, 1, PROTO_MAX_IMAGE_SIDE, PROTO_MAX_IMAGE_SIDE),
                         "the largest image"));
    CHECK(s_tile_rejects(s_tile(0, 0, 1, 1, 0, 50), "image size", "image_w = 0"));
    CHECK(s_tile_rejects(s_tile(0, 0, 1, 1, 100, 0), "image size", "image_h = 0"));
    CHECK(s_tile_rejects(s_tile(0, 0, 1, 1, PROTO_MAX_IMAGE_SIDE + 1, 50), "image size",
                         "image_w = PROTO_MAX_IMAGE_SIDE + 1"));
    CHECK(s_tile_rejects(s_tile(0, 0, 1, 1, 100, PROTO_MAX_IMAGE_SIDE + 1), "image size",
                         "image_h = PROTO_MAX_IMAGE_SIDE + 1"));
    CHECK(s_tile_rejects(s_tile(0, 0, 1, 1, UINT32_MAX, UINT32_MAX), "image size",
                         "image UINT32_MAX"));
}

TEST(msg_tile_unknown_flags_are_rejected)
{
    struct msg m = s_tile(0, 0, 8, 8, 100, 50);
    m.u.tile.flags = PROTO_TILE_CULL;
    CHECK(s_tile_accepts(m, "CULL"));
    static const uint32_t bad[] = {2, 3, 0x100, 0x80000000u, UINT32_MAX};
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        m.u.tile.flags = bad[k];
        CHECK(s_tile_rejects(m, "flags", "undefined flag bits"));
    }
}

/* A RESULT frame built by hand: one literal packet claiming w * h pixels, then nfloat floats
 * v, v + 1, ... (whatever w * h says). */
static void s_result(struct wire_w *w, uint32_t x, uint32_t y, uint32_t rw, uint32_t rh,
                     size_t nfloat, float v)
{
    s_begin(w, MSG_RESULT);
    wire_put_u64(w, (uint64_t)2 << 32 | 5);
    wire_put_u32(w, x);
    wire_put_u32(w, y);
    wire_put_u32(w, rw);
    wire_put_u32(w, rh);
    wire_put_u64(w, 1000);
    wire_put_u32(w, 77);
    wire_put_u32(w, rw * rh);
    for (size_t i = 0; i < nfloat; i++)
        wire_put_f32(w, v + (float)i);
    s_end(w);
}

TEST(msg_result_pixel_bytes_must_match_the_tile)
{
    struct wire_w w;
    wire_w_init(&w);
    s_result(&w, 0, 0, 4, 2, 24, 0.5f);
    CHECK(s_accepts(w.buf, w.len, "4x2 with 24 floats"));
    s_result(&w, 0, 0, 4, 2, 23, 0.5f);
    CHECK(s_rejects_w(&w, "pixel", "one float short"));
    s_result(&w, 0, 0, 4, 2, 25, 0.5f);
    CHECK(s_rejects_w(&w, "pixel", "one float extra"));
    s_result(&w, 0, 0, 4, 2, 0, 0.5f);
    CHECK(s_rejects_w(&w, "pixel", "no pixels"));
    s_result(&w, 0, 0, 4, 2, 24, 0.5f);
    wire_put_u8(&w, 0);
    s_end(&w);
    CHECK(s_rejects_w(&w, "pixel", "one byte extra"));
    s_result(&w, 0, 0, 4, 2, 24, 0.5f);
    w.len--;
    s_end(&w);
    CHECK(s_rejects_w(&w, "pixel", "one byte short"));
    /* w * h * 12 would wrap 32 bits for the largest tile, if computed so */
    s_result(&w, 0, 0, PROTO_MAX_TILE, PROTO_MAX_TILE, 24, 0.5f);
    CHECK(s_rejects_w(&w, "pixel", "4096x4096 claimed, 24 floats present"));
    /* the pixel count is 3 per pixel, not 1 or 4 */
    s_result(&w, 0, 0, 4, 2, 8, 0.5f);
    CHECK(s_rejects_w(&w, "pixel", "one float per pixel"));
    s_result(&w, 0, 0, 4, 2, 32, 0.5f);
    CHECK(s_rejects_w(&w, "pixel", "four floats per pixel"));
    wire_w_free(&w);
}

TEST(msg_result_non_finite_or_negative_pixel_is_rejected)
{
    static const uint32_t bad[] = {
        0x7fc00000u, /* quiet NaN */
        0x7f800001u, /* signalling NaN */
        0xffc00000u, /* negative NaN */
        0x7f800000u, /* +inf */
        0xff800000u, /* -inf */
        0xbf800000u, /* -1 */
        0x80000001u, /* the smallest negative subnormal */
        0xff7fffffu, /* -FLT_MAX */
    };
    const size_t nf = 3 * 3 * 2;
    struct wire_w w;
    wire_w_init(&w);
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        const size_t at[] = {0, nf / 2, nf - 1};
        for (size_t a = 0; a < 3; a++) {
            s_result(&w, 7, 7, 3, 2, nf, 1.0f);
            s_put32(w.buf + OFF_RESULT_PIXELS + 4 * at[a], bad[k]);
            char what[64];
            snprintf(what, sizeof what, "pixel float %zu = 0x%08x", at[a], bad[k]);
            CHECK(s_rejects_w(&w, "pixel", what));
        }
    }
    /* their neighbours are fine: +0, -0 (which is >= 0), subnormals, FLT_MAX */
    static const uint32_t good[] = {0x00000000u, 0x80000000u, 0x00000001u,
                                    0x007fffffu, 0x7f7fffffu, 0x3f800000u};
    for (size_t k = 0; k < sizeof good / sizeof good[0]; k++) {
        s_result(&w, 7, 7, 3, 2, nf, 1.0f);
        s_put32(w.buf + OFF_RESULT_PIXELS + 4 * (nf - 1), good[k]);
        char what[64];
        snprintf(what, sizeof what, "last pixel float = 0x%08x", good[k]);
        CHECK(s_accepts(w.buf, w.len, what));
        int accepted;
        CHECK(s_canonical(w.buf, w.len, &accepted) && accepted); /* the bits survive */
    }
    wire_w_free(&w);
}

TEST(msg_result_rectangle_out_of_range_is_rejected)
{
    struct wire_w w;
    wire_w_init(&w);
    s_result(&w, PROTO_MAX_IMAGE_SIDE - 1, PROTO_MAX_IMAGE_SIDE - 1, 1, 1, 3, 0.0f);
    CHECK(s_accepts(w.buf, w.len, "the last pixel of the largest image"));
    s_result(&w, 0, 0, 0, 1, 0, 0.0f);
    CHECK(s_rejects_w(&w, "rectangle", "w = 0"));
    s_result(&w, 0, 0, 1, 0, 0, 0.0f);
    CHECK(s_rejects_w(&w, "rectangle", "h = 0"));
    s_result(&w, 0, 0, PROTO_MAX_TILE + 1, 1, 3 * (PROTO_MAX_TILE + 1), 0.0f);
    CHECK(s_rejects_w(&w, "rectangle", "w = PROTO_MAX_TILE + 1, pixels present"));
    s_result(&w, 0, 0, 1, PROTO_MAX_TILE + 1, 3 * (PROTO_MAX_TILE + 1), 0.0f);
    CHECK(s_rejects_w(&w, "rectangle", "h = PROTO_MAX_TILE + 1, pixels present"));
    s_result(&w, PROTO_MAX_IMAGE_SIDE, 0, 1, 1, 3, 0.0f);
    CHECK(s_rejects_w(&w, "rectangle", "x past the largest image"));
    s_result(&w, 0, PROTO_MAX_IMAGE_SIDE - 1, 1, 2, 6, 0.0f);
    CHECK(s_rejects_w(&w, "rectangle", "y + h past the largest image"));
    s_result(&w, UINT32_MAX - 1, 0, 4, 1, 12, 0.0f);
    CHECK(s_rejects_w(&w, "rectangle", "x + w wraps"));
    s_result(&w, 0, UINT32_MAX, 1, 1, 3, 0.0f);
    CHECK(s_rejects_w(&w, "rectangle", "y = UINT32_MAX"));
    wire_w_free(&w);
}

static void s_blob(struct wire_w *w, uint32_t size_field, size_t present)
{
    s_begin(w, MSG_BLOB);
    uint8_t h[PROTO_HASH_SIZE];
    s_fill_hash(h, 3);
    wire_put_bytes(w, h, sizeof h);
    wire_put_u32(w, size_field);
    for (size_t i = 0; i < present; i++)
        wire_put_u8(w, (uint8_t)i);
    s_end(w);
}

TEST(msg_blob_size_must_match_the_bytes)
{
    struct wire_w w;
    wire_w_init(&w);
    s_blob(&w, 100, 100);
    CHECK(s_accepts(w.buf, w.len, "100 of 100"));
    const uint32_t sizes[] = {99, 101, 0, 200, UINT32_MAX, PROTO_MAX_BLOB, PROTO_MAX_BLOB + 1};
    for (size_t k = 0; k < sizeof sizes / sizeof sizes[0]; k++) {
        s_blob(&w, sizes[k], 100);
        char what[64];
        snprintf(what, sizeof what, "size field %u, 100 bytes", sizes[k]);
        CHECK(s_rejects_w(&w, "blob size", what));
    }
    s_blob(&w, 1, 0);
    CHECK(s_rejects_w(&w, "blob size", "size 1, no bytes"));
    wire_w_free(&w);
}

/* A frame of len bytes, all zero but what the caller writes (untouched pages stay unbacked). */
static uint8_t *s_map(size_t len)
{
    void *p =
        mmap(NULL, len, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
    return p == MAP_FAILED ? NULL : p;
}

static void s_blob_header(uint8_t *f, size_t len, uint32_t size_field)
{
    f[0] = 0x54;
    f[1] = 0x53;
    f[2] = PROTO_VERSION;
    f[3] = MSG_BLOB;
    s_put32(f + OFF_LENGTH, (uint32_t)(len - 8));
    s_put32(f + OFF_BLOB_SIZE, size_field);
}

TEST(msg_blob_of_the_largest_size_is_accepted_one_more_rejected)
{
    const size_t head = 8 + PROTO_HASH_SIZE + 4, len = head + PROTO_MAX_BLOB + 1;
    uint8_t *f = s_map(len);
    REQUIRE(f != NULL);
    s_blob_header(f, len, PROTO_MAX_BLOB + 1);
    CHECK(
        s_rejects_in_place(f, len, "blob size", "a blob of PROTO_MAX_BLOB + 1 bytes, all present"));
    /* the same mapping, one byte shorter: exactly the limit */
    s_blob_header(f, len - 1, PROTO_MAX_BLOB);
    struct msg m;
    struct diag d;
    diag_clear(&d);
    int rc = msg_decode(f, len - 1, &m, &d);
    if (rc)
        fprintf(stderr, "  rejected: %s\n", d.msg);
    CHECK_INT(rc, 0);
    if (rc == 0) {
        CHECK_INT(m.u.blob.size, PROTO_MAX_BLOB);
        CHECK(m.u.blob.data == f + head);
        msg_release(&m);
    }
    munmap(f, len);
}

TEST(msg_frame_larger_than_the_largest_message_is_rejected)
{
    const size_t len = PROTO_MAX_MESSAGE + 1;
    uint8_t *f = s_map(len);
    REQUIRE(f != NULL);
    s_blob_header(f, len, (uint32_t)(len - 8 - PROTO_HASH_SIZE - 4));
    CHECK(s_rejects_in_place(f, len, "larger", "a frame of PROTO_MAX_MESSAGE + 1 bytes"));
    munmap(f, len);
}

/* A MANIFEST built by hand: `count` in the count field, then the n entries given. */
static void s_manifest(struct wire_w *w, const char *name, size_t name_len, uint32_t count,
                       const char *const *paths, const size_t *lens, size_t n)
{
    uint8_t h[PROTO_HASH_SIZE];
    s_begin(w, MSG_MANIFEST);
    s_fill_hash(h, 1);
    wire_put_bytes(w, h, sizeof h);
    s_fill_hash(h, 2);
    wire_put_bytes(w, h, sizeof h);
    wire_put_str(w, name, name_len);
    wire_put_u32(w, count);
    for (size_t i = 0; i < n; i++) {
        wire_put_str(w, paths[i], lens ? lens[i] : strlen(paths[i]));
        s_fill_hash(h, 100 + (unsigned)i);
        wire_put_bytes(w, h, sizeof h);
    }
    s_end(w);
}

TEST(msg_manifest_count_beyond_the_bytes_is_rejected)
{
    static const char *const two[] = {"a.ply", "b.ply"};
    struct wire_w w;
    wire_w_init(&w);
    s_manifest(&w, "s.xml", 5, 2, two, NULL, 2);
    CHECK(s_accepts(w.buf, w.len, "count 2 with 2 files"));
    const uint32_t counts[] = {3, 1000, PROTO_MAX_FILES, 4000000000u, UINT32_MAX};
    for (size_t k = 0; k < sizeof counts / sizeof counts[0]; k++) {
        s_manifest(&w, "s.xml", 5, counts[k], two, NULL, 2);
        char what[64];
        snprintf(what, sizeof what, "count %u with 2 files", counts[k]);
        CHECK(s_rejects_w(&w, "count", what));
    }
    s_manifest(&w, "s.xml", 5, 1, two, NULL, 2);
    CHECK(s_rejects_w(&w, "trailing", "count 1 with 2 files"));
    s_manifest(&w, "s.xml", 5, 0, two, NULL, 2);
    CHECK(s_rejects_w(&w, "trailing", "count 0 with 2 files"));
    wire_w_free(&w);
}

/* Limits the address space to what the process uses and 64 MiB, so that an allocation sized
 * by an unchecked count (gigabytes) fails and aborts the test. Not under AddressSanitizer,
 * whose shadow memory needs the address space. */
static int s_limit_address_space(void)
{
#if TEST_ASAN
    fprintf(stderr, "  (address-space limit skipped under AddressSanitizer)\n");
    return 1;
#else
    long pages = 0;
    FILE *fp = fopen("/proc/self/statm", "r");
    if (!fp)
        return 0;
    int got = fscanf(fp, "%ld", &pages);
    fclose(fp);
    struct rlimit rl;
    if (got != 1 || getrlimit(RLIMIT_AS, &rl) != 0)
        return 0;
    rl.rlim_cur = (rlim_t)pages * (rlim_t)sysconf(_SC_PAGESIZE) + ((rlim_t)64 << 20);
    if (setrlimit(RLIMIT_AS, &rl) != 0)
        return 0;
    void *big = malloc((size_t)1 << 30); /* the limit bites */
    free(big);
    return big == NULL;
#endif
}

/* The decoder must bound count by the bytes present before it allocates: with the address
 * space limited, a count of 4e9 in a tiny frame allocating would abort the process. */
TEST(msg_manifest_huge_count_is_rejected_before_allocating)
{
    REQUIRE(s_limit_address_space());
    static const char *const one[] = {"a.ply"};
    const uint32_t counts[] = {4000000000u, UINT32_MAX, 0x80000000u, PROTO_MAX_FILES,
                               PROTO_MAX_FILES + 1};
    struct wire_w w;
    wire_w_init(&w);
    for (size_t k = 0; k < sizeof counts / sizeof counts[0]; k++) {
        for (size_t n = 0; n <= 1; n++) {
            s_manifest(&w, "s.xml", 5, counts[k], one, NULL, n);
            char what[64];
            snprintf(what, sizeof what, "count %u, %zu files present", counts[k], n);
            CHECK(s_rejects_w(&w, "count", what));
        }
    }
    wire_w_free(&w);
}

TEST(msg_manifest_more_than_the_most_files_is_rejected)
{
    const size_t n = PROTO_MAX_FILES + 1;
    const char **paths = xmallocarray(n, sizeof *paths);
    char *names = xmalloc(n * 32);
    for (size_t i = 0; i < n; i++) {
        snprintf(names + i * 32, 32, "m%06zu.ply", i);
        paths[i] = names + i * 32;
    }
    struct wire_w w;
    wire_w_init(&w);
    s_manifest(&w, "s.xml", 5, (uint32_t)n, paths, NULL, n);
    CHECK(s_rejects_w(&w, "count", "65537 files, all present"));
    s_manifest(&w, "s.xml", 5, (uint32_t)n - 1, paths, NULL, n - 1);
    CHECK(s_accepts(w.buf, w.len, "65536 files, all present"));
    wire_w_free(&w);
    free(names);
    free(paths);
}

TEST(msg_manifest_bad_names_are_rejected)
{
    struct wire_w w;
    wire_w_init(&w);
    static const char *const empty[] = {"a.ply", ""};
    s_manifest(&w, "s.xml", 5, 2, empty, NULL, 2);
    CHECK(s_rejects_w(&w, "empty", "an empty name"));
    static const char *const nul[] = {"a.ply", "b\0c.ply"};
    static const size_t nul_len[] = {5, 7};
    s_manifest(&w, "s.xml", 5, 2, nul, nul_len, 2);
    CHECK(s_rejects_w(&w, "NUL", "a NUL inside a name"));
    static const char *const nul0[] = {"\0bc.ply"};
    static const size_t nul0_len[] = {7};
    s_manifest(&w, "s.xml", 5, 1, nul0, nul0_len, 1);
    CHECK(s_rejects_w(&w, "NUL", "a NUL first in a name"));
    static const char *const nul1[] = {"abc.ply"};
    static const size_t nul1_len[] = {8}; /* the terminator is sent */
    s_manifest(&w, "s.xml", 5, 1, nul1, nul1_len, 1);
    CHECK(s_rejects_w(&w, "NUL", "a NUL last in a name"));
    wire_w_free(&w);
}

TEST(msg_manifest_duplicate_names_are_rejected)
{
    struct wire_w w;
    wire_w_init(&w);
    static const char *const dup[] = {"x.ply", "y.ply", "x.ply"};
    s_manifest(&w, "s.xml", 5, 3, dup, NULL, 3);
    CHECK(s_rejects_w(&w, "twice", "x.ply twice"));
    static const char *const dup2[] = {"../x/mesh_1.ply", "../x/mesh_1.ply"};
    s_manifest(&w, "s.xml", 5, 2, dup2, NULL, 2);
    CHECK(s_rejects_w(&w, "twice", "adjacent duplicates"));
    /* names equal but in their first or last byte, in case, or in a prefix are different */
    static const char *const distinct[] = {"x.ply", "x.ply2", "X.ply",           "y.ply",
                                           "x.pl",  "x.ply1", "../x/mesh_1.ply", "../y/mesh_1.ply"};
    s_manifest(&w, "s.xml", 5, 8, distinct, NULL, 8);
    CHECK(s_accepts(w.buf, w.len, "distinct names"));
    wire_w_free(&w);
}

TEST(msg_hello_field_rules_are_checked)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_HELLO;
    m.u.hello.name = s_str("w");
    struct {
        uint16_t vmin, vmax;
        uint32_t threads;
        const char *word; /* NULL: accepted */
    } cases[] = {
        {1, 1, 1, NULL},
        {1, 0xffff, PROTO_MAX_THREADS, NULL},
        {0xffff, 0xffff, 8, NULL},
        {2, 1, 8, "version"},
        {0xffff, 1, 8, "version"},
        {0, 1, 8, "version"},
        {0, 0, 8, "version"},
        {1, 1, 0, "thread"},
        {1, 1, PROTO_MAX_THREADS + 1, "thread"},
        {1, 1, UINT32_MAX, "thread"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        m.u.hello.version_min = cases[k].vmin;
        m.u.hello.version_max = cases[k].vmax;
        m.u.hello.threads = cases[k].threads;
        struct wire_w w;
        s_encode(&m, &w);
        char what[64];
        snprintf(what, sizeof what, "HELLO %u..%u, %u threads", cases[k].vmin, cases[k].vmax,
                 cases[k].threads);
        if (cases[k].word)
            CHECK(s_rejects_w(&w, cases[k].word, what));
        else
            CHECK(s_accepts(w.buf, w.len, what));
        wire_w_free(&w);
    }
}

TEST(msg_welcome_timeout_must_exceed_heartbeat)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_WELCOME;
    m.u.welcome.version = PROTO_VERSION;
    m.u.welcome.session = 42;
    struct {
        uint32_t hb, to;
        int ok;
    } cases[] = {
        {2000, 2001, 1},    {2000, 10000, 1}, {2000, 2000, 0},
        {2000, 1999, 0},    {10000, 2000, 0}, {UINT32_MAX, UINT32_MAX, 0},
        {UINT32_MAX, 0, 0},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        m.u.welcome.heartbeat_ms = cases[k].hb;
        m.u.welcome.timeout_ms = cases[k].to;
        struct wire_w w;
        s_encode(&m, &w);
        char what[64];
        snprintf(what, sizeof what, "heartbeat %u, timeout %u", cases[k].hb, cases[k].to);
        if (cases[k].ok)
            CHECK(s_accepts(w.buf, w.len, what));
        else
            CHECK(s_rejects_w(&w, "heartbeat", what));
        wire_w_free(&w);
    }
}

/* ---- the client messages: frames written field by field, past the encoder's asserts ---- */

/* A SUBMIT up to its scenes: the given name and owner, raw priority bits, tile, flags and
 * scene count; s_submit_scene appends scenes, s_end closes the frame. */
static void s_submit_head_named(struct wire_w *w, struct msg_str name, struct msg_str owner,
                                uint32_t priority, uint32_t tile, uint32_t flags, uint32_t nscenes)
{
    uint8_t h[PROTO_HASH_SIZE];
    s_begin(w, MSG_SUBMIT);
    wire_put_u32(w, 7);
    s_fill_hash(h, 1);
    wire_put_bytes(w, h, sizeof h);
    wire_put_str(w, name.p, name.len);
    wire_put_str(w, owner.p, owner.len);
    wire_put_u32(w, priority);
    wire_put_u32(w, tile);
    wire_put_u32(w, flags);
    wire_put_u32(w, nscenes);
}

static void s_submit_head(struct wire_w *w, uint32_t priority, uint32_t tile, uint32_t flags,
                          uint32_t nscenes)
{
    s_submit_head_named(w, s_str("job"), s_str("ann"), priority, tile, flags, nscenes);
}

/* One scene: `nfiles` in its count field, then the n paths given (lens NULL: C strings). */
static void s_submit_scene(struct wire_w *w, const char *name, size_t name_len, uint32_t nfiles,
                           const char *const *paths, const size_t *lens, size_t n)
{
    uint8_t h[PROTO_HASH_SIZE];
    s_fill_hash(h, 2);
    wire_put_bytes(w, h, sizeof h);
    wire_put_str(w, name, name_len);
    wire_put_u32(w, nfiles);
    for (size_t i = 0; i < n; i++) {
        wire_put_str(w, paths[i], lens ? lens[i] : strlen(paths[i]));
        s_fill_hash(h, 100 + (unsigned)i);
        wire_put_bytes(w, h, sizeof h);
    }
}

/* A SUBMIT of one scene "s.xml" holding the n paths given. */
static void s_submit_one(struct wire_w *w, const char *const *paths, const size_t *lens, size_t n)
{
    s_submit_head(w, 0, 64, 0, 1);
    s_submit_scene(w, "s.xml", 5, (uint32_t)n, paths, lens, n);
    s_end(w);
}

static void s_raw_job(struct wire_w *w, const struct msg_job *j)
{
    wire_put_u64(w, j->id);
    wire_put_str(w, j->name.p, j->name.len);
    wire_put_str(w, j->owner.p, j->owner.len);
    wire_put_u8(w, j->state);
    wire_put_u32(w, (uint32_t)j->priority);
    wire_put_u32(w, j->images_done);
    wire_put_u32(w, j->images_failed);
    wire_put_u32(w, j->images_total);
    wire_put_u64(w, j->tiles_done);
    wire_put_u64(w, j->tiles_total);
    wire_put_u32(w, j->eta_s);
    wire_put_u64(w, j->submitted_us);
    wire_put_u32(w, j->tile);
}

static void s_raw_worker(struct wire_w *w, const struct msg_worker *k)
{
    wire_put_str(w, k->name.p, k->name.len);
    wire_put_u32(w, k->threads);
    wire_put_u8(w, k->state);
    wire_put_u64(w, k->job);
    wire_put_u32(w, k->tiles_per_s);
    wire_put_u32(w, k->heard_ms);
}

static void s_raw_image(struct wire_w *w, const struct msg_image *im)
{
    wire_put_str(w, im->name.p, im->name.len);
    wire_put_u8(w, im->state);
    wire_put_u64(w, im->size);
}

/* A JOBS, WORKERS or IMAGES frame (IMAGES of job 9): `count` in the count field, then n
 * records of what `recs` points to. */
static void s_list_frame(struct wire_w *w, int type, uint32_t count, const void *recs, size_t n)
{
    s_begin(w, (uint8_t)type);
    wire_put_u32(w, 5);
    if (type == MSG_IMAGES)
        wire_put_u64(w, 9);
    wire_put_u32(w, count);
    for (size_t i = 0; i < n; i++) {
        if (type == MSG_JOBS)
            s_raw_job(w, (const struct msg_job *)recs + i);
        else if (type == MSG_WORKERS)
            s_raw_worker(w, (const struct msg_worker *)recs + i);
        else
            s_raw_image(w, (const struct msg_image *)recs + i);
    }
    s_end(w);
}

static struct msg_job s_job_ok(void)
{
    return (struct msg_job){.id = 3,
                            .name = s_str("anim"),
                            .owner = s_str("ann"),
                            .state = PROTO_JOB_QUEUED,
                            .priority = 0,
                            .images_done = 1,
                            .images_failed = 1,
                            .images_total = 4,
                            .tiles_done = 10,
                            .tiles_total = 100,
                            .eta_s = 60,
                            .submitted_us = 1700000000000000u,
                            .tile = 64};
}

static struct msg_worker s_worker_ok(void)
{
    return (struct msg_worker){
        .name = s_str("w1"), .threads = 8, .state = PROTO_WORKER_BUSY, .job = 3};
}

static struct msg_image s_image_ok(void)
{
    return (struct msg_image){.name = s_str("f.png"), .state = PROTO_IMAGE_WRITTEN, .size = 99};
}

static void s_need_frame(struct wire_w *w, uint32_t count, size_t nhashes)
{
    uint8_t h[PROTO_HASH_SIZE];
    s_begin(w, MSG_NEED);
    wire_put_u32(w, 3);
    wire_put_u32(w, count);
    for (size_t i = 0; i < nhashes; i++) {
        s_fill_hash(h, (unsigned)i);
        wire_put_bytes(w, h, sizeof h);
    }
    s_end(w);
}

/* A PUT of a blob of `total` bytes: `len` bytes from `offset`. */
static void s_put_frame(struct wire_w *w, uint32_t total, uint32_t offset, size_t len)
{
    uint8_t h[PROTO_HASH_SIZE];
    s_begin(w, MSG_PUT);
    s_fill_hash(h, 4);
    wire_put_bytes(w, h, sizeof h);
    wire_put_u32(w, total);
    wire_put_u32(w, offset);
    if (len)
        memset(wire_put_space(w, len), 0xab, len);
    s_end(w);
}

static void s_data_frame(struct wire_w *w, uint64_t total, uint64_t offset, size_t len)
{
    s_begin(w, MSG_DATA);
    wire_put_u32(w, 4);
    wire_put_u64(w, total);
    wire_put_u64(w, offset);
    if (len)
        memset(wire_put_space(w, len), 0xcd, len);
    s_end(w);
}

static void s_query_frame(struct wire_w *w, uint8_t what, uint64_t job)
{
    s_begin(w, MSG_QUERY);
    wire_put_u32(w, 1);
    wire_put_u8(w, what);
    wire_put_u64(w, job);
    s_end(w);
}

static void s_control_frame(struct wire_w *w, uint64_t job, uint8_t action, uint32_t value)
{
    s_begin(w, MSG_CONTROL);
    wire_put_u32(w, 2);
    wire_put_u64(w, job);
    wire_put_u8(w, action);
    wire_put_u32(w, value);
    s_end(w);
}

static void s_get_frame(struct wire_w *w, uint64_t job, const char *name, size_t len)
{
    s_begin(w, MSG_GET);
    wire_put_u32(w, 3);
    wire_put_u64(w, job);
    wire_put_str(w, name, len);
    wire_put_u64(w, 0);
    s_end(w);
}

/* Checks w is accepted (word NULL) and re-encodes to the same bytes, or rejected with a
 * diagnostic containing word. */
static void s_expect(const struct wire_w *w, const char *word, const char *what)
{
    if (word) {
        CHECK(s_rejects_w(w, word, what));
        return;
    }
    int accepted = 0;
    CHECK(s_canonical(w->buf, w->len, &accepted));
    if (!accepted)
        fprintf(stderr, "  %s: rejected\n", what);
    CHECK(accepted);
}

TEST(msg_submit_has_the_exact_byte_layout)
{
    static const uint8_t want[] = {
        0x54, 0x53, 0x02, 0x0d, 0x85, 0x00, 0x00, 0x00, /* header: SUBMIT, 133 */
        0x2a, 0x00, 0x00, 0x00,                         /* request 42 */
        0xc0, 0xc1, 0xc2, 0xc3, 0xc4, 0xc5, 0xc6, 0xc7, /* token */
        0xc8, 0xc9, 0xca, 0xcb, 0xcc, 0xcd, 0xce, 0xcf, /* */
        0xd0, 0xd1, 0xd2, 0xd3, 0xd4, 0xd5, 0xd6, 0xd7, /* */
        0xd8, 0xd9, 0xda, 0xdb, 0xdc, 0xdd, 0xde, 0xdf, /* */
        0x01, 0x00, 0x6a,                               /* name "j" */
        0x00, 0x00,                                     /* owner "" */
        0xfe, 0xff, 0xff, 0xff,                         /* priority -2 */
        0x20, 0x00, 0x00, 0x00,                         /* tile 32 */
        0x01, 0x00, 0x00, 0x00,                         /* flags CULL */
        0x01, 0x00, 0x00, 0x00,                         /* nscenes 1 */
        0xe0, 0xe1, 0xe2, 0xe3, 0xe4, 0xe5, 0xe6, 0xe7, /* scene 0: xml */
        0xe8, 0xe9, 0xea, 0xeb, 0xec, 0xed, 0xee, 0xef, /* */
        0xf0, 0xf1, 0xf2, 0xf3, 0xf4, 0xf5, 0xf6, 0xf7, /* */
        0xf8, 0xf9, 0xfa, 0xfb, 0xfc, 0xfd, 0xfe, 0xff, /* */
        0x03, 0x00, 0x73, 0x2e, 0x78,                   /* name "s.x" */
        0x01, 0x00, 0x00, 0x00,                         /* nfiles 1 */
        0x01, 0x00, 0x6d,                               /* path "m" */
        0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, /* blob */
        0x08, 0x09, 0x0a, 0x0b, 0x0c, 0x0d, 0x0e, 0x0f, /* */
        0x10, 0x11, 0x12, 0x13, 0x14, 0x15, 0x16, 0x17, /* */
        0x18, 0x19, 0x1a, 0x1b, 0x1c, 0x1d, 0x1e, 0x1f, /* */
    };
    struct msg_scene sc;
    struct msg_file f;
    memset(&sc, 0, sizeof sc);
    memset(&f, 0, sizeof f);
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_SUBMIT;
    m.u.submit.request = 42;
    for (int i = 0; i < PROTO_HASH_SIZE; i++) {
        m.u.submit.token[i] = (uint8_t)(0xc0 + i);
        sc.xml[i] = (uint8_t)(0xe0 + i);
        f.hash[i] = (uint8_t)i;
    }
    m.u.submit.name = s_str("j");
    m.u.submit.owner = s_str("");
    m.u.submit.priority = -2;
    m.u.submit.tile = 32;
    m.u.submit.flags = PROTO_TILE_CULL;
    sc.name = s_str("s.x");
    sc.nfiles = 1;
    f.path = s_str("m");
    m.u.submit.nscenes = 1;
    m.u.submit.nfiles = 1;
    m.u.submit.scenes = &sc;
    m.u.submit.files = &f;
    s_check_layout(&m, want, sizeof want);
}

TEST(msg_jobs_has_the_exact_byte_layout)
{
    static const uint8_t want[] = {
        0x54, 0x53, 0x02, 0x12, 0x48, 0x00, 0x00, 0x00, /* header: JOBS, 72 */
        0x09, 0x00, 0x00, 0x00,                         /* request 9 */
        0x01, 0x00, 0x00, 0x00,                         /* count 1 */
        0x0c, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, /* id 12 */
        0x02, 0x00, 0x6a, 0x31,                         /* name "j1" */
        0x01, 0x00, 0x61,                               /* owner "a" */
        0x03,                                           /* state PAUSED */
        0x18, 0xfc, 0xff, 0xff,                         /* priority -1000 */
        0x02, 0x00, 0x00, 0x00,                         /* images_done 2 */
        0x01, 0x00, 0x00, 0x00,                         /* images_failed 1 */
        0x05, 0x00, 0x00, 0x00,                         /* images_total 5 */
        0x10, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, /* tiles_done 16 */
        0x00, 0x01, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, /* tiles_total 2^32 + 256 */
        0xff, 0xff, 0xff, 0xff,                         /* eta_s: none */
        0x88, 0x77, 0x66, 0x55, 0x44, 0x33, 0x22, 0x11, /* submitted_us */
        0x40, 0x00, 0x00, 0x00,                         /* tile 64 */
    };
    struct msg_job j = {.id = 12,
                        .name = s_str("j1"),
                        .owner = s_str("a"),
                        .state = PROTO_JOB_PAUSED,
                        .priority = -1000,
                        .images_done = 2,
                        .images_failed = 1,
                        .images_total = 5,
                        .tiles_done = 16,
                        .tiles_total = ((uint64_t)1 << 32) + 256,
                        .eta_s = PROTO_NO_ETA,
                        .submitted_us = 0x1122334455667788u,
                        .tile = 64};
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_JOBS;
    m.u.jobs.request = 9;
    m.u.jobs.count = 1;
    m.u.jobs.jobs = &j;
    s_check_layout(&m, want, sizeof want);
}

/* The fixed layouts of the smaller client messages, byte by byte (i32 as two's complement). */
TEST(msg_small_client_messages_have_the_exact_byte_layout)
{
    static const uint8_t query[] = {
        0x54, 0x53, 0x02, 0x11, 0x0d, 0x00, 0x00, 0x00, /* header: QUERY, 13 */
        0x05, 0x00, 0x00, 0x00,                         /* request 5 */
        0x04,                                           /* what IMAGES */
        0x07, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x80, /* job 2^63 + 7 */
    };
    static const uint8_t control[] = {
        0x54, 0x53, 0x02, 0x15, 0x11, 0x00, 0x00, 0x00, /* header: CONTROL, 17 */
        0x06, 0x00, 0x00, 0x00,                         /* request 6 */
        0x0c, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, /* job 12 */
        0x04,                                           /* action PRIORITY */
        0xff, 0xff, 0xff, 0xff,                         /* value -1 */
    };
    static const uint8_t data[] = {
        0x54, 0x53, 0x02, 0x17, 0x17, 0x00, 0x00, 0x00, /* header: DATA, 23 */
        0x07, 0x00, 0x00, 0x00,                         /* request 7 */
        0x00, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, /* total 2^32 */
        0xfd, 0xff, 0xff, 0xff, 0x00, 0x00, 0x00, 0x00, /* offset 2^32 - 3 */
        0x61, 0x62, 0x63,                               /* 3 bytes */
    };
    static const uint8_t stored[] = {
        0x54, 0x53, 0x02, 0x10, 0x24, 0x00, 0x00, 0x00, /* header: STORED, 36 */
        0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, /* blob */
        0x08, 0x09, 0x0a, 0x0b, 0x0c, 0x0d, 0x0e, 0x0f, /* */
        0x10, 0x11, 0x12, 0x13, 0x14, 0x15, 0x16, 0x17, /* */
        0x18, 0x19, 0x1a, 0x1b, 0x1c, 0x1d, 0x1e, 0x1f, /* */
        0x00, 0x00, 0x10, 0x00,                         /* have 1 MiB */
    };
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_QUERY;
    m.u.query.request = 5;
    m.u.query.what = PROTO_QUERY_IMAGES;
    m.u.query.job = ((uint64_t)1 << 63) + 7;
    s_check_layout(&m, query, sizeof query);
    memset(&m, 0, sizeof m);
    m.type = MSG_CONTROL;
    m.u.control.request = 6;
    m.u.control.job = 12;
    m.u.control.action = PROTO_ACT_PRIORITY;
    m.u.control.value = -1;
    s_check_layout(&m, control, sizeof control);
    memset(&m, 0, sizeof m);
    m.type = MSG_DATA;
    m.u.data.request = 7;
    m.u.data.total = (uint64_t)1 << 32;
    m.u.data.offset = ((uint64_t)1 << 32) - 3;
    m.u.data.len = 3;
    m.u.data.data = (const uint8_t *)"abc";
    s_check_layout(&m, data, sizeof data);
    memset(&m, 0, sizeof m);
    m.type = MSG_STORED;
    for (int i = 0; i < PROTO_HASH_SIZE; i++)
        m.u.stored.hash[i] = (uint8_t)i;
    m.u.stored.have = 1u << 20;
    s_check_layout(&m, stored, sizeof stored);
}

TEST(msg_submit_field_rules_are_checked)
{
    static const struct {
        uint32_t priority, tile, flags;
        const char *word; /* NULL: accepted */
    } cases[] = {
        {0, 64, 0, NULL},
        {(uint32_t)PROTO_PRIORITY_MIN, 1, PROTO_TILE_CULL, NULL},
        {(uint32_t)PROTO_PRIORITY_MAX, PROTO_MAX_TILE, 0, NULL},
        {(uint32_t)(PROTO_PRIORITY_MIN - 1), 64, 0, "priority"},
        {(uint32_t)(PROTO_PRIORITY_MAX + 1), 64, 0, "priority"},
        {0x80000000u, 64, 0, "priority"}, /* INT32_MIN */
        {0x7fffffffu, 64, 0, "priority"}, /* INT32_MAX */
        {0xffffffffu, 64, 0, NULL},       /* -1 */
        {0, 0, 0, "tile"},
        {0, PROTO_MAX_TILE + 1, 0, "tile"},
        {0, UINT32_MAX, 0, "tile"},
        {0, 64, 2, "flags"},
        {0, 64, 0x80000001u, "flags"},
        {0, 64, UINT32_MAX, "flags"},
    };
    struct wire_w w;
    wire_w_init(&w);
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        s_submit_head(&w, cases[k].priority, cases[k].tile, cases[k].flags, 1);
        s_submit_scene(&w, "s.xml", 5, 0, NULL, NULL, 0);
        s_end(&w);
        char what[80];
        snprintf(what, sizeof what, "SUBMIT priority bits 0x%x, tile %u, flags 0x%x",
                 cases[k].priority, cases[k].tile, cases[k].flags);
        s_expect(&w, cases[k].word, what);
    }
    /* no scenes, with and without bytes after the count */
    s_submit_head(&w, 0, 64, 0, 0);
    s_end(&w);
    CHECK(s_rejects_w(&w, "scene count", "SUBMIT of no scenes"));
    s_submit_head(&w, 0, 64, 0, 0);
    s_submit_scene(&w, "s.xml", 5, 0, NULL, NULL, 0);
    s_end(&w);
    CHECK(s_rejects_w(&w, "scene count", "SUBMIT of no scenes, a scene after it"));
    /* the decoded priority is the signed value */
    s_submit_head(&w, (uint32_t)-1000, 64, 0, 1);
    s_submit_scene(&w, "s.xml", 5, 0, NULL, NULL, 0);
    s_end(&w);
    struct msg m;
    struct diag d;
    diag_clear(&d);
    REQUIRE(msg_decode(w.buf, w.len, &m, &d) == 0);
    CHECK_INT(m.u.submit.priority, -1000);
    msg_release(&m);
    wire_w_free(&w);
}

TEST(msg_submit_scene_names_are_file_names)
{
    static const struct {
        const char *name;
        size_t len;
        const char *word; /* NULL: accepted */
    } cases[] = {
        {"dragon.xml", 10, NULL}, {"a", 1, NULL},     {"scene \xc3\xa9.xml", 12, NULL},
        {"a\\b.xml", 7, NULL}, /* only '/' separates */
        {"", 0, "scene name"},    {"/", 1, "'/'"},    {"a/b.xml", 7, "'/'"},
        {"/abs.xml", 8, "'/'"},   {"dir/", 4, "'/'"}, {"../s.xml", 8, "'/'"},
        {"a\0b.xml", 7, "NUL"},
    };
    struct wire_w w;
    wire_w_init(&w);
    static const char *const one[] = {"p"}; /* a file, so that an empty name is not too short */
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        s_submit_head(&w, 0, 64, 0, 1);
        s_submit_scene(&w, cases[k].name, cases[k].len, 1, one, NULL, 1);
        s_end(&w);
        char what[80];
        snprintf(what, sizeof what, "scene name case %zu", k);
        s_expect(&w, cases[k].word, what);
    }
    /* the rule holds for every scene, not only the first */
    s_submit_head(&w, 0, 64, 0, 3);
    s_submit_scene(&w, "a.xml", 5, 0, NULL, NULL, 0);
    s_submit_scene(&w, "b.xml", 5, 0, NULL, NULL, 0);
    s_submit_scene(&w, "c/d.xml", 7, 0, NULL, NULL, 0);
    s_end(&w);
    CHECK(s_rejects_w(&w, "'/'", "the third scene's name"));
    wire_w_free(&w);
}

TEST_NO_LEAK(msg_submit_paths_follow_the_manifest_rules)
{
    struct wire_w w;
    wire_w_init(&w);
    static const char *const ok[] = {"ply/dragon.ply", "../x/mesh_1.ply", "X.ply", "x.ply",
                                     "x.ply2"};
    s_submit_one(&w, ok, NULL, 5);
    s_expect(&w, NULL, "distinct paths");
    static const char *const dup[] = {"x.ply", "y.ply", "x.ply"};
    s_submit_one(&w, dup, NULL, 3);
    CHECK(s_rejects_w(&w, "twice", "x.ply twice in one scene"));
    static const char *const empty[] = {"a.ply", ""};
    s_submit_one(&w, empty, NULL, 2);
    CHECK(s_rejects_w(&w, "empty", "an empty path"));
    static const char *const nul[] = {"a.ply", "b\0c.ply"};
    static const size_t nul_len[] = {5, 7};
    s_submit_one(&w, nul, nul_len, 2);
    CHECK(s_rejects_w(&w, "NUL", "a NUL inside a path"));
    /* one path in two scenes is two lookup keys, one in each scene: accepted */
    static const char *const one[] = {"x.ply"};
    s_submit_head(&w, 0, 64, 0, 2);
    s_submit_scene(&w, "a.xml", 5, 1, one, NULL, 1);
    s_submit_scene(&w, "b.xml", 5, 1, one, NULL, 1);
    s_end(&w);
    s_expect(&w, NULL, "x.ply in two scenes");
    /* a duplicate in the second scene, behind a first scene of other files */
    s_submit_head(&w, 0, 64, 0, 2);
    s_submit_scene(&w, "a.xml", 5, 2, ok, NULL, 2);
    s_submit_scene(&w, "b.xml", 5, 3, dup, NULL, 3);
    s_end(&w);
    CHECK(s_rejects_w(&w, "twice", "a duplicate in the second scene"));
    wire_w_free(&w);
}

TEST_NO_LEAK(msg_submit_counts_beyond_the_bytes_are_rejected)
{
    static const char *const two[] = {"a.ply", "b.ply"};
    struct wire_w w;
    wire_w_init(&w);
    s_submit_one(&w, two, NULL, 2);
    s_expect(&w, NULL, "nfiles 2 with 2 files");
    const uint32_t nfiles[] = {3, 1000, PROTO_MAX_FILES, PROTO_MAX_FILES + 1, UINT32_MAX};
    for (size_t k = 0; k < sizeof nfiles / sizeof nfiles[0]; k++) {
        s_submit_head(&w, 0, 64, 0, 1);
        s_submit_scene(&w, "s.xml", 5, nfiles[k], two, NULL, 2);
        s_end(&w);
        char what[64];
        snprintf(what, sizeof what, "nfiles %u with 2 files", nfiles[k]);
        CHECK(s_rejects_w(&w, "file count", what));
    }
    s_submit_head(&w, 0, 64, 0, 1);
    s_submit_scene(&w, "s.xml", 5, 1, two, NULL, 2);
    s_end(&w);
    CHECK(s_rejects_w(&w, "trailing", "nfiles 1 with 2 files"));
    const uint32_t nscenes[] = {2, 3, PROTO_MAX_SCENES, PROTO_MAX_SCENES + 1, UINT32_MAX};
    for (size_t k = 0; k < sizeof nscenes / sizeof nscenes[0]; k++) {
        s_submit_head(&w, 0, 64, 0, nscenes[k]);
        s_submit_scene(&w, "s.xml", 5, 0, NULL, NULL, 0);
        s_end(&w);
        char what[64];
        snprintf(what, sizeof what, "nscenes %u with 1 scene", nscenes[k]);
        CHECK(s_rejects_w(&w, "scene count", what));
    }
    s_submit_head(&w, 0, 64, 0, 1);
    s_submit_scene(&w, "a.xml", 5, 0, NULL, NULL, 0);
    s_submit_scene(&w, "b.xml", 5, 0, NULL, NULL, 0);
    s_end(&w);
    CHECK(s_rejects_w(&w, "trailing", "nscenes 1 with 2 scenes"));
    wire_w_free(&w);
}

/* PROTO_MAX_SCENES scenes of a file each, and a scene of PROTO_MAX_FILES files, round-trip
 * (the flat file list grows scene by scene); one more of either is rejected. */
TEST_NO_LEAK(msg_submit_with_the_most_scenes_and_files_round_trips)
{
    const uint32_t n = PROTO_MAX_SCENES;
    struct msg_scene *sc = xcalloc(n, sizeof *sc);
    struct msg_file *f = xcalloc(PROTO_MAX_FILES, sizeof *f);
    char *names = xmalloc((size_t)n * 16);
    for (uint32_t i = 0; i < n; i++) {
        char *p = names + (size_t)i * 16;
        int len = snprintf(p, 16, "s%05u.xml", i);
        sc[i].name = s_strn(p, (size_t)len);
        s_fill_hash(sc[i].xml, i);
        sc[i].first_file = i;
        sc[i].nfiles = 1;
        f[i].path = s_strn(p, (size_t)len); /* any non-empty key */
        s_fill_hash(f[i].hash, i + 7);
    }
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_SUBMIT;
    m.u.submit.priority = 5;
    m.u.submit.tile = 16;
    m.u.submit.nscenes = n;
    m.u.submit.nfiles = n;
    m.u.submit.scenes = sc;
    m.u.submit.files = f;
    s_round_trip(&m, "SUBMIT of 65536 scenes");
    /* one scene of the most files */
    sc[0].nfiles = PROTO_MAX_FILES;
    m.u.submit.nscenes = 1;
    m.u.submit.nfiles = PROTO_MAX_FILES;
    s_round_trip(&m, "SUBMIT of a scene of 65536 files");
    /* one more of each, written by hand (the encoder asserts the limits) */
    struct wire_w w;
    wire_w_init(&w);
    s_submit_head(&w, 0, 64, 0, n + 1);
    for (uint32_t i = 0; i <= n; i++)
        s_submit_scene(&w, "s.xml", 5, 0, NULL, NULL, 0);
    s_end(&w);
    CHECK(s_rejects_w(&w, "scene count", "65537 scenes, all present"));
    const char **paths = xmallocarray((size_t)PROTO_MAX_FILES + 1, sizeof *paths);
    char *pn = xmalloc(((size_t)PROTO_MAX_FILES + 1) * 16);
    for (size_t i = 0; i <= PROTO_MAX_FILES; i++) {
        snprintf(pn + i * 16, 16, "m%06zu.ply", i);
        paths[i] = pn + i * 16;
    }
    s_submit_one(&w, paths, NULL, (size_t)PROTO_MAX_FILES + 1);
    CHECK(s_rejects_w(&w, "file count", "a scene of 65537 files, all present"));
    s_submit_one(&w, paths, NULL, PROTO_MAX_FILES);
    s_expect(&w, NULL, "a scene of 65536 files written by hand");
    wire_w_free(&w);
    free(pn);
    free(paths);
    free(names);
    free(f);
    free(sc);
}

/* Every count of a client message is bounded by the bytes present before anything is
 * allocated for it: the rejection names the count (not a truncation met while reading what a
 * too-large allocation was made for), and with the address space limited nothing aborts. */
TEST(msg_client_huge_counts_are_rejected_before_allocating)
{
    REQUIRE(s_limit_address_space());
    const uint32_t counts[] = {4000000000u,    UINT32_MAX,         0x80000000u,
                               PROTO_MAX_LIST, PROTO_MAX_LIST + 1, 2};
    static const char *const one[] = {"a.ply"};
    struct msg_job j = s_job_ok();
    struct msg_worker k = s_worker_ok();
    struct msg_image im = s_image_ok();
    struct wire_w w;
    wire_w_init(&w);
    for (size_t c = 0; c < sizeof counts / sizeof counts[0]; c++) {
        for (size_t n = 0; n <= 1; n++) {
            char what[80];
            snprintf(what, sizeof what, "count %u, %zu present", counts[c], n);
            s_submit_head(&w, 0, 64, 0, counts[c]);
            if (n)
                s_submit_scene(&w, "s.xml", 5, 0, NULL, NULL, 0);
            s_end(&w);
            CHECK(s_rejects_w(&w, "scene count", what));
            s_submit_head(&w, 0, 64, 0, 1);
            s_submit_scene(&w, "s.xml", 5, counts[c], one, NULL, n);
            s_end(&w);
            CHECK(s_rejects_w(&w, "file count", what));
            s_need_frame(&w, counts[c], n);
            CHECK(s_rejects_w(&w, "hash count", what));
            s_list_frame(&w, MSG_JOBS, counts[c], &j, n);
            CHECK(s_rejects_w(&w, "job count", what));
            s_list_frame(&w, MSG_WORKERS, counts[c], &k, n);
            CHECK(s_rejects_w(&w, "worker count", what));
            s_list_frame(&w, MSG_IMAGES, counts[c], &im, n);
            CHECK(s_rejects_w(&w, "image count", what));
        }
    }
    wire_w_free(&w);
}

TEST(msg_need_count_must_match_the_hashes)
{
    struct wire_w w;
    wire_w_init(&w);
    s_need_frame(&w, 1, 1);
    s_expect(&w, NULL, "NEED of 1");
    s_need_frame(&w, 0, 0);
    CHECK(s_rejects_w(&w, "hash count", "NEED of 0"));
    s_need_frame(&w, 0, 1);
    CHECK(s_rejects_w(&w, "hash count", "NEED of 0, a hash after it"));
    s_need_frame(&w, 3, 2);
    CHECK(s_rejects_w(&w, "hash count", "NEED of 3 with 2 hashes"));
    s_need_frame(&w, 2, 3);
    CHECK(s_rejects_w(&w, "trailing", "NEED of 2 with 3 hashes"));
    s_need_frame(&w, 2, 2);
    wire_put_u8(&w, 0);
    s_end(&w);
    CHECK(s_rejects_w(&w, "trailing", "NEED of 2 and a byte"));
    s_need_frame(&w, PROTO_MAX_NEED, PROTO_MAX_NEED);
    s_expect(&w, NULL, "NEED of the most hashes");
    s_need_frame(&w, PROTO_MAX_NEED + 1, PROTO_MAX_NEED + 1);
    CHECK(s_rejects_w(&w, "hash count", "NEED of one more, all present"));
    wire_w_free(&w);
}

TEST(msg_put_chunk_lies_within_its_blob)
{
    static const struct {
        uint32_t total, offset;
        size_t len;
        const char *word; /* NULL: accepted */
    } cases[] = {
        {1000, 0, 1000, NULL},
        {1000, 999, 1, NULL},
        {1000, 0, 1, NULL},
        {0, 0, 0, NULL}, /* the whole of an empty blob */
        {PROTO_MAX_BLOB, PROTO_MAX_BLOB - 1, 1, NULL},
        {PROTO_MAX_BLOB, PROTO_MAX_BLOB - PROTO_MAX_CHUNK, PROTO_MAX_CHUNK, NULL},
        {1000, 901, 100, "past"},
        {1000, 1000, 1, "past"},
        {1000, UINT32_MAX, 1, "past"},
        {PROTO_MAX_BLOB, UINT32_MAX - 4, 10, "past"}, /* offset + len wraps 32 bits */
        {0, 1, 0, "past"},
        {0, 0, 1, "past"},
        {1000, 0, 0, "empty chunk"},
        {1000, 1000, 0, "empty chunk"},
        {PROTO_MAX_BLOB + 1, 0, 1, "blob size"},
        {UINT32_MAX, 0, 1, "blob size"},
        {PROTO_MAX_BLOB, 0, PROTO_MAX_CHUNK + 1, "1 MiB"},
    };
    struct wire_w w;
    wire_w_init(&w);
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        s_put_frame(&w, cases[k].total, cases[k].offset, cases[k].len);
        char what[80];
        snprintf(what, sizeof what, "PUT of %zu bytes at %u of %u", cases[k].len, cases[k].offset,
                 cases[k].total);
        s_expect(&w, cases[k].word, what);
    }
    wire_w_free(&w);
}

TEST(msg_stored_holds_at_most_the_largest_blob)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_STORED;
    m.u.stored.have = PROTO_MAX_BLOB;
    struct wire_w w;
    s_encode(&m, &w);
    s_expect(&w, NULL, "have = PROTO_MAX_BLOB");
    const uint32_t bad[] = {PROTO_MAX_BLOB + 1, UINT32_MAX};
    for (size_t k = 0; k < 2; k++) {
        s_put32(w.buf + 8 + PROTO_HASH_SIZE, bad[k]);
        CHECK(s_rejects_w(&w, "stored", "have past the largest blob"));
    }
    wire_w_free(&w);
}

TEST(msg_query_names_a_job_exactly_when_it_asks_about_one)
{
    static const struct {
        uint8_t what;
        uint64_t job;
        const char *word;
    } cases[] = {
        {PROTO_QUERY_JOBS, 0, NULL},
        {PROTO_QUERY_WORKERS, 0, NULL},
        {PROTO_QUERY_JOB, 1, NULL},
        {PROTO_QUERY_IMAGES, UINT64_MAX, NULL},
        {PROTO_QUERY_JOB, 0, "job 0"},
        {PROTO_QUERY_IMAGES, 0, "job 0"},
        {PROTO_QUERY_JOBS, 1, "names a job"},
        {PROTO_QUERY_WORKERS, UINT64_MAX, "names a job"},
        {0, 0, "unknown query"},
        {PROTO_QUERY_MAX + 1, 1, "unknown query"},
        {255, 0, "unknown query"},
    };
    struct wire_w w;
    wire_w_init(&w);
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        s_query_frame(&w, cases[k].what, cases[k].job);
        char what[64];
        snprintf(what, sizeof what, "QUERY %u of job %llu", cases[k].what,
                 (unsigned long long)cases[k].job);
        s_expect(&w, cases[k].word, what);
    }
    wire_w_free(&w);
}

TEST_NO_LEAK(msg_jobs_record_rules_are_checked)
{
    struct msg_job base = s_job_ok(), j[2];
    struct wire_w w;
    wire_w_init(&w);
    for (int k = 0; k < 17; k++) {
        const char *word = NULL;
        j[0] = j[1] = base;
        struct msg_job *b = &j[1]; /* a bad record behind a good one */
        switch (k) {
        case 0:
            break;
        case 1: /* done equals total: accepted */
            b->tiles_done = b->tiles_total = UINT64_MAX;
            b->images_done = 3, b->images_failed = 1, b->images_total = 4;
            break;
        case 2:
            b->tiles_done = 101, word = "tiles";
            break;
        case 3:
            b->tiles_done = UINT64_MAX, b->tiles_total = 0, word = "tiles";
            break;
        case 4:
            b->id = 0, word = "job 0";
            break;
        case 5:
            b->state = 0, word = "state";
            break;
        case 6:
            b->state = PROTO_JOB_STATE_MAX + 1, word = "state";
            break;
        case 7:
            b->priority = PROTO_PRIORITY_MAX + 1, word = "priority";
            break;
        case 8:
            b->priority = INT32_MIN, word = "priority";
            break;
        case 9:
            b->images_done = 3, b->images_failed = 2, b->images_total = 4, word = "images";
            break;
        case 10: /* the sum wraps to 0 in 32 bits */
            b->images_done = UINT32_MAX, b->images_failed = 1, b->images_total = 0;
            word = "images";
            break;
        case 11:
            b->tile = 0, word = "tile side";
            break;
        case 12:
            b->tile = PROTO_MAX_TILE + 1, word = "tile side";
            break;
        case 13: /* every state and both ends of the priorities */
            b->state = PROTO_JOB_CANCELLED, b->priority = PROTO_PRIORITY_MIN;
            j[0].state = PROTO_JOB_QUEUED, j[0].priority = PROTO_PRIORITY_MAX;
            break;
        case 14:
            b->images_done = UINT32_MAX, b->images_failed = 0, b->images_total = UINT32_MAX;
            break;
        case 15: /* empty strings */
            b->name = s_str(""), b->owner = s_str("");
            break;
        default:
            b->name = s_strn("a\0b", 3), word = "NUL";
            break;
        }
        s_list_frame(&w, MSG_JOBS, 2, j, 2);
        char what[64];
        snprintf(what, sizeof what, "JOBS record case %d", k);
        s_expect(&w, word, what);
    }
    wire_w_free(&w);
}

TEST_NO_LEAK(msg_workers_record_rules_are_checked)
{
    static const struct {
        uint32_t threads;
        uint8_t state;
        const char *word;
    } cases[] = {
        {1, PROTO_WORKER_IDLE, NULL},
        {PROTO_MAX_THREADS, PROTO_WORKER_SILENT, NULL},
        {0, PROTO_WORKER_IDLE, "thread"},
        {PROTO_MAX_THREADS + 1, PROTO_WORKER_BUSY, "thread"},
        {UINT32_MAX, PROTO_WORKER_BUSY, "thread"},
        {8, 0, "state"},
        {8, PROTO_WORKER_SILENT + 1, "state"},
        {8, 255, "state"},
    };
    struct msg_worker k[2];
    struct wire_w w;
    wire_w_init(&w);
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        k[0] = k[1] = s_worker_ok();
        k[1].threads = cases[c].threads;
        k[1].state = cases[c].state;
        s_list_frame(&w, MSG_WORKERS, 2, k, 2);
        char what[64];
        snprintf(what, sizeof what, "worker of %u threads, state %u", cases[c].threads,
                 cases[c].state);
        s_expect(&w, cases[c].word, what);
    }
    wire_w_free(&w);
}

TEST_NO_LEAK(msg_images_record_rules_are_checked)
{
    static const struct {
        const char *name;
        size_t len;
        uint8_t state;
        uint64_t size;
        const char *word;
    } cases[] = {
        {"f.png", 5, PROTO_IMAGE_WRITTEN, UINT64_MAX, NULL},
        {"f.png", 5, PROTO_IMAGE_WRITTEN, 0, NULL},
        {"f.png", 5, PROTO_IMAGE_PENDING, 0, NULL},
        {"f.png", 5, PROTO_IMAGE_FAILED, 0, NULL},
        {"../out/f.png", 12, PROTO_IMAGE_PENDING, 0, NULL}, /* a lookup key, never a path */
        {"f.png", 5, PROTO_IMAGE_PENDING, 1, "size"},
        {"f.png", 5, PROTO_IMAGE_PENDING, UINT64_MAX, "size"},
        {"f.png", 5, PROTO_IMAGE_FAILED, 12345, "size"},
        {"f.png", 5, 0, 0, "state"},
        {"f.png", 5, PROTO_IMAGE_FAILED + 1, 0, "state"},
        {"", 0, PROTO_IMAGE_PENDING, 0, "empty"},
        {"f\0.png", 6, PROTO_IMAGE_PENDING, 0, "NUL"},
    };
    struct msg_image im[2];
    struct wire_w w;
    wire_w_init(&w);
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        im[0] = s_image_ok();
        im[1] =
            (struct msg_image){s_strn(cases[c].name, cases[c].len), cases[c].state, cases[c].size};
        s_list_frame(&w, MSG_IMAGES, 2, im, 2);
        char what[64];
        snprintf(what, sizeof what, "IMAGES record case %zu", c);
        s_expect(&w, cases[c].word, what);
    }
    /* an IMAGES reply is of one job, never of job 0 */
    im[0] = s_image_ok();
    s_list_frame(&w, MSG_IMAGES, 1, im, 1);
    memset(w.buf + 8 + 4, 0, 8);
    CHECK(s_rejects_w(&w, "job 0", "IMAGES of job 0"));
    wire_w_free(&w);
}

/* JOBS, WORKERS and IMAGES: the count is exactly the records present, at most PROTO_MAX_LIST;
 * an empty list is a list. */
TEST_NO_LEAK(msg_list_counts_must_match_the_records)
{
    static const int types[] = {MSG_JOBS, MSG_WORKERS, MSG_IMAGES};
    static const char *const words[] = {"job count", "worker count", "image count"};
    const size_t max = PROTO_MAX_LIST;
    struct msg_job *j = xcalloc(max + 1, sizeof *j);
    struct msg_worker *k = xcalloc(max + 1, sizeof *k);
    struct msg_image *im = xcalloc(max + 1, sizeof *im);
    for (size_t i = 0; i <= max; i++) {
        j[i] = s_job_ok();
        k[i] = s_worker_ok();
        im[i] = s_image_ok();
    }
    const void *recs[] = {j, k, im};
    struct wire_w w;
    wire_w_init(&w);
    for (int t = 0; t < 3; t++) {
        const char *name = msg_type_name(types[t]);
        s_list_frame(&w, types[t], 0, recs[t], 0);
        s_expect(&w, NULL, name);
        s_list_frame(&w, types[t], 3, recs[t], 3);
        s_expect(&w, NULL, name);
        s_list_frame(&w, types[t], 4, recs[t], 3); /* within the bound, then truncated */
        CHECK(s_rejects_w(&w, NULL, name));
        s_list_frame(&w, types[t], 100, recs[t], 3);
        CHECK(s_rejects_w(&w, words[t], name));
        s_list_frame(&w, types[t], 2, recs[t], 3);
        CHECK(s_rejects_w(&w, "trailing", name));
        s_list_frame(&w, types[t], 0, recs[t], 1);
        CHECK(s_rejects_w(&w, "trailing", name));
        s_list_frame(&w, types[t], (uint32_t)max, recs[t], max);
        s_expect(&w, NULL, name);
        s_list_frame(&w, types[t], (uint32_t)max + 1, recs[t], max + 1);
        CHECK(s_rejects_w(&w, words[t], name));
    }
    wire_w_free(&w);
    free(im);
    free(k);
    free(j);
}

TEST(msg_control_value_follows_the_action)
{
    static const struct {
        uint64_t job;
        uint8_t action;
        uint32_t value; /* the i32's bits */
        const char *word;
    } cases[] = {
        {1, PROTO_ACT_PAUSE, 0, NULL},
        {UINT64_MAX, PROTO_ACT_CANCEL, 0, NULL},
        {3, PROTO_ACT_PRIORITY, (uint32_t)PROTO_PRIORITY_MIN, NULL},
        {3, PROTO_ACT_PRIORITY, PROTO_PRIORITY_MAX, NULL},
        {3, PROTO_ACT_PRIORITY, 0, NULL},
        {3, PROTO_ACT_PRIORITY, (uint32_t)(PROTO_PRIORITY_MIN - 1), "value"},
        {3, PROTO_ACT_PRIORITY, PROTO_PRIORITY_MAX + 1, "value"},
        {3, PROTO_ACT_PRIORITY, 0x80000000u, "value"},
        {3, PROTO_ACT_PAUSE, 1, "value"},
        {3, PROTO_ACT_RESUME, 0xffffffffu, "value"},
        {3, PROTO_ACT_CANCEL, 5, "value"},
        {3, 0, 0, "action"},
        {3, PROTO_ACT_MAX + 1, 0, "action"},
        {0, PROTO_ACT_PAUSE, 0, "job 0"},
    };
    struct wire_w w;
    wire_w_init(&w);
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        s_control_frame(&w, cases[k].job, cases[k].action, cases[k].value);
        char what[80];
        snprintf(what, sizeof what, "CONTROL job %llu, action %u, value bits 0x%x",
                 (unsigned long long)cases[k].job, cases[k].action, cases[k].value);
        s_expect(&w, cases[k].word, what);
    }
    wire_w_free(&w);
}

TEST(msg_get_names_an_image_of_a_job)
{
    struct wire_w w;
    wire_w_init(&w);
    s_get_frame(&w, 1, "f.png", 5);
    s_expect(&w, NULL, "GET f.png of job 1");
    s_get_frame(&w, 1, "../../etc/passwd", 16); /* looked up, never opened: accepted */
    s_expect(&w, NULL, "GET of a path-like name");
    s_get_frame(&w, 0, "f.png", 5);
    CHECK(s_rejects_w(&w, "job 0", "GET of job 0"));
    s_get_frame(&w, 1, "", 0);
    CHECK(s_rejects_w(&w, "empty", "GET of an empty name"));
    s_get_frame(&w, 1, "f\0.png", 6);
    CHECK(s_rejects_w(&w, "NUL", "GET of a name with a NUL"));
    wire_w_free(&w);
}

TEST(msg_data_chunk_lies_within_its_image)
{
    static const struct {
        uint64_t total, offset;
        size_t len;
        const char *word;
    } cases[] = {
        {1000, 0, 1000, NULL},
        {1000, 999, 1, NULL},
        {1000, 1000, 0, NULL}, /* the end */
        {0, 0, 0, NULL},       /* an empty image */
        {UINT64_MAX, UINT64_MAX - 1, 1, NULL},
        {(uint64_t)1 << 40, 0, PROTO_MAX_CHUNK, NULL},
        {1000, 901, 100, "past"},
        {1000, 1001, 0, "past"},
        {1000, UINT64_MAX, 0, "past"},
        {UINT64_MAX, UINT64_MAX, 1, "past"}, /* offset + len wraps 64 bits */
        {1000, UINT64_MAX - 10, 20, "past"},
        {0, 0, 1, "past"},
        {1000, 0, 0, "empty chunk"},
        {1000, 999, 0, "empty chunk"},
        {(uint64_t)1 << 40, 0, PROTO_MAX_CHUNK + 1, "1 MiB"},
    };
    struct wire_w w;
    wire_w_init(&w);
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        s_data_frame(&w, cases[k].total, cases[k].offset, cases[k].len);
        char what[96];
        snprintf(what, sizeof what, "DATA of %zu bytes at %llu of %llu", cases[k].len,
                 (unsigned long long)cases[k].offset, (unsigned long long)cases[k].total);
        s_expect(&w, cases[k].word, what);
    }
    wire_w_free(&w);
}

/* msg_encode asserts the field rules on what it is given: a message the decoder would reject
 * is never written. Each is encoded in a child process, which must abort. */
static int s_encode_aborts(const struct msg *m)
{
    fflush(stderr);
    pid_t pid = fork();
    if (pid == 0) {
        if (!freopen("/dev/null", "w", stderr))
            _exit(3);
        struct wire_w w;
        s_encode(m, &w);
        wire_w_free(&w);
        _exit(0);
    }
    int st = 0;
    if (pid < 0 || waitpid(pid, &st, 0) < 0)
        return 0;
    return WIFSIGNALED(st) && WTERMSIG(st) == SIGABRT;
}

TEST(msg_encode_asserts_the_client_field_rules)
{
    struct msg s[NSAMPLES_MAX];
    int n = s_samples(s);
    struct msg m, *sub = NULL, *jobs = NULL, *put = NULL, *data = NULL, *images = NULL;
    for (int i = 0; i < n; i++) {
        if (s[i].type == MSG_SUBMIT && !sub)
            sub = &s[i];
        if (s[i].type == MSG_JOBS && !jobs)
            jobs = &s[i];
        if (s[i].type == MSG_PUT && !put)
            put = &s[i];
        if (s[i].type == MSG_DATA && !data)
            data = &s[i];
        if (s[i].type == MSG_IMAGES && !images)
            images = &s[i];
    }
    REQUIRE(sub && jobs && put && data && images);
    m = *sub;
    m.u.submit.priority = PROTO_PRIORITY_MAX + 1;
    CHECK(s_encode_aborts(&m));
    m = *sub;
    m.u.submit.tile = 0;
    CHECK(s_encode_aborts(&m));
    m = *sub;
    m.u.submit.nscenes = 0;
    CHECK(s_encode_aborts(&m));
    struct msg_scene sc[3];
    struct msg_file f[5];
    memcpy(sc, sub->u.submit.scenes, sizeof sc);
    memcpy(f, sub->u.submit.files, sizeof f);
    m = *sub;
    m.u.submit.scenes = sc;
    m.u.submit.files = f;
    sc[2].name = s_str("a/b.xml");
    CHECK(s_encode_aborts(&m));
    sc[2].name = sub->u.submit.scenes[2].name;
    f[3].path = f[2].path; /* the third scene's first two paths the same */
    CHECK(s_encode_aborts(&m));
    f[3].path = sub->u.submit.files[3].path;
    m.u.submit.nfiles = 4; /* the last scene's files run past the list */
    CHECK(s_encode_aborts(&m));
    struct msg_job j[2];
    memcpy(j, jobs->u.jobs.jobs, sizeof j);
    m = *jobs;
    m.u.jobs.jobs = j;
    j[1].tiles_done = 1, j[1].tiles_total = 0;
    CHECK(s_encode_aborts(&m));
    m = *put;
    m.u.put.offset += 1;
    CHECK(s_encode_aborts(&m));
    m = *data;
    m.u.data.total -= 1;
    CHECK(s_encode_aborts(&m));
    struct msg_image im[3];
    memcpy(im, images->u.images.images, sizeof im);
    m = *images;
    m.u.images.images = im;
    im[1].size = 5; /* a pending image */
    CHECK(s_encode_aborts(&m));
    memset(&m, 0, sizeof m);
    m.type = MSG_QUERY;
    m.u.query.what = PROTO_QUERY_JOB;
    CHECK(s_encode_aborts(&m));
    memset(&m, 0, sizeof m);
    m.type = MSG_CONTROL;
    m.u.control.job = 1;
    m.u.control.action = PROTO_ACT_PRIORITY;
    m.u.control.value = PROTO_PRIORITY_MIN - 1;
    CHECK(s_encode_aborts(&m));
    memset(&m, 0, sizeof m);
    m.type = MSG_NEED;
    CHECK(s_encode_aborts(&m));
}

/* The client messages' frames of s_string_frame (which 5 to 13), closed. */
static void s_client_string_frame(struct wire_w *w, int which, const char *s, size_t len)
{
    static const char *const one[1] = {"p"};
    const char *path[1] = {s};
    struct msg_job j = s_job_ok();
    struct msg_worker k = s_worker_ok();
    struct msg_image im = s_image_ok();
    switch (which) {
    case 5:
    case 6:
        s_submit_head_named(w, which == 5 ? s_strn(s, len) : s_str("j"),
                            which == 5 ? s_str("") : s_strn(s, len), 0, 64, 0, 1);
        s_submit_scene(w, "s.xml", 5, 0, NULL, NULL, 0);
        break;
    case 7:
        s_submit_head(w, 0, 64, 0, 1);
        s_submit_scene(w, s, len, 0, one, NULL, 0);
        break;
    case 8:
        s_submit_head(w, 0, 64, 0, 1);
        s_submit_scene(w, "s.xml", 5, 1, path, &len, 1);
        break;
    case 9:
    case 10:
        *(which == 9 ? &j.name : &j.owner) = s_strn(s, len);
        s_list_frame(w, MSG_JOBS, 1, &j, 1);
        return;
    case 11:
        k.name = s_strn(s, len);
        s_list_frame(w, MSG_WORKERS, 1, &k, 1);
        return;
    case 12:
        im.name = s_strn(s, len);
        s_list_frame(w, MSG_IMAGES, 1, &im, 1);
        return;
    default:
        s_get_frame(w, 1, s, len);
        return;
    }
    s_end(w);
}

/* Frames whose one string is `len` bytes long (all present): HELLO name, GOODBYE reason,
 * ERROR text, MANIFEST name, MANIFEST file name, and every string of the client messages. */
static void s_string_frame(struct wire_w *w, int which, const char *s, size_t len)
{
    uint8_t h[PROTO_HASH_SIZE];
    s_fill_hash(h, 9);
    switch (which) {
    case 0:
        s_begin(w, MSG_HELLO);
        wire_put_u16(w, 1);
        wire_put_u16(w, 1);
        wire_put_u32(w, 4);
        wire_put_str(w, s, len);
        break;
    case 1:
        s_begin(w, MSG_GOODBYE);
        wire_put_str(w, s, len);
        break;
    case 2:
        s_begin(w, MSG_ERROR);
        wire_put_u64(w, 9);
        wire_put_u32(w, 1);
        wire_put_str(w, s, len);
        break;
    case 3:
        s_begin(w, MSG_MANIFEST);
        wire_put_bytes(w, h, sizeof h);
        wire_put_bytes(w, h, sizeof h);
        wire_put_str(w, s, len);
        wire_put_u32(w, 0);
        break;
    case 4:
        s_begin(w, MSG_MANIFEST);
        wire_put_bytes(w, h, sizeof h);
        wire_put_bytes(w, h, sizeof h);
        wire_put_str(w, "n", 1);
        wire_put_u32(w, 1);
        wire_put_str(w, s, len);
        wire_put_bytes(w, h, sizeof h);
        break;
    default:
        s_client_string_frame(w, which, s, len);
        return;
    }
    s_end(w);
}

#define S_NSTRING_FRAMES 14

static const char *const s_string_frame_names[S_NSTRING_FRAMES] = {
    "HELLO name",  "GOODBYE reason", "ERROR text",        "MANIFEST name",    "MANIFEST file name",
    "SUBMIT name", "SUBMIT owner",   "SUBMIT scene name", "SUBMIT file path", "JOBS name",
    "JOBS owner",  "WORKERS name",   "IMAGES name",       "GET name"};

/* Bytes after the string in an s_string_frame (a MANIFEST's count, a file's hash, the rest of
 * a SUBMIT, a record, a GET). */
static size_t s_string_frame_tail(int which)
{
    static const size_t tail[S_NSTRING_FRAMES] = {
        0,
        0,
        0,
        4,
        PROTO_HASH_SIZE,
        2 + 16 + PROTO_HASH_SIZE + 7 + 4, /* owner "", 4 u32, the scene "s.xml" */
        16 + PROTO_HASH_SIZE + 7 + 4,     /* 4 u32, the scene */
        4,                                /* nfiles */
        PROTO_HASH_SIZE,                  /* the file's blob */
        5 + 49,                           /* owner "ann", the record's numbers */
        49,                               /* the record's numbers */
        21,                               /* threads, state, job, tiles_per_s, heard_ms */
        9,                                /* state, size */
        8,                                /* offset */
    };
    return tail[which];
}

TEST(msg_strings_longer_than_the_limit_are_rejected)
{
    static char s[PROTO_MAX_STRING + 2];
    memset(s, 'q', sizeof s);
    struct wire_w w;
    wire_w_init(&w);
    for (int which = 0; which < S_NSTRING_FRAMES; which++) {
        s_string_frame(&w, which, s, PROTO_MAX_STRING);
        CHECK(s_accepts(w.buf, w.len, s_string_frame_names[which]));
        s_string_frame(&w, which, s, PROTO_MAX_STRING + 1);
        CHECK(s_rejects_w(&w, NULL, s_string_frame_names[which]));
        /* a length that runs past the frame */
        s_string_frame(&w, which, s, 10);
        w.len -= 10 + s_string_frame_tail(which);
        s_end(&w);
        CHECK(s_rejects_w(&w, NULL, s_string_frame_names[which]));
        /* length 0xffff (past the limit and the frame) with no bytes */
        s_string_frame(&w, which, s, 0);
        w.buf[w.len - 2 - s_string_frame_tail(which)] = 0xff;
        w.buf[w.len - 1 - s_string_frame_tail(which)] = 0xff;
        CHECK(s_rejects_w(&w, NULL, s_string_frame_names[which]));
    }
    wire_w_free(&w);
}

/* A complete frame with a 4097-byte string is not truncated: the message must say what is
 * wrong (the string is too long), so the operator reading the log is not misled. */
TEST(msg_overlong_string_message_names_the_string)
{
    static char s[PROTO_MAX_STRING + 1];
    memset(s, 'q', sizeof s);
    struct wire_w w;
    wire_w_init(&w);
    for (int which = 0; which < S_NSTRING_FRAMES; which++) {
        s_string_frame(&w, which, s, PROTO_MAX_STRING + 1);
        CHECK(s_rejects_w(&w, "string", s_string_frame_names[which]));
    }
    wire_w_free(&w);
}

/* PROTOCOL.md, "Message layout": strings are UTF-8 with no NUL, and a message that does not
 * follow the spec is rejected. The same rule as for MANIFEST file names, for every string. */
TEST(msg_strings_with_a_nul_byte_are_rejected)
{
    static const char s[] = "job\0done";
    struct wire_w w;
    wire_w_init(&w);
    for (int which = 0; which < S_NSTRING_FRAMES; which++) {
        s_string_frame(&w, which, s, sizeof s - 1);
        CHECK(s_rejects_w(&w, "NUL", s_string_frame_names[which]));
    }
    wire_w_free(&w);
}

/* ---- random input ---------------------------------------------------------------------- */

TEST(msg_random_bytes_never_crash_and_accepted_ones_are_canonical)
{
    uint8_t buf[300];
    int accepted;
    s_seed(1);
    for (int i = 0; i < 100000; i++) {
        size_t len = s_below(301);
        for (size_t k = 0; k < len; k++)
            buf[k] = (uint8_t)s_rand();
        if (!s_canonical(buf, len, &accepted)) {
            CHECK(!"random bytes");
            break;
        }
    }
}

/* Random bodies behind a valid header reach every body decoder. */
TEST(msg_random_bodies_never_crash_and_accepted_ones_are_canonical)
{
    static const size_t typical[] = {0, 4, 13, 17, 18, 20, 28, 32, 36, 44, 48, 60, 72, 84, 110};
    uint8_t buf[8 + 300];
    int accepted, n_accepted = 0;
    s_seed(2);
    for (int i = 0; i < 100000; i++) {
        size_t body =
            s_below(2) ? typical[s_below(sizeof typical / sizeof typical[0])] : s_below(301);
        buf[0] = 0x54;
        buf[1] = 0x53;
        buf[2] = PROTO_VERSION;
        buf[3] = (uint8_t)s_below(MSG_DATA + 2); /* every type and an unknown one */
        s_put32(buf + 4, (uint32_t)body);
        for (size_t k = 0; k < body; k++) /* small values make plausible lengths and counts */
            buf[8 + k] = (uint8_t)(s_below(3) ? s_below(4) : s_rand());
        if (!s_canonical(buf, 8 + body, &accepted)) {
            CHECK(!"random body");
            break;
        }
        n_accepted += accepted;
    }
    if (n_accepted <= 500)
        fprintf(stderr, "  only %d accepted\n", n_accepted);
    CHECK(n_accepted > 500); /* the canonical check was exercised */
}

TEST(msg_mutations_of_valid_frames_never_crash_and_accepted_ones_are_canonical)
{
    struct msg s[NSAMPLES_MAX];
    int n = s_samples(s), n_accepted = 0, accepted;
    struct wire_w w;
    s_seed(3);
    for (int i = 0; i < 10000; i++) {
        s_encode(&s[s_below((uint32_t)n)], &w);
        int muts = 1 + (int)s_below(4);
        for (int k = 0; k < muts; k++) {
            switch (s_below(5)) {
            case 0: /* a random byte */
                w.buf[s_below((uint32_t)w.len)] = (uint8_t)s_rand();
                break;
            case 1: /* one bit */
                w.buf[s_below((uint32_t)w.len)] ^= (uint8_t)(1u << s_below(8));
                break;
            case 2: /* truncate */
                w.len = s_below((uint32_t)w.len + 1);
                break;
            case 3: { /* extend */
                uint32_t more = 1 + s_below(64);
                for (uint32_t b = 0; b < more; b++)
                    wire_put_u8(&w, (uint8_t)s_rand());
                break;
            }
            default: /* a small value into a field-sized slot */
                if (w.len >= 4) {
                    uint32_t at = s_below((uint32_t)w.len - 3);
                    s_put32(w.buf + at, s_below(3) ? s_below(8) : 0xffffffffu - s_below(8));
                }
                break;
            }
            if (w.len < 8)
                break;
        }
        if (w.len >= 8 && s_below(4)) /* mostly keep the length consistent, to go deeper */
            s_end(&w);
        if (!s_canonical(w.buf, w.len, &accepted)) {
            CHECK(!"mutated frame");
            wire_w_free(&w);
            break;
        }
        n_accepted += accepted;
        wire_w_free(&w);
    }
    if (n_accepted <= 500)
        fprintf(stderr, "  only %d accepted\n", n_accepted);
    CHECK(n_accepted > 500);
}

/* ---- the manifest hash ----------------------------------------------------------------- */

static struct msg s_manifest_msg(struct msg_file *files, uint32_t n)
{
    static const char *const names[] = {"ply/dragon.ply", "../x/mesh_1.ply", "bunny.ply",
                                        "../windmill/mesh_1.ply"};
    for (uint32_t i = 0; i < n; i++) {
        files[i].path = s_str(names[i % 4]);
        s_fill_hash(files[i].hash, 50 + i);
    }
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_MANIFEST;
    s_fill_hash(m.u.manifest.scene, 1);
    s_fill_hash(m.u.manifest.xml, 2);
    m.u.manifest.name = s_str("dragon.xml");
    m.u.manifest.count = n;
    m.u.manifest.files = files;
    return m;
}

TEST(msg_manifest_hash_is_stable)
{
    struct msg_file f[4], g[4];
    struct msg a = s_manifest_msg(f, 4), b = s_manifest_msg(g, 4);
    /* b's strings live elsewhere: the hash is of content, not of pointers */
    char copy[4][32];
    for (int i = 0; i < 4; i++) {
        memcpy(copy[i], g[i].path.p, g[i].path.len);
        g[i].path.p = copy[i];
    }
    uint8_t h1[PROTO_HASH_SIZE], h2[PROTO_HASH_SIZE], h3[PROTO_HASH_SIZE];
    msg_manifest_hash(&a, h1);
    msg_manifest_hash(&a, h2);
    msg_manifest_hash(&b, h3);
    CHECK_HASH(h1, h2);
    CHECK_HASH(h1, h3);
    /* and a decoded copy hashes the same */
    struct wire_w w;
    s_encode(&a, &w);
    struct msg d;
    struct diag dg;
    diag_clear(&dg);
    REQUIRE(msg_decode(w.buf, w.len, &d, &dg) == 0);
    msg_manifest_hash(&d, h3);
    CHECK_HASH(h1, h3);
    msg_release(&d);
    wire_w_free(&w);
}

TEST(msg_manifest_hash_changes_with_any_file_hash_or_name)
{
    struct msg_file f[4];
    struct msg m = s_manifest_msg(f, 4);
    uint8_t base[PROTO_HASH_SIZE], h[PROTO_HASH_SIZE];
    msg_manifest_hash(&m, base);
    for (int i = 0; i < 4; i++) {
        for (int byte = 0; byte < PROTO_HASH_SIZE; byte += 31) {
            f[i].hash[byte] ^= 0x01;
            msg_manifest_hash(&m, h);
            CHECK(memcmp(h, base, sizeof h) != 0);
            f[i].hash[byte] ^= 0x01;
        }
        char name[32];
        struct msg_str old = f[i].path;
        memcpy(name, old.p, old.len);
        name[old.len - 1] ^= 0x20; /* one character */
        f[i].path = s_strn(name, old.len);
        msg_manifest_hash(&m, h);
        CHECK(memcmp(h, base, sizeof h) != 0);
        name[old.len - 1] ^= 0x20;
        f[i].path = s_strn(name, old.len - 1); /* one character shorter */
        msg_manifest_hash(&m, h);
        CHECK(memcmp(h, base, sizeof h) != 0);
        f[i].path = old;
    }
    m.u.manifest.xml[5] ^= 0x80;
    msg_manifest_hash(&m, h);
    CHECK(memcmp(h, base, sizeof h) != 0);
    m.u.manifest.xml[5] ^= 0x80;
    m.u.manifest.name = s_str("dragon2.xml");
    msg_manifest_hash(&m, h);
    CHECK(memcmp(h, base, sizeof h) != 0);
    m.u.manifest.name = s_str("dragon.xml");
    m.u.manifest.count = 3; /* a file fewer */
    msg_manifest_hash(&m, h);
    CHECK(memcmp(h, base, sizeof h) != 0);
    m.u.manifest.count = 4;
    msg_manifest_hash(&m, h);
    CHECK_HASH(h, base);
}

TEST(msg_manifest_hash_ignores_the_scene_field)
{
    struct msg_file f[4];
    struct msg m = s_manifest_msg(f, 4);
    uint8_t base[PROTO_HASH_SIZE], h[PROTO_HASH_SIZE];
    msg_manifest_hash(&m, base);
    memset(m.u.manifest.scene, 0, PROTO_HASH_SIZE);
    msg_manifest_hash(&m, h);
    CHECK_HASH(h, base);
    memcpy(m.u.manifest.scene, base, PROTO_HASH_SIZE); /* a manifest naming its own hash */
    msg_manifest_hash(&m, h);
    CHECK_HASH(h, base);
}

/* PROTOCOL.md: the scene hash is BLAKE2b-256 of the manifest body after the scene field.
 * Assembled here byte by byte, independent of the encoder. */
TEST(msg_manifest_hash_is_blake2b_of_the_body_after_scene)
{
    struct msg_file f[2];
    struct msg m = s_manifest_msg(f, 2);
    uint8_t body[512];
    size_t n = 0;
    memcpy(body + n, m.u.manifest.xml, PROTO_HASH_SIZE);
    n += PROTO_HASH_SIZE;
    body[n++] = (uint8_t)m.u.manifest.name.len;
    body[n++] = 0;
    memcpy(body + n, m.u.manifest.name.p, m.u.manifest.name.len);
    n += m.u.manifest.name.len;
    s_put32(body + n, 2);
    n += 4;
    for (int i = 0; i < 2; i++) {
        body[n++] = (uint8_t)f[i].path.len;
        body[n++] = 0;
        memcpy(body + n, f[i].path.p, f[i].path.len);
        n += f[i].path.len;
        memcpy(body + n, f[i].hash, PROTO_HASH_SIZE);
        n += PROTO_HASH_SIZE;
    }
    uint8_t want[PROTO_HASH_SIZE], got[PROTO_HASH_SIZE];
    REQUIRE(sodium_init() >= 0);
    crypto_generichash(want, sizeof want, body, n, NULL, 0);
    msg_manifest_hash(&m, got);
    CHECK_HASH(got, want);
    msg_hash(body, n, got);
    CHECK_HASH(got, want);
}

TEST(msg_type_names_follow_the_table)
{
    CHECK(strcmp(msg_type_name(MSG_HELLO), "HELLO") == 0);
    CHECK(strcmp(msg_type_name(MSG_RESULT), "RESULT") == 0);
    CHECK(strcmp(msg_type_name(MSG_LOADED), "LOADED") == 0);
    CHECK(strcmp(msg_type_name(0), "UNKNOWN") == 0);
    CHECK(strcmp(msg_type_name(MSG_SUBMIT), "SUBMIT") == 0);
    CHECK(strcmp(msg_type_name(MSG_DATA), "DATA") == 0);
    CHECK(strcmp(msg_type_name(24), "UNKNOWN") == 0);
    CHECK(strcmp(msg_type_name(-1), "UNKNOWN") == 0);
}

TEST_MAIN(
    RUN(msg_round_trips_every_type_with_every_field_set);
    RUN(msg_round_trips_manifest_with_the_most_files); RUN(msg_tile_has_the_exact_byte_layout);
    RUN(msg_result_has_the_exact_byte_layout); RUN(msg_result_run_has_the_exact_byte_layout);
    RUN(msg_result_pixels_round_trip_through_runs_and_literals);
    RUN(msg_result_packets_follow_the_rules); RUN(msg_hello_has_the_exact_byte_layout);
    RUN(msg_truncated_at_every_offset_is_rejected);
    RUN(msg_length_field_not_matching_the_frame_is_rejected); RUN(msg_trailing_bytes_are_rejected);
    RUN(msg_bad_magic_is_rejected); RUN(msg_other_protocol_version_is_rejected);
    RUN(msg_unknown_type_is_rejected); RUN(msg_frame_shorter_than_the_header_is_rejected);
    RUN(msg_tile_outside_the_image_is_rejected); RUN(msg_tile_of_bad_size_is_rejected);
    RUN(msg_tile_image_size_out_of_range_is_rejected); RUN(msg_tile_unknown_flags_are_rejected);
    RUN(msg_result_pixel_bytes_must_match_the_tile);
    RUN(msg_result_non_finite_or_negative_pixel_is_rejected);
    RUN(msg_result_rectangle_out_of_range_is_rejected); RUN(msg_blob_size_must_match_the_bytes);
    RUN(msg_blob_of_the_largest_size_is_accepted_one_more_rejected);
    RUN(msg_frame_larger_than_the_largest_message_is_rejected);
    RUN(msg_manifest_count_beyond_the_bytes_is_rejected);
    RUN(msg_manifest_huge_count_is_rejected_before_allocating);
    RUN(msg_manifest_more_than_the_most_files_is_rejected);
    RUN(msg_manifest_bad_names_are_rejected); RUN(msg_manifest_duplicate_names_are_rejected);
    RUN(msg_hello_field_rules_are_checked); RUN(msg_welcome_timeout_must_exceed_heartbeat);
    RUN(msg_submit_has_the_exact_byte_layout); RUN(msg_jobs_has_the_exact_byte_layout);
    RUN(msg_small_client_messages_have_the_exact_byte_layout);
    RUN(msg_submit_field_rules_are_checked); RUN(msg_submit_scene_names_are_file_names);
    RUN(msg_submit_paths_follow_the_manifest_rules);
    RUN(msg_submit_counts_beyond_the_bytes_are_rejected);
    RUN(msg_submit_with_the_most_scenes_and_files_round_trips);
    RUN(msg_client_huge_counts_are_rejected_before_allocating);
    RUN(msg_need_count_must_match_the_hashes); RUN(msg_put_chunk_lies_within_its_blob);
    RUN(msg_stored_holds_at_most_the_largest_blob);
    RUN(msg_query_names_a_job_exactly_when_it_asks_about_one);
    RUN(msg_jobs_record_rules_are_checked); RUN(msg_workers_record_rules_are_checked);
    RUN(msg_images_record_rules_are_checked); RUN(msg_list_counts_must_match_the_records);
    RUN(msg_control_value_follows_the_action); RUN(msg_get_names_an_image_of_a_job);
    RUN(msg_data_chunk_lies_within_its_image); RUN(msg_encode_asserts_the_client_field_rules);
    RUN(msg_strings_longer_than_the_limit_are_rejected);
    RUN(msg_overlong_string_message_names_the_string);
    RUN(msg_strings_with_a_nul_byte_are_rejected);
    RUN(msg_random_bytes_never_crash_and_accepted_ones_are_canonical);
    RUN(msg_random_bodies_never_crash_and_accepted_ones_are_canonical);
    RUN(msg_mutations_of_valid_frames_never_crash_and_accepted_ones_are_canonical);
    RUN(msg_manifest_hash_is_stable); RUN(msg_manifest_hash_changes_with_any_file_hash_or_name);
    RUN(msg_manifest_hash_ignores_the_scene_field);
    RUN(msg_manifest_hash_is_blake2b_of_the_body_after_scene); RUN(msg_type_names_follow_the_table))
