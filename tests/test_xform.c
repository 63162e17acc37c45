/* tests/test_xform.c: 4x4 transforms against matrices worked out by hand and written
 * here literally (never computed by the code under test), the composition order of
 * docs/FORMAT.md §9, inversion (round trips on random well-conditioned matrices, singular and
 * non-finite input), mirroring determinants and the inverse-transpose normal rule. */
#include <stdint.h>

#include "core/xform.h"
#include "tests/test.h"

/* Exact enough for results built from sin/cos of multiples of 90 degrees. */
#define TOL 1e-12

/* Checks every entry of mat4 m against 16 row-major values (the caller's line). */
#define CHECK_MAT(mat, expect, tol)                                                           \
    do {                                                                                      \
        mat4 cm_ = (mat);                                                                     \
        const double *ce_ = (expect);                                                         \
        for (int r_ = 0; r_ < 4; r_++)                                                        \
            for (int c_ = 0; c_ < 4; c_++)                                                    \
                if (!(fabs(cm_.m[r_][c_] - ce_[4 * r_ + c_]) <= (tol))) {                     \
                    fprintf(stderr, "  %s:%d: m[%d][%d] = %.17g, expected %.17g\n", __FILE__, \
                            __LINE__, r_, c_, cm_.m[r_][c_], ce_[4 * r_ + c_]);               \
                    test_failures_in_this_test++;                                             \
                }                                                                             \
    } while (0)

#define CHECK_VEC(a, ex, ey, ez, tol)   \
    do {                                \
        vec3 cv_ = (a);                 \
        CHECK_NEAR(cv_.x, (ex), (tol)); \
        CHECK_NEAR(cv_.y, (ey), (tol)); \
        CHECK_NEAR(cv_.z, (ez), (tol)); \
    } while (0)

static const double IDENTITY[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};

/* xorshift64*: a fixed sequence, so every run tests the same matrices. */
static uint64_t s_rng_state = 0x9E3779B97F4A7C15ull;

static double s_rand01(void)
{
    s_rng_state ^= s_rng_state >> 12;
    s_rng_state ^= s_rng_state << 25;
    s_rng_state ^= s_rng_state >> 27;
    return (double)((s_rng_state * 0x2545F4914F6CDD1Dull) >> 11) * (1.0 / 9007199254740992.0);
}

static double s_rand_range(double lo, double hi) { return lo + (hi - lo) * s_rand01(); }

/* ------------------------------------------------------------------ primitives */

TEST(xform_identity_matches_hand_matrix)
{
    CHECK_MAT(xform_identity(), IDENTITY, 0);
    CHECK(xform_is_identity(xform_identity()));
}

TEST(xform_translate_matches_hand_matrix)
{
    static const double e[16] = {1, 0, 0, 2, 0, 1, 0, -3, 0, 0, 1, 4.5, 0, 0, 0, 1};
    mat4 m = xform_translate(2, -3, 4.5);
    CHECK_MAT(m, e, 0);
    CHECK_VEC(xform_point(m, vec3_make(1, 1, 1)), 3, -2, 5.5, 0);
}

TEST(xform_scale_matches_hand_matrix)
{
    static const double e[16] = {2, 0, 0, 0, 0, -3, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, 1};
    mat4 m = xform_scale(2, -3, 0.5);
    CHECK_MAT(m, e, 0);
    CHECK_VEC(xform_point(m, vec3_make(1, 1, 1)), 2, -3, 0.5, 0);
}

TEST(xform_rotate_90_about_x_matches_hand_matrix)
{
    /* y -> z, z -> -y */
    static const double e[16] = {1, 0, 0, 0, 0, 0, -1, 0, 0, 1, 0, 0, 0, 0, 0, 1};
    mat4 m = xform_rotate(90, 1, 0, 0);
    CHECK_MAT(m, e, TOL);
    CHECK_VEC(xform_point(m, vec3_make(0, 1, 0)), 0, 0, 1, 1e-7);
    CHECK_VEC(xform_point(m, vec3_make(0, 0, 1)), 0, -1, 0, 1e-7);
}

