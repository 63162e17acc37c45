/* core/integrator.c: see integrator.h. The shading model is the CENG795 HW1
 * text's (Blinn-Phong, Shirley & Marschner ch. 4 and 13); Beer's law attenuates
 * the radiance carried along every segment that runs inside a dielectric by
 * exp(-c * length). */
#include "core/integrator.h"

#include <math.h>

struct s_ctx {
    const struct scene *s;
    struct integrator_stats *st;
    int cull;
};

static vec3 s_trace(const struct s_ctx *c, const ray *r, int depth, int inside, float *t_hit);

/* Reflection of the incoming direction d about n. */
static inline vec3 s_reflect(vec3 d, vec3 n)
{
    return vec3_sub(d, vec3_scale(n, 2.0f * vec3_dot(d, n)));
}

static inline vec3 s_exp_atten(vec3 c, float x)
{
    return vec3_make(expf(-c.x * x), expf(-c.y * x), expf(-c.z * x));
}

static vec3 s_direct(const struct s_ctx *c, const struct material *m, vec3 p, vec3 n, vec3 w0)
{
    const struct scene *s = c->s;
    vec3 L = vec3_mul(m->ka, s->ambient);
    vec3 origin = vec3_madd(p, n, s->shadow_eps);
    for (int i = 0; i < s->nlights; i++) {
        const struct scene_light *lt = &s->lights[i];
        vec3 to = vec3_sub(lt->pos, origin);
        float dist = vec3_length(to);
        if (!(dist > 0.0f))
            continue;
        vec3 wi = vec3_scale(to, 1.0f / dist);
        float cos_i = vec3_dot(n, wi);
        /* a light behind the surface gives neither diffuse nor specular, so
         * its shadow ray could not change the result: it is not traced */
        if (!(cos_i > 0.0f))
            continue;
        /* the ray ends ShadowRayEpsilon beyond the light: a light lying on a
         * surface (mirror_room's ceiling light) is hidden by it consistently,
         * not by rounding, and the official image shows it hidden */
        ray sr = {origin, wi, 0.0f, dist + s->shadow_eps};
        c->st->shadow_rays++;
        if (accel_occluded(s->accel, &sr))
            continue;
        vec3 lp = vec3_sub(lt->pos, p);
        float d2 = vec3_dot(lp, lp);
        vec3 E = vec3_scale(lt->intensity, 1.0f / d2);
        L = vec3_add(L, vec3_scale(vec3_mul(m->kd, E), cos_i));
        vec3 h = vec3_normalize(vec3_add(wi, w0));
        float ch = vec3_dot(n, h);
        if (ch > 0.0f && (m->ks.x > 0.0f || m->ks.y > 0.0f || m->ks.z > 0.0f))
            L = vec3_add(L, vec3_scale(vec3_mul(m->ks, E), powf(ch, m->phong)));
    }
    return L;
}

static vec3 s_spawn(const struct s_ctx *c, vec3 p, vec3 offset_n, vec3 dir, int depth, int inside,
                    float *t)
{
    ray r = {vec3_madd(p, offset_n, c->s->shadow_eps), vec3_normalize(dir), 0.0f, INFINITY};
    c->st->secondary_rays++;
    return s_trace(c, &r, depth, inside, t);
}

