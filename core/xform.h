/* core/xform.h: 4x4 affine transforms in double precision.
 *
 * Owns: building transforms from the scene format's primitives (translation,
 * scaling, rotation about an axis in degrees, a row-major composite), composing
 * them, inverting, and applying them to points, vectors and normals.
 * Composition and inversion run in double so that long chains of instances
 * (marching_dragons chains 9) do not drift; the tracer takes float copies.
 *
 * Names follow the direction of the map: `world_from_object` maps object-space
 * points to world space; its inverse is `object_from_world`.
 *
 * Not here: parsing transform references (scene_file.c). */
#ifndef TESSERA_CORE_XFORM_H
#define TESSERA_CORE_XFORM_H

#include "core/vec3.h"

typedef struct {
    double m[4][4]; /* row-major: m[row][col]; points are column vectors */
} mat4;

mat4 xform_identity(void);
mat4 xform_translate(double dx, double dy, double dz);
mat4 xform_scale(double sx, double sy, double sz);
/* Counter-clockwise (right-hand rule) rotation by angle_deg about the axis
 * (ax, ay, az) through the origin. The axis is normalised; a zero axis gives
 * the identity. */
mat4 xform_rotate(double angle_deg, double ax, double ay, double az);
/* From 16 values in row-major order (the format's <Composite>). */
mat4 xform_from_rows(const double v[16]);

/* a * b: the transform that applies b first, then a. */
mat4 xform_mul(mat4 a, mat4 b);
/* Inverse of an affine transform. Returns 0, or -1 when m is singular (or not
 * finite), in which case *out is left unchanged. */
int xform_invert(mat4 m, mat4 *out);
mat4 xform_transpose(mat4 m);
/* Determinant of the upper 3x3 (negative for a mirroring transform). */
double xform_det3(mat4 m);
int xform_is_identity(mat4 m);
int xform_isfinite(mat4 m);

vec3 xform_point(mat4 m, vec3 p);  /* m * (p, 1) */
vec3 xform_vector(mat4 m, vec3 v); /* m * (v, 0) */
/* Normal transform: given the INVERSE (object_from_world) of the point map,
 * returns (inv^T) * (n, 0), not normalised. */
vec3 xform_normal(mat4 inv, vec3 n);

#endif
