/* proto/msg.h: the messages of the job protocol (PROTOCOL.md) and their codec.
 *
 * Owns: the message table (MSG_TYPES, one X-macro list), the decoded form of
 * every message, msg_encode and msg_decode. The decoder checks every byte it
 * reads against PROTOCOL.md's field rules and limits and rejects anything else
 * with one diagnostic; it allocates only for the lists of a MANIFEST, a SUBMIT,
 * JOBS, WORKERS and IMAGES, and only after checking their counts against the
 * bytes present. Large payloads (blob
 * bytes, pixels) are not copied: the decoded message points into the frame,
 * which must outlive it.
 *
 * Not here: sockets (link.c), what the coordinator and worker do with a
 * message. This file knows nothing of ZeroMQ or of ray tracing. */
#ifndef TESSERA_PROTO_MSG_H
#define TESSERA_PROTO_MSG_H

#include <stddef.h>
#include <stdint.h>

#include "base/diag.h"
#include "proto/wire.h"

#define PROTO_VERSION 2
#define PROTO_MAGIC 0x5354u /* "TS" little-endian */
#define PROTO_HEADER_SIZE 8
#define PROTO_HASH_SIZE 32

#define PROTO_MAX_BLOB ((uint32_t)1 << 30)
#define PROTO_MAX_MESSAGE ((size_t)PROTO_MAX_BLOB + 4096)
#define PROTO_MAX_TILE 4096
#define PROTO_MAX_IMAGE_SIDE 32768
#define PROTO_MAX_STRING 4096
#define PROTO_MAX_FILES 65536
#define PROTO_MAX_THREADS 4096

/* RESULT pixel packets: a u32 head whose top bit marks a run (one pixel
 * repeated `count` times, count >= PROTO_RUN_MIN) and whose other bits are
 * the count; without it, `count` literal pixels follow. */
#define PROTO_RUN_BIT 0x80000000u
#define PROTO_RUN_MIN 3

/* The client's conversation with a service (PROTOCOL.md, "Clients"). */
#define PROTO_MAX_SCENES 65536     /* scenes one SUBMIT names */
#define PROTO_MAX_NEED 65536       /* hashes one NEED lists */
#define PROTO_MAX_CHUNK (1u << 20) /* bytes of one PUT or DATA */
#define PROTO_MAX_LIST 65536       /* records one JOBS, WORKERS or IMAGES holds */
#define PROTO_PRIORITY_MIN (-1000)
#define PROTO_PRIORITY_MAX 1000
/* job states (JOBS records) */
enum proto_job_state {
    PROTO_JOB_QUEUED = 1,
    PROTO_JOB_RUNNING,
    PROTO_JOB_PAUSED,
    PROTO_JOB_DONE,
    PROTO_JOB_FAILED,
    PROTO_JOB_CANCELLED,
};
#define PROTO_JOB_STATE_MAX PROTO_JOB_CANCELLED
/* QUERY.what */
enum proto_query {
    PROTO_QUERY_JOBS = 1, /* every job: answered by JOBS */
    PROTO_QUERY_JOB,      /* one job (QUERY.job): JOBS with one record */
    PROTO_QUERY_WORKERS,  /* WORKERS */
    PROTO_QUERY_IMAGES,   /* a job's images: IMAGES */
};
#define PROTO_QUERY_MAX PROTO_QUERY_IMAGES
/* CONTROL.action */
enum proto_action {
    PROTO_ACT_PAUSE = 1,
    PROTO_ACT_RESUME,
    PROTO_ACT_CANCEL,
    PROTO_ACT_PRIORITY, /* CONTROL.value is the new priority */
};
#define PROTO_ACT_MAX PROTO_ACT_PRIORITY
/* worker states (WORKERS records) */
enum proto_worker_state { PROTO_WORKER_IDLE = 1, PROTO_WORKER_BUSY, PROTO_WORKER_SILENT };
/* image states (IMAGES records) */
enum proto_image_state { PROTO_IMAGE_PENDING = 1, PROTO_IMAGE_WRITTEN, PROTO_IMAGE_FAILED };
#define PROTO_NO_ETA UINT32_MAX

/* TILE flags */
#define PROTO_TILE_CULL 1u /* back-face culling on */
#define PROTO_TILE_FLAGS_ALL PROTO_TILE_CULL

