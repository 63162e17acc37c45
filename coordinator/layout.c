/* coordinator/layout.c: see layout.h. */
#include "coordinator/layout.h"

#include <sodium.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/fileio.h"
#include "base/hashmap.h"
#include "base/xmalloc.h"
#include "core/image_png.h"

/* An output that a previous run finished: a PNG that decodes entirely, at the
 * camera's size. (Outputs appear by rename only when complete, so anything
 * else under the name was damaged by something else, and is redone.) */
static int s_output_complete(const char *path, uint32_t w, uint32_t h)
{
    uint8_t *rgb;
    int pw, ph;
    struct diag d;
    diag_clear(&d);
    if (image_png_read(path, &rgb, &pw, &ph, &d) != 0)
        return 0;
    free(rgb);
    return (uint32_t)pw == w && (uint32_t)ph == h;
}

/* Whether an image name is one the coordinator keeps for its own files in the
 * output folder: the journal and anything else named COORD_OWN_PREFIX..., and
 * the temporaries every output is written under before its rename
 * (".NAME.tmp.PID.N", base/fileio.h), which --resume removes. An image under
 * such a name would be renamed onto the journal, or removed as a stale
 * temporary. */
int layout_name_reserved(const char *name)
{
    if (!strncmp(name, COORD_OWN_PREFIX, strlen(COORD_OWN_PREFIX)))
        return 1;
    return name[0] == '.' && strstr(name, ".tmp.") != NULL;
}

/* A scene's cameras as images of the job, unless one is refused (a name taken
 * by an earlier scene or kept by Tessera) or the job would pass its bounds. */
static int s_scene_ok(struct farm_job *J, const char *file, const struct assets_scene *sc,
                      struct hashmap *names, uint64_t *pixels)
{
    struct diag d;
    diag_clear(&d);
    uint64_t px = 0, tiles = 0;
    for (int c = 0; c < sc->ncameras; c++) {
        const struct assets_camera *cam = &sc->cameras[c];
        const char *name = cam->image_name;
        if (layout_name_reserved(name))
            diag_set_at(&d, DIAG_EINPUT, file, cam->line, cam->col,
                        "ImageName '%s' of Camera %d is a name Tessera keeps for its own files in "
                        "the output folder (the journal, temporaries)",
                        name, cam->id);
        else if (hashmap_get(names, name, strlen(name) + 1, NULL))
            diag_set_at(&d, DIAG_EINPUT, file, cam->line, cam->col,
                        "ImageName '%s' of Camera %d is also written by an earlier scene", name,
                        cam->id);
        px += (uint64_t)cam->width * cam->height;
        tiles += jobs_tiles_of(cam->width, cam->height, (uint32_t)J->jo.tile);
    }
    if (!d.code &&
        (*pixels + px > COORD_MAX_JOB_PIXELS || jobs_tile_count(J->jobs) + tiles > JOBS_MAX_TILES ||
         jobs_image_count(J->jobs) + (uint64_t)sc->ncameras > JOBS_MAX_IMAGES))
        diag_set(&d, DIAG_ELIMIT, file, 0,
                 "the job would be too large with this scene: %llu images, %llu pixels and "
                 "%llu tiles of %d pixels in all (at most %u images, %llu pixels, %u tiles)",
                 (unsigned long long)(jobs_image_count(J->jobs) + (uint64_t)sc->ncameras),
                 (unsigned long long)(*pixels + px),
                 (unsigned long long)(jobs_tile_count(J->jobs) + tiles), J->jo.tile,
                 JOBS_MAX_IMAGES, (unsigned long long)COORD_MAX_JOB_PIXELS, JOBS_MAX_TILES);
    if (d.code) {
        farm_say(&d);
        farm_fail(J, 2);
        return 0;
    }
    for (int c = 0; c < sc->ncameras; c++)
        hashmap_put(names, sc->cameras[c].image_name, strlen(sc->cameras[c].image_name) + 1, 1);
    *pixels += px;
    return 1;
}

int layout_job(struct farm *F, struct farm_job *J, char *const *scenes, int nscenes,
               farm_load_fn load, void *ctx)
{
    int complete = 0;
    uint64_t pixels = 0;
    struct hashmap *names = hashmap_new();
    J->assets_base = assets_scene_count(F->assets);
    for (int i = 0; i <= nscenes; i++)
        J->arg_of_assets[i] = -1;
    for (int i = 0; i < nscenes; i++) {
        struct coord_scene_report *r = &J->rep->scenes[i];
        r->file = scenes[i];
        J->assets_of_arg[i] = -1;
        struct diag d;
        diag_clear(&d);
        int si = load(ctx, i, F->assets, &d);
        if (si < 0) {
            farm_say(&d);
            farm_fail(J, diag_exit_status(d.code));
            continue;
        }
        J->nassets = si - J->assets_base + 1;
        const struct assets_scene *sc = assets_scene(F->assets, si);
        r->parse_ms = sc->parse_ms;
        r->triangles = sc->triangles;
        if (!s_scene_ok(J, scenes[i], sc, names, &pixels))
            continue;
        J->arg_of_assets[si - J->assets_base] = i;
        J->assets_of_arg[i] = si;
        r->ok = 1;
        for (int c = 0; c < sc->ncameras; c++) {
            char out[4096];
            snprintf(out, sizeof out, "%s/%s", J->jo.outdir, sc->cameras[c].image_name);
            J->rep->images =
                xreallocarray(J->rep->images, (size_t)J->rep->nimages + 1, sizeof *J->rep->images);
            J->rep->images[J->rep->nimages++] = xstrdup(out);
            if (J->jo.resume) {
                J->rep->stale_removed += fileio_remove_stale_tmp(out);
                if (s_output_complete(out, sc->cameras[c].width, sc->cameras[c].height)) {
                    J->rep->skipped++;
                    r->images++;
                    complete++;
                    continue;
                }
            }
            int64_t im = jobs_add_image(J->jobs, (uint32_t)si, (uint32_t)c, sc->cameras[c].width,
                                        sc->cameras[c].height, (uint32_t)J->jo.tile);
            assembly_add_image(J->images, (uint32_t)im, out, (uint32_t)i, (uint32_t)c);
            J->images_left[i]++;
        }
    }
    hashmap_destroy(&names);
    return complete;
}

void layout_fingerprint(const struct farm_job *J, const struct assets *a, int nscenes,
                        uint8_t fp[JOURNAL_FINGERPRINT_SIZE])
{
    crypto_generichash_state st;
    crypto_generichash_init(&st, NULL, 0, JOURNAL_FINGERPRINT_SIZE);
    uint32_t head[5] = {1, (uint32_t)J->jo.tile, (uint32_t)J->jo.rounding, J->jo.tile_flags,
                        (uint32_t)nscenes};
    crypto_generichash_update(&st, (const unsigned char *)"tessera job", 11);
    crypto_generichash_update(&st, (const unsigned char *)head, sizeof head);
    for (int i = 0; i < nscenes; i++) {
        uint8_t h[PROTO_HASH_SIZE] = {0};
        if (J->assets_of_arg[i] >= 0)
            memcpy(h, assets_scene(a, J->assets_of_arg[i])->hash, PROTO_HASH_SIZE);
        crypto_generichash_update(&st, h, sizeof h);
    }
    crypto_generichash_final(&st, fp, JOURNAL_FINGERPRINT_SIZE);
}