TEST(xform_rotate_90_about_y_matches_hand_matrix)
{
    /* z -> x, x -> -z */
    static const double e[16] = {0, 0, 1, 0, 0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 0, 1};
    mat4 m = xform_rotate(90, 0, 1, 0);
    CHECK_MAT(m, e, TOL);
    CHECK_VEC(xform_point(m, vec3_make(0, 0, 1)), 1, 0, 0, 1e-7);
    CHECK_VEC(xform_point(m, vec3_make(1, 0, 0)), 0, 0, -1, 1e-7);
}

TEST(xform_rotate_90_about_z_matches_hand_matrix)
{
    /* x -> y, y -> -x (counter-clockwise seen from +z) */
    static const double e[16] = {0, -1, 0, 0, 1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    mat4 m = xform_rotate(90, 0, 0, 1);
    CHECK_MAT(m, e, TOL);
    CHECK_VEC(xform_point(m, vec3_make(1, 0, 0)), 0, 1, 0, 1e-7);
    CHECK_VEC(xform_point(m, vec3_make(0, 1, 0)), -1, 0, 0, 1e-7);
}

TEST(xform_rotate_30_about_negative_z_matches_hand_matrix)
{
    /* about -z by +30 degrees = about +z by -30: [c s; -s c], c = sqrt(3)/2, s = 1/2 */
    const double c = 0.86602540378443864676, s = 0.5;
    const double e[16] = {c, s, 0, 0, -s, c, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    CHECK_MAT(xform_rotate(30, 0, 0, -1), e, TOL);
}

TEST(xform_rotate_normalises_non_unit_axis)
{
    /* the z rotation again, about (0, 0, 5) */
    static const double rz[16] = {0, -1, 0, 0, 1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    CHECK_MAT(xform_rotate(90, 0, 0, 5), rz, TOL);
    /* 120 degrees about the diagonal (2,2,2) cycles the axes x -> y -> z -> x:
     * columns are the images of the basis vectors (0,1,0), (0,0,1), (1,0,0). */
    static const double cyc[16] = {0, 0, 1, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1};
    mat4 m = xform_rotate(120, 2, 2, 2);
    CHECK_MAT(m, cyc, TOL);
    CHECK_VEC(xform_point(m, vec3_make(1, 0, 0)), 0, 1, 0, 1e-7);
}

TEST(xform_rotate_about_zero_axis_is_identity)
{
    CHECK_MAT(xform_rotate(45, 0, 0, 0), IDENTITY, 0);
}

TEST(xform_from_rows_is_row_major)
{
    static const double v[16] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 0, 0, 0, 1};
    mat4 m = xform_from_rows(v);
    CHECK_NEAR(m.m[0][3], 4, 0); /* translation in elements 4, 8, 12 (docs/FORMAT.md §9) */
    CHECK_NEAR(m.m[1][0], 5, 0);
    CHECK_NEAR(m.m[2][1], 10, 0);
    CHECK_MAT(m, v, 0);
    CHECK_VEC(xform_point(m, vec3_make(0, 0, 0)), 4, 8, 12, 0);
    /* (1,1,1): row sums 1+2+3+4, 5+6+7+8, 9+10+11+12 */
    CHECK_VEC(xform_point(m, vec3_make(1, 1, 1)), 10, 26, 42, 0);
}

TEST(xform_transpose_matches_hand_matrix)
{
    static const double v[16] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
    static const double t[16] = {1, 5, 9, 13, 2, 6, 10, 14, 3, 7, 11, 15, 4, 8, 12, 16};
    CHECK_MAT(xform_transpose(xform_from_rows(v)), t, 0);
}

/* ------------------------------------------------------------------ composition */

TEST(xform_mul_applies_right_operand_first)
{
    mat4 t = xform_translate(1, 0, 0), s = xform_scale(2, 3, 4);
    /* T*S: scale (1,1,1) to (2,3,4), then translate: (3,3,4) */
    CHECK_VEC(xform_point(xform_mul(t, s), vec3_make(1, 1, 1)), 3, 3, 4, 0);
    /* S*T: translate to (2,1,1), then scale: (4,3,4) */
    CHECK_VEC(xform_point(xform_mul(s, t), vec3_make(1, 1, 1)), 4, 3, 4, 0);
    static const double ts[16] = {2, 0, 0, 1, 0, 3, 0, 0, 0, 0, 4, 0, 0, 0, 0, 1};
    static const double st[16] = {2, 0, 0, 2, 0, 3, 0, 0, 0, 0, 4, 0, 0, 0, 0, 1};
    CHECK_MAT(xform_mul(t, s), ts, 0);
    CHECK_MAT(xform_mul(s, t), st, 0);
}

TEST(xform_chain_r1_t1_s2_applies_left_to_right)
{
    /* docs/FORMAT.md §9: "r1 t1 s2" is M = S2*T1*R1, built as M = Mat(tok)*M per token.
     * R1 = 90 deg about z, T1 = (1,0,0), S2 = (2,3,4). By hand:
     *   T1*R1    = [0 -1 0 1; 1 0 0 0; 0 0 1 0]
     *   S2*T1*R1 = [0 -2 0 2; 3 0 0 0; 0 0 4 0]
     * and (1,0,0) -> R1 (0,1,0) -> T1 (1,1,0) -> S2 (2,3,0). */
    static const double e[16] = {0, -2, 0, 2, 3, 0, 0, 0, 0, 0, 4, 0, 0, 0, 0, 1};
    mat4 chain[3] = {xform_rotate(90, 0, 0, 1), xform_translate(1, 0, 0), xform_scale(2, 3, 4)};
    mat4 m = xform_identity();
    for (int i = 0; i < 3; i++)
        m = xform_mul(chain[i], m);
    CHECK_MAT(m, e, TOL);
    CHECK_VEC(xform_point(m, vec3_make(1, 0, 0)), 2, 3, 0, 1e-6);
    /* the reversed reading (R1*T1*S2) sends the same point to (0,3,0): the test tells them apart */
    vec3 rev = xform_point(xform_mul(chain[0], xform_mul(chain[1], chain[2])), vec3_make(1, 0, 0));
    CHECK_VEC(rev, 0, 3, 0, 1e-6);
}

/* ------------------------------------------------------------------ inversion */

TEST(xform_invert_matches_hand_inverse)
{
    /* (T(1,2,3) * S(2,4,8))^-1 = S(1/2,1/4,1/8) * T(-1,-2,-3) */
    static const double e[16] = {0.5, 0, 0,     -0.5,   0, 0.25, 0, -0.5,
                                 0,   0, 0.125, -0.375, 0, 0,    0, 1};
    mat4 m = xform_mul(xform_translate(1, 2, 3), xform_scale(2, 4, 8)), inv;
    REQUIRE(xform_invert(m, &inv) == 0);
    CHECK_MAT(inv, e, TOL);
    /* rotation: the inverse of 90 deg about z is -90 deg, the transpose */
    static const double rzt[16] = {0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    REQUIRE(xform_invert(xform_rotate(90, 0, 0, 1), &inv) == 0);
    CHECK_MAT(inv, rzt, TOL);
}

TEST(xform_invert_accepts_small_uniform_scale)
{
    /* well conditioned though the determinant is 1e-9: the test must be relative */
    static const double e[16] = {1e3, 0, 0, 0, 0, 1e3, 0, 0, 0, 0, 1e3, 0, 0, 0, 0, 1};
    mat4 inv;
    REQUIRE(xform_invert(xform_scale(1e-3, 1e-3, 1e-3), &inv) == 0);
    CHECK_MAT(inv, e, 1e-9);
}

/* A random well-conditioned affine map: translation * rotation * scale with every
 * |scale| in [0.5, 2] (random signs, so some mirror), or a diagonally dominant matrix. */
static mat4 s_random_affine(int kind)
{
    if (kind == 0) {
        double sx = s_rand_range(0.5, 2) * (s_rand01() < 0.5 ? -1 : 1);
        double sy = s_rand_range(0.5, 2) * (s_rand01() < 0.5 ? -1 : 1);
        double sz = s_rand_range(0.5, 2) * (s_rand01() < 0.5 ? -1 : 1);
        mat4 r = xform_rotate(s_rand_range(-180, 180), s_rand_range(-1, 1), s_rand_range(-1, 1),
                              s_rand_range(-1, 1));
        mat4 t =
            xform_translate(s_rand_range(-10, 10), s_rand_range(-10, 10), s_rand_range(-10, 10));
        return xform_mul(t, xform_mul(r, xform_scale(sx, sy, sz)));
    }
    double v[16] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1};
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++)
            v[4 * i + j] = s_rand_range(-1, 1) + (i == j ? 4.0 : 0.0);
        v[4 * i + 3] = s_rand_range(-100, 100);
    }
    return xform_from_rows(v);
}

