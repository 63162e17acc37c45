/* tests/test_scene.c: scene_commit on scenes built through the scene_add_* API: what is baked
 * into the one world-space mesh and what stays an instance, winding and normals under
 * mirroring transforms, statistics, ray queries that find the right object, and the
 * lifecycle (commit twice, destroy NULL, references to shared meshes). */
#include <stdint.h>

#include "core/scene.h"
#include "core/xform.h"
#include "tests/test.h"

#define CHECK_V3(v, X, Y, Z, tol)     \
    do {                              \
        vec3 v_ = (v);                \
        CHECK_NEAR(v_.x, (X), (tol)); \
        CHECK_NEAR(v_.y, (Y), (tol)); \
        CHECK_NEAR(v_.z, (Z), (tol)); \
    } while (0)

/* ---------------------------------------------------------------- building scenes */

static struct mesh *s_mesh(const float *pos, uint32_t nv, const uint32_t *tris, uint32_t nt)
{
    struct mesh *m = mesh_new(nv, nt);
    for (uint32_t i = 0; i < nv; i++)
        m->pos[i] = vec3_make(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]);
    memcpy(m->tris, tris, 3 * sizeof *tris * nt);
    return m;
}

/* One counter-clockwise triangle in z = 0, face normal +z. */
static struct mesh *s_tri(void)
{
    static const float p[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    static const uint32_t t[] = {0, 1, 2};
    return s_mesh(p, 3, t, 1);
}

/* The square [-1,1]^2 in z = 0 as two triangles, normal +z. */
static struct mesh *s_square(void)
{
    static const float p[] = {-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0};
    static const uint32_t t[] = {0, 1, 2, 0, 2, 3};
    return s_mesh(p, 4, t, 2);
}

/* A tent: two triangles folded along the edge x = 0 (vertices 0 and 1), both facing +z-ish,
 * so the vertex normals on the ridge differ from either face normal. */
static struct mesh *s_tent(void)
{
    static const float p[] = {0, -1, 1, 0, 1, 1, -1, 0, 0, 1, 0, 0};
    static const uint32_t t[] = {2, 0, 1, 0, 3, 1};
    return s_mesh(p, 4, t, 2);
}

static int s_add_mesh_object(struct scene *s, int mesh, mat4 m, int smooth, int id)
{
    struct scene_object o;
    memset(&o, 0, sizeof o);
    o.shape = SCENE_MESH;
    o.id = id;
    o.mesh = mesh;
    o.smooth = smooth;
    o.world_from_object = m;
    return scene_add_object(s, &o);
}

static int s_add_triangle(struct scene *s, vec3 a, vec3 b, vec3 c, mat4 m, int id)
{
    struct scene_object o;
    memset(&o, 0, sizeof o);
    o.shape = SCENE_TRIANGLE;
    o.id = id;
    o.p[0] = a;
    o.p[1] = b;
    o.p[2] = c;
    o.world_from_object = m;
    return scene_add_object(s, &o);
}

static int s_add_sphere(struct scene *s, vec3 c, float r, mat4 m, int id)
{
    struct scene_object o;
    memset(&o, 0, sizeof o);
    o.shape = SCENE_SPHERE;
    o.id = id;
    o.p[0] = c;
    o.radius = r;
    o.world_from_object = m;
    return scene_add_object(s, &o);
}

static int s_add_plane(struct scene *s, vec3 p, vec3 n, mat4 m, int id)
{
    struct scene_object o;
    memset(&o, 0, sizeof o);
    o.shape = SCENE_PLANE;
    o.id = id;
    o.p[0] = p;
    o.normal = n;
    o.world_from_object = m;
    return scene_add_object(s, &o);
}

static struct scene *s_new_with_material(void)
{
    struct scene *s = scene_new();
    struct material mat;
    memset(&mat, 0, sizeof mat);
    mat.phong = 1;
    scene_add_material(s, &mat);
    return s;
}

static int s_commit(struct scene *s)
{
    struct diag d;
    diag_clear(&d);
    int rc = scene_commit(s, 2, &d);
    if (rc)
        fprintf(stderr, "  scene_commit: %d %s\n", rc, d.msg);
    return rc;
}

/* Closest hit of the ray o + t d; returns 1 and fills *surf on a hit. */
static int s_trace(const struct scene *s, vec3 o, vec3 d, int flags, float *t,
                   struct accel_surface *surf)
{
    ray r;
    r.o = o;
    r.d = d;
    r.tmin = 0.0f;
    r.tmax = INFINITY;
    struct hit h;
    if (!accel_intersect(s->accel, &r, flags, &h))
        return 0;
    *t = h.t;
    accel_surface_at(s->accel, &r, &h, surf);
    return 1;
}

/* Unit normal of the inverse-transpose map of object normal n by m. */
static vec3 s_world_normal(mat4 m, vec3 n)
{
    mat4 inv;
    if (xform_invert(m, &inv) != 0)
        abort();
    return vec3_normalize(xform_normal(inv, n));
}

/* Unit geometric normal cross(e1, e2) of triangle k of mesh m. */
static vec3 s_face_normal(const struct mesh *m, uint32_t k)
{
    const uint32_t *t = &m->tris[3 * (size_t)k];
    vec3 a = m->pos[t[0]], b = m->pos[t[1]], c = m->pos[t[2]];
    return vec3_normalize(vec3_cross(vec3_sub(b, a), vec3_sub(c, a)));
}

/* A mirroring transform (det < 0) with rotation, non-uniform scale and translation. */
static mat4 s_mirroring(void)
{
    return xform_mul(xform_translate(1, 2, 3),
                     xform_mul(xform_rotate(30, 1, 0.5, 0), xform_scale(-1, 2, 0.5)));
}

/* ================================================================ construction */

TEST_NO_LEAK(scene_new_has_format_defaults)
{
    struct scene *s = scene_new();
    REQUIRE(s);
    CHECK(s->shadow_eps == 1e-3f);
    CHECK(s->isect_eps == 1e-6f);
    CHECK_INT(s->max_depth, SCENE_DEFAULT_MAX_DEPTH);
    CHECK_V3(s->background, 0, 0, 0, 0);
    CHECK_V3(s->ambient, 0, 0, 0, 0);
    CHECK_INT(s->ncameras + s->nlights + s->nmaterials + s->nmeshes + s->nobjects, 0);
    CHECK(s->accel == NULL && s->baked == NULL);
    CHECK_INT(s->committed, 0);
    scene_destroy(&s);
    CHECK(s == NULL);
}

TEST_NO_LEAK(adders_return_consecutive_indices_and_copy)
{
    struct scene *s = scene_new();
    struct camera c;
    memset(&c, 0, sizeof c);
    struct scene_light l = {7, {1, 2, 3}, {4, 5, 6}};
    struct material m;
    memset(&m, 0, sizeof m);
    for (int i = 0; i < 9; i++) {
        c.id = 100 + i;
        m.id = 200 + i;
        l.id = 300 + i;
        CHECK_INT(scene_add_camera(s, &c), i);
        CHECK_INT(scene_add_light(s, &l), i);
        CHECK_INT(scene_add_material(s, &m), i);
        CHECK_INT(scene_add_mesh(s, s_tri()), i);
        CHECK_INT(s_add_mesh_object(s, i, xform_identity(), 0, 400 + i), i);
    }
    c.id = m.id = l.id = -1; /* the scene holds copies */
    for (int i = 0; i < 9; i++) {
        CHECK_INT(s->cameras[i].id, 100 + i);
        CHECK_INT(s->materials[i].id, 200 + i);
        CHECK_INT(s->lights[i].id, 300 + i);
        CHECK_INT(s->objects[i].id, 400 + i);
        CHECK_INT(s->objects[i].mesh, i);
    }
    CHECK_V3(s->lights[8].pos, 1, 2, 3, 0);
    scene_destroy(&s);
}

/* ================================================================ baking */

TEST_NO_LEAK(mesh_placed_once_is_baked_in_world_space)
{
    struct scene *s = s_new_with_material();
    int mi = scene_add_mesh(s, s_tri());
    mat4 m = xform_mul(xform_translate(10, 0, -5), xform_scale(2, 3, 4));
    int oi = s_add_mesh_object(s, mi, m, 0, 1);
    REQUIRE(s_commit(s) == 0);
    REQUIRE(s->baked);
    CHECK_INT(s->baked->nverts, 3);
    CHECK_INT(s->baked->ntris, 1);
    /* every corner of the object-space triangle, placed by M */
    const struct mesh *src = s->meshes[mi];
    for (int k = 0; k < 3; k++) {
        vec3 want = xform_point(m, src->pos[src->tris[k]]);
        vec3 got = s->baked->pos[s->baked->tris[k]];
        CHECK_V3(got, want.x, want.y, want.z, 1e-5);
    }
    CHECK_V3(s->baked->pos[s->baked->tris[1]], 12, 0, -5, 1e-5);
    REQUIRE(s->baked->tri_owner);
    CHECK_INT(s->baked->tri_owner[0], (uint32_t)oi);
    /* the source mesh stays in object space */
    CHECK_V3(src->pos[1], 1, 0, 0, 0);
    CHECK_INT(s->stats.instances, 1);
    CHECK_INT(s->stats.triangles, 1);
    CHECK_INT(s->stats.unique_triangles, 1);
    CHECK_INT(s->committed, 1);
    scene_destroy(&s);
}

TEST_NO_LEAK(loose_triangle_is_baked_in_world_space)
{
    struct scene *s = s_new_with_material();
    mat4 m = xform_translate(0, 0, -3);
    int oi = s_add_triangle(s, vec3_make(0, 0, 0), vec3_make(1, 0, 0), vec3_make(0, 1, 0), m, 4);
    REQUIRE(s_commit(s) == 0);
    REQUIRE(s->baked);
    CHECK_INT(s->baked->ntris, 1);
    CHECK_V3(s->baked->pos[s->baked->tris[0]], 0, 0, -3, 1e-6);
    CHECK_V3(s->baked->pos[s->baked->tris[1]], 1, 0, -3, 1e-6);
    CHECK_V3(s->baked->pos[s->baked->tris[2]], 0, 1, -3, 1e-6);
    CHECK_INT(s->baked->tri_owner[0], (uint32_t)oi);
    CHECK_INT(s->stats.instances, 1);
    scene_destroy(&s);
}

TEST_NO_LEAK(mesh_placed_twice_is_instanced_not_baked)
{
    struct scene *s = s_new_with_material();
    s->bake_budget = 0; /* keep multiply-placed meshes instanced */
    int mi = scene_add_mesh(s, s_square());
    s_add_mesh_object(s, mi, xform_translate(-3, 0, 0), 0, 1);
    s_add_mesh_object(s, mi, xform_translate(3, 0, 0), 0, 2);
    REQUIRE(s_commit(s) == 0);
    CHECK(s->baked == NULL);
    CHECK_INT(s->stats.instances, 2);
    CHECK_INT(s->stats.triangles, 4);
    CHECK_INT(s->stats.unique_triangles, 2);
    CHECK(s->meshes[mi]->bvh != NULL); /* committed once, shared by both */
    /* the mesh itself stays in object space */
    CHECK_V3(s->meshes[mi]->pos[0], -1, -1, 0, 0);
    scene_destroy(&s);
}

/* Within the bake budget, every placement of a multiply-placed mesh is baked
 * into the world-space mesh (one BVH), and nothing is instanced. */
TEST_NO_LEAK(mesh_placed_twice_is_baked_within_budget)
{
    struct scene *s = s_new_with_material();
    int mi = scene_add_mesh(s, s_square());
    s_add_mesh_object(s, mi, xform_translate(-3, 0, 0), 0, 1);
    s_add_mesh_object(s, mi, xform_translate(3, 0, 0), 0, 2);
    REQUIRE(s_commit(s) == 0);
    REQUIRE(s->baked != NULL);
    CHECK_INT(s->baked->ntris, 4);
    CHECK_INT(s->stats.instances, 1);
    CHECK_INT(s->stats.triangles, 4);
    CHECK(s->meshes[mi]->bvh == NULL); /* the object-space mesh needs no BVH of its own */
    /* each copy at its own place: baked x spans both translations */
    float lo = INFINITY, hi = -INFINITY;
    for (uint32_t i = 0; i < s->baked->nverts; i++) {
        lo = fminf(lo, s->baked->pos[i].x);
        hi = fmaxf(hi, s->baked->pos[i].x);
    }
    CHECK_NEAR(lo, -4, 1e-6);
    CHECK_NEAR(hi, 4, 1e-6);
    /* one unit over the budget: the second placement stays instanced */
    struct scene *t = s_new_with_material();
    t->bake_budget = 3;
    int mj = scene_add_mesh(t, s_square());
    s_add_mesh_object(t, mj, xform_translate(-3, 0, 0), 0, 1);
    s_add_mesh_object(t, mj, xform_translate(3, 0, 0), 0, 2);
    REQUIRE(s_commit(t) == 0);
    CHECK(t->baked == NULL);
    CHECK_INT(t->stats.instances, 2);
    scene_destroy(&s);
    scene_destroy(&t);
}

/* stats.triangles counts every placement; unique_triangles what is stored. */
TEST_NO_LEAK(stats_count_every_placement)
{
    struct scene *s = s_new_with_material();
    s->bake_budget = 0; /* keep multiply-placed meshes instanced */
    int once = scene_add_mesh(s, s_square());
    int twice = scene_add_mesh(s, s_tent());
    int thrice = scene_add_mesh(s, s_tri());
    scene_add_mesh(s, s_square()); /* never placed */
    s_add_mesh_object(s, once, xform_translate(0, 0, -5), 0, 1);
    s_add_mesh_object(s, twice, xform_translate(5, 0, 0), 0, 2);
    s_add_mesh_object(s, twice, xform_translate(-5, 0, 0), 1, 3);
    for (int i = 0; i < 3; i++)
        s_add_mesh_object(s, thrice, xform_translate(0, 5.0 * i, 0), 0, 4 + i);
    s_add_triangle(s, vec3_make(0, 0, 1), vec3_make(1, 0, 1), vec3_make(0, 1, 1), xform_identity(),
                   7);
    s_add_sphere(s, vec3_make(0, 0, -20), 1, xform_identity(), 8);
    s_add_plane(s, vec3_make(0, -10, 0), vec3_make(0, 1, 0), xform_identity(), 9);
    REQUIRE(s_commit(s) == 0);
    REQUIRE(s->baked);
    CHECK_INT(s->baked->ntris, 2 + 1);
    /* baked mesh + 2 tent placements + 3 triangle placements + the sphere; planes are not */
    CHECK_INT(s->stats.instances, 1 + 2 + 3 + 1);
    CHECK_INT(s->stats.triangles, 3 + 2 * 2 + 3 * 1);
    CHECK_INT(s->stats.unique_triangles, 3 + 2 + 1);
    CHECK(s->stats.accel_bytes > 0);
    CHECK(s->stats.mesh_bytes > 0);
    scene_destroy(&s);
}

/* A mirroring transform (det < 0) reverses the winding of transformed corners; the baked face
 * normal cross(e1, e2) must still point where the inverse transpose sends the object normal. */
TEST_NO_LEAK(baked_winding_stays_outward_under_mirroring)
{
    mat4 ms[2] = {s_mirroring(), xform_mul(xform_translate(0, 1, 0), xform_rotate(50, 0, 1, 1))};
    CHECK(xform_det3(ms[0]) < 0);
    CHECK(xform_det3(ms[1]) > 0);
    for (int k = 0; k < 2; k++) {
        struct scene *s = s_new_with_material();
        int mi = scene_add_mesh(s, s_tri());
        s_add_mesh_object(s, mi, ms[k], 0, 1);
        s_add_triangle(s, vec3_make(0, 0, 0), vec3_make(1, 0, 0), vec3_make(0, 1, 0), ms[k], 2);
        REQUIRE(s_commit(s) == 0);
        REQUIRE(s->baked && s->baked->ntris == 2);
        vec3 want = s_world_normal(ms[k], vec3_make(0, 0, 1));
        for (uint32_t t = 0; t < 2; t++) {
            float c = vec3_dot(s_face_normal(s->baked, t), want);
            if (!(c > 0.9999f)) {
                fprintf(stderr, "  det %s, baked triangle %u: cos to the outward normal %g\n",
                        k ? "> 0" : "< 0", t, c);
                test_failures_in_this_test++;
            }
        }
        /* the query agrees: the surface normal is outward, and culling keeps the front */
        vec3 centre = xform_point(ms[k], vec3_make(0.25f, 0.25f, 0));
        vec3 from = vec3_madd(centre, want, 3.0f);
        float t = 0;
        struct accel_surface surf;
        CHECK(s_trace(s, from, vec3_neg(want), ACCEL_CULL_BACK, &t, &surf));
        CHECK_NEAR(t, 3, 1e-4);
        CHECK(vec3_dot(surf.ng, want) > 0.9999f);
        CHECK(!s_trace(s, vec3_madd(centre, want, -3.0f), want, ACCEL_CULL_BACK, &t, &surf));
        scene_destroy(&s);
    }
}

/* Vertex normals of a smooth mesh baked under a mirroring transform follow the inverse
 * transpose too (same side as the baked faces). */
TEST_NO_LEAK(baked_smooth_normals_follow_inverse_transpose)
{
    mat4 ms[2] = {s_mirroring(), xform_scale(1, 3, 0.5)};
    for (int k = 0; k < 2; k++) {
        struct scene *s = s_new_with_material();
        int mi = scene_add_mesh(s, s_tent());
        s_add_mesh_object(s, mi, ms[k], 1, 1);
        REQUIRE(s_commit(s) == 0);
        REQUIRE(s->baked && s->baked->normals);
        const struct mesh *src = s->meshes[mi];
        REQUIRE(src->normals);
        for (uint32_t v = 0; v < 4; v++) {
            vec3 want = s_world_normal(ms[k], src->normals[v]);
            CHECK_V3(s->baked->normals[v], want.x, want.y, want.z, 1e-5);
        }
        for (uint32_t t = 0; t < 2; t++) {
            const uint32_t *tri = &s->baked->tris[3 * t];
            vec3 fn = s_face_normal(s->baked, t);
            for (int c = 0; c < 3; c++)
                CHECK(vec3_dot(fn, s->baked->normals[tri[c]]) > 0.0f);
        }
        scene_destroy(&s);
    }
}

/* ================================================================ normals */

TEST_NO_LEAK(smooth_objects_get_vertex_normals)
{
    /* placed once (baked) and placed twice (instanced): both get normals */
    struct scene *s = s_new_with_material();
    int once = scene_add_mesh(s, s_tent());
    int twice = scene_add_mesh(s, s_tent());
    int flat = scene_add_mesh(s, s_tent());
    s_add_mesh_object(s, once, xform_translate(0, 0, -10), 1, 1);
    s_add_mesh_object(s, twice, xform_translate(-5, 0, -10), 1, 2);
    s_add_mesh_object(s, twice, xform_translate(5, 0, -10), 1, 3);
    s_add_mesh_object(s, flat, xform_translate(0, 5, -10), 0, 4);
    REQUIRE(s_commit(s) == 0);
    REQUIRE(s->meshes[once]->normals && s->meshes[twice]->normals);
    CHECK(s->meshes[flat]->normals == NULL);
    REQUIRE(s->baked && s->baked->normals);
    /* a ridge vertex: the normalised sum of the two (equal-area) face normals, (0, 0, 1) */
    const struct mesh *m = s->meshes[twice];
    CHECK_V3(m->normals[0], 0, 0, 1, 1e-6);
    CHECK_V3(m->normals[1], 0, 0, 1, 1e-6);
    /* the eave vertices have only their own face's normal */
    CHECK_V3(m->normals[2], -1 / sqrt(2.0), 0, 1 / sqrt(2.0), 1e-6);

    /* shading normals: interpolated near the ridge for smooth objects, the face normal else */
    static const float xs[] = {0, -5, 5, 0};
    static const float ys[] = {0, 0, 0, 5};
    for (int i = 0; i < 4; i++) {
        float t = 0;
        struct accel_surface surf;
        vec3 o = vec3_make(xs[i] + 0.05f, ys[i] + 0.1f, 0);
        REQUIRE(s_trace(s, o, vec3_make(0, 0, -1), 0, &t, &surf));
        CHECK_INT(surf.owner, (uint32_t)i);
        CHECK_V3(surf.ng, 1 / sqrt(2.0), 0, 1 / sqrt(2.0), 1e-5);
        if (i < 3)
            CHECK(surf.ns.z > 0.99f); /* close to the ridge normal (0, 0, 1) */
        else
            CHECK_V3(surf.ns, surf.ng.x, surf.ng.y, surf.ng.z, 1e-6);
    }
    scene_destroy(&s);
}

/* ================================================================ queries */

/* Every kind of placement answers for its own object index. */
TEST_NO_LEAK(committed_scene_queries_hit_the_right_object)
{
    struct scene *s = s_new_with_material();
    int sq = scene_add_mesh(s, s_square());
    int tri = scene_add_mesh(s, s_tri());
    int o_sq = s_add_mesh_object(s, sq, xform_translate(0, 0, -5), 0, 1);    /* baked */
    int o_t1 = s_add_mesh_object(s, tri, xform_translate(10, 0, -6), 0, 2);  /* inst */
    int o_t2 = s_add_mesh_object(s, tri, xform_translate(-10, 0, -7), 0, 3); /* inst */
    int o_lt = s_add_triangle(s, vec3_make(0, 10, 0), vec3_make(1, 10, 0), vec3_make(0, 11, 0),
                              xform_translate(0, 0, -8), 4);                       /* baked */
    int o_sp = s_add_sphere(s, vec3_make(20, 0, 0), 2, xform_scale(1, 1, 0.5), 5); /* ellipsoid */
    int o_pl = s_add_plane(s, vec3_make(0, -3, 0), vec3_make(1, 1, 0), xform_scale(2, 1, 1), 6);
    int o_sq2 = s_add_mesh_object(s, scene_add_mesh(s, s_square()), xform_translate(0, -20, -9), 1,
                                  7); /* a second baked mesh, smooth */
    REQUIRE(s_commit(s) == 0);

    static const struct {
        float ox, oy, oz, dx, dy, dz;
        float t;
    } rays[] = {
        {0.5f, 0.5f, 0, 0, 0, -1, 5},   /* square */
        {10.2f, 0.2f, 0, 0, 0, -1, 6},  /* first triangle instance */
        {-9.8f, 0.2f, 0, 0, 0, -1, 7},  /* second triangle instance */
        {0.2f, 10.2f, 0, 0, 0, -1, 8},  /* loose triangle */
        {20, 0, 10, 0, 0, -1, 9},       /* ellipsoid: z radius 2 * 0.5 = 1 */
        {0, 5, 0, 0, -1, 0, 0},         /* plane (t computed below) */
        {0.5f, -19.5f, 0, 0, 0, -1, 9}, /* second baked square */
    };
    const int owner[] = {o_sq, o_t1, o_t2, o_lt, o_sp, o_pl, o_sq2};
    /* plane: world normal from (M^-1)^T (1,1,0) = (0.5, 1, 0); through (0,-3,0) under x*2
     * it still contains (0,-3,0). The ray x = 0 meets it at y = -3: t = 8. */
    for (size_t i = 0; i < sizeof rays / sizeof rays[0]; i++) {
        float t = 0;
        struct accel_surface surf;
        vec3 o = vec3_make(rays[i].ox, rays[i].oy, rays[i].oz);
        vec3 d = vec3_make(rays[i].dx, rays[i].dy, rays[i].dz);
        int hit = s_trace(s, o, d, 0, &t, &surf);
        if (!hit || surf.owner != (uint32_t)owner[i]) {
            fprintf(stderr, "  ray %zu: hit %d owner %u, want owner %d\n", i, hit,
                    hit ? surf.owner : 0u, owner[i]);
            test_failures_in_this_test++;
            continue;
        }
        float want_t = i == 5 ? 8.0f : rays[i].t;
        CHECK_NEAR(t, want_t, 1e-4);
        if (i == 5) {
            vec3 n = vec3_normalize(vec3_make(0.5f, 1, 0));
            CHECK(fabsf(vec3_dot(surf.ng, n)) > 0.9999f);
        }
        if (i == 4)
            CHECK_V3(surf.ng, 0, 0, 1, 1e-4);
    }
    /* and a miss */
    float t;
    struct accel_surface surf;
    CHECK(!s_trace(s, vec3_make(50, 50, 0), vec3_make(0, 0, 1), 0, &t, &surf));
    scene_destroy(&s);
}

/* An instance placed by a mirroring transform: its surface normal is the inverse transpose of
 * the object normal, and culling keeps the side that normal faces. */
TEST_NO_LEAK(mirrored_instance_normal_follows_inverse_transpose)
{
    struct scene *s = s_new_with_material();
    s->bake_budget = 0; /* keep multiply-placed meshes instanced */
    int mi = scene_add_mesh(s, s_tri());
    mat4 m = s_mirroring();
    s_add_mesh_object(s, mi, m, 0, 1);
    s_add_mesh_object(s, mi, xform_translate(100, 0, 0), 0, 2);
    REQUIRE(s_commit(s) == 0);
    CHECK(s->baked == NULL);
    vec3 want = s_world_normal(m, vec3_make(0, 0, 1));
    vec3 centre = xform_point(m, vec3_make(0.25f, 0.25f, 0));
    float t = 0;
    struct accel_surface surf;
    REQUIRE(s_trace(s, vec3_madd(centre, want, 2.0f), vec3_neg(want), ACCEL_CULL_BACK, &t, &surf));
    CHECK_INT(surf.owner, 0);
    CHECK_NEAR(t, 2, 1e-4);
    CHECK(vec3_dot(surf.ng, want) > 0.9999f);
    CHECK(!s_trace(s, vec3_madd(centre, want, -2.0f), want, ACCEL_CULL_BACK, &t, &surf));
    scene_destroy(&s);
}

TEST_NO_LEAK(empty_scene_commits_and_misses)
{
    struct scene *s = s_new_with_material();
    REQUIRE(s_commit(s) == 0);
    CHECK(s->baked == NULL);
    CHECK_INT(s->stats.instances, 0);
    CHECK_INT(s->stats.triangles, 0);
    REQUIRE(s->accel);
    float t;
    struct accel_surface surf;
    CHECK(!s_trace(s, vec3_make(0, 0, 0), vec3_make(0, 0, -1), 0, &t, &surf));
    scene_destroy(&s);

    /* an unplaced mesh is neither baked nor committed */
    s = s_new_with_material();
    int mi = scene_add_mesh(s, s_tri());
    REQUIRE(s_commit(s) == 0);
    CHECK(s->baked == NULL);
    CHECK(s->meshes[mi]->bvh == NULL);
    scene_destroy(&s);
}

/* ================================================================ lifecycle */

TEST_NO_LEAK(commit_twice_is_harmless)
{
    struct scene *s = s_new_with_material();
    int mi = scene_add_mesh(s, s_square());
    s_add_mesh_object(s, mi, xform_translate(0, 0, -5), 0, 1);
    int inst = scene_add_mesh(s, s_tri());
    s_add_mesh_object(s, inst, xform_translate(5, 0, -5), 0, 2);
    s_add_mesh_object(s, inst, xform_translate(-5, 0, -5), 0, 3);
    REQUIRE(s_commit(s) == 0);
    const struct accel *a = s->accel;
    const struct mesh *baked = s->baked;
    struct scene_stats st = s->stats;
    CHECK_INT(s_commit(s), 0);
    CHECK(s->accel == a);
    CHECK(s->baked == baked);
    CHECK(memcmp(&st, &s->stats, sizeof st) == 0);
    float t = 0;
    struct accel_surface surf;
    CHECK(s_trace(s, vec3_make(0.5f, 0.5f, 0), vec3_make(0, 0, -1), 0, &t, &surf));
    CHECK_NEAR(t, 5, 1e-5);
    CHECK_INT(surf.owner, 0);
    scene_destroy(&s);
}

TEST_NO_LEAK(destroy_is_safe_on_null)
{
    scene_destroy(NULL);
    struct scene *s = NULL;
    scene_destroy(&s);
    CHECK(s == NULL);
    s = scene_new();
    scene_destroy(&s);
    CHECK(s == NULL);
    scene_destroy(&s);
    CHECK(s == NULL);
}

/* scene_add_mesh takes the caller's reference; destroying the scene drops exactly it, so a
 * mesh shared with another holder (a worker's cache) survives. */
TEST_NO_LEAK(scene_releases_exactly_its_mesh_references)
{
    struct mesh *m = s_square();
    struct scene *a = s_new_with_material(), *b = s_new_with_material();
    int ia = scene_add_mesh(a, mesh_retain(m));
    int ib = scene_add_mesh(b, mesh_retain(m));
    CHECK_INT(m->refs, 3);
    /* placed once in a (baked), twice in b (instanced) */
    s_add_mesh_object(a, ia, xform_identity(), 1, 1);
    s_add_mesh_object(b, ib, xform_translate(-2, 0, 0), 0, 1);
    s_add_mesh_object(b, ib, xform_translate(2, 0, 0), 0, 2);
    REQUIRE(s_commit(a) == 0);
    REQUIRE(s_commit(b) == 0);
    scene_destroy(&a);
    CHECK_INT(m->refs, 2);
    float t = 0;
    struct accel_surface surf;
    CHECK(s_trace(b, vec3_make(2.5f, 0.5f, 3), vec3_make(0, 0, -1), 0, &t, &surf));
    CHECK_INT(surf.owner, 1);
    scene_destroy(&b);
    CHECK_INT(m->refs, 1);
    mesh_destroy(&m);
    CHECK(m == NULL);

    /* never committed: destroy still frees the meshes (the leak check sees it) */
    struct scene *c = scene_new();
    scene_add_mesh(c, s_tri());
    s_add_mesh_object(c, 0, xform_identity(), 0, 1);
    scene_destroy(&c);
}

/* A singular instance transform makes commit fail with a diagnostic; the scene can still be
 * destroyed without leaks. */
TEST_NO_LEAK(singular_instance_transform_fails_commit)
{
    struct scene *s = s_new_with_material();
    int mi = scene_add_mesh(s, s_tri());
    s_add_mesh_object(s, mi, xform_identity(), 0, 1);
    s_add_mesh_object(s, mi, xform_scale(0, 1, 1), 0, 2);
    s_add_triangle(s, vec3_make(0, 0, 0), vec3_make(1, 0, 0), vec3_make(0, 1, 0), xform_identity(),
                   3);
    struct diag d;
    diag_clear(&d);
    int rc = scene_commit(s, 1, &d);
    CHECK(rc < 0);
    CHECK_INT(d.code, rc);
    CHECK_CONTAINS(d.msg, "singular");
    CHECK_INT(s->committed, 0);
    scene_destroy(&s);
}

TEST_MAIN(RUN(scene_new_has_format_defaults); RUN(adders_return_consecutive_indices_and_copy);
          RUN(mesh_placed_once_is_baked_in_world_space);
          RUN(loose_triangle_is_baked_in_world_space);
          RUN(mesh_placed_twice_is_instanced_not_baked);
          RUN(mesh_placed_twice_is_baked_within_budget); RUN(stats_count_every_placement);
          RUN(baked_winding_stays_outward_under_mirroring);
          RUN(baked_smooth_normals_follow_inverse_transpose);
          RUN(smooth_objects_get_vertex_normals); RUN(committed_scene_queries_hit_the_right_object);
          RUN(mirrored_instance_normal_follows_inverse_transpose);
          RUN(empty_scene_commits_and_misses); RUN(commit_twice_is_harmless);
          RUN(destroy_is_safe_on_null); RUN(scene_releases_exactly_its_mesh_references);
          RUN(singular_instance_transform_fails_commit))
