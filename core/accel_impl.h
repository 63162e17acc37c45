/* core/accel_impl.h: internals shared by accel.c and the per-ISA kernel files
 * (accel_sse2.c, accel_avx2.c, accel_avx512.c). Not part of the core's API. */
#ifndef TESSERA_CORE_ACCEL_IMPL_H
#define TESSERA_CORE_ACCEL_IMPL_H

#include "core/accel.h"

struct accel {
    struct accel_inst *insts;
    uint32_t ninsts;
    struct bvh *tlas;
    struct accel_plane *planes;
    uint32_t nplanes;
    /* one identity mesh instance and nothing else: skip the top level */
    int direct;
    aabb bounds;
};

struct accel_kernels {
    const char *name;
    int (*intersect)(const struct accel *a, const ray *r, int flags, struct hit *h);
    int (*occluded)(const struct accel *a, const ray *r);
};

extern const struct accel_kernels accel_kernels_sse2;
extern const struct accel_kernels accel_kernels_avx2;
extern const struct accel_kernels accel_kernels_avx512;

#endif