TEST(xform_invert_round_trip_on_random_matrices)
{
    for (int n = 0; n < 2000; n++) {
        mat4 m = s_random_affine(n & 1), inv;
        int rc = xform_invert(m, &inv);
        CHECK_INT(rc, 0);
        if (rc)
            continue;
        CHECK_MAT(xform_mul(m, inv), IDENTITY, 1e-12);
        CHECK_MAT(xform_mul(inv, m), IDENTITY, 1e-12);
        /* and on a point, through the float interface */
        vec3 p = vec3_make((float)s_rand_range(-5, 5), (float)s_rand_range(-5, 5),
                           (float)s_rand_range(-5, 5));
        vec3 q = xform_point(inv, xform_point(m, p));
        CHECK_VEC(q, p.x, p.y, p.z, 1e-4);
    }
}

static mat4 s_sentinel(void)
{
    mat4 s;
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++)
            s.m[i][j] = 42.0 + i * 4 + j;
    return s;
}

TEST(xform_invert_singular_fails_and_leaves_out_unchanged)
{
    /* the last one has rank 2 without a zero on the diagonal: row 1 = 2 * row 0 */
    static const double rank2[16] = {1, 2, 3, 5, 2, 4, 6, 7, 0, 1, 1, 9, 0, 0, 0, 1};
    const mat4 singular[5] = {xform_scale(0, 1, 1), xform_scale(1, 0, 1), xform_scale(1, 1, 0),
                              xform_scale(0, 0, 0), xform_from_rows(rank2)};
    for (int i = 0; i < 5; i++) {
        mat4 out = s_sentinel(), before = out;
        CHECK_INT(xform_invert(singular[i], &out), -1);
        CHECK(memcmp(&out, &before, sizeof out) == 0);
    }
}

