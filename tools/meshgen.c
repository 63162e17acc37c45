/* tools/meshgen.c: tessera-meshgen, the generator of the project's own meshes.
 *
 *   tessera-meshgen NAME OUT.ply     write mesh NAME to OUT.ply
 *   tessera-meshgen --list           print the valid names, one per line
 *
 * Exit status: 0 on success, 2 on bad usage (one line naming the valid names), 1 when
 * the file cannot be written (one line naming the path).
 *
 * Owns: building three procedural triangle meshes (a torus-knot tube, a terrain
 * heightfield, a noise-displaced icosphere) and writing them as binary_little_endian
 * PLY files with float x y z vertices and `list uchar int vertex_indices` faces. Every
 * mesh is indexed (a vertex shared by adjacent faces appears once, seams included, so
 * averaging face normals gives smooth shading) and wound counter-clockwise seen from
 * outside: (v1 - v0) x (v2 - v0) points outward. The knot and the blob are closed
 * (every edge is used by exactly two faces, in opposite directions).
 *
 * The output is byte-identical on every run and machine. Geometry is computed in double
 * with only the IEEE-754 operations that are correctly rounded everywhere (+ - * / and
 * sqrt), floor (exact), and integer hashing; sin, cos and atan2 are the short series
 * below rather than libm's, whose last bits differ between libm versions. Coordinates are
 * rounded to float once, when written, and serialised byte by byte so the host's byte
 * order does not matter. This relies on the compiler not fusing a * b + c into an fma:
 * GCC does not in ISO C mode (-std=c11 implies -ffp-contract=off); clang is told so by
 * the pragma below.
 *
 * The file is written under a temporary name beside OUT.ply and renamed onto it only
 * when complete, so a half-written PLY never carries the final name.
 *
 * Not here: reading PLY (core/ply.c), vertex normals (core/mesh.c), scenes using these
 * meshes (scenes/).
 *
 * Sources:
 * - Torus knot: the (p,q) parametrisation on a torus, x = r cos(p phi),
 *   y = r sin(p phi), z = -sin(q phi), r = R + cos(q phi), as given in e.g. Wikipedia,
 *   "Torus knot" (section "Geometrical representation"), with R = 2.
 * - Tube frame: rotation-minimizing frame by the double reflection method, W. Wang,
 *   B. Juttler, D. Zheng, Y. Liu, "Computation of Rotation Minimizing Frames", ACM
 *   Transactions on Graphics 27(1), 2008, Section 4. The frame's holonomy on a closed
 *   curve (the angle by which the transported frame comes back rotated) is removed by
 *   spreading the opposite rotation evenly along the curve, as in J. Bloomenthal,
 *   "Calculation of Reference Frames Along a Space Curve", Graphics Gems I, 1990.
 * - Icosphere: the regular icosahedron from three orthogonal golden rectangles, each
 *   triangle split into four at its edge midpoints pushed onto the unit sphere, with a
 *   midpoint cache so shared edges get one vertex; vertex and face order as in
 *   A. Kahler, "Creating an icosphere mesh in code", 2009
 *   (http://blog.andreaskahler.com/2009/06/creating-icosphere-mesh-in-code.html).
 * - Value noise and fBm: random values on the integer lattice blended with Perlin's
 *   quintic fade 6t^5 - 15t^4 + 10t^3 (K. Perlin, "Improving Noise", SIGGRAPH 2002);
 *   octaves summed as fractional Brownian motion (F. K. Musgrave, in D. Ebert et al.,
 *   "Texturing & Modeling: A Procedural Approach", 3rd ed., 2003, ch. 16). The lattice
 *   hash is the PCG hash of M. Jarzynski, M. Olano, "Hash Functions for GPU Rendering",
 *   JCGT 9(3), 2020 (after M. O'Neill's PCG generators, 2014), nested per coordinate.
 * - sin/cos: exact range reduction in turns to [-1/8, 1/8] turn, then Taylor series in
 *   Horner form; atan: two half-angle reductions, atan(x) = 2 atan(x / (1 + sqrt(1 + x^2))),
 *   then its Taylor series. */
