/* core/scene.c: see scene.h. */
#include "core/scene.h"

#include <stdlib.h>
#include <string.h>

#include "base/xmalloc.h"

struct scene *scene_new(void)
{
    struct scene *s = xcalloc(1, sizeof *s);
    s->shadow_eps = 1e-3f;
    s->isect_eps = 1e-6f;
    s->max_depth = SCENE_DEFAULT_MAX_DEPTH;
    s->bake_budget = SCENE_BAKE_MAX_TRIANGLES;
    return s;
}

void scene_destroy(struct scene **sp)
{
    if (!sp || !*sp)
        return;
    struct scene *s = *sp;
    accel_destroy(&s->accel);
    mesh_destroy(&s->baked);
    for (int i = 0; i < s->nmeshes; i++)
        mesh_destroy(&s->meshes[i]);
    free(s->meshes);
    free(s->cameras);
    free(s->lights);
    free(s->materials);
    free(s->objects);
    free(s);
    *sp = NULL;
}

/* Appends one element to a growing array (capacity doubles at powers of two). */
#define S_PUSH(arr, n, item)                                                        \
    do {                                                                            \
        if (((n) & ((n)-1)) == 0)                                                   \
            (arr) = xreallocarray((arr), (n) ? 2 * (size_t)(n) : 4, sizeof *(arr)); \
        (arr)[(n)] = (item);                                                        \
    } while (0)

int scene_add_camera(struct scene *s, const struct camera *c)
{
    S_PUSH(s->cameras, s->ncameras, *c);
    return s->ncameras++;
}

int scene_add_light(struct scene *s, const struct scene_light *l)
{
    S_PUSH(s->lights, s->nlights, *l);
    return s->nlights++;
}

int scene_add_material(struct scene *s, const struct material *m)
{
    S_PUSH(s->materials, s->nmaterials, *m);
    return s->nmaterials++;
}

int scene_add_mesh(struct scene *s, struct mesh *m)
{
    S_PUSH(s->meshes, s->nmeshes, m);
    return s->nmeshes++;
}

int scene_add_object(struct scene *s, const struct scene_object *o)
{
    S_PUSH(s->objects, s->nobjects, *o);
    return s->nobjects++;
}

static uint32_t s_owner(const struct scene_object *o, int index)
{
    return (uint32_t)index | (o->smooth ? ACCEL_OWNER_SMOOTH : 0u);
}

/* Decides which meshes are baked into the world-space mesh: those placed
 * once, then those placed several times, smallest total first, while the baked
 * total stays within s->bake_budget. One flat BVH is the fastest
 * structure for static geometry (a ray through overlapping instances
 * descends each one's BVH, where a baked mesh needs one descent); instancing
 * remains for what would not fit (thousands of copies, huge meshes placed
 * often). */
static void s_choose_baked(const struct scene *s, const int *placements, uint8_t *bake)
{
    uint64_t total = 0;
    for (int i = 0; i < s->nmeshes; i++)
        if (placements[i] == 1) {
            bake[i] = 1;
            total += s->meshes[i]->ntris;
        }
    for (;;) {
        int best = -1;
        uint64_t best_cost = 0;
        for (int i = 0; i < s->nmeshes; i++) {
            uint64_t cost = (uint64_t)placements[i] * s->meshes[i]->ntris;
            if (!bake[i] && placements[i] > 1 && (best < 0 || cost < best_cost)) {
                best = i;
                best_cost = cost;
            }
        }
        if (best < 0 || total + best_cost > s->bake_budget)
            return;
        bake[best] = 1;
        total += best_cost;
    }
}

/* Bakes the chosen meshes (every placement) and loose triangles into one
 * world-space mesh. */