static vec3 s_dielectric(const struct s_ctx *c, const struct material *m, vec3 p, vec3 n, vec3 d,
                         int depth)
{
    float dn = vec3_dot(d, n);
    int entering = dn < 0.0f;
    vec3 nn = entering ? n : vec3_neg(n); /* faces the incoming ray */
    float n1 = entering ? 1.0f : m->ior, n2 = entering ? m->ior : 1.0f;
    float cos_i = -vec3_dot(d, nn);
    float cos_t;
    float fr = material_fresnel_dielectric(cos_i, n1, n2, &cos_t);
    vec3 L = vec3_make(0.0f, 0.0f, 0.0f);
    float t;
    /* reflected ray stays on the incoming side: inside the medium when exiting */
    vec3 Lr = s_spawn(c, p, nn, s_reflect(d, nn), depth + 1, !entering, &t);
    if (!entering && isfinite(t))
        Lr = vec3_mul(Lr, s_exp_atten(m->absorption, t));
    L = vec3_add(L, vec3_scale(Lr, fr));
    if (fr < 1.0f) {
        float eta = n1 / n2;
        vec3 dir = vec3_add(vec3_scale(d, eta), vec3_scale(nn, eta * cos_i - cos_t));
        vec3 Lt = s_spawn(c, p, vec3_neg(nn), dir, depth + 1, entering, &t);
        /* refracted ray runs inside the medium when entering */
        if (entering && isfinite(t))
            Lt = vec3_mul(Lt, s_exp_atten(m->absorption, t));
        L = vec3_add(L, vec3_scale(Lt, 1.0f - fr));
    }
    return L;
}

/* Radiance arriving along r. `inside`: r runs inside a dielectric, where the
 * back faces of the medium's boundary are exactly what it must find, so it is
 * never culled. */
static vec3 s_trace(const struct s_ctx *c, const ray *r, int depth, int inside, float *t_hit)
{
    const struct scene *s = c->s;
    struct hit h;
    *t_hit = INFINITY;
    int flags = c->cull && !inside ? ACCEL_CULL_BACK : 0;
    if (!accel_intersect(s->accel, r, flags, &h))
        return depth == 0 ? s->background : vec3_make(0.0f, 0.0f, 0.0f);
    *t_hit = h.t;
    struct accel_surface surf;
    accel_surface_at(s->accel, r, &h, &surf);
    const struct scene_object *o = &s->objects[surf.owner];
    const struct material *m = &s->materials[o->material];
    vec3 n = surf.ns;
    vec3 w0 = vec3_neg(r->d);
    vec3 L = vec3_make(0.0f, 0.0f, 0.0f);
    if (m->type != MATERIAL_DIELECTRIC || vec3_dot(r->d, n) < 0.0f)
        L = s_direct(c, m, surf.p, n, w0);
    if (depth >= s->max_depth)
        return L;
    switch (m->type) {
    case MATERIAL_MIRROR:
    case MATERIAL_CONDUCTOR: {
        vec3 nf = vec3_dot(n, w0) >= 0.0f ? n : vec3_neg(n);
        float t;
        vec3 Lr = s_spawn(c, surf.p, nf, s_reflect(r->d, nf), depth + 1, inside, &t);
        vec3 k = m->km;
        if (m->type == MATERIAL_CONDUCTOR)
            k = vec3_scale(k, material_fresnel_conductor(vec3_dot(nf, w0), m->ior, m->kappa));
        L = vec3_add(L, vec3_mul(k, Lr));
        break;
    }
    case MATERIAL_DIELECTRIC:
        L = vec3_add(L, s_dielectric(c, m, surf.p, n, r->d, depth));
        break;
    default:
        break;
    }
    return L;
}

vec3 integrator_radiance(const struct scene *s, const ray *r, unsigned flags,
                         struct integrator_stats *st)
{
    struct s_ctx c = {s, st, (flags & INTEGRATOR_CULL_BACK) != 0};
    float t;
    st->primary_rays++;
    return s_trace(&c, r, 0, 0, &t);
}

void integrator_render_tile(const struct scene *s, const struct integrator_tile *t, float *rgb,
                            struct integrator_stats *st)
{
    const struct camera *cam = &s->cameras[t->camera];
    for (int y = 0; y < t->h; y++)
        for (int x = 0; x < t->w; x++) {
            ray r = camera_ray(cam, t->x + x, t->y + y);
            vec3 L = integrator_radiance(s, &r, t->flags, st);
            float *px = &rgb[3 * ((size_t)y * t->w + x)];
            px[0] = L.x;
            px[1] = L.y;
            px[2] = L.z;
        }
}
