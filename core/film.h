/* core/film.h: an image assembled from tiles of radiance.
 *
 * Owns: the one conversion from the tracer's float radiance (0-255 scale) to
 * 8-bit pixels, clamped to [0, 255] with no gamma (docs/FORMAT.md §13), applied as
 * each tile arrives, and the bookkeeping of which pixels have arrived.
 *
 * Rounding. The HW1 text says "clamped to 255 and rounded to the nearest
 * integer", but the official reference images were made by truncation, which
 * matches them where rounding does not (docs/FORMAT.md, section 15). Truncation is
 * the default so that output matches the references; FILM_NEAREST follows
 * the text. The bytes of an image depend only on the radiance floats, so they
 * are the same whatever the tile size or order.
 *
 * Not here: PNG encoding (image_png.c), scheduling tiles. */
#ifndef TESSERA_CORE_FILM_H
#define TESSERA_CORE_FILM_H

#include <stdint.h>

#include "base/diag.h"

enum film_rounding {
    FILM_TRUNCATE, /* floor(L): what the official reference images do */
    FILM_NEAREST,  /* round(L), halves up: what the HW1 text says */
};

struct film {
    int width, height;
    int rounding;         /* enum film_rounding */
    uint8_t *rgb;         /* width * height * 3 */
    uint8_t *seen;        /* one bit per pixel: stored at least once */
    uint64_t pixels_done; /* distinct pixels stored so far */
};

struct film *film_new(int width, int height, int rounding);
void film_destroy(struct film **f);
/* Forgets every pixel (none seen, film_complete false again), so a film can be
 * reused for another image of the same size without a fresh allocation (whose
 * pages the kernel must fault in and zero). The 8-bit values stay until
 * overwritten: only a complete film is read as a whole. */
void film_clear(struct film *f);

/* The 8-bit value of one radiance channel: 0 for negative or NaN, 255 for
 * anything at or above 255 (254.5 when rounding), else floor(v) or round(v). */
static inline uint8_t film_quantize(float v, int rounding)
{
    if (!(v > 0.0f))
        return 0;
    if (v >= 255.0f)
        return 255;
    int i = (int)v;
    /* v - i is exact in float; v + 0.5f is not (0.49999997f + 0.5f == 1.0f) */
    if (rounding == FILM_NEAREST && v - (float)i >= 0.5f)
        i++;
    return (uint8_t)i;
}

/* Stores a tile of w x h pixels (3 floats each, rows of w) at (x, y). The
 * rectangle must lie inside the film. */
void film_put_tile(struct film *f, int x, int y, int w, int h, const float *rgb);
/* The same with pixels already converted (restored from the coordinator's
 * journal), and the converted pixels of a rectangle back out. */
void film_put_tile_rgb8(struct film *f, int x, int y, int w, int h, const uint8_t *rgb);
void film_get_tile_rgb8(const struct film *f, int x, int y, int w, int h, uint8_t *rgb);

/* 1 when every pixel has been stored at least once (a tile stored twice
 * counts once). */
int film_complete(const struct film *f);

int film_write_png(const struct film *f, const char *path, struct diag *d);

#endif