TEST(xform_invert_non_finite_fails_and_leaves_out_unchanged)
{
    const double bad[3] = {NAN, INFINITY, -INFINITY};
    const int where[3][2] = {{0, 0}, {1, 2}, {2, 3}}; /* in the 3x3 and in the translation */
    for (int b = 0; b < 3; b++)
        for (int w = 0; w < 3; w++) {
            mat4 m = xform_identity();
            m.m[where[w][0]][where[w][1]] = bad[b];
            mat4 out = s_sentinel(), before = out;
            CHECK_INT(xform_invert(m, &out), -1);
            CHECK(memcmp(&out, &before, sizeof out) == 0);
            CHECK(!xform_isfinite(m));
        }
    CHECK(xform_isfinite(xform_identity()));
}

/* ------------------------------------------------------------------ det, normals, vectors */

TEST(xform_det3_sign_marks_mirroring)
{
    CHECK_NEAR(xform_det3(xform_scale(-1, 1, 1)), -1, 0);
    CHECK_NEAR(xform_det3(xform_scale(2, 3, 4)), 24, 0);
    /* two_berserkers s2 = (0.75, -0.75, 0.75): 0.75^3 = 0.421875, mirrored */
    CHECK_NEAR(xform_det3(xform_scale(0.75, -0.75, 0.75)), -0.421875, 1e-15);
    CHECK_NEAR(xform_det3(xform_rotate(37, 1, 2, 3)), 1, 1e-12);
    /* translation does not enter the 3x3 determinant */
    CHECK_NEAR(xform_det3(xform_translate(5, 6, 7)), 1, 0);
    static const double v[16] = {2, 1, 0, 9, 0, 3, 1, 9, 1, 0, 4, 9, 0, 0, 0, 1};
    /* 2*(3*4 - 1*0) - 1*(0*4 - 1*1) + 0 = 24 + 1 = 25 */
    CHECK_NEAR(xform_det3(xform_from_rows(v)), 25, 1e-12);
}

