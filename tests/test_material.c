/* tests/test_material.c: the Fresnel reflectances against textbook formulas written out
 * separately here in double precision: the dielectric in Fresnel's sine/tangent form
 * (Hecht, Optics, 4.6: a different algebraic form from the cosine form in material.c),
 * total internal reflection around the critical angle, energy bounds and reciprocity; the
 * conductor against the docs/FORMAT.md §7 formula and its normal-incidence closed form. */
#include "core/material.h"
#include "tests/test.h"

#define DEG (M_PI / 180.0)

/* Unpolarised dielectric reflectance at incidence angle ti (radians) from n1 into n2,
 * below the critical angle, in Fresnel's form:
 *   Rs = sin^2(ti - tt) / sin^2(ti + tt),  Rp = tan^2(ti - tt) / tan^2(ti + tt). */
static double s_hecht_dielectric(double ti, double n1, double n2, double *cos_t)
{
    double tt = asin(n1 / n2 * sin(ti));
    *cos_t = cos(tt);
    if (ti == 0.0) {
        double r = (n1 - n2) / (n1 + n2);
        return r * r;
    }
    double rs = sin(ti - tt) / sin(ti + tt);
    double rp = tan(ti - tt) / tan(ti + tt);
    return 0.5 * (rs * rs + rp * rp);
}

/* docs/FORMAT.md §7, the course's conductor formula, in double. */
static double s_format_conductor(double c, double eta, double kappa)
{
    double ek = eta * eta + kappa * kappa;
    double rs = (ek - 2 * eta * c + c * c) / (ek + 2 * eta * c + c * c);
    double rp = (ek * c * c - 2 * eta * c + 1) / (ek * c * c + 2 * eta * c + 1);
    return 0.5 * (rs + rp);
}

/* The staged conductors (docs/FORMAT.md §7): gold-ish and silver-ish. */
static const float CONDUCTORS[2][2] = {{0.370f, 2.820f}, {0.135f, 3.985f}};

/* ------------------------------------------------------------------ dielectric */

TEST(fresnel_dielectric_normal_incidence_is_squared_index_ratio)
{
    float ct = -1;
    CHECK_NEAR(material_fresnel_dielectric(1.0f, 1.0f, 1.5f, &ct), 0.04, 1e-6);
    CHECK_NEAR(ct, 1, 1e-6);
    ct = -1;
    CHECK_NEAR(material_fresnel_dielectric(1.0f, 1.5f, 1.0f, &ct), 0.04, 1e-6);
    CHECK_NEAR(ct, 1, 1e-6);
    static const float ns[] = {1.3f, 1.55f, 2.4f};
    for (int i = 0; i < 3; i++) {
        double r = (1.0 - ns[i]) / (1.0 + ns[i]);
        CHECK_NEAR(material_fresnel_dielectric(1.0f, 1.0f, ns[i], &ct), r * r, 1e-6);
    }
}

TEST(fresnel_dielectric_at_45_degrees_matches_hecht)
{
    /* By hand for 1 -> 1.5: sin tt = sin45/1.5 = 0.47140, cos tt = 0.88192,
     * Rs = 0.09201, Rp = 0.00847, R = 0.05024. */
    double cos_t_ref;
    double ref = s_hecht_dielectric(45 * DEG, 1.0, 1.5, &cos_t_ref);
    CHECK_NEAR(ref, 0.05024, 5e-5); /* the reference itself, against the hand numbers */
    CHECK_NEAR(cos_t_ref, 0.88192, 5e-5);
    float ct;
    float r = material_fresnel_dielectric((float)cos(45 * DEG), 1.0f, 1.5f, &ct);
    CHECK_NEAR(r, ref, 1e-6);
    CHECK_NEAR(ct, cos_t_ref, 1e-6);
}

