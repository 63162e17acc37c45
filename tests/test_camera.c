/* tests/test_camera.c: camera bases and primary rays against docs/FORMAT.md §5, with the
 * expected directions written out from the §5 pixel formula by hand: the example
 * camera's corners and centre, an Up that is not perpendicular to Gaze (marching_dragons),
 * degenerate gaze/up, the look-at field of view of §5, and camera transforms (§5:
 * rotation, translation, the zoom of a scaling along the gaze). */
#include <stdint.h>

#include "core/camera.h"
#include "tests/test.h"

#define DEG (M_PI / 180.0)

#define CHECK_VEC(a, ex, ey, ez, tol)   \
    do {                                \
        vec3 cv_ = (a);                 \
        CHECK_NEAR(cv_.x, (ex), (tol)); \
        CHECK_NEAR(cv_.y, (ey), (tol)); \
        CHECK_NEAR(cv_.z, (ez), (tol)); \
    } while (0)

/* Checks that unit vector d points along (x, y, z), normalised here in double. */
#define CHECK_DIR(d, x, y, z, tol)                                                   \
    do {                                                                             \
        double l_ = sqrt((double)(x) * (x) + (double)(y) * (y) + (double)(z) * (z)); \
        CHECK_VEC((d), (x) / l_, (y) / l_, (z) / l_, (tol));                         \
    } while (0)

static const float NP_UNIT[4] = {-1, 1, -1, 1};

static uint64_t s_rng_state = 0xC0FFEE1234567ull;

static double s_rand_range(double lo, double hi)
{
    s_rng_state ^= s_rng_state >> 12;
    s_rng_state ^= s_rng_state << 25;
    s_rng_state ^= s_rng_state >> 27;
    double u = (double)((s_rng_state * 0x2545F4914F6CDD1Dull) >> 11) / 9007199254740992.0;
    return lo + (hi - lo) * u;
}

/* The docs/FORMAT.md §5 example-like camera: at the origin looking down -z, 800x800. */
static int s_example_camera(struct camera *c, int w, int h)
{
    return camera_init(c, vec3_make(0, 0, 0), vec3_make(0, 0, -1), vec3_make(0, 1, 0), NP_UNIT,
                       1.0f, w, h, xform_identity());
}

static void s_check_orthonormal(const struct camera *c)
{
    CHECK_NEAR(vec3_length(c->u), 1, 1e-6);
    CHECK_NEAR(vec3_length(c->v), 1, 1e-6);
    CHECK_NEAR(vec3_length(c->w), 1, 1e-6);
    CHECK_NEAR(vec3_dot(c->u, c->v), 0, 1e-6);
    CHECK_NEAR(vec3_dot(c->v, c->w), 0, 1e-6);
    CHECK_NEAR(vec3_dot(c->w, c->u), 0, 1e-6);
    /* right-handed: u x v = w */
    vec3 uxv = vec3_cross(c->u, c->v);
    CHECK_VEC(uxv, c->w.x, c->w.y, c->w.z, 1e-6);
}

/* ------------------------------------------------------------------ standard camera */

TEST(camera_example_basis_is_right_handed_axes)
{
    struct camera c;
    REQUIRE(s_example_camera(&c, 800, 800) == 0);
    CHECK_VEC(c.u, 1, 0, 0, 0);
    CHECK_VEC(c.v, 0, 1, 0, 0);
    CHECK_VEC(c.w, 0, 0, 1, 0);
    CHECK_VEC(c.pos, 0, 0, 0, 0);
    CHECK_NEAR(c.dist, 1, 0);
    CHECK(c.l == -1 && c.r == 1 && c.b == -1 && c.t == 1);
    CHECK_INT(c.width, 800);
    CHECK_INT(c.height, 800);
}

TEST(camera_ray_through_first_pixel_goes_to_top_left)
{
    struct camera c;
    REQUIRE(s_example_camera(&c, 800, 800) == 0);
    /* centre of pixel (0,0): s_u = -1 + 0.5*2/800, s_v = 1 - 0.5*2/800, at distance 1 */
    ray r = camera_ray(&c, 0, 0);
    CHECK_DIR(r.d, -1 + 0.5 * 2 / 800.0, 1 - 0.5 * 2 / 800.0, -1.0, 1e-6);
}

TEST(camera_ray_through_last_pixel_goes_to_bottom_right)
{
    struct camera c;
    REQUIRE(s_example_camera(&c, 800, 800) == 0);
    ray r = camera_ray(&c, 799, 799);
    CHECK_DIR(r.d, 1 - 0.5 * 2 / 800.0, -1 + 0.5 * 2 / 800.0, -1.0, 1e-6);
    /* the other two corners: column picks x, row picks y */
    CHECK_DIR(camera_ray(&c, 799, 0).d, 1 - 1 / 800.0, 1 - 1 / 800.0, -1.0, 1e-6);
    CHECK_DIR(camera_ray(&c, 0, 799).d, -1 + 1 / 800.0, -1 + 1 / 800.0, -1.0, 1e-6);
}