TEST(xform_normal_stays_perpendicular_under_non_uniform_scale)
{
    /* the plane x + y = 0: normal (1,1,0), tangents (1,-1,0) and (0,0,1). Scaling by
     * (2,1,1) maps the tangent to (2,-1,0); the inverse scale (1/2,1,1) transposed maps
     * the normal to (1/2, 1, 0), and (1/2)(2) + (1)(-1) = 0. */
    mat4 m = xform_scale(2, 1, 1), inv;
    REQUIRE(xform_invert(m, &inv) == 0);
    vec3 n = xform_normal(inv, vec3_make(1, 1, 0));
    CHECK_VEC(n, 0.5, 1, 0, 1e-7);
    vec3 t1 = xform_vector(m, vec3_make(1, -1, 0)), t2 = xform_vector(m, vec3_make(0, 0, 1));
    CHECK_NEAR(vec3_dot(n, t1), 0, 1e-7);
    CHECK_NEAR(vec3_dot(n, t2), 0, 1e-7);
    /* transforming the normal like a vector would not be perpendicular: (2,1,0).(2,-1,0) = 3 */
    CHECK_NEAR(vec3_dot(xform_vector(m, vec3_make(1, 1, 0)), t1), 3, 1e-7);
}

TEST(xform_normal_uses_transpose_of_the_inverse)
{
    /* a shear inverse: with inv = [1 2 0; 0 1 0; 0 0 1], inv^T n for n = (1,0,0) is
     * (1, 2, 0) (column 0 of inv^T = row 0 of inv); a non-transposed product gives (1,0,0). */
    static const double v[16] = {1, 2, 0, 5, 0, 1, 0, 6, 0, 0, 1, 7, 0, 0, 0, 1};
    CHECK_VEC(xform_normal(xform_from_rows(v), vec3_make(1, 0, 0)), 1, 2, 0, 0);
    CHECK_VEC(xform_normal(xform_from_rows(v), vec3_make(0, 1, 0)), 0, 1, 0, 0);
}

TEST(xform_vector_ignores_translation)
{
    CHECK_VEC(xform_vector(xform_translate(5, 6, 7), vec3_make(1, 2, 3)), 1, 2, 3, 0);
    /* translation after a z rotation: the vector only turns */
    mat4 m = xform_mul(xform_translate(5, 6, 7), xform_rotate(90, 0, 0, 1));
    CHECK_VEC(xform_vector(m, vec3_make(1, 0, 0)), 0, 1, 0, 1e-7);
    CHECK_VEC(xform_point(m, vec3_make(1, 0, 0)), 5, 7, 7, 1e-6);
    /* normals ignore it as well */
    CHECK_VEC(xform_normal(xform_translate(5, 6, 7), vec3_make(0, 0, 1)), 0, 0, 1, 0);
}

TEST(xform_is_identity_detects_every_entry)
{
    CHECK(xform_is_identity(xform_identity()));
    CHECK(xform_is_identity(xform_translate(0, 0, 0)));
    CHECK(xform_is_identity(xform_scale(1, 1, 1)));
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            mat4 m = xform_identity();
            m.m[i][j] += 1e-9;
            if (xform_is_identity(m)) {
                fprintf(stderr, "  entry [%d][%d] changed but still identity\n", i, j);
                test_failures_in_this_test++;
            }
        }
}

TEST_MAIN(RUN(xform_identity_matches_hand_matrix); RUN(xform_translate_matches_hand_matrix);
          RUN(xform_scale_matches_hand_matrix); RUN(xform_rotate_90_about_x_matches_hand_matrix);
          RUN(xform_rotate_90_about_y_matches_hand_matrix);
          RUN(xform_rotate_90_about_z_matches_hand_matrix);
          RUN(xform_rotate_30_about_negative_z_matches_hand_matrix);
          RUN(xform_rotate_normalises_non_unit_axis); RUN(xform_rotate_about_zero_axis_is_identity);
          RUN(xform_from_rows_is_row_major); RUN(xform_transpose_matches_hand_matrix);
          RUN(xform_mul_applies_right_operand_first);
          RUN(xform_chain_r1_t1_s2_applies_left_to_right); RUN(xform_invert_matches_hand_inverse);
          RUN(xform_invert_accepts_small_uniform_scale);
          RUN(xform_invert_round_trip_on_random_matrices);
          RUN(xform_invert_singular_fails_and_leaves_out_unchanged);
          RUN(xform_invert_non_finite_fails_and_leaves_out_unchanged);
          RUN(xform_det3_sign_marks_mirroring);
          RUN(xform_normal_stays_perpendicular_under_non_uniform_scale);
          RUN(xform_normal_uses_transpose_of_the_inverse); RUN(xform_vector_ignores_translation);
          RUN(xform_is_identity_detects_every_entry))
