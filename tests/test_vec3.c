/* tests/test_vec3.c: the inline vec3 and aabb operations of core/vec3.h against values
 * worked out by hand (cross-product orientation, normalisation, box growth and area). */
#include <float.h>

#include "core/vec3.h"
#include "tests/test.h"

#define CHECK_VEC(a, ex, ey, ez, tol)   \
    do {                                \
        vec3 cv_ = (a);                 \
        CHECK_NEAR(cv_.x, (ex), (tol)); \
        CHECK_NEAR(cv_.y, (ey), (tol)); \
        CHECK_NEAR(cv_.z, (ez), (tol)); \
    } while (0)

static int s_vec_eq(vec3 a, vec3 b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

/* ------------------------------------------------------------------ vec3 */

TEST(vec3_cross_of_axes_is_right_handed)
{
    vec3 x = vec3_make(1, 0, 0), y = vec3_make(0, 1, 0), z = vec3_make(0, 0, 1);
    CHECK_VEC(vec3_cross(x, y), 0, 0, 1, 0);
    CHECK_VEC(vec3_cross(y, z), 1, 0, 0, 0);
    CHECK_VEC(vec3_cross(z, x), 0, 1, 0, 0);
    /* anticommutative: the swapped order points the other way */
    CHECK_VEC(vec3_cross(y, x), 0, 0, -1, 0);
    CHECK_VEC(vec3_cross(x, z), 0, -1, 0, 0);
}

TEST(vec3_cross_of_general_vectors_matches_hand_value)
{
    /* (1,2,3) x (4,5,6) = (2*6 - 3*5, 3*4 - 1*6, 1*5 - 2*4) = (-3, 6, -3) */
    vec3 c = vec3_cross(vec3_make(1, 2, 3), vec3_make(4, 5, 6));
    CHECK_VEC(c, -3, 6, -3, 0);
    /* perpendicular to both factors */
    CHECK_NEAR(vec3_dot(c, vec3_make(1, 2, 3)), 0, 0);
    CHECK_NEAR(vec3_dot(c, vec3_make(4, 5, 6)), 0, 0);
}

TEST(vec3_arithmetic_matches_hand_values)
{
    vec3 a = vec3_make(1, -2, 3), b = vec3_make(4, 5, -6);
    CHECK_VEC(vec3_add(a, b), 5, 3, -3, 0);
    CHECK_VEC(vec3_sub(a, b), -3, -7, 9, 0);
    CHECK_VEC(vec3_mul(a, b), 4, -10, -18, 0);
    CHECK_VEC(vec3_scale(a, 2.5f), 2.5, -5, 7.5, 0);
    CHECK_VEC(vec3_neg(a), -1, 2, -3, 0);
    CHECK_NEAR(vec3_dot(a, b), 4 - 10 - 18, 0);
    CHECK_VEC(vec3_madd(a, b, 0.5f), 3, 0.5, 0, 0);
    CHECK_VEC(vec3_min(a, b), 1, -2, -6, 0);
    CHECK_VEC(vec3_max(a, b), 4, 5, 3, 0);
    CHECK_NEAR(vec3_length(vec3_make(2, 3, 6)), 7, 1e-6);
    CHECK_NEAR(vec3_comp(a, 0), 1, 0);
    CHECK_NEAR(vec3_comp(a, 1), -2, 0);
    CHECK_NEAR(vec3_comp(a, 2), 3, 0);
}

TEST(vec3_normalize_of_zero_stays_zero_without_nan)
{
    vec3 z = vec3_normalize(vec3_make(0, 0, 0));
    CHECK(vec3_isfinite(z));
    CHECK(z.x == 0.0f && z.y == 0.0f && z.z == 0.0f);
}

TEST(vec3_normalize_gives_unit_vector_along_input)
{
    CHECK_VEC(vec3_normalize(vec3_make(3, 0, -4)), 0.6, 0, -0.8, 1e-7);
    CHECK_VEC(vec3_normalize(vec3_make(0, -7, 0)), 0, -1, 0, 0);
    vec3 n = vec3_normalize(vec3_make(1, 2, 2)); /* |(1,2,2)| = 3 */
    CHECK_VEC(n, 1.0 / 3, 2.0 / 3, 2.0 / 3, 1e-7);
}

/* "Unit vector along a" holds for every finite non-zero a, not only for lengths whose
 * square fits a float: |a|^2 overflows to inf above ~1.8e19 and underflows to 0 below
 * ~1e-23, though the direction is perfectly representable. */
TEST(vec3_normalize_is_unit_for_huge_and_tiny_finite_vectors)
{
    static const float mags[] = {1e20f, 1e30f, 3e38f, 1e-23f, 1e-30f, FLT_MIN};
    for (size_t i = 0; i < sizeof mags / sizeof mags[0]; i++) {
        vec3 n = vec3_normalize(vec3_make(mags[i], 0, 0));
        CHECK(vec3_isfinite(n));
        CHECK_NEAR(n.x, 1.0, 1e-6);
        CHECK_NEAR(n.y, 0.0, 0);
        n = vec3_normalize(vec3_make(0, -mags[i], mags[i]));
        CHECK_NEAR(vec3_length(n), 1.0, 1e-6);
    }
}

TEST(vec3_isfinite_rejects_nan_and_inf_in_any_component)
{
    CHECK(vec3_isfinite(vec3_make(1, -2, FLT_MAX)));
    for (int axis = 0; axis < 3; axis++) {
        float v[3] = {0, 0, 0};
        v[axis] = NAN;
        CHECK(!vec3_isfinite(vec3_make(v[0], v[1], v[2])));
        v[axis] = -INFINITY;
        CHECK(!vec3_isfinite(vec3_make(v[0], v[1], v[2])));
    }
}

/* ------------------------------------------------------------------ aabb */

TEST(aabb_empty_is_empty_with_zero_area)
{
    aabb e = aabb_empty();
    CHECK(aabb_is_empty(e));
    CHECK_NEAR(aabb_half_area(e), 0, 0);
    CHECK(aabb_is_empty(aabb_union(e, aabb_empty())));
}

TEST(aabb_extend_by_one_point_is_that_point)
{
    vec3 p = vec3_make(1, -2, 3);
    aabb b = aabb_extend(aabb_empty(), p);
    CHECK(!aabb_is_empty(b));
    CHECK(s_vec_eq(b.lo, p));
    CHECK(s_vec_eq(b.hi, p));
    CHECK_NEAR(aabb_half_area(b), 0, 0);
    CHECK(s_vec_eq(aabb_center(b), p));
}

TEST(aabb_extend_grows_to_cover_all_points)
{
    aabb b = aabb_empty();
    b = aabb_extend(b, vec3_make(1, 5, -1));
    b = aabb_extend(b, vec3_make(-2, 3, 4));
    b = aabb_extend(b, vec3_make(0, 7, 0)); /* inside in x and z, extends y */
    CHECK_VEC(b.lo, -2, 3, -1, 0);
    CHECK_VEC(b.hi, 1, 7, 4, 0);
    /* extents 3, 4, 5: half area 3*4 + 4*5 + 5*3 = 47 */
    CHECK_NEAR(aabb_half_area(b), 47, 0);
    CHECK_VEC(aabb_center(b), -0.5, 5, 1.5, 0);
}

TEST(aabb_half_area_matches_hand_value)
{
    aabb b = {{0, 0, 0}, {1, 2, 3}};
    CHECK_NEAR(aabb_half_area(b), 1 * 2 + 2 * 3 + 3 * 1, 0);
    aabb flat = {{0, 0, 0}, {2, 3, 0}}; /* a rectangle: only the xy face counts */
    CHECK_NEAR(aabb_half_area(flat), 6, 0);
}

TEST(aabb_union_covers_both_and_empty_is_neutral)
{
    aabb a = {{0, 0, 0}, {1, 1, 1}};
    aabb b = {{2, -1, 0.5f}, {3, 0.5f, 4}};
    aabb u = aabb_union(a, b);
    CHECK_VEC(u.lo, 0, -1, 0, 0);
    CHECK_VEC(u.hi, 3, 1, 4, 0);
    CHECK_NEAR(aabb_half_area(u), 3 * 2 + 2 * 4 + 4 * 3, 0);
    aabb ua = aabb_union(aabb_empty(), a), ub = aabb_union(a, aabb_empty());
    CHECK(s_vec_eq(ua.lo, a.lo) && s_vec_eq(ua.hi, a.hi));
    CHECK(s_vec_eq(ub.lo, a.lo) && s_vec_eq(ub.hi, a.hi));
}

TEST_MAIN(RUN(vec3_cross_of_axes_is_right_handed);
          RUN(vec3_cross_of_general_vectors_matches_hand_value);
          RUN(vec3_arithmetic_matches_hand_values);
          RUN(vec3_normalize_of_zero_stays_zero_without_nan);
          RUN(vec3_normalize_gives_unit_vector_along_input);
          RUN(vec3_normalize_is_unit_for_huge_and_tiny_finite_vectors);
          RUN(vec3_isfinite_rejects_nan_and_inf_in_any_component);
          RUN(aabb_empty_is_empty_with_zero_area); RUN(aabb_extend_by_one_point_is_that_point);
          RUN(aabb_extend_grows_to_cover_all_points); RUN(aabb_half_area_matches_hand_value);
          RUN(aabb_union_covers_both_and_empty_is_neutral))
