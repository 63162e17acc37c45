/* core/film.c: see film.h. */
#include "core/film.h"

#include <assert.h>
#include <stdlib.h>
#include <string.h>

#include "base/xmalloc.h"
#include "core/image_png.h"

struct film *film_new(int width, int height, int rounding)
{
    assert(width > 0 && height > 0);
    struct film *f = xcalloc(1, sizeof *f);
    f->rounding = rounding;
    f->width = width;
    f->height = height;
    f->rgb = xbig((size_t)width * (size_t)height, 3);
    f->seen = xcalloc(((size_t)width * (size_t)height + 7) / 8, 1);
    return f;
}

void film_clear(struct film *f)
{
    memset(f->seen, 0, ((size_t)f->width * (size_t)f->height + 7) / 8);
    f->pixels_done = 0;
}

void film_destroy(struct film **f)
{
    if (!f || !*f)
        return;
    xbig_free((*f)->rgb, (size_t)(*f)->width * (size_t)(*f)->height, 3);
    free((*f)->seen);
    free(*f);
    *f = NULL;
}

/* Marks the bits [px, px + w) of the seen bitmap (bit i of byte i / 8 is
 * pixel i) and counts the ones not set before: a byte at a time, so a 64-pixel
 * row costs a handful of operations, not 64 tests. */
static void s_mark_row(struct film *f, int x, int y, int w)
{
    size_t a = (size_t)y * f->width + (size_t)x, b = a + (size_t)w;
    uint64_t fresh = 0;
    while (a < b) {
        size_t byte = a >> 3;
        unsigned lo = (unsigned)(a & 7);
        unsigned hi = b - (a - lo) >= 8 ? 8 : (unsigned)(b - (a - lo)); /* bits [lo, hi) */
        uint8_t mask = (uint8_t)(((1u << hi) - 1u) & ~((1u << lo) - 1u));
        uint8_t old = f->seen[byte];
        fresh += (uint64_t)__builtin_popcount((unsigned)(mask & (uint8_t)~old));
        f->seen[byte] = (uint8_t)(old | mask);
        a = (a - lo) + hi;
    }
    f->pixels_done += fresh;
}

void film_put_tile(struct film *f, int x, int y, int w, int h, const float *rgb)
{
    assert(x >= 0 && y >= 0 && w > 0 && h > 0 && x + w <= f->width && y + h <= f->height);
    /* film_quantize without branches, so the loops vectorise: the coordinator
     * runs this for every tile while the render threads want the cores */
    for (int j = 0; j < h; j++) {
        uint8_t *dst = &f->rgb[3 * ((size_t)(y + j) * f->width + x)];
        const float *src = &rgb[3 * (size_t)j * w];
        if (f->rounding == FILM_NEAREST) {
            for (int i = 0; i < 3 * w; i++) {
                float c = src[i] > 0.0f ? src[i] : 0.0f; /* NaN too */
                c = c < 255.0f ? c : 255.0f;
                int q = (int)c;
                dst[i] = (uint8_t)(q + (c - (float)q >= 0.5f));
            }
        } else {
            for (int i = 0; i < 3 * w; i++) {
                float c = src[i] > 0.0f ? src[i] : 0.0f;
                c = c < 255.0f ? c : 255.0f;
                dst[i] = (uint8_t)(int)c;
            }
        }
        s_mark_row(f, x, y + j, w);
    }
}

void film_put_tile_rgb8(struct film *f, int x, int y, int w, int h, const uint8_t *rgb)
{
    assert(x >= 0 && y >= 0 && w > 0 && h > 0 && x + w <= f->width && y + h <= f->height);
    for (int j = 0; j < h; j++) {
        memcpy(&f->rgb[3 * ((size_t)(y + j) * f->width + x)], &rgb[3 * (size_t)j * w],
               (size_t)3 * w);
        s_mark_row(f, x, y + j, w);
    }
}

void film_get_tile_rgb8(const struct film *f, int x, int y, int w, int h, uint8_t *rgb)
{
    assert(x >= 0 && y >= 0 && w > 0 && h > 0 && x + w <= f->width && y + h <= f->height);
    for (int j = 0; j < h; j++)
        memcpy(&rgb[3 * (size_t)j * w], &f->rgb[3 * ((size_t)(y + j) * f->width + x)],
               (size_t)3 * w);
}

int film_complete(const struct film *f) { return f->pixels_done >= (uint64_t)f->width * f->height; }

int film_write_png(const struct film *f, const char *path, struct diag *d)
{
    return image_png_write(path, f->rgb, f->width, f->height, d);
}
