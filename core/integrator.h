/* core/integrator.h: the one function that turns a tile request into pixels.
 *
 * Owns: Whitted-style recursive ray tracing as the CENG795 format defines it
 * (docs/FORMAT.md §6, §7, §13): ambient + Blinn-Phong point lights with 1/d^2
 * falloff and shadow rays, mirror, conductor (Fresnel with eta + i kappa,
 * times MirrorReflectance) and dielectric (Fresnel reflection + refraction,
 * total internal reflection, Beer's law inside), MaxRecursionDepth,
 * BackgroundColor for primary rays only, and back-face culling when the
 * request asks for it (INTEGRATOR_CULL_BACK: as the official reference
 * images were rendered, docs/FORMAT.md, section 15).
 *
 * Every pixel is a pure function of (scene, camera, pixel): no state is
 * carried between pixels, so a tile renders to the same floats whatever the
 * tile size, order, thread or machine that computes it.
 *
 * Radiance is returned as float RGB on the format's 0-255 scale, unclamped;
 * the 8-bit conversion happens once, when the image is assembled (film.c).
 *
 * Not here: tiling and threads (the worker), image assembly (film.c). */
#ifndef TESSERA_CORE_INTEGRATOR_H
#define TESSERA_CORE_INTEGRATOR_H

#include <stdint.h>

#include "core/scene.h"

struct integrator_stats {
    uint64_t primary_rays;
    uint64_t secondary_rays; /* reflection and refraction */
    uint64_t shadow_rays;
};

/* Render options of a request (they travel with every tile). */
#define INTEGRATOR_CULL_BACK 1u /* back-face culling for non-shadow rays outside dielectrics */

/* A rectangle of pixels of one camera's image; (x, y) is its top-left pixel. */
struct integrator_tile {
    int camera; /* index into scene.cameras */
    int x, y, w, h;
    unsigned flags; /* INTEGRATOR_* */
};

/* Renders the tile of a committed scene into rgb: 3 floats per pixel, rows of
 * t->w pixels, top row first. The tile must lie inside the camera's image.
 * Adds the rays traced to *st (which the caller owns, one per thread). */
void integrator_render_tile(const struct scene *s, const struct integrator_tile *t, float *rgb,
                            struct integrator_stats *st);

/* Radiance along one primary ray (exposed for tests); flags as in a tile. */
vec3 integrator_radiance(const struct scene *s, const ray *r, unsigned flags,
                         struct integrator_stats *st);

#endif