TEST(camera_ray_through_centre_looks_along_gaze)
{
    struct camera c;
    /* odd resolution: pixel (400,400) is centred exactly */
    REQUIRE(s_example_camera(&c, 801, 801) == 0);
    CHECK_VEC(camera_ray(&c, 400, 400).d, 0, 0, -1, 1e-6);
    /* even resolution: (399,399) is half a pixel up-left of the axis */
    REQUIRE(s_example_camera(&c, 800, 800) == 0);
    CHECK_DIR(camera_ray(&c, 399, 399).d, -1 / 800.0, 1 / 800.0, -1.0, 1e-6);
    CHECK_DIR(camera_ray(&c, 400, 400).d, 1 / 800.0, -1 / 800.0, -1.0, 1e-6);
}

TEST(camera_ray_starts_at_position_with_unit_direction)
{
    struct camera c;
    REQUIRE(camera_init(&c, vec3_make(1, 2, 3), vec3_make(0, 0, -1), vec3_make(0, 1, 0), NP_UNIT,
                        1.0f, 16, 8, xform_identity()) == 0);
    for (int j = 0; j < 8; j++)
        for (int i = 0; i < 16; i++) {
            ray r = camera_ray(&c, i, j);
            CHECK_VEC(r.o, 1, 2, 3, 0);
            CHECK_NEAR(vec3_length(r.d), 1, 1e-6);
            CHECK(r.tmin == 0.0f);
            CHECK(isinf(r.tmax) && r.tmax > 0);
        }
}

TEST(camera_ray_follows_non_square_near_plane)
{
    /* two_berserkers: 768x1024 with NearPlane -1 1 -1.333 1.333, distance 2 */
    const float np[4] = {-1, 1, -1.333f, 1.333f};
    struct camera c;
    REQUIRE(camera_init(&c, vec3_make(0, 0, 0), vec3_make(0, 0, -1), vec3_make(0, 1, 0), np, 2.0f,
                        768, 1024, xform_identity()) == 0);
    /* pixel (0,0): s_u = -1 + 0.5*2/768, s_v = 1.333 - 0.5*2.666/1024 */
    CHECK_DIR(camera_ray(&c, 0, 0).d, -1 + 1 / 768.0, 1.333 - 1.333 / 1024.0, -2.0, 1e-6);
    /* pixel (767, 1023) */
    CHECK_DIR(camera_ray(&c, 767, 1023).d, 1 - 1 / 768.0, -1.333 + 1.333 / 1024.0, -2.0, 1e-6);
    /* an inner pixel (100, 700): s_u = -1 + 100.5*2/768, s_v = 1.333 - 700.5*2.666/1024 */
    CHECK_DIR(camera_ray(&c, 100, 700).d, -1 + 100.5 * 2 / 768.0, 1.333 - 700.5 * 2.666 / 1024.0,
              -2.0, 1e-6);
}

TEST(camera_up_not_perpendicular_to_gaze_is_reorthogonalised)
{
    /* marching_dragons: gaze (0,-0.55,-1), up (0,1,0). By hand, with L = sqrt(1.3025):
     * w = (0, 0.55, 1)/L, u = up x w = (1, 0, 0)/L normalised = (1, 0, 0),
     * v = w x u = (0, 1, -0.55)/L. */
    const double L = sqrt(1.3025);
    struct camera c;
    REQUIRE(camera_init(&c, vec3_make(0, 0, 0), vec3_make(0, -0.55f, -1), vec3_make(0, 1, 0),
                        NP_UNIT, 1.0f, 1920, 1080, xform_identity()) == 0);
    CHECK_VEC(c.w, 0, 0.55 / L, 1 / L, 1e-6);
    CHECK_VEC(c.u, 1, 0, 0, 1e-6);
    CHECK_VEC(c.v, 0, 1 / L, -0.55 / L, 1e-6);
    s_check_orthonormal(&c);
    /* v is the part of Up perpendicular to the gaze, so it still points up */
    CHECK(c.v.y > 0.8f);
}

