/* proto/wire.h: bounded little-endian readers and a growable writer.
 *
 * Owns: the only code that touches message bytes. A reader never reads past
 * its end: every get checks the bytes left first, and the first failure
 * latches (later gets return zeros and fail too), so a decoder can read a
 * whole message and check once, at its one `malformed:` exit. Lengths read
 * from the wire are never used to allocate before they are checked against
 * the bytes actually present (wire_get_bytes hands out a pointer into the
 * frame, not a copy).
 *
 * Not here: message layouts (msg.c), sockets (link.c). */
#ifndef TESSERA_PROTO_WIRE_H
#define TESSERA_PROTO_WIRE_H

#include <stddef.h>
#include <stdint.h>

struct wire_r {
    const uint8_t *p, *end;
    int bad; /* latched: a read ran past the end or failed a check */
};

static inline void wire_r_init(struct wire_r *r, const void *buf, size_t len)
{
    r->p = buf;
    r->end = r->p + len;
    r->bad = 0;
}
static inline size_t wire_left(const struct wire_r *r) { return (size_t)(r->end - r->p); }

uint8_t wire_get_u8(struct wire_r *r);
uint16_t wire_get_u16(struct wire_r *r);
uint32_t wire_get_u32(struct wire_r *r);
uint64_t wire_get_u64(struct wire_r *r);
float wire_get_f32(struct wire_r *r);
/* n bytes in place: a pointer into the buffer, or NULL (and bad) if fewer remain. */
const uint8_t *wire_get_bytes(struct wire_r *r, size_t n);
/* u16 length then bytes; fails when the length exceeds max_len or the bytes
 * left. *s points into the buffer (not NUL-terminated). */
const char *wire_get_str(struct wire_r *r, size_t max_len, uint16_t *len);

struct wire_w {
    uint8_t *buf;
    size_t len, cap;
};

void wire_w_init(struct wire_w *w);
void wire_w_free(struct wire_w *w);
/* Makes room for n more bytes and returns where they go (len is advanced). */
uint8_t *wire_put_space(struct wire_w *w, size_t n);
void wire_put_u8(struct wire_w *w, uint8_t v);
void wire_put_u16(struct wire_w *w, uint16_t v);
void wire_put_u32(struct wire_w *w, uint32_t v);
void wire_put_u64(struct wire_w *w, uint64_t v);
void wire_put_f32(struct wire_w *w, float v);
void wire_put_bytes(struct wire_w *w, const void *p, size_t n);
/* u16 length then bytes; the caller keeps n within the protocol's limit. */
void wire_put_str(struct wire_w *w, const char *s, size_t n);
/* Overwrites 4 bytes at offset with v (for lengths known only at the end). */
void wire_patch_u32(struct wire_w *w, size_t offset, uint32_t v);

#endif
