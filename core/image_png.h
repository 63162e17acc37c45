/* core/image_png.h: 8-bit RGB images in and out of PNG files (the only file that
 * includes png.h).
 *
 * Owns: writing an RGB8 buffer as a PNG under its final name only once it is
 * complete (temporary name + rename, see fileio.h), and reading a PNG (any
 * colour type or bit depth libpng can expand) back to RGB8 for comparisons.
 *
 * Not here: turning radiance into 8-bit values (film.c). */
#ifndef TESSERA_CORE_IMAGE_PNG_H
#define TESSERA_CORE_IMAGE_PNG_H

#include <stdint.h>

#include "base/diag.h"

/* Largest image read or written: 2^28 pixels (about 16k x 16k). */
#define IMAGE_PNG_MAX_PIXELS ((uint64_t)1 << 28)

/* Writes w*h pixels of 3 bytes (rows top to bottom) to `path`. */
int image_png_write(const char *path, const uint8_t *rgb, int w, int h, struct diag *d);

/* Reads `path` into a new RGB8 buffer (caller frees *rgb). Alpha is dropped,
 * 16-bit channels are reduced to 8, grey and palette are expanded. */
int image_png_read(const char *path, uint8_t **rgb, int *w, int *h, struct diag *d);

#endif