TEST(camera_basis_is_orthonormal_for_random_gaze_and_up)
{
    for (int n = 0; n < 500; n++) {
        vec3 g = vec3_make((float)s_rand_range(-3, 3), (float)s_rand_range(-3, 3),
                           (float)s_rand_range(-3, 3));
        vec3 up = vec3_make((float)s_rand_range(-3, 3), (float)s_rand_range(-3, 3),
                            (float)s_rand_range(-3, 3));
        vec3 gn = vec3_normalize(g);
        if (vec3_length(vec3_cross(gn, vec3_normalize(up))) < 0.05f)
            continue; /* too close to parallel to be a fair case */
        struct camera c;
        CHECK_INT(camera_init(&c, vec3_make(0, 0, 0), g, up, NP_UNIT, 1, 4, 4, xform_identity()),
                  0);
        s_check_orthonormal(&c);
        CHECK_VEC(c.w, -gn.x, -gn.y, -gn.z, 1e-6);
        CHECK(vec3_dot(c.v, up) > 0); /* re-orthogonalised Up keeps its sense */
        CHECK_NEAR(vec3_dot(c.u, up), 0, 1e-5);
    }
}

TEST(camera_rejects_parallel_or_zero_gaze_and_up)
{
    struct camera c;
    const vec3 o = vec3_make(0, 0, 0), g = vec3_make(0, 0, -1);
    CHECK_INT(camera_init(&c, o, g, vec3_make(0, 0, 1), NP_UNIT, 1, 8, 8, xform_identity()), -1);
    CHECK_INT(camera_init(&c, o, g, vec3_make(0, 0, -3), NP_UNIT, 1, 8, 8, xform_identity()), -1);
    CHECK_INT(camera_init(&c, o, vec3_make(0, 0, 0), vec3_make(0, 1, 0), NP_UNIT, 1, 8, 8,
                          xform_identity()),
              -1);
    CHECK_INT(camera_init(&c, o, g, vec3_make(0, 0, 0), NP_UNIT, 1, 8, 8, xform_identity()), -1);
    /* a transform that collapses the gaze or the up direction */
    CHECK_INT(camera_init(&c, o, g, vec3_make(0, 1, 0), NP_UNIT, 1, 8, 8, xform_scale(1, 1, 0)),
              -1);
    CHECK_INT(camera_init(&c, o, g, vec3_make(0, 1, 0), NP_UNIT, 1, 8, 8, xform_scale(1, 0, 1)),
              -1);
    /* and a valid one, so the cases above fail for their own reason */
    CHECK_INT(camera_init(&c, o, g, vec3_make(0, 1, 0), NP_UNIT, 1, 8, 8, xform_identity()), 0);
}

/* ------------------------------------------------------------------ look-at camera */

TEST(camera_lookat_near_plane_from_fovy_and_aspect)
{
    /* other_dragon: FovY 32, 800x480; here d = 2 so that t = d tan(16 deg) shows the d */
    const double t = 2 * tan(16 * DEG), r = t * 800.0 / 480.0;
    struct camera c;
    REQUIRE(camera_init_lookat(&c, vec3_make(3, 0, 10), vec3_make(3, 0, 0), vec3_make(0, 1, 0),
                               32.0f, 2.0f, 800, 480, xform_identity()) == 0);
    CHECK_NEAR(c.t, t, 1e-6);
    CHECK_NEAR(c.b, -t, 1e-6);
    CHECK_NEAR(c.r, r, 1e-6);
    CHECK_NEAR(c.l, -r, 1e-6);
    CHECK_NEAR(c.dist, 2, 1e-6);
    /* gaze = gaze point - position = (0,0,-10): w = (0,0,1) */
    CHECK_VEC(c.w, 0, 0, 1, 1e-6);
    CHECK_VEC(c.pos, 3, 0, 10, 0);
}

TEST(camera_lookat_top_row_is_half_fovy_up)
{
    const int W = 800, H = 480;
    const double t = tan(16 * DEG), r = t * W / H;
    struct camera c;
    REQUIRE(camera_init_lookat(&c, vec3_make(0, 0, 0), vec3_make(0, 0, -1), vec3_make(0, 1, 0),
                               32.0f, 1.0f, W, H, xform_identity()) == 0);
    /* top row, column 399 (just left of the vertical centre line):
     * s_u = -r + 399.5*2r/800 = -r/800, s_v = t - 0.5*2t/480 = t(1 - 1/480) */
    const double su = -r / W, sv = t * (1 - 1.0 / H);
    ray ry = camera_ray(&c, 399, 0);
    double elev = asin((double)ry.d.y);
    CHECK_NEAR(elev, atan2(sv, hypot(su, 1.0)), 1e-6);
    /* that is FovY/2 less about half a pixel (32 deg over 480 rows) */
    CHECK(elev < 16 * DEG);
    CHECK(16 * DEG - elev < 0.5 * (32 * DEG / H) * 1.1);
    /* the bottom row mirrors it; the leftmost column is atan(r) to the side */
    CHECK_NEAR(asin((double)camera_ray(&c, 399, H - 1).d.y), -elev, 1e-6);
    ray left = camera_ray(&c, 0, 240);
    CHECK_DIR(left.d, -r + r / W, t - 240.5 * 2 * t / H, -1.0, 1e-6);
}