/* X(name, value, text) */
#define MSG_TYPES(X)                 \
    X(MSG_HELLO, 1, "HELLO")         \
    X(MSG_WELCOME, 2, "WELCOME")     \
    X(MSG_CREDIT, 3, "CREDIT")       \
    X(MSG_TILE, 4, "TILE")           \
    X(MSG_FETCH, 5, "FETCH")         \
    X(MSG_BLOB, 6, "BLOB")           \
    X(MSG_RESULT, 7, "RESULT")       \
    X(MSG_HEARTBEAT, 8, "HEARTBEAT") \
    X(MSG_GOODBYE, 9, "GOODBYE")     \
    X(MSG_ERROR, 10, "ERROR")        \
    X(MSG_MANIFEST, 11, "MANIFEST")  \
    X(MSG_LOADED, 12, "LOADED")      \
    X(MSG_SUBMIT, 13, "SUBMIT")      \
    X(MSG_NEED, 14, "NEED")          \
    X(MSG_PUT, 15, "PUT")            \
    X(MSG_STORED, 16, "STORED")      \
    X(MSG_QUERY, 17, "QUERY")        \
    X(MSG_JOBS, 18, "JOBS")          \
    X(MSG_WORKERS, 19, "WORKERS")    \
    X(MSG_IMAGES, 20, "IMAGES")      \
    X(MSG_CONTROL, 21, "CONTROL")    \
    X(MSG_GET, 22, "GET")            \
    X(MSG_DATA, 23, "DATA")

enum msg_type {
#define MSG_X_ENUM(name, value, text) name = value,
    MSG_TYPES(MSG_X_ENUM)
#undef MSG_X_ENUM
};

/* A string inside a frame: not NUL-terminated. */
struct msg_str {
    const char *p;
    uint16_t len;
};

struct msg_file {
    struct msg_str path;
    uint8_t hash[PROTO_HASH_SIZE];
};

/* One scene of a SUBMIT: its XML blob, its file name, and its plyFile names
 * with their blobs (files[first_file .. first_file + nfiles - 1] of the
 * message's flat file list). */
struct msg_scene {
    uint8_t xml[PROTO_HASH_SIZE];
    struct msg_str name;
    uint32_t first_file, nfiles;
};

/* A job as a service reports it (JOBS). */
struct msg_job {
    uint64_t id;
    struct msg_str name, owner;
    uint8_t state;    /* enum proto_job_state */
    int32_t priority; /* PROTO_PRIORITY_MIN .. PROTO_PRIORITY_MAX */
    uint32_t images_done, images_failed, images_total;
    uint64_t tiles_done, tiles_total;
    uint32_t eta_s;        /* PROTO_NO_ETA: no rate yet */
    uint64_t submitted_us; /* Unix time, microseconds */
    uint32_t tile;
};

/* A worker as a service reports it (WORKERS). */
struct msg_worker {
    struct msg_str name;
    uint32_t threads;
    uint8_t state;        /* enum proto_worker_state */
    uint64_t job;         /* the job of its latest tiles, 0: none */
    uint32_t tiles_per_s; /* over the last minute, times 100 */
    uint32_t heard_ms;    /* since it was last heard */
};

/* An image of a job (IMAGES). */
struct msg_image {
    struct msg_str name;
    uint8_t state; /* enum proto_image_state */
    uint64_t size; /* bytes of the PNG once written, else 0 */
};

