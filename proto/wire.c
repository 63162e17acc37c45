/* proto/wire.c: see wire.h. Byte order is assembled explicitly, so the code
 * is right on any host; compilers turn it into plain loads on x86. */
#include "proto/wire.h"

#include <stdlib.h>
#include <string.h>

#include "base/xmalloc.h"

static inline int s_need(struct wire_r *r, size_t n)
{
    if (r->bad || (size_t)(r->end - r->p) < n) {
        r->bad = 1;
        return 0;
    }
    return 1;
}

uint8_t wire_get_u8(struct wire_r *r)
{
    if (!s_need(r, 1))
        return 0;
    return *r->p++;
}

uint16_t wire_get_u16(struct wire_r *r)
{
    if (!s_need(r, 2))
        return 0;
    uint16_t v = (uint16_t)(r->p[0] | (uint16_t)r->p[1] << 8);
    r->p += 2;
    return v;
}

uint32_t wire_get_u32(struct wire_r *r)
{
    if (!s_need(r, 4))
        return 0;
    uint32_t v = (uint32_t)r->p[0] | (uint32_t)r->p[1] << 8 | (uint32_t)r->p[2] << 16 |
                 (uint32_t)r->p[3] << 24;
    r->p += 4;
    return v;
}

uint64_t wire_get_u64(struct wire_r *r)
{
    uint64_t lo = wire_get_u32(r);
    uint64_t hi = wire_get_u32(r);
    return lo | hi << 32;
}

float wire_get_f32(struct wire_r *r)
{
    uint32_t u = wire_get_u32(r);
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

const uint8_t *wire_get_bytes(struct wire_r *r, size_t n)
{
    if (!s_need(r, n))
        return NULL;
    const uint8_t *p = r->p;
    r->p += n;
    return p;
}

const char *wire_get_str(struct wire_r *r, size_t max_len, uint16_t *len)
{
    uint16_t n = wire_get_u16(r);
    *len = 0;
    if (r->bad)
        return NULL;
    if (n > max_len) {
        r->bad = 1;
        return NULL;
    }
    const uint8_t *p = wire_get_bytes(r, n);
    if (!p)
        return NULL;
    *len = n;
    return (const char *)p;
}

void wire_w_init(struct wire_w *w)
{
    w->buf = NULL;
    w->len = w->cap = 0;
}

void wire_w_free(struct wire_w *w)
{
    free(w->buf);
    wire_w_init(w);
}

uint8_t *wire_put_space(struct wire_w *w, size_t n)
{
    if (w->cap - w->len < n) {
        size_t cap = w->cap ? w->cap : 256;
        while (cap - w->len < n)
            cap *= 2;
        w->buf = xreallocarray(w->buf, cap, 1);
        w->cap = cap;
    }
    uint8_t *p = w->buf + w->len;
    w->len += n;
    return p;
}

void wire_put_u8(struct wire_w *w, uint8_t v) { *wire_put_space(w, 1) = v; }

void wire_put_u16(struct wire_w *w, uint16_t v)
{
    uint8_t *p = wire_put_space(w, 2);
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

void wire_put_u32(struct wire_w *w, uint32_t v)
{
    uint8_t *p = wire_put_space(w, 4);
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

void wire_put_u64(struct wire_w *w, uint64_t v)
{
    wire_put_u32(w, (uint32_t)v);
    wire_put_u32(w, (uint32_t)(v >> 32));
}

void wire_put_f32(struct wire_w *w, float v)
{
    uint32_t u;
    memcpy(&u, &v, sizeof u);
    wire_put_u32(w, u);
}

void wire_put_bytes(struct wire_w *w, const void *p, size_t n)
{
    if (n)
        memcpy(wire_put_space(w, n), p, n);
}

void wire_put_str(struct wire_w *w, const char *s, size_t n)
{
    wire_put_u16(w, (uint16_t)n);
    wire_put_bytes(w, s, n);
}

void wire_patch_u32(struct wire_w *w, size_t offset, uint32_t v)
{
    uint8_t *p = w->buf + offset;
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}
