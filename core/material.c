/* core/material.c: Fresnel reflectance. Dielectric: the unpolarised average
 * of the s and p amplitude ratios squared (Hecht, Optics, 4.6). Conductor: the
 * approximation used by the CENG795 course (docs/FORMAT.md §7, after the course
 * slides), with Rs and Rp written in eta^2 + kappa^2. */
#include "core/material.h"

#include <math.h>

float material_fresnel_dielectric(float cos_i, float n1, float n2, float *cos_t)
{
    float eta = n1 / n2;
    float sin2_t = eta * eta * fmaxf(0.0f, 1.0f - cos_i * cos_i);
    if (sin2_t >= 1.0f) {
        *cos_t = 0.0f;
        return 1.0f;
    }
    float ct = sqrtf(1.0f - sin2_t);
    *cos_t = ct;
    float r_par = (n2 * cos_i - n1 * ct) / (n2 * cos_i + n1 * ct);
    float r_perp = (n1 * cos_i - n2 * ct) / (n1 * cos_i + n2 * ct);
    return 0.5f * (r_par * r_par + r_perp * r_perp);
}

float material_fresnel_conductor(float cos_i, float eta, float kappa)
{
    float c = fminf(1.0f, fmaxf(0.0f, cos_i));
    float c2 = c * c;
    float ek = eta * eta + kappa * kappa;
    float two_ec = 2.0f * eta * c;
    float rs = (ek - two_ec + c2) / (ek + two_ec + c2);
    float rp = (ek * c2 - two_ec + 1.0f) / (ek * c2 + two_ec + 1.0f);
    return 0.5f * (rs + rp);
}
