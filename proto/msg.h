/* proto/msg.h: the messages of the job protocol (PROTOCOL.md) and their codec.
 *
 * Owns: the message table (MSG_TYPES, one X-macro list), the decoded form of
 * every message, msg_encode and msg_decode. The decoder checks every byte it
 * reads against PROTOCOL.md's field rules and limits and rejects anything else
 * with one diagnostic; it allocates only for a MANIFEST's file list, and only
 * after checking the count against the bytes present. Large payloads (blob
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
    X(MSG_LOADED, 12, "LOADED")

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
