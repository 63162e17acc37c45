/* tools/imgdiff.c: compares two PNG images channel by channel.
 *
 *   tessera-imgdiff A.png B.png [--diff OUT.png] [--tol N]
 *
 * Prints one line: "within=<% of pixels whose every channel differs by at
 * most tol (default 2)> mae=<mean absolute error over all channels, in 8-bit
 * levels> max=<largest channel difference> psnr=<peak signal-to-noise ratio
 * in dB over all channels, 'inf' for identical images> pixels=<count>". Exit status 0 when
 * the images have the same size, 2 for bad usage or unreadable images, 3 for
 * different sizes. The reference-image tests use these figures. --diff writes
 * an image of the differences (x8, clamped) to look at. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/diag.h"
#include "base/xmalloc.h"
#include "core/image_png.h"

int main(int argc, char **argv)
{
    const char *a = NULL, *b = NULL, *diff = NULL;
    int tol = 2;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--diff") && i + 1 < argc)
            diff = argv[++i];
        else if (!strcmp(argv[i], "--tol") && i + 1 < argc)
            tol = atoi(argv[++i]);
        else if (!a)
            a = argv[i];
        else if (!b)
            b = argv[i];
        else
            a = NULL, i = argc;
    }
    if (!a || !b) {
        fprintf(stderr, "usage: tessera-imgdiff A.png B.png [--diff OUT.png] [--tol N]\n");
        return 2;
    }
    struct diag d;
    diag_clear(&d);
    uint8_t *pa, *pb;
    int wa, ha, wb, hb;
    char msg[DIAG_FILE_MAX + DIAG_MSG_MAX];
    if (image_png_read(a, &pa, &wa, &ha, &d) || image_png_read(b, &pb, &wb, &hb, &d)) {
        diag_format(&d, msg, sizeof msg);
        fprintf(stderr, "tessera-imgdiff: %s\n", msg);
        return 2;
    }
    if (wa != wb || ha != hb) {
        printf("size differs: %dx%d vs %dx%d\n", wa, ha, wb, hb);
        return 3;
    }
    size_t n = (size_t)wa * ha, within = 0;
    double sum = 0, sq = 0;
    int maxd = 0;
    uint8_t *out = diff ? xcalloc(n, 3) : NULL;
    for (size_t i = 0; i < n; i++) {
        int worst = 0;
        for (int c = 0; c < 3; c++) {
            int dd = abs((int)pa[3 * i + c] - (int)pb[3 * i + c]);
            sum += dd;
            sq += (double)dd * dd;
            if (dd > worst)
                worst = dd;
            if (out)
                out[3 * i + c] = (uint8_t)(dd * 8 > 255 ? 255 : dd * 8);
        }
        if (worst <= tol)
            within++;
        if (worst > maxd)
            maxd = worst;
    }
    double mse = sq / (3.0 * (double)n);
    char psnr[32];
    if (mse > 0)
        snprintf(psnr, sizeof psnr, "%.2f", 10.0 * log10(255.0 * 255.0 / mse));
    else
        snprintf(psnr, sizeof psnr, "inf");
    printf("within=%.4f mae=%.4f max=%d psnr=%s pixels=%zu\n", 100.0 * (double)within / (double)n,
           sum / (3.0 * (double)n), maxd, psnr, n);
    if (out && image_png_write(diff, out, wa, ha, &d)) {
        diag_format(&d, msg, sizeof msg);
        fprintf(stderr, "tessera-imgdiff: %s\n", msg);
    }
    free(out);
    free(pa);
    free(pb);
    return 0;
}
