/* tests/test_digest.c: base/digest.h. The digest is a file format's checksum (the
 * journal's), so its values are pinned; it changes with every flipped bit and every
 * length, with the seed, and not with the buffer's alignment. */
#include <stdint.h>
#include <string.h>

#include "base/digest.h"
#include "tests/test.h"

static void s_fill(uint8_t *p, size_t n)
{
    uint32_t x = 12345;
    for (size_t i = 0; i < n; i++) {
        x = x * 1103515245u + 12345u;
        p[i] = (uint8_t)(x >> 16);
    }
}

TEST(digest_values_are_pinned)
{
    /* journal version 2 stores these: a change here makes old journals unreadable */
    uint8_t b[100];
    s_fill(b, sizeof b);
    CHECK(digest64(b, 0, 0) == 0x23e8f0da250309a1ull);
    CHECK(digest64(b, 7, 0) == 0x7e966d6b08ce29d7ull);
    CHECK(digest64(b, 100, 0) == 0xf86d2006a64edf00ull);
    CHECK(digest64(b, 100, 1) == 0xa345882c2af524b0ull);
}

TEST(digest_changes_with_every_flipped_bit)
{
    uint8_t b[1000];
    s_fill(b, sizeof b);
    uint64_t h = digest64(b, sizeof b, 0);
    int same = 0;
    for (size_t i = 0; i < sizeof b; i++)
        for (int k = 0; k < 8; k++) {
            b[i] ^= (uint8_t)(1u << k);
            same += digest64(b, sizeof b, 0) == h;
            b[i] ^= (uint8_t)(1u << k);
        }
    CHECK_INT(same, 0);
    CHECK(digest64(b, sizeof b, 0) == h);
}

TEST(digest_changes_with_the_length_and_the_seed)
{
    uint8_t z[129] = {0};
    uint64_t h[130];
    for (size_t n = 0; n <= 129; n++)
        h[n] = digest64(z, n, 0);
    int same = 0;
    for (size_t a = 0; a <= 129; a++)
        for (size_t b = a + 1; b <= 129; b++)
            same += h[a] == h[b];
    CHECK_INT(same, 0); /* zero bytes of every length: the length is in the digest */
    CHECK(digest64(z, 64, 0) != digest64(z, 64, 1));
    CHECK(digest64(z, 64, 1) != digest64(z, 64, 2));
}

TEST(digest_does_not_depend_on_alignment)
{
    uint8_t b[300], c[310];
    s_fill(b, sizeof b);
    for (size_t off = 0; off < 8; off++) {
        memcpy(c + off, b, sizeof b);
        CHECK(digest64(c + off, sizeof b, 9) == digest64(b, sizeof b, 9));
    }
}

TEST_MAIN(RUN(digest_values_are_pinned); RUN(digest_changes_with_every_flipped_bit);
          RUN(digest_changes_with_the_length_and_the_seed);
          RUN(digest_does_not_depend_on_alignment))