/* ------------------------------------------------------------------ camera transforms */

TEST(camera_rotation_moves_position_and_turns_gaze)
{
    /* at (1,0,0) looking at the origin, up +z; rotate 90 deg about z. By hand:
     * position (0,1,0), gaze (0,-1,0) so w = (0,1,0), u = up x w = (0,0,1)x(0,1,0) = (-1,0,0),
     * v = w x u = (0,0,1). */
    struct camera c;
    REQUIRE(camera_init(&c, vec3_make(1, 0, 0), vec3_make(-1, 0, 0), vec3_make(0, 0, 1), NP_UNIT,
                        1.0f, 801, 801, xform_rotate(90, 0, 0, 1)) == 0);
    CHECK_VEC(c.pos, 0, 1, 0, 1e-6);
    CHECK_VEC(c.w, 0, 1, 0, 1e-6);
    CHECK_VEC(c.u, -1, 0, 0, 1e-6);
    CHECK_VEC(c.v, 0, 0, 1, 1e-6);
    CHECK_NEAR(c.dist, 1, 1e-6); /* a rotation does not zoom */
    ray r = camera_ray(&c, 400, 400);
    CHECK_VEC(r.o, 0, 1, 0, 1e-6);
    CHECK_VEC(r.d, 0, -1, 0, 1e-6);
}

TEST(camera_translation_moves_only_position)
{
    struct camera c;
    REQUIRE(camera_init(&c, vec3_make(1, 2, 3), vec3_make(0, 0, -1), vec3_make(0, 1, 0), NP_UNIT,
                        1.0f, 800, 800, xform_translate(10, 20, 30)) == 0);
    CHECK_VEC(c.pos, 11, 22, 33, 1e-5);
    CHECK_VEC(c.u, 1, 0, 0, 0);
    CHECK_VEC(c.v, 0, 1, 0, 0);
    CHECK_VEC(c.w, 0, 0, 1, 0);
    CHECK_NEAR(c.dist, 1, 0);
}

TEST(camera_scaling_along_gaze_zooms)
{
    /* docs/FORMAT.md §5: scaling the gaze axis by s moves the image plane to s*d */
    struct camera c;
    REQUIRE(camera_init(&c, vec3_make(0, 0, 0), vec3_make(0, 0, -1), vec3_make(0, 1, 0), NP_UNIT,
                        1.0f, 800, 800, xform_scale(1, 1, 2)) == 0);
    CHECK_NEAR(c.dist, 2, 1e-6);
    s_check_orthonormal(&c);
    CHECK_VEC(c.w, 0, 0, 1, 1e-6);
    /* the corner ray now sees half as far off-axis */
    CHECK_DIR(camera_ray(&c, 0, 0).d, -1 + 1 / 800.0, 1 - 1 / 800.0, -2.0, 1e-6);
    /* camera_zoom_david: s3 = (1, s, 1) along a gaze on y, d = 3, s = 1.5 -> 4.5 */
    REQUIRE(camera_init(&c, vec3_make(0, -5, 0), vec3_make(0, 1, 0), vec3_make(0, 0, 1), NP_UNIT,
                        3.0f, 800, 800, xform_scale(1, 1.5, 1)) == 0);
    CHECK_NEAR(c.dist, 4.5, 1e-5);
    s_check_orthonormal(&c);
    CHECK_VEC(c.pos, 0, -7.5, 0, 1e-5);
    /* scaling across the gaze leaves the distance alone */
    REQUIRE(camera_init(&c, vec3_make(0, 0, 0), vec3_make(0, 0, -1), vec3_make(0, 1, 0), NP_UNIT,
                        1.0f, 800, 800, xform_scale(3, 1, 1)) == 0);
    CHECK_NEAR(c.dist, 1, 1e-6);
    s_check_orthonormal(&c);
}

TEST_MAIN(RUN(camera_example_basis_is_right_handed_axes);
          RUN(camera_ray_through_first_pixel_goes_to_top_left);
          RUN(camera_ray_through_last_pixel_goes_to_bottom_right);
          RUN(camera_ray_through_centre_looks_along_gaze);
          RUN(camera_ray_starts_at_position_with_unit_direction);
          RUN(camera_ray_follows_non_square_near_plane);
          RUN(camera_up_not_perpendicular_to_gaze_is_reorthogonalised);
          RUN(camera_basis_is_orthonormal_for_random_gaze_and_up);
          RUN(camera_rejects_parallel_or_zero_gaze_and_up);
          RUN(camera_lookat_near_plane_from_fovy_and_aspect);
          RUN(camera_lookat_top_row_is_half_fovy_up);
          RUN(camera_rotation_moves_position_and_turns_gaze);
          RUN(camera_translation_moves_only_position); RUN(camera_scaling_along_gaze_zooms))