#include <assert.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/diag.h"
#include "base/fileio.h"
#include "base/hashmap.h"
#include "base/xmalloc.h"

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif

/* --- tuning constants --------------------------------------------------------------- */

/* Knot: a (KNOT_P, KNOT_Q) torus knot; P and Q must be coprime or the curve is a link. */
#define KNOT_P 3       /* windings around the torus's axis of symmetry (z) */
#define KNOT_Q 2       /* windings through the torus's hole */
#define KNOT_MAJOR 2.0 /* torus radius (axis to tube centre), curve units; > KNOT_MINOR */
#define KNOT_MINOR 1.0 /* radius of the torus tube the curve winds on, curve units */
/* Curve units to output units. The curve reaches (MAJOR + MINOR) * SCALE = 0.87 from the
 * axis, so the tube's outside stays within 0.99; strands come no closer than ~0.49 and the
 * curve's radius of curvature stays above ~0.45, both well over 2 * KNOT_TUBE_RADIUS. */
#define KNOT_SCALE 0.29
#define KNOT_TUBE_RADIUS 0.12 /* output units; must stay below the radius of curvature */
#define KNOT_SEGMENTS 600     /* rings along the curve; 2 * SEGMENTS * SIDES triangles */
#define KNOT_SIDES 40         /* vertices around each ring; >= 3 */

/* Terrain: a heightfield over [-1,1] x [-1,1] in the xz plane, y up. */
#define TERRAIN_QUADS 256      /* quads per side; 2 * QUADS^2 triangles */
#define TERRAIN_AMPLITUDE 0.15 /* height = AMPLITUDE * fBm; fBm in [-1, 1], here -0.59..0.64 */
#define TERRAIN_FREQUENCY 2.0  /* first-octave lattice cells per unit of x or z; 1..4 */
#define TERRAIN_OCTAVES 5      /* finest: 4 * 2^4 = 64 cells across, 4 quads per cell; 1..6 */
#define TERRAIN_SEED 0x7e22a1u /* any value; changes the landscape */

/* Blob: an icosphere displaced radially, radius 1 + AMPLITUDE * fBm(direction). */
#define BLOB_LEVELS 5       /* subdivisions: 20 * 4^LEVELS triangles; 0..10 */
#define BLOB_AMPLITUDE 0.15 /* radius within 1 +- AMPLITUDE (here 0.866..1.094); < 1 */
#define BLOB_FREQUENCY 1.5  /* first-octave lattice cells per unit of the direction */
#define BLOB_OCTAVES 4      /* finest: 12 cells per unit, ~75 round the equator; 1..5 */
#define BLOB_SEED 0xb10bu   /* any value; changes the lumps */

/* fBm: each octave has LACUNARITY times the frequency and GAIN times the amplitude of
 * the one before; 2 and 0.5 are the classic values (1/f noise). */
#define FBM_LACUNARITY 2.0
#define FBM_GAIN 0.5

#define MESHGEN_PI 3.14159265358979323846

/* --- vectors -------------------------------------------------------------------------- */

typedef struct {
    double x, y, z;
} dvec3;