static struct mesh *s_bake(struct scene *s, const uint8_t *baked)
{
    uint64_t nv = 0, nt = 0;
    int any_smooth = 0;
    for (int i = 0; i < s->nobjects; i++) {
        const struct scene_object *o = &s->objects[i];
        if (o->shape == SCENE_TRIANGLE) {
            nv += 3, nt += 1;
        } else if (o->shape == SCENE_MESH && baked[o->mesh]) {
            nv += s->meshes[o->mesh]->nverts;
            nt += s->meshes[o->mesh]->ntris;
            any_smooth |= o->smooth;
        }
    }
    if (nt == 0 || nv > UINT32_MAX || nt > UINT32_MAX / 3)
        return NULL;
    struct mesh *b = mesh_new((uint32_t)nv, (uint32_t)nt);
    b->tri_owner = xmallocarray(nt, sizeof *b->tri_owner);
    if (any_smooth)
        b->normals = xcalloc(nv, sizeof *b->normals);
    uint32_t v = 0, t = 0;
    for (int i = 0; i < s->nobjects; i++) {
        const struct scene_object *o = &s->objects[i];
        mat4 inv;
        if (o->shape == SCENE_TRIANGLE) {
            for (int k = 0; k < 3; k++)
                b->pos[v + k] = xform_point(o->world_from_object, o->p[k]);
            int flip = xform_det3(o->world_from_object) < 0.0;
            b->tris[3 * t] = v;
            b->tris[3 * t + 1] = v + (flip ? 2 : 1);
            b->tris[3 * t + 2] = v + (flip ? 1 : 2);
            b->tri_owner[t] = s_owner(o, i) & ~ACCEL_OWNER_SMOOTH;
            v += 3, t += 1;
            continue;
        }
        if (o->shape != SCENE_MESH || !baked[o->mesh])
            continue;
        const struct mesh *m = s->meshes[o->mesh];
        int identity = xform_is_identity(o->world_from_object);
        int flip = xform_det3(o->world_from_object) < 0.0;
        if (!identity && xform_invert(o->world_from_object, &inv) != 0)
            inv = xform_identity(); /* unreachable: checked by the loader */
        for (uint32_t k = 0; k < m->nverts; k++)
            b->pos[v + k] = identity ? m->pos[k] : xform_point(o->world_from_object, m->pos[k]);
        if (o->smooth && m->normals)
            for (uint32_t k = 0; k < m->nverts; k++)
                b->normals[v + k] =
                    identity ? m->normals[k] : vec3_normalize(xform_normal(inv, m->normals[k]));
        uint32_t owner = s_owner(o, i);
        for (uint32_t k = 0; k < m->ntris; k++) {
            const uint32_t *src = &m->tris[3 * (size_t)k];
            uint32_t *dst = &b->tris[3 * (size_t)(t + k)];
            /* a mirroring transform reverses the winding; swap two corners so
             * the baked face normal still points to the same side */
            dst[0] = v + src[0];
            dst[1] = v + src[flip ? 2 : 1];
            dst[2] = v + src[flip ? 1 : 2];
            b->tri_owner[t + k] = owner;
        }
        v += m->nverts;
        t += m->ntris;
    }
    return b;
}

/* The bake cache key: every input of s_bake, in s_bake's order. */
static void s_bake_key(struct scene *s, const uint8_t *baked, const struct scene_bake_cache *bc,
                       uint8_t key[32])
{
    uint8_t *buf = NULL;
    size_t n = 0, cap = 0;
#define S_ADD(p, len)                         \
    do {                                      \
        if (n + (len) > cap) {                \
            cap = 2 * (n + (len)) + 256;      \
            buf = xreallocarray(buf, cap, 1); \
        }                                     \
        memcpy(buf + n, (p), (len));          \
        n += (len);                           \
    } while (0)
    const char tag[] = "tessera-bake-1";
    S_ADD(tag, sizeof tag);
    for (int i = 0; i < s->nobjects; i++) {
        const struct scene_object *o = &s->objects[i];
        int mesh = o->shape == SCENE_MESH && baked[o->mesh];
        if (o->shape != SCENE_TRIANGLE && !mesh)
            continue;
        uint32_t owner = s_owner(o, i);
        S_ADD(&owner, sizeof owner);
        S_ADD(&o->shape, sizeof o->shape);
        S_ADD(&o->world_from_object, sizeof o->world_from_object);
        if (mesh)
            S_ADD(mesh_content_key(s->meshes[o->mesh], bc->hash, bc->ctx), 32);
        else
            S_ADD(o->p, sizeof o->p);
    }
#undef S_ADD
    bc->hash(bc->ctx, buf, n, key);
    free(buf);
}

