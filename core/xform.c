/* core/xform.c: see xform.h. Rotation about an arbitrary axis is Rodrigues'
 * formula (e.g. Shirley & Marschner, Fundamentals of Computer Graphics, 6.2);
 * the affine inverse is the 3x3 adjugate divided by the determinant, with the
 * translation carried through. */
#include "core/xform.h"

#include <math.h>
#include <string.h>

mat4 xform_identity(void)
{
    mat4 r;
    memset(&r, 0, sizeof r);
    for (int i = 0; i < 4; i++)
        r.m[i][i] = 1.0;
    return r;
}

mat4 xform_translate(double dx, double dy, double dz)
{
    mat4 r = xform_identity();
    r.m[0][3] = dx;
    r.m[1][3] = dy;
    r.m[2][3] = dz;
    return r;
}

mat4 xform_scale(double sx, double sy, double sz)
{
    mat4 r = xform_identity();
    r.m[0][0] = sx;
    r.m[1][1] = sy;
    r.m[2][2] = sz;
    return r;
}

mat4 xform_rotate(double angle_deg, double ax, double ay, double az)
{
    double len = sqrt(ax * ax + ay * ay + az * az);
    if (!(len > 0.0))
        return xform_identity();
    double x = ax / len, y = ay / len, z = az / len;
    double a = angle_deg * (M_PI / 180.0);
    double c = cos(a), s = sin(a), t = 1.0 - c;
    mat4 r = xform_identity();
    r.m[0][0] = t * x * x + c;
    r.m[0][1] = t * x * y - s * z;
    r.m[0][2] = t * x * z + s * y;
    r.m[1][0] = t * x * y + s * z;
    r.m[1][1] = t * y * y + c;
    r.m[1][2] = t * y * z - s * x;
    r.m[2][0] = t * x * z - s * y;
    r.m[2][1] = t * y * z + s * x;
    r.m[2][2] = t * z * z + c;
    return r;
}

mat4 xform_from_rows(const double v[16])
{
    mat4 r;
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++)
            r.m[i][j] = v[4 * i + j];
    return r;
}

mat4 xform_mul(mat4 a, mat4 b)
{
    mat4 r;
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            double s = 0.0;
            for (int k = 0; k < 4; k++)
                s += a.m[i][k] * b.m[k][j];
            r.m[i][j] = s;
        }
    return r;
}

double xform_det3(mat4 m)
{
    const double(*a)[4] = m.m;
    return a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
           a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
           a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
}

int xform_isfinite(mat4 m)
{
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++)
            if (!isfinite(m.m[i][j]))
                return 0;
    return 1;
}

int xform_invert(mat4 m, mat4 *out)
{
    if (!xform_isfinite(m))
        return -1;
    const double(*a)[4] = m.m;
    double det = xform_det3(m);
    /* relative test: a scale of 1e-30 is as singular as 0 for our purposes */
    double scale = 0.0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            scale = fmax(scale, fabs(a[i][j]));
    if (!(scale > 0.0) || !(fabs(det) > 1e-300) || fabs(det) < 1e-12 * scale * scale * scale)
        return -1;
    double inv = 1.0 / det;
    mat4 r = xform_identity();
    r.m[0][0] = (a[1][1] * a[2][2] - a[1][2] * a[2][1]) * inv;
    r.m[0][1] = (a[0][2] * a[2][1] - a[0][1] * a[2][2]) * inv;
    r.m[0][2] = (a[0][1] * a[1][2] - a[0][2] * a[1][1]) * inv;
    r.m[1][0] = (a[1][2] * a[2][0] - a[1][0] * a[2][2]) * inv;
    r.m[1][1] = (a[0][0] * a[2][2] - a[0][2] * a[2][0]) * inv;
    r.m[1][2] = (a[0][2] * a[1][0] - a[0][0] * a[1][2]) * inv;
    r.m[2][0] = (a[1][0] * a[2][1] - a[1][1] * a[2][0]) * inv;
    r.m[2][1] = (a[0][1] * a[2][0] - a[0][0] * a[2][1]) * inv;
    r.m[2][2] = (a[0][0] * a[1][1] - a[0][1] * a[1][0]) * inv;
    for (int i = 0; i < 3; i++)
        r.m[i][3] = -(r.m[i][0] * a[0][3] + r.m[i][1] * a[1][3] + r.m[i][2] * a[2][3]);
    *out = r;
    return 0;
}

mat4 xform_transpose(mat4 m)
{
    mat4 r;
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++)
            r.m[i][j] = m.m[j][i];
    return r;
}

int xform_is_identity(mat4 m)
{
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++)
            if (m.m[i][j] != (i == j ? 1.0 : 0.0))
                return 0;
    return 1;
}

vec3 xform_point(mat4 m, vec3 p)
{
    const double(*a)[4] = m.m;
    return vec3_make((float)(a[0][0] * p.x + a[0][1] * p.y + a[0][2] * p.z + a[0][3]),
                     (float)(a[1][0] * p.x + a[1][1] * p.y + a[1][2] * p.z + a[1][3]),
                     (float)(a[2][0] * p.x + a[2][1] * p.y + a[2][2] * p.z + a[2][3]));
}

vec3 xform_vector(mat4 m, vec3 v)
{
    const double(*a)[4] = m.m;
    return vec3_make((float)(a[0][0] * v.x + a[0][1] * v.y + a[0][2] * v.z),
                     (float)(a[1][0] * v.x + a[1][1] * v.y + a[1][2] * v.z),
                     (float)(a[2][0] * v.x + a[2][1] * v.y + a[2][2] * v.z));
}

vec3 xform_normal(mat4 inv, vec3 n)
{
    const double(*a)[4] = inv.m;
    return vec3_make((float)(a[0][0] * n.x + a[1][0] * n.y + a[2][0] * n.z),
                     (float)(a[0][1] * n.x + a[1][1] * n.y + a[2][1] * n.z),
                     (float)(a[0][2] * n.x + a[1][2] * n.y + a[2][2] * n.z));
}
