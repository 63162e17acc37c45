/* core/accel_avx512.c: the ray-query kernels built with AVX-512 (F, VL, DQ,
 * BW; the Makefile compiles *_avx512.c so). The kernels stay 8- and 4-wide,
 * but AVX-512VL gives them 32 vector registers instead of 16, which keeps the
 * node and triangle constants of a ray out of the stack in the inner loops.
 * Only called after CPUID reports the features (accel.c). The kernels
 * themselves are in accel_kernels.inc. */
#define ACCEL_KERNELS_NAME "avx512"
#define ACCEL_KERNELS_TABLE accel_kernels_avx512
#include "core/accel_kernels.inc"