static dvec3 s_v(double x, double y, double z)
{
    dvec3 r = {x, y, z};
    return r;
}
static dvec3 s_add(dvec3 a, dvec3 b) { return s_v(a.x + b.x, a.y + b.y, a.z + b.z); }
static dvec3 s_sub(dvec3 a, dvec3 b) { return s_v(a.x - b.x, a.y - b.y, a.z - b.z); }
static dvec3 s_scale(dvec3 a, double s) { return s_v(a.x * s, a.y * s, a.z * s); }
static double s_dot(dvec3 a, dvec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static dvec3 s_cross(dvec3 a, dvec3 b)
{
    return s_v(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
static dvec3 s_normalize(dvec3 a) { return s_scale(a, 1.0 / sqrt(s_dot(a, a))); }

/* --- libm-independent trigonometry ----------------------------------------------------- */

/* sin and cos of `turns` full turns (angle = 2 pi turns). The reduction to a quarter-turn
 * quadrant is exact in binary floating point; the series is accurate to about 1 ulp on
 * the remaining |x| <= pi/4 (the first omitted term is below 1e-19). */
static void s_sincos_turns(double turns, double *s, double *c)
{
    double f = turns - floor(turns);                /* [0, 1], exact */
    double q = floor(f * 4.0 + 0.5);                /* nearest quarter turn, 0..4 */
    double x = (f - q * 0.25) * (2.0 * MESHGEN_PI); /* [-pi/4, pi/4] */
    double x2 = x * x, sn = 1.0, cs = 1.0;
    for (int k = 9; k >= 1; k--) {
        sn = 1.0 - x2 / (double)((2 * k) * (2 * k + 1)) * sn;
        cs = 1.0 - x2 / (double)((2 * k - 1) * (2 * k)) * cs;
    }
    sn *= x;
    switch ((int)q & 3) {
    case 0:
        *s = sn, *c = cs;
        break;
    case 1:
        *s = cs, *c = -sn;
        break;
    case 2:
        *s = -sn, *c = -cs;
        break;
    default:
        *s = -cs, *c = sn;
        break;
    }
}

/* atan(x) for |x| <= 1: two half-angle steps bring |x| below tan(pi/16) ~ 0.2, where
 * the series' first omitted term is below 1e-19. */
static double s_atan_unit(double x)
{
    x = x / (1.0 + sqrt(1.0 + x * x));
    x = x / (1.0 + sqrt(1.0 + x * x));
    double x2 = x * x, sum = 0.0;
    for (int k = 12; k >= 0; k--)
        sum = 1.0 / (double)(2 * k + 1) - x2 * sum;
    return 4.0 * x * sum;
}

/* atan2(y, x) in turns, in [-1/2, 1/2]; 0 for the origin. */
static double s_atan2_turns(double y, double x)
{
    double a;
    if (x == 0.0 && y == 0.0)
        return 0.0;
    if (fabs(y) <= fabs(x)) {
        a = s_atan_unit(y / x);
        if (x < 0.0)
            a += y < 0.0 ? -MESHGEN_PI : MESHGEN_PI;
    } else {
        a = (y < 0.0 ? -0.5 * MESHGEN_PI : 0.5 * MESHGEN_PI) - s_atan_unit(x / y);
    }
    return a / (2.0 * MESHGEN_PI);
}

/* --- noise ---------------------------------------------------------------------------- */

/* PCG hash (Jarzynski & Olano 2020): a well-mixed 32-bit permutation. */
static uint32_t s_pcg_hash(uint32_t v)
{
    uint32_t state = v * 747796405u + 2891336453u;
    uint32_t word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

/* The random value in [-1, 1) at lattice point (x, y, z); a multiple of 2^-23, exact. */
static double s_lattice(int32_t x, int32_t y, int32_t z, uint32_t seed)
{
    uint32_t h = s_pcg_hash(
        seed + s_pcg_hash((uint32_t)x + s_pcg_hash((uint32_t)y + s_pcg_hash((uint32_t)z))));
    return (double)(h >> 8) * (2.0 / 16777216.0) - 1.0;
}

static double s_fade(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }
static double s_lerp(double a, double b, double t) { return a + (b - a) * t; }

/* Value noise in [-1, 1], C2-continuous (the fade has zero first and second derivatives
 * at the lattice). `p` must be within +-2^30 of the origin. */
static double s_value_noise(dvec3 p, uint32_t seed)
{
    double fx = floor(p.x), fy = floor(p.y), fz = floor(p.z);
    int32_t ix = (int32_t)fx, iy = (int32_t)fy, iz = (int32_t)fz;
    double tx = s_fade(p.x - fx), ty = s_fade(p.y - fy), tz = s_fade(p.z - fz);
    double yz[2][2];
    for (int dz = 0; dz < 2; dz++)
        for (int dy = 0; dy < 2; dy++)
            yz[dz][dy] = s_lerp(s_lattice(ix, iy + dy, iz + dz, seed),
                                s_lattice(ix + 1, iy + dy, iz + dz, seed), tx);
    return s_lerp(s_lerp(yz[0][0], yz[0][1], ty), s_lerp(yz[1][0], yz[1][1], ty), tz);
}

/* fBm of `octaves` value-noise octaves, each with its own seed so that octaves are not
 * correlated, divided by the sum of the amplitudes: the result stays in [-1, 1]. */
static double s_fbm(dvec3 p, int octaves, uint32_t seed)
{
    double sum = 0.0, norm = 0.0, amp = 1.0, freq = 1.0;
    for (int o = 0; o < octaves; o++) {
        sum += amp * s_value_noise(s_scale(p, freq), seed + (uint32_t)o);
        norm += amp;
        amp *= FBM_GAIN;
        freq *= FBM_LACUNARITY;
    }
    return sum / norm;
}

/* --- the mesh being built --------------------------------------------------------------- */

/* An indexed triangle mesh with capacity fixed at creation (each shape knows its final
 * counts). Positions are double until written. */
struct meshgen_mesh {
    uint32_t nverts, ntris;
    uint32_t max_verts, max_tris;
    double *pos;    /* 3 * max_verts: x y z */
    uint32_t *tris; /* 3 * max_tris, counter-clockwise seen from outside */
};

static void s_mesh_init(struct meshgen_mesh *m, uint32_t max_verts, uint32_t max_tris)
{
    m->nverts = m->ntris = 0;
    m->max_verts = max_verts;
    m->max_tris = max_tris;
    m->pos = xmallocarray((size_t)max_verts * 3, sizeof *m->pos);
    m->tris = xmallocarray((size_t)max_tris * 3, sizeof *m->tris);
}

/* Frees the arrays and zeroes *m; safe twice. */
static void s_mesh_release(struct meshgen_mesh *m)
{
    free(m->pos);
    free(m->tris);
    memset(m, 0, sizeof *m);
}

static uint32_t s_mesh_add_vertex(struct meshgen_mesh *m, dvec3 p)
{
    assert(m->nverts < m->max_verts);
    double *d = m->pos + (size_t)m->nverts * 3;
    d[0] = p.x, d[1] = p.y, d[2] = p.z;
    return m->nverts++;
}

static dvec3 s_mesh_vertex(const struct meshgen_mesh *m, uint32_t i)
{
    const double *d = m->pos + (size_t)i * 3;
    return s_v(d[0], d[1], d[2]);
}

static void s_mesh_add_tri(struct meshgen_mesh *m, uint32_t a, uint32_t b, uint32_t c)
{
    assert(m->ntris < m->max_tris && a < m->nverts && b < m->nverts && c < m->nverts);
    uint32_t *t = m->tris + (size_t)m->ntris * 3;
    t[0] = a, t[1] = b, t[2] = c;
    m->ntris++;
}

/* --- knot ------------------------------------------------------------------------------- */

/* Point `i` of KNOT_SEGMENTS along the knot (output units) and its unit tangent. The
 * angles p phi and q phi are reduced to [0, 1) turn in integers, so point i and point
 * i + KNOT_SEGMENTS are bit-identical. The derivative is written as a sum of scaled
 * vectors rather than in the complex-multiply shape (a c - b d, a d + b c): GCC 12 with
 * -mfma turns that shape into vfmaddsub even under -ffp-contract=off, which changes the
 * output bytes. */
static dvec3 s_knot_point(uint32_t i, dvec3 *tangent)
{
    double sp, cp, sq, cq;
    i %= KNOT_SEGMENTS;
    s_sincos_turns((double)(KNOT_P * i % KNOT_SEGMENTS) / KNOT_SEGMENTS, &sp, &cp);
    s_sincos_turns((double)(KNOT_Q * i % KNOT_SEGMENTS) / KNOT_SEGMENTS, &sq, &cq);
    double r = KNOT_MAJOR + KNOT_MINOR * cq;
    dvec3 radial = s_v(cp, sp, 0.0), around = s_v(-sp, cp, 0.0);
    /* d/dphi of r radial - MINOR sin(q phi) z, with dr/dphi = -MINOR q sin q phi */
    dvec3 d = s_add(s_scale(radial, -KNOT_MINOR * KNOT_Q * sq), s_scale(around, r * KNOT_P));
    d.z = -KNOT_MINOR * KNOT_Q * cq;
    *tangent = s_normalize(d);
    return s_scale(s_v(r * cp, r * sp, -KNOT_MINOR * sq), KNOT_SCALE);
}

/* One double-reflection step (Wang et al. 2008): carries the normal r0 at (x0, t0) to
 * the frame at (x1, t1) with no rotation about the curve. Re-orthogonalised against t1
 * so rounding does not accumulate over the loop. */
static dvec3 s_rmf_step(dvec3 x0, dvec3 t0, dvec3 r0, dvec3 x1, dvec3 t1)
{
    dvec3 v1 = s_sub(x1, x0);
    double c1 = s_dot(v1, v1);
    dvec3 rl = s_sub(r0, s_scale(v1, 2.0 / c1 * s_dot(v1, r0)));
    dvec3 tl = s_sub(t0, s_scale(v1, 2.0 / c1 * s_dot(v1, t0)));
    dvec3 v2 = s_sub(t1, tl);
    double c2 = s_dot(v2, v2);
    dvec3 r1 = c2 > 0.0 ? s_sub(rl, s_scale(v2, 2.0 / c2 * s_dot(v2, rl))) : rl;
    return s_normalize(s_sub(r1, s_scale(t1, s_dot(t1, r1))));
}

/* The tube around the torus knot: ring i (of KNOT_SEGMENTS) has KNOT_SIDES vertices
 * i * KNOT_SIDES + j. Ring vertex j sits at angle j / SIDES turn in the ring's frame
 * (r, t x r), minus i / SEGMENTS of the holonomy, so the frame transported once round
 * the loop lands exactly on ring 0's and the last ring joins ring 0 with no twist. */
static void s_build_knot(struct meshgen_mesh *m)
{
    enum { N = KNOT_SEGMENTS, M = KNOT_SIDES };
    dvec3 *x = xmallocarray(N + 1, sizeof *x);
    dvec3 *t = xmallocarray(N + 1, sizeof *t);
    dvec3 *r = xmallocarray(N + 1, sizeof *r);

    for (uint32_t i = 0; i <= N; i++)
        x[i] = s_knot_point(i, &t[i]);
    /* Start with the coordinate axis least aligned with the tangent, made normal to it. */
    dvec3 axis = s_v(1, 0, 0);
    if (fabs(t[0].y) < fabs(t[0].x) && fabs(t[0].y) <= fabs(t[0].z))
        axis = s_v(0, 1, 0);
    else if (fabs(t[0].z) < fabs(t[0].x) && fabs(t[0].z) < fabs(t[0].y))
        axis = s_v(0, 0, 1);
    r[0] = s_normalize(s_sub(axis, s_scale(t[0], s_dot(t[0], axis))));
    for (uint32_t i = 0; i < N; i++)
        r[i + 1] = s_rmf_step(x[i], t[i], r[i], x[i + 1], t[i + 1]);
    /* Holonomy: the angle from r[0] to r[N] about t[0] (== t[N]). */
    double twist = s_atan2_turns(s_dot(r[N], s_cross(t[0], r[0])), s_dot(r[N], r[0]));

    s_mesh_init(m, N * M, 2 * N * M);
    for (uint32_t i = 0; i < N; i++) {
        dvec3 s = s_cross(t[i], r[i]);
        for (uint32_t j = 0; j < M; j++) {
            double sn, cs;
            s_sincos_turns((double)j / M - twist * ((double)i / N), &sn, &cs);
            dvec3 out = s_add(s_scale(r[i], cs), s_scale(s, sn));
            s_mesh_add_vertex(m, s_add(x[i], s_scale(out, KNOT_TUBE_RADIUS)));
        }
    }
    /* Around the ring (j) x along the curve (i) points outward: with out = cos r + sin s,
     * d/dj is t x out and (t x out) x t = out. */
    for (uint32_t i = 0; i < N; i++) {
        uint32_t i1 = (i + 1) % N;
        for (uint32_t j = 0; j < M; j++) {
            uint32_t j1 = (j + 1) % M;
            uint32_t a = i * M + j, b = i * M + j1, c = i1 * M + j1, d = i1 * M + j;
            s_mesh_add_tri(m, a, b, c);
            s_mesh_add_tri(m, a, c, d);
        }
    }
    free(x);
    free(t);
    free(r);
}

/* --- terrain ---------------------------------------------------------------------------- */

/* (QUADS + 1)^2 vertices k * (QUADS + 1) + i at x = -1 + 2i/QUADS, z = -1 + 2k/QUADS; the
 * noise is the y = 0 slice of the 3D value noise, i.e. 2D value noise. */
static void s_build_terrain(struct meshgen_mesh *m)
{
    enum { G = TERRAIN_QUADS, W = TERRAIN_QUADS + 1 };
    s_mesh_init(m, W * W, 2 * G * G);
    for (uint32_t k = 0; k < W; k++) {
        for (uint32_t i = 0; i < W; i++) {
            double x = -1.0 + 2.0 * i / G, z = -1.0 + 2.0 * k / G;
            dvec3 p = s_v(x * TERRAIN_FREQUENCY, 0.0, z * TERRAIN_FREQUENCY);
            double y = TERRAIN_AMPLITUDE * s_fbm(p, TERRAIN_OCTAVES, TERRAIN_SEED);
            s_mesh_add_vertex(m, s_v(x, y, z));
        }
    }
    /* z-step x x-step = +y, so (v00, v01, v11) and (v00, v11, v10) face up whatever the
     * heights: the y of a face normal depends only on the xz footprint. */
    for (uint32_t k = 0; k < G; k++) {
        for (uint32_t i = 0; i < G; i++) {
            uint32_t v00 = k * W + i, v10 = v00 + 1, v01 = v00 + W, v11 = v01 + 1;
            s_mesh_add_tri(m, v00, v01, v11);
            s_mesh_add_tri(m, v00, v11, v10);
        }
    }
}

/* --- blob ------------------------------------------------------------------------------- */

/* The vertex at the midpoint of edge (a, b) on the unit sphere, created on first use and
 * kept in `edges` (base/hashmap.h) under a key that packs the two vertex indices, smaller
 * first, so both directions of an edge find it. Vertex numbering depends only on face
 * order, never on the hash. */
static uint32_t s_midpoint(struct meshgen_mesh *m, struct hashmap *edges, uint32_t a, uint32_t b)
{
    uint64_t key = a < b ? (uint64_t)a << 32 | b : (uint64_t)b << 32 | a, v;
    if (hashmap_get_u64(edges, key, &v))
        return (uint32_t)v;
    dvec3 mid = s_add(s_mesh_vertex(m, a), s_mesh_vertex(m, b));
    uint32_t at = s_mesh_add_vertex(m, s_normalize(mid));
    hashmap_put_u64(edges, key, at);
    return at;
}

/* An icosphere of BLOB_LEVELS subdivisions (10 * 4^L + 2 vertices, 20 * 4^L faces), each
 * vertex then moved along its direction d to radius 1 + AMPLITUDE * fBm(d). The surface
 * stays star-shaped about the origin, so every face still faces away from it. */
static void s_build_blob(struct meshgen_mesh *m)
{
    static const signed char ico_v[12][3] = {
        {-1, 1, 0},  {1, 1, 0},  {-1, -1, 0}, {1, -1, 0}, {0, -1, 1},  {0, 1, 1},
        {0, -1, -1}, {0, 1, -1}, {1, 0, -1},  {1, 0, 1},  {-1, 0, -1}, {-1, 0, 1},
    };
    /* The golden-ratio coordinate of each vertex: which of x y z holds the +-1 times phi. */
    static const unsigned char ico_phi_axis[12] = {1, 1, 1, 1, 2, 2, 2, 2, 0, 0, 0, 0};
    static const unsigned char ico_f[20][3] = {
        {0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
        {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
        {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1},
    };
    const double phi = (1.0 + sqrt(5.0)) / 2.0;

    uint32_t nverts = 12, ntris = 20;
    for (int l = 0; l < BLOB_LEVELS; l++) {
        nverts += ntris * 3 / 2; /* one new vertex per edge */
        ntris *= 4;
    }
    s_mesh_init(m, nverts, ntris);
    for (int i = 0; i < 12; i++) {
        double c[3] = {ico_v[i][0], ico_v[i][1], ico_v[i][2]};
        c[ico_phi_axis[i]] *= phi;
        s_mesh_add_vertex(m, s_normalize(s_v(c[0], c[1], c[2])));
    }
    for (int f = 0; f < 20; f++)
        s_mesh_add_tri(m, ico_f[f][0], ico_f[f][1], ico_f[f][2]);

    /* Each level writes its faces into `next`, then the two buffers swap. */
    uint32_t *next = xmallocarray((size_t)ntris * 3, sizeof *next);
    for (int l = 0; l < BLOB_LEVELS; l++) {
        struct hashmap *edges = hashmap_new();
        uint32_t n = 0;
        for (uint32_t f = 0; f < m->ntris; f++) {
            const uint32_t *v = m->tris + (size_t)f * 3;
            uint32_t ab = s_midpoint(m, edges, v[0], v[1]);
            uint32_t bc = s_midpoint(m, edges, v[1], v[2]);
            uint32_t ca = s_midpoint(m, edges, v[2], v[0]);
            const uint32_t quad[4][3] = {
                {v[0], ab, ca}, {v[1], bc, ab}, {v[2], ca, bc}, {ab, bc, ca}};
            memcpy(next + (size_t)n * 3, quad, sizeof quad);
            n += 4;
        }
        hashmap_destroy(&edges);
        uint32_t *old = m->tris;
        m->tris = next;
        next = old;
        m->ntris = n;
    }
    free(next);
    assert(m->nverts == nverts && m->ntris == ntris);

    for (uint32_t i = 0; i < m->nverts; i++) {
        dvec3 d = s_mesh_vertex(m, i);
        double radius =
            1.0 + BLOB_AMPLITUDE * s_fbm(s_scale(d, BLOB_FREQUENCY), BLOB_OCTAVES, BLOB_SEED);
        dvec3 p = s_scale(d, radius);
        double *dst = m->pos + (size_t)i * 3;
        dst[0] = p.x, dst[1] = p.y, dst[2] = p.z;
    }
}

/* --- PLY writer ------------------------------------------------------------------------- */

static uint8_t *s_put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v, p[1] = (uint8_t)(v >> 8), p[2] = (uint8_t)(v >> 16),
    p[3] = (uint8_t)(v >> 24);
    return p + 4;
}

static uint8_t *s_put_f32(uint8_t *p, double v)
{
    float f = (float)v; /* the one rounding to float, to nearest */
    uint32_t bits;
    memcpy(&bits, &f, sizeof bits);
    return s_put_u32(p, bits);
}

/* Serialises `m` as a complete PLY file into a new buffer of *len bytes (caller frees). */
static uint8_t *s_ply_encode(const struct meshgen_mesh *m, const char *name, size_t *len)
{
    char header[512];
    int hlen = snprintf(header, sizeof header,
                        "ply\n"
                        "format binary_little_endian 1.0\n"
                        "comment generated by tessera-meshgen %s\n"
                        "element vertex %u\n"
                        "property float x\n"
                        "property float y\n"
                        "property float z\n"
                        "element face %u\n"
                        "property list uchar int vertex_indices\n"
                        "end_header\n",
                        name, (unsigned)m->nverts, (unsigned)m->ntris);
    assert(hlen > 0 && (size_t)hlen < sizeof header);
    assert(m->nverts <= INT32_MAX); /* indices are written as signed int */
    *len = (size_t)hlen + (size_t)m->nverts * 12 + (size_t)m->ntris * 13;
    uint8_t *buf = xmalloc(*len), *p = buf + hlen;
    memcpy(buf, header, (size_t)hlen);
    for (size_t i = 0; i < (size_t)m->nverts * 3; i++)
        p = s_put_f32(p, m->pos[i]);
    for (size_t f = 0; f < m->ntris; f++) {
        *p++ = 3;
        for (int k = 0; k < 3; k++)
            p = s_put_u32(p, m->tris[f * 3 + (size_t)k]);
    }
    assert(p == buf + *len);
    return buf;
}

/* Writes `m` to `path` through core/fileio's temporary-name-and-rename, so
 * `path` is either untouched or the complete file. */
static int s_ply_write(const struct meshgen_mesh *m, const char *name, const char *path,
                       struct diag *d)
{
    struct fileio_tmp t;
    if (fileio_tmp_open(&t, path, d) != 0)
        return -1;
    size_t len;
    uint8_t *buf = s_ply_encode(m, name, &len);
    size_t w = fwrite(buf, 1, len, t.f);
    free(buf);
    if (w != len) {
        fileio_tmp_abort(&t);
        return diag_set(d, DIAG_EIO, NULL, 0, "cannot write %s", path);
    }
    return fileio_tmp_commit(&t, d);
}

/* --- main ------------------------------------------------------------------------------- */

static const struct {
    const char *name;
    void (*build)(struct meshgen_mesh *m);
} s_shapes[] = {
    {"knot", s_build_knot},
    {"terrain", s_build_terrain},
    {"blob", s_build_blob},
};
#define MESHGEN_NSHAPES (sizeof s_shapes / sizeof s_shapes[0])

static void s_usage(const char *why)
{
    fprintf(stderr,
            "tessera-meshgen: %s; usage: tessera-meshgen NAME OUT.ply | --list (NAME:", why);
    for (size_t i = 0; i < MESHGEN_NSHAPES; i++)
        fprintf(stderr, " %s", s_shapes[i].name);
    fprintf(stderr, ")\n");
}

int main(int argc, char **argv)
{
    if (argc >= 2 && strcmp(argv[1], "--list") == 0) {
        if (argc != 2) {
            s_usage("--list takes no arguments");
            return 2;
        }
        for (size_t i = 0; i < MESHGEN_NSHAPES; i++)
            printf("%s\n", s_shapes[i].name);
        return fflush(stdout) == 0 ? 0 : 1;
    }
    if (argc != 3) {
        s_usage("expected a mesh name and an output path");
        return 2;
    }
    size_t shape = 0;
    while (shape < MESHGEN_NSHAPES && strcmp(argv[1], s_shapes[shape].name) != 0)
        shape++;
    if (shape == MESHGEN_NSHAPES) {
        char why[128];
        snprintf(why, sizeof why, "unknown mesh '%.64s'", argv[1]);
        s_usage(why);
        return 2;
    }

    struct meshgen_mesh m;
    s_shapes[shape].build(&m);
    struct diag d;
    diag_clear(&d);
    int err = s_ply_write(&m, s_shapes[shape].name, argv[2], &d);
    s_mesh_release(&m);
    if (err != 0) {
        char msg[DIAG_FILE_MAX + DIAG_MSG_MAX];
        diag_format(&d, msg, sizeof msg);
        fprintf(stderr, "tessera-meshgen: %s\n", msg);
        return 1;
    }
    return 0;
}
