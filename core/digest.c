/* core/digest.c: see digest.h. */
#include "core/digest.h"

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

static uint64_t s_le64(const unsigned char *p)
{
    uint64_t v = 0;
    for (int i = 7; i >= 0; i--) /* one load on a little-endian machine */
        v = v << 8 | p[i];
    return v;
}

uint64_t digest64(const void *data, size_t len, uint64_t seed)
{
    const unsigned char *p = data;
    const uint64_t k = 0x9e3779b97f4a7c15ull;
    uint64_t s = s_mix64(seed ^ k);
    uint64_t h[4] = {k ^ s, k ^ 0x243f6a8885a308d3ull ^ s, k ^ 0x13198a2e03707344ull ^ s,
                     k ^ 0xa4093822299f31d0ull ^ s};
    size_t i = 0;
    for (; i + 32 <= len; i += 32)
        for (int l = 0; l < 4; l++) {
            h[l] = (h[l] ^ s_le64(p + i + 8 * (size_t)l)) * k;
            h[l] ^= h[l] >> 29;
        }
    for (int l = 0; i + 8 <= len; i += 8, l++) { /* up to 3 words left */
        h[l] = (h[l] ^ s_le64(p + i)) * k;
        h[l] ^= h[l] >> 29;
    }
    unsigned char last[8] = {0};
    memcpy(last, p + i, len - i); /* under 8 bytes */
    uint64_t r = s_mix64(h[0]) ^ s_mix64(h[1] + 1) * 3 ^ s_mix64(h[2] + 2) * 5 ^
                 s_mix64(h[3] + 3) * 7;
    return s_mix64(r ^ s_mix64(s_le64(last) ^ (uint64_t)len));
}
