/* core/vec3.h: 3-vectors of float, rays and axis-aligned boxes, all inline.
 *
 * Owns: the math value types the tracer passes around (vec3, ray, aabb) and the
 * handful of operations on them. Everything is a pure inline function on values.
 *
 * Not here: 4x4 transforms (xform.h), SIMD kernels (accel_kernels.inc). */
#ifndef TESSERA_CORE_VEC3_H
#define TESSERA_CORE_VEC3_H

#include <math.h>

typedef struct {
    float x, y, z;
} vec3;

/* A ray o + t*d for t in (tmin, tmax). d need not be unit length. */
typedef struct {
    vec3 o, d;
    float tmin, tmax;
} ray;

typedef struct {
    vec3 lo, hi;
} aabb;

static inline vec3 vec3_make(float x, float y, float z)
{
    vec3 r = {x, y, z};
    return r;
}
static inline vec3 vec3_add(vec3 a, vec3 b) { return vec3_make(a.x + b.x, a.y + b.y, a.z + b.z); }
static inline vec3 vec3_sub(vec3 a, vec3 b) { return vec3_make(a.x - b.x, a.y - b.y, a.z - b.z); }
static inline vec3 vec3_mul(vec3 a, vec3 b) { return vec3_make(a.x * b.x, a.y * b.y, a.z * b.z); }
static inline vec3 vec3_scale(vec3 a, float s) { return vec3_make(a.x * s, a.y * s, a.z * s); }
static inline vec3 vec3_neg(vec3 a) { return vec3_make(-a.x, -a.y, -a.z); }
static inline float vec3_dot(vec3 a, vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static inline vec3 vec3_cross(vec3 a, vec3 b)
{
    return vec3_make(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
static inline float vec3_length(vec3 a) { return sqrtf(vec3_dot(a, a)); }
/* Unit vector along a; the zero vector stays zero (no NaN). Vectors whose
 * squared length would overflow or underflow float are rescaled first. */
static inline vec3 vec3_normalize(vec3 a)
{
    float l2 = vec3_dot(a, a);
    if (l2 > 1e-30f && l2 < 1e30f)
        return vec3_scale(a, 1.0f / sqrtf(l2));
    float m = fabsf(a.x) > fabsf(a.y) ? fabsf(a.x) : fabsf(a.y);
    m = fabsf(a.z) > m ? fabsf(a.z) : m;
    if (!(m > 0.0f) || !isfinite(m))
        return a;
    a = vec3_scale(a, 1.0f / m);
    return vec3_scale(a, 1.0f / sqrtf(vec3_dot(a, a)));
}
/* a + s*b */
static inline vec3 vec3_madd(vec3 a, vec3 b, float s)
{
    return vec3_make(a.x + b.x * s, a.y + b.y * s, a.z + b.z * s);
}
/* Plain comparisons rather than fminf/fmaxf: they compile to one minss/maxss
 * (fminf's NaN rules make it a library call on baseline x86-64). A NaN second
 * operand is ignored (the first is returned), so extending a box by a NaN
 * point leaves the box as it was. */
static inline float vec3_fmin(float a, float b) { return b < a ? b : a; }
static inline float vec3_fmax(float a, float b) { return b > a ? b : a; }
static inline vec3 vec3_min(vec3 a, vec3 b)
{
    return vec3_make(vec3_fmin(a.x, b.x), vec3_fmin(a.y, b.y), vec3_fmin(a.z, b.z));
}
static inline vec3 vec3_max(vec3 a, vec3 b)
{
    return vec3_make(vec3_fmax(a.x, b.x), vec3_fmax(a.y, b.y), vec3_fmax(a.z, b.z));
}
static inline float vec3_comp(vec3 a, int axis) { return axis == 0 ? a.x : axis == 1 ? a.y : a.z; }
static inline int vec3_isfinite(vec3 a) { return isfinite(a.x) && isfinite(a.y) && isfinite(a.z); }

/* The empty box: lo = +inf, hi = -inf, so any extend makes it valid. */
static inline aabb aabb_empty(void)
{
    aabb b = {{INFINITY, INFINITY, INFINITY}, {-INFINITY, -INFINITY, -INFINITY}};
    return b;
}
static inline aabb aabb_extend(aabb b, vec3 p)
{
    b.lo = vec3_min(b.lo, p);
    b.hi = vec3_max(b.hi, p);
    return b;
}
static inline aabb aabb_union(aabb a, aabb b)
{
    a.lo = vec3_min(a.lo, b.lo);
    a.hi = vec3_max(a.hi, b.hi);
    return a;
}
/* Empty when inverted (or NaN) on any axis. */
static inline int aabb_is_empty(aabb b)
{
    return !(b.lo.x <= b.hi.x && b.lo.y <= b.hi.y && b.lo.z <= b.hi.z);
}
/* Half the surface area (the SAH only needs ratios); 0 for an empty box. */
static inline float aabb_half_area(aabb b)
{
    if (aabb_is_empty(b))
        return 0.0f;
    vec3 e = vec3_sub(b.hi, b.lo);
    return e.x * e.y + e.y * e.z + e.z * e.x;
}
static inline vec3 aabb_center(aabb b) { return vec3_scale(vec3_add(b.lo, b.hi), 0.5f); }

#endif