struct msg {
    int type; /* enum msg_type */
    union {
        struct {
            uint16_t version_min, version_max;
            uint32_t threads;
            struct msg_str name;
        } hello;
        struct {
            uint16_t version;
            uint32_t heartbeat_ms, timeout_ms;
            uint64_t session;
        } welcome;
        struct {
            uint32_t tiles;
        } credit;
        struct {
            uint64_t lease;
            uint8_t scene[PROTO_HASH_SIZE];
            uint32_t camera, x, y, w, h, image_w, image_h, flags;
        } tile;
        struct {
            uint8_t hash[PROTO_HASH_SIZE];
        } fetch;
        struct {
            uint8_t hash[PROTO_HASH_SIZE];
            uint32_t size;
            const uint8_t *data; /* into the frame */
        } blob;
        struct {
            uint64_t lease;
            uint32_t x, y, w, h;
            uint64_t rays;
            uint32_t render_us;
            /* encode: 3*w*h floats to send; decode: NULL (use msg_result_pixels) */
            const float *pixels;
            /* decode: the pixel packets in the frame, checked */
            const uint8_t *raw;
            size_t raw_len;
        } result;
        struct {
            struct msg_str reason;
        } goodbye;
        struct {
            uint64_t lease;
            uint32_t code;
            struct msg_str text;
        } error;
        struct {
            uint8_t scene[PROTO_HASH_SIZE], xml[PROTO_HASH_SIZE];
            struct msg_str name;
            uint32_t count;
            struct msg_file *files; /* decode: allocated, freed by msg_release */
        } manifest;
        struct {
            uint8_t scene[PROTO_HASH_SIZE];
            uint32_t build_us;
            uint64_t triangles;
        } loaded;
        /* ---- clients of a service ---- */
        struct {
            uint32_t request;
            uint8_t token[PROTO_HASH_SIZE]; /* the client's: a retried SUBMIT is one job */
            struct msg_str name, owner;
            int32_t priority;
            uint32_t tile, flags; /* tile side; PROTO_TILE_* */
            uint32_t nscenes, nfiles;
            struct msg_scene *scenes; /* decode: allocated, freed by msg_release */
            struct msg_file *files;   /* decode: allocated, freed by msg_release */
        } submit;
        struct {
            uint32_t request;
            uint32_t count;
            const uint8_t *hashes; /* count * PROTO_HASH_SIZE bytes (decode: into the frame) */
        } need;
        struct {
            uint8_t hash[PROTO_HASH_SIZE];
            uint32_t total, offset, len; /* the blob's size; this chunk's place and bytes */
            const uint8_t *data;         /* decode: into the frame */
        } put;
        struct {
            uint8_t hash[PROTO_HASH_SIZE];
            uint32_t have; /* bytes the service holds; == total: stored and checked */
        } stored;
        struct {
            uint32_t request;
            uint8_t what; /* enum proto_query */
            uint64_t job; /* PROTO_QUERY_JOB, PROTO_QUERY_IMAGES; else 0 */
        } query;
        struct {
            uint32_t request;
            uint32_t count;
            struct msg_job *jobs; /* decode: allocated, freed by msg_release */
        } jobs;
        struct {
            uint32_t request;
            uint32_t count;
            struct msg_worker *workers; /* decode: allocated */
        } workers;
        struct {
            uint32_t request;
            uint64_t job;
            uint32_t count;
            struct msg_image *images; /* decode: allocated */
        } images;
        struct {
            uint32_t request;
            uint64_t job;
            uint8_t action; /* enum proto_action */
            int32_t value;  /* PROTO_ACT_PRIORITY: the priority; else 0 */
        } control;
        struct {
            uint32_t request;
            uint64_t job;
            struct msg_str name; /* an image of the job, looked up, never a path */
            uint64_t offset;
        } get;
        struct {
            uint32_t request;
            uint64_t total, offset; /* the image's size; this chunk's place */
            uint32_t len;
            const uint8_t *data; /* decode: into the frame */
        } data;
    } u;
};

/* Encodes m (header included) into w, replacing its contents. The caller
 * fills fields within the protocol's limits (asserted: misuse, not input). */
void msg_encode(const struct msg *m, struct wire_w *w);
/* At least as many bytes as msg_encode writes for a RESULT (what its buffer
 * is sized by); 0 for the other types, which are small or rare. */
size_t msg_encode_bound(const struct msg *m);

/* Decodes one frame. Returns 0, or DIAG_EINPUT with *d saying what is wrong
 * ("RESULT: tile 4000x8 at (200, 0) lies outside 4096"). On success the
 * message may point into buf; msg_release frees what it allocated. */
int msg_decode(const void *buf, size_t len, struct msg *m, struct diag *d);
void msg_release(struct msg *m);

/* The pixels of a decoded RESULT as floats (3 * w * h of them) into out:
 * its packets expanded. */
void msg_result_pixels(const struct msg *m, float *out);
/* The same a piece at a time, in order (a row, so that it stays in the
 * cache): msg_pixels_read gives the next n pixels (3 * n floats); the reads
 * of one message add up to at most its w * h pixels. The message's frame must
 * outlive the reader. */
struct msg_pixels {
    struct wire_r r;
    uint32_t left; /* pixels left in the current packet */
    int run;       /* it repeats one pixel, px */
    float px[3];
    const uint8_t *lit; /* a literal packet: its next pixel */
};
void msg_pixels_begin(const struct msg *m, struct msg_pixels *p);
void msg_pixels_read(struct msg_pixels *p, float *out, size_t n);

/* The hash a MANIFEST is known by: BLAKE2b-256 of its body after the scene
 * field (so a scene's identity is the content of its files and names). */
void msg_manifest_hash(const struct msg *m, uint8_t out[PROTO_HASH_SIZE]);

/* BLAKE2b-256 of n bytes (libsodium). */
void msg_hash(const void *p, size_t n, uint8_t out[PROTO_HASH_SIZE]);

/* "HELLO", ..., or "UNKNOWN". */
const char *msg_type_name(int type);

/* 64 hex digits of a hash into out (65 bytes). */
void msg_hash_hex(const uint8_t hash[PROTO_HASH_SIZE], char out[2 * PROTO_HASH_SIZE + 1]);

/* A MANIFEST file name: non-empty and without NUL bytes (a lookup key for a
 * plyFile attribute, never opened as a path). */
int msg_name_ok(const char *p, size_t n);

#endif
