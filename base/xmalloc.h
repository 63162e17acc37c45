/* base/xmalloc.h: the allocation family that never returns NULL.
 *
 * Owns: the policy that running out of memory is not an error path callers handle
 * one by one: it prints one line and aborts. Sizes are checked for overflow, so a
 * count read from a file can never wrap into a small allocation (callers still
 * bound counts against the bytes actually present before allocating).
 *
 * Not here: limits on input sizes (each parser enforces its own). */
#ifndef TESSERA_BASE_XMALLOC_H
#define TESSERA_BASE_XMALLOC_H

#include <stddef.h>

void *xmalloc(size_t n);
void *xcalloc(size_t count, size_t size);
/* n elements of `size` bytes: aborts on overflow of count * size. */
void *xmallocarray(size_t count, size_t size);
void *xreallocarray(void *p, size_t count, size_t size);
/* 64-byte aligned (cache line), released with free(). */
void *xaligned(size_t count, size_t size);
/* Like xaligned, but a block of 2 MiB or more is 2 MiB-aligned and the kernel
 * is asked to back it with transparent huge pages (madvise): a BVH of tens of
 * megabytes is walked in no order a 4 KiB-page TLB can follow. Released with
 * free(). */
void *xhuge(size_t count, size_t size);
/* A large buffer written whole (a film, a span's pixels): from 256 KiB
 * on, rounded up to whole 2 MiB pages, 2 MiB-aligned and madvised for
 * transparent huge pages, because the first write to each 4 KiB page is what
 * costs (mapping it, by a fault or by MAP_POPULATE alike, far more than
 * zeroing it; a huge page maps 512 at once), mapped on their own, not from
 * malloc's heap; smaller ones come from calloc. Zeroed either way.
 * Released with xbig_free and the same count and size, or with a size
 * between that asked for and its xbig_capacity (what worker/pool.c keeps). */
void *xbig(size_t count, size_t size);
void xbig_free(void *p, size_t count, size_t size);
/* The bytes an xbig(count, size) block can hold: the rounded-up mapping, so a
 * render thread's buffer (worker/pool.c) serves a larger need without a new
 * mapping. */
size_t xbig_capacity(size_t count, size_t size);
char *xstrdup(const char *s);

#endif
