/* core/film.h: an image assembled from tiles of radiance.
 *
 * Owns: the one conversion from the tracer's float radiance (0-255 scale) to
 * 8-bit pixels, min(255, round(L)) per channel with no gamma (FORMAT.md §9),
 * applied as each tile arrives, and the bookkeeping of which pixels have
 * arrived. The bytes of an image depend only on the radiance floats, so they
 * are the same whatever the tile size or order.
 *
 * Not here: PNG encoding (image_png.c), scheduling tiles. */
#ifndef TESSERA_CORE_FILM_H
#define TESSERA_CORE_FILM_H

#include <stdint.h>

#include "core/diag.h"

struct film {
    int width, height;
    uint8_t *rgb;          /* width * height * 3 */
    uint64_t pixels_done;  /* pixels written so far */
};

struct film *film_new(int width, int height);
void film_destroy(struct film **f);

/* The 8-bit value of one radiance channel: 0 for negative or NaN, 255 at and
 * above 254.5, otherwise rounded to nearest (halves up). */
static inline uint8_t film_quantize(float v)
{
    if (!(v > 0.0f))
        return 0;
    if (v >= 254.5f)
        return 255;
    return (uint8_t)(int)(v + 0.5f);
}

/* Stores a tile of w x h pixels (3 floats each, rows of w) at (x, y). The
 * rectangle must lie inside the film. */
void film_put_tile(struct film *f, int x, int y, int w, int h, const float *rgb);

/* 1 when every pixel has been stored once. */
int film_complete(const struct film *f);

int film_write_png(const struct film *f, const char *path, struct diag *d);

#endif
