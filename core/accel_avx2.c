/* core/accel_avx2.c: the ray-query kernels built with AVX2 and FMA (the
 * Makefile compiles *_avx2.c with -mavx2 -mfma). Only called after CPUID says
 * the CPU has both (accel.c). The kernels themselves are in accel_kernels.inc. */
#define ACCEL_KERNELS_NAME "avx2"
#define ACCEL_KERNELS_TABLE accel_kernels_avx2
#include "core/accel_kernels.inc"