TEST(fresnel_dielectric_matches_hecht_over_angles)
{
    static const float ns[] = {1.3f, 1.5f, 1.55f};
    for (int k = 0; k < 3; k++)
        for (int a = 0; a < 90; a++) {
            double ti = a * DEG, cos_t_ref;
            /* air into glass: never total */
            double ref = s_hecht_dielectric(ti, 1.0, ns[k], &cos_t_ref);
            float ct;
            float r = material_fresnel_dielectric((float)cos(ti), 1.0f, ns[k], &ct);
            CHECK_NEAR(r, ref, 2e-5);
            CHECK_NEAR(ct, cos_t_ref, 2e-5);
            /* glass into air below its critical angle */
            double tc = asin(1.0 / ns[k]);
            double ti2 = tc * a / 90.0;
            ref = s_hecht_dielectric(ti2, ns[k], 1.0, &cos_t_ref);
            r = material_fresnel_dielectric((float)cos(ti2), ns[k], 1.0f, &ct);
            CHECK_NEAR(r, ref, 2e-4);
            CHECK_NEAR(ct, cos_t_ref, 2e-4);
        }
}

TEST(fresnel_dielectric_is_reciprocal)
{
    /* reflectance entering at ti equals reflectance leaving at the refracted angle */
    for (int a = 1; a < 89; a += 4) {
        double ti = a * DEG;
        float ct_in, ct_out;
        float r_in = material_fresnel_dielectric((float)cos(ti), 1.0f, 1.5f, &ct_in);
        float r_out = material_fresnel_dielectric(ct_in, 1.5f, 1.0f, &ct_out);
        CHECK_NEAR(r_in, r_out, 1e-4);
        CHECK_NEAR(ct_out, cos(ti), 1e-4);
    }
}

TEST(fresnel_total_internal_reflection_beyond_critical_angle)
{
    const double tc = asin(1.0 / 1.5); /* 41.81 degrees */
    static const double past_deg[] = {0.2, 1, 5, 20, 48};
    for (int i = 0; i < 5; i++) {
        float ct = 0.5f;
        float r = material_fresnel_dielectric((float)cos(tc + past_deg[i] * DEG), 1.5f, 1.0f, &ct);
        CHECK_NEAR(r, 1, 0);
        CHECK_NEAR(ct, 0, 0);
    }
    /* grazing from inside */
    float ct = 0.5f;
    CHECK_NEAR(material_fresnel_dielectric(0.0f, 1.5f, 1.0f, &ct), 1, 0);
    CHECK_NEAR(ct, 0, 0);
}

TEST(fresnel_just_below_critical_angle_transmits)
{
    const double tc = asin(1.0 / 1.5);
    static const double before_deg[] = {0.2, 0.5, 2};
    for (int i = 0; i < 3; i++) {
        double ti = tc - before_deg[i] * DEG, cos_t_ref;
        double ref = s_hecht_dielectric(ti, 1.5, 1.0, &cos_t_ref);
        float ct = 0;
        float r = material_fresnel_dielectric((float)cos(ti), 1.5f, 1.0f, &ct);
        CHECK(r < 1.0f);
        CHECK(ct > 0.0f);
        CHECK_NEAR(r, ref, 5e-3); /* steep near the critical angle: float cos_i limits this */
        CHECK_NEAR(ct, cos_t_ref, 5e-3);
    }
}

TEST(fresnel_dielectric_stays_in_unit_interval)
{
    static const float pairs[4][2] = {{1, 1.5f}, {1.5f, 1}, {1, 1.3f}, {1.55f, 1}};
    for (int p = 0; p < 4; p++)
        for (int i = 0; i <= 1000; i++) {
            float ct = -7, c = (float)i / 1000.0f;
            float r = material_fresnel_dielectric(c, pairs[p][0], pairs[p][1], &ct);
            CHECK(r >= 0.0f && r <= 1.0f);
            CHECK(ct >= 0.0f && ct <= 1.0f);
        }
}

/* ------------------------------------------------------------------ conductor */

