/* core/image_png.c: see image_png.h. Uses libpng's simplified API
 * (png_image_*, libpng >= 1.6), which does its own error handling without
 * setjmp in our code. */
#include "core/image_png.h"

#include <errno.h>
#include <png.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "base/fileio.h"
#include "base/xmalloc.h"

int image_png_write(const char *path, const uint8_t *rgb, int w, int h, struct diag *d)
{
    if (w <= 0 || h <= 0 || (uint64_t)w * (uint64_t)h > IMAGE_PNG_MAX_PIXELS)
        return diag_set(d, DIAG_ELIMIT, path, 0, "image size %dx%d out of range", w, h);
    struct fileio_tmp t;
    int rc = fileio_tmp_open(&t, path, d);
    if (rc)
        return rc;
    png_image img;
    memset(&img, 0, sizeof img);
    img.version = PNG_IMAGE_VERSION;
    img.width = (png_uint_32)w;
    img.height = (png_uint_32)h;
    img.format = PNG_FORMAT_RGB;
    /* favour speed over size: zlib at its default level costs a noticeable
     * part of a small scene's render; the files are a little larger and
     * decode the same */
    img.flags = PNG_IMAGE_FLAG_FAST;
    errno = 0;
    if (!png_image_write_to_stdio(&img, t.f, 0, rgb, (png_int_32)(3 * w), NULL)) {
        /* a failed fwrite is libpng's "Write Error": the system's reason
         * (errno of the failed write, which glibc's free keeps) says more */
        int e = errno;
        if (ferror(t.f))
            diag_set_errno(d, DIAG_EIO, e ? e : EIO, NULL, 0, "cannot write %s: %s", path,
                           strerror(e ? e : EIO));
        else
            diag_set(d, DIAG_EIO, path, 0, "cannot write PNG: %s", img.message);
        png_image_free(&img);
        fileio_tmp_abort(&t);
        return DIAG_EIO;
    }
    png_image_free(&img);
    return fileio_tmp_commit(&t, d);
}

int image_png_read(const char *path, uint8_t **rgb, int *w, int *h, struct diag *d)
{
    *rgb = NULL;
    *w = *h = 0;
    png_image img;
    memset(&img, 0, sizeof img);
    img.version = PNG_IMAGE_VERSION;
    struct stat st;
    int fd = fileio_open_regular(path, &st, d);
    if (fd < 0)
        return fd;
    FILE *f = fdopen(fd, "rb");
    if (!f) {
        close(fd);
        return diag_set(d, DIAG_EIO, NULL, 0, "cannot open %s", path);
    }
    if (!png_image_begin_read_from_stdio(&img, f)) {
        fclose(f);
        return diag_set(d, DIAG_EINPUT, path, 0, "not a readable PNG: %s", img.message);
    }
    if ((uint64_t)img.width * img.height > IMAGE_PNG_MAX_PIXELS || img.width == 0) {
        png_image_free(&img);
        fclose(f);
        return diag_set(d, DIAG_ELIMIT, path, 0, "PNG of %ux%u pixels is too large", img.width,
                        img.height);
    }
    img.format = PNG_FORMAT_RGB;
    uint8_t *buf = xmallocarray((size_t)img.width * img.height, 3);
    if (!png_image_finish_read(&img, NULL, buf, (png_int_32)(3 * img.width), NULL)) {
        free(buf);
        png_image_free(&img);
        fclose(f);
        return diag_set(d, DIAG_EINPUT, path, 0, "cannot decode PNG: %s", img.message);
    }
    fclose(f);
    *rgb = buf;
    *w = (int)img.width;
    *h = (int)img.height;
    return 0;
}
