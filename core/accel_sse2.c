/* core/accel_sse2.c: the ray-query kernels for baseline x86-64 (SSE2), the
 * fallback every x86-64 CPU runs. The kernels themselves are in
 * accel_kernels.inc. */
#define ACCEL_KERNELS_NAME "sse2"
#define ACCEL_KERNELS_TABLE accel_kernels_sse2
#include "core/accel_kernels.inc"