int scene_commit(struct scene *s, int nthreads, struct diag *d)
{
    if (s->committed)
        return 0;
    /* a commit that failed part-way may be retried: start from plain data */
    accel_destroy(&s->accel);
    mesh_destroy(&s->baked);
    for (int i = 0; i < s->nobjects; i++) {
        mat4 inv;
        if (xform_invert(s->objects[i].world_from_object, &inv) != 0)
            return diag_set(d, DIAG_EINPUT, NULL, 0,
                            "object %d (id %d) has a singular transformation", i, s->objects[i].id);
    }
    int *placements = xcalloc((size_t)s->nmeshes + 1, sizeof *placements);
    int *smooth = xcalloc((size_t)s->nmeshes + 1, sizeof *smooth);
    for (int i = 0; i < s->nobjects; i++) {
        const struct scene_object *o = &s->objects[i];
        if (o->shape == SCENE_MESH) {
            placements[o->mesh]++;
            smooth[o->mesh] |= o->smooth;
        }
    }
    for (int i = 0; i < s->nmeshes; i++)
        if (smooth[i] && placements[i])
            mesh_compute_normals(s->meshes[i]);

    memset(&s->stats, 0, sizeof s->stats);
    uint8_t *baked = xcalloc((size_t)s->nmeshes + 1, 1);
    s_choose_baked(s, placements, baked);
    uint8_t key[32];
    const struct scene_bake_cache *bc = s->bake_cache;
    if (bc) {
        s_bake_key(s, baked, bc, key);
        s->baked = bc->get(bc->ctx, key);
    }
    if (!s->baked) {
        s->baked = s_bake(s, baked);
        if (s->baked) {
            mesh_commit(s->baked, nthreads);
            if (bc)
                bc->put(bc->ctx, key, s->baked);
        }
    }
    uint32_t ninst = 0, nplanes = 0;
    for (int i = 0; i < s->nobjects; i++) {
        int sh = s->objects[i].shape;
        if (sh == SCENE_PLANE)
            nplanes++;
        else if (sh == SCENE_SPHERE || (sh == SCENE_MESH && !baked[s->objects[i].mesh]))
            ninst++;
    }
    struct accel_inst_desc *insts = xmallocarray((size_t)ninst + 1, sizeof *insts);
    struct accel_plane *planes = xmallocarray((size_t)nplanes + 1, sizeof *planes);
    uint32_t ni = 0, np = 0;
    if (s->baked) {
        insts[ni].kind = ACCEL_MESH;
        insts[ni].owner = 0;
        insts[ni].mesh = &s->baked->view;
        insts[ni].world_from_object = xform_identity();
        ni++;
        s->stats.unique_triangles += s->baked->ntris;
        s->stats.triangles += s->baked->ntris;
        s->stats.accel_bytes += bvh_bytes(s->baked->bvh);
        s->stats.mesh_bytes += mesh_bytes(s->baked);
    }
    for (int i = 0; i < s->nmeshes; i++)
        if (placements[i] > 0 && !baked[i]) {
            mesh_commit(s->meshes[i], nthreads);
            s->stats.unique_triangles += s->meshes[i]->ntris;
            s->stats.accel_bytes += bvh_bytes(s->meshes[i]->bvh);
            s->stats.mesh_bytes += mesh_bytes(s->meshes[i]);
        }
    for (int i = 0; i < s->nobjects; i++) {
        const struct scene_object *o = &s->objects[i];
        if (o->shape == SCENE_MESH && !baked[o->mesh]) {
            insts[ni].kind = ACCEL_MESH;
            insts[ni].owner = s_owner(o, i);
            insts[ni].mesh = &s->meshes[o->mesh]->view;
            insts[ni].world_from_object = o->world_from_object;
            s->stats.triangles += s->meshes[o->mesh]->ntris;
            ni++;
        } else if (o->shape == SCENE_SPHERE) {
            insts[ni].kind = ACCEL_SPHERE;
            insts[ni].owner = (uint32_t)i;
            insts[ni].mesh = NULL;
            mat4 local = xform_mul(xform_translate(o->p[0].x, o->p[0].y, o->p[0].z),
                                   xform_scale(o->radius, o->radius, o->radius));
            insts[ni].world_from_object = xform_mul(o->world_from_object, local);
            ni++;
        } else if (o->shape == SCENE_PLANE) {
            mat4 inv;
            if (xform_invert(o->world_from_object, &inv) != 0)
                inv = xform_identity();
            planes[np].point = xform_point(o->world_from_object, o->p[0]);
            planes[np].normal = vec3_normalize(xform_normal(inv, o->normal));
            planes[np].owner = (uint32_t)i;
            np++;
        }
    }
    uint32_t bad = 0;
    s->accel = accel_new(insts, ni, planes, np, nthreads, &bad);
    free(insts);
    free(planes);
    free(placements);
    free(smooth);
    free(baked);
    if (!s->accel)
        return diag_set(d, DIAG_EINPUT, NULL, 0, "an object has a singular transformation");
    s->stats.instances = ni;
    s->stats.accel_bytes += accel_bytes(s->accel);
    s->committed = 1;
    return 0;
}