TEST(fresnel_conductor_normal_incidence_matches_closed_form)
{
    for (int k = 0; k < 2; k++) {
        double eta = CONDUCTORS[k][0], kappa = CONDUCTORS[k][1];
        double ref =
            ((eta - 1) * (eta - 1) + kappa * kappa) / ((eta + 1) * (eta + 1) + kappa * kappa);
        CHECK_NEAR(material_fresnel_conductor(1.0f, (float)eta, (float)kappa), ref, 1e-6);
    }
    /* gold by hand: (0.63^2 + 2.82^2) / (1.37^2 + 2.82^2) = 8.3493 / 9.8293 = 0.84943 */
    CHECK_NEAR(material_fresnel_conductor(1.0f, 0.370f, 2.820f), 0.84943, 1e-5);
}

TEST(fresnel_conductor_grazing_is_one)
{
    for (int k = 0; k < 2; k++)
        CHECK_NEAR(material_fresnel_conductor(0.0f, CONDUCTORS[k][0], CONDUCTORS[k][1]), 1, 1e-6);
}

TEST(fresnel_conductor_matches_format_formula_over_angles)
{
    for (int k = 0; k < 2; k++)
        for (int i = 0; i <= 100; i++) {
            double c = i / 100.0;
            CHECK_NEAR(material_fresnel_conductor((float)c, CONDUCTORS[k][0], CONDUCTORS[k][1]),
                       s_format_conductor(c, CONDUCTORS[k][0], CONDUCTORS[k][1]), 1e-5);
        }
}

TEST(fresnel_conductor_rises_toward_grazing)
{
    for (int k = 0; k < 2; k++) {
        float eta = CONDUCTORS[k][0], kappa = CONDUCTORS[k][1];
        float f1 = material_fresnel_conductor(1.0f, eta, kappa);
        float prev = material_fresnel_conductor(0.25f, eta, kappa);
        /* strictly increasing as the angle grows past ~75 degrees (cos 0.25 -> 0) */
        for (int i = 24; i >= 0; i--) {
            float f = material_fresnel_conductor(i / 100.0f, eta, kappa);
            CHECK(f > prev);
            prev = f;
        }
        /* elsewhere at most a shallow dip below the normal value, never above 1 */
        for (int i = 0; i <= 100; i++) {
            float f = material_fresnel_conductor(i / 100.0f, eta, kappa);
            CHECK(f <= 1.0f && f > f1 - 0.01f);
        }
        CHECK(material_fresnel_conductor(0.1f, eta, kappa) > f1 + 0.005f);
    }
}

TEST(fresnel_conductor_clamps_cos_outside_unit_interval)
{
    for (int k = 0; k < 2; k++) {
        float eta = CONDUCTORS[k][0], kappa = CONDUCTORS[k][1];
        float at0 = material_fresnel_conductor(0.0f, eta, kappa);
        float at1 = material_fresnel_conductor(1.0f, eta, kappa);
        CHECK(material_fresnel_conductor(-0.5f, eta, kappa) == at0);
        CHECK(material_fresnel_conductor(-3.0f, eta, kappa) == at0);
        CHECK(material_fresnel_conductor(1.7f, eta, kappa) == at1);
        CHECK(material_fresnel_conductor(40.0f, eta, kappa) == at1);
    }
}

TEST_MAIN(RUN(fresnel_dielectric_normal_incidence_is_squared_index_ratio);
          RUN(fresnel_dielectric_at_45_degrees_matches_hecht);
          RUN(fresnel_dielectric_matches_hecht_over_angles); RUN(fresnel_dielectric_is_reciprocal);
          RUN(fresnel_total_internal_reflection_beyond_critical_angle);
          RUN(fresnel_just_below_critical_angle_transmits);
          RUN(fresnel_dielectric_stays_in_unit_interval);
          RUN(fresnel_conductor_normal_incidence_matches_closed_form);
          RUN(fresnel_conductor_grazing_is_one);
          RUN(fresnel_conductor_matches_format_formula_over_angles);
          RUN(fresnel_conductor_rises_toward_grazing);
          RUN(fresnel_conductor_clamps_cos_outside_unit_interval))
