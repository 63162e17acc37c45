/* core/material.h: surface materials and the Fresnel equations.
 *
 * Owns: the material record of the CENG795 format (Blinn-Phong coefficients
 * plus the mirror / conductor / dielectric extras) and the reflectance
 * formulas the integrator applies: unpolarised Fresnel for dielectrics and the
 * course's conductor Fresnel with complex index eta + i kappa (docs/FORMAT.md §7).
 *
 * Not here: the recursion that uses them (integrator.c). */
#ifndef TESSERA_CORE_MATERIAL_H
#define TESSERA_CORE_MATERIAL_H

#include "core/vec3.h"

enum material_type {
    MATERIAL_PLAIN,      /* no type attribute: Blinn-Phong only, MirrorReflectance ignored */
    MATERIAL_MIRROR,     /* constant reflectivity km */
    MATERIAL_CONDUCTOR,  /* Fresnel(eta, kappa) * km */
    MATERIAL_DIELECTRIC, /* Fresnel reflection + refraction, Beer's law inside */
};

struct material {
    int type;
    vec3 ka, kd, ks; /* ambient, diffuse, specular reflectance */
    vec3 km;         /* MirrorReflectance (mirror, conductor) */
    float phong;     /* PhongExponent; 1 when absent */
    float ior;       /* RefractionIndex: conductor eta, dielectric n */
    float kappa;     /* AbsorptionIndex: conductor imaginary part */
    vec3 absorption; /* AbsorptionCoefficient c: L *= exp(-c x) inside */
    int id;          /* id in the scene file, for messages */
};

/* Reflectance of a dielectric boundary for light arriving with cos_i (> 0) from
 * a medium of index n1 into n2. Returns 1 on total internal reflection, when
 * *cos_t is set to 0. Otherwise *cos_t is the cosine of the refracted ray. */
float material_fresnel_dielectric(float cos_i, float n1, float n2, float *cos_t);

/* Reflectance of a conductor (eta + i kappa) seen from air at cos_i in [0,1]. */
float material_fresnel_conductor(float cos_i, float eta, float kappa);

#endif
