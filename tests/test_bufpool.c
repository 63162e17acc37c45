/* tests/test_bufpool.c: base/bufpool.h, and the xbig blocks of
 * base/xmalloc.h: big blocks are zeroed and 2 MiB-aligned and their capacity
 * is the whole mapping; the pool hands a kept block to any need it can hold,
 * keeps at most BUFPOOL_MAX of them and the largest. */
#include <stdint.h>
#include <string.h>

#include "base/bufpool.h"
#include "base/xmalloc.h"
#include "tests/test.h"

#define MIB ((size_t)1 << 20)

TEST(xbig_blocks_are_zeroed_aligned_and_rounded)
{
    CHECK(xbig_capacity(1000, 1) == 1000); /* small: calloc, as asked */
    CHECK(xbig_capacity(300 << 10, 1) == 2 * MIB);
    CHECK(xbig_capacity(2 * MIB, 1) == 2 * MIB);
    CHECK(xbig_capacity(2 * MIB + 1, 1) == 4 * MIB);
    CHECK(xbig_capacity(100 << 10, 12) == 2 * MIB);
    size_t n = 300 << 10;
    uint8_t *p = xbig(n, 1);
    REQUIRE(p != NULL);
    CHECK(((uintptr_t)p & (2 * MIB - 1)) == 0);
    size_t nonzero = 0;
    for (size_t i = 0; i < xbig_capacity(n, 1); i++)
        nonzero += p[i] != 0;
    CHECK(nonzero == 0);
    memset(p, 0xab, xbig_capacity(n, 1)); /* all of the capacity is writable */
    xbig_free(p, xbig_capacity(n, 1), 1);
    uint8_t *q = xbig(1000, 1);
    REQUIRE(q != NULL);
    CHECK(q[0] == 0 && q[999] == 0);
    xbig_free(q, 1000, 1);
}

TEST(bufpool_reuses_a_block_for_any_need_it_holds)
{
    struct bufpool b = BUFPOOL_INIT;
    size_t cap1 = 0, cap2 = 0;
    void *p = bufpool_take(&b, 300 << 10, &cap1);
    CHECK(cap1 == 320 << 10); /* what the block holds: rounded up to BUFPOOL_STEP */
    memset(p, 0xab, cap1);    /* all of it is writable */
    bufpool_give(&b, p, cap1);
    /* a need other than the first still gets the same block if it fits: no
     * new allocation, no page written for the first time */
    void *q = bufpool_take(&b, 310 << 10, &cap2);
    CHECK(q == p);
    CHECK(cap2 == cap1);
    bufpool_give(&b, q, cap2);
    /* one it cannot hold gets a block of its own */
    size_t cap3 = 0;
    void *r = bufpool_take(&b, 1 * MIB, &cap3);
    CHECK(r != p);
    CHECK(cap3 == 1 * MIB);
    bufpool_give(&b, r, cap3);
    /* the smallest block that holds the need: the 320 KiB one */
    void *s = bufpool_take(&b, 100 << 10, &cap2);
    CHECK(s == p);
    bufpool_give(&b, s, cap2);
    bufpool_drain(&b);
    CHECK_INT(b.n, 0);
}

TEST(bufpool_keeps_the_largest_blocks)
{
    struct bufpool b = BUFPOOL_INIT;
    void *p[BUFPOOL_MAX + 1];
    size_t cap[BUFPOOL_MAX + 1];
    for (int i = 0; i <= BUFPOOL_MAX; i++) /* 1, 2, ... steps */
        p[i] = bufpool_take(&b, (size_t)(i + 1) * BUFPOOL_STEP, &cap[i]);
    for (int i = 0; i <= BUFPOOL_MAX; i++)
        bufpool_give(&b, p[i], cap[i]);
    CHECK_INT(b.n, BUFPOOL_MAX);
    size_t smallest = SIZE_MAX;
    for (int i = 0; i < b.n; i++)
        smallest = b.cap[i] < smallest ? b.cap[i] : smallest;
    CHECK(smallest == 2 * BUFPOOL_STEP); /* the one-step block was the one let go */
    bufpool_drain(&b);
}

TEST_MAIN(RUN(xbig_blocks_are_zeroed_aligned_and_rounded);
          RUN(bufpool_reuses_a_block_for_any_need_it_holds); RUN(bufpool_keeps_the_largest_blocks))
