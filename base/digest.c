/* base/digest.c: see digest.h. */
#include "base/digest.h"

#include <string.h>

static uint64_t s_mix64(uint64_t x)
{
    x ^= x >> 33;
    x *= 0xff51afd7ed558ccdull;
    x ^= x >> 33;
    x *= 0xc4ceb9fe1a85ec53ull;
    x ^= x >> 33;
    return x;
}

static inline uint64_t s_le64(const unsigned char *p)
{
    uint64_t v;
    memcpy(&v, p, 8); /* one load */
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
    v = __builtin_bswap64(v);
#endif
    return v;
}

static inline uint64_t s_step(uint64_t h, uint64_t v)
{
    h = (h ^ v) * 0x9e3779b97f4a7c15ull;
    return h ^ h >> 29;
}

uint64_t digest64(const void *data, size_t len, uint64_t seed)
{
    const unsigned char *p = data;
    const uint64_t k = 0x9e3779b97f4a7c15ull;
    uint64_t s = s_mix64(seed ^ k);
    /* four lanes in registers: the multiplies of one 32-byte block overlap */
    uint64_t h0 = k ^ s, h1 = k ^ 0x243f6a8885a308d3ull ^ s, h2 = k ^ 0x13198a2e03707344ull ^ s,
             h3 = k ^ 0xa4093822299f31d0ull ^ s;
    size_t i = 0;
    for (; i + 32 <= len; i += 32) {
        h0 = s_step(h0, s_le64(p + i));
        h1 = s_step(h1, s_le64(p + i + 8));
        h2 = s_step(h2, s_le64(p + i + 16));
        h3 = s_step(h3, s_le64(p + i + 24));
    }
    /* up to 3 words left, into lanes 0, 1, 2 */
    if (i + 8 <= len)
        h0 = s_step(h0, s_le64(p + i)), i += 8;
    if (i + 8 <= len)
        h1 = s_step(h1, s_le64(p + i)), i += 8;
    if (i + 8 <= len)
        h2 = s_step(h2, s_le64(p + i)), i += 8;
    unsigned char last[8] = {0};
    memcpy(last, p + i, len - i); /* under 8 bytes */
    uint64_t r = s_mix64(h0) ^ s_mix64(h1 + 1) * 3 ^ s_mix64(h2 + 2) * 5 ^ s_mix64(h3 + 3) * 7;
    return s_mix64(r ^ s_mix64(s_le64(last) ^ (uint64_t)len));
}
