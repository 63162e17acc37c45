/* tests/test_scene_file.c: the XML scene loader against scenes written in memory, one test per
 * element and per quirk of docs/FORMAT.md (section numbers below are its own),
 * then hostile input: every error with its line and a message that names the element.
 *
 * Most tests wrap a small fragment into a minimal scene (a camera and Material 1, lines 1-3),
 * so a fragment's line k is line PRE_LINES + k of the document. PLY files come from a callback
 * that builds meshes in memory, keyed by the exact plyFile string. */
#include <stdarg.h>
#include <stdint.h>
#include <sys/resource.h>
#include <sys/stat.h>

#include "core/scene_file.h"
#include "core/xform.h"
#include "tests/test.h"

/* Sanitizers whose shadow memory needs far more address space than an rlimit allows. */
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define TEST_UNDER_SHADOW_SANITIZER 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(memory_sanitizer) || \
    __has_feature(thread_sanitizer)
#define TEST_UNDER_SHADOW_SANITIZER 1
#endif
#endif
#ifndef TEST_UNDER_SHADOW_SANITIZER
#define TEST_UNDER_SHADOW_SANITIZER 0
#endif

#define NELEM(a) (sizeof(a) / sizeof((a)[0]))

/* ---------------------------------------------------------------- building documents */

/* Concatenation of the strings up to NULL, malloc'd. */
static char *s_cat(const char *first, ...)
{
    va_list ap;
    size_t n = 0;
    va_start(ap, first);
    for (const char *p = first; p; p = va_arg(ap, const char *))
        n += strlen(p);
    va_end(ap);
    char *r = malloc(n + 1);
    if (!r)
        abort();
    char *w = r;
    va_start(ap, first);
    for (const char *p = first; p; p = va_arg(ap, const char *)) {
        size_t l = strlen(p);
        memcpy(w, p, l);
        w += l;
    }
    va_end(ap);
    *w = '\0';
    return r;
}

/* The lines before a fragment: <Scene>, the camera line, the material line. */
#define PRE_LINES 3
enum { W_NONE = 0, W_CAMERA = 1, W_MATERIAL = 2, W_BOTH = 3 };

static const char CAMERA_LINE[] =
    "<Cameras><Camera id=\"1\"><Position>0 0 0</Position><Gaze>0 0 -1</Gaze><Up>0 1 0</Up>"
    "<NearPlane>-1 1 -1 1</NearPlane><NearDistance>1</NearDistance>"
    "<ImageResolution>8 8</ImageResolution><ImageName>t.png</ImageName></Camera></Cameras>\n";
static const char MATERIAL_LINE[] =
    "<Materials><Material id=\"1\"><AmbientReflectance>0.1 0.1 0.1</AmbientReflectance>"
    "<DiffuseReflectance>0.5 0.5 0.5</DiffuseReflectance>"
    "<SpecularReflectance>0 0 0</SpecularReflectance></Material></Materials>\n";

static char *s_wrap(int flags, const char *frag)
{
    return s_cat("<Scene>\n", flags & W_CAMERA ? CAMERA_LINE : "<!-- no camera -->\n",
                 flags & W_MATERIAL ? MATERIAL_LINE : "<!-- no material -->\n", frag, "</Scene>\n",
                 (const char *)NULL);
}

/* A camera fragment, one child per line (fragment line 2 is <Camera>, children from line 3
 * in the order listed); the line holding <tag> becomes `repl` (an empty line for ""). */
static const char *const CAM_STD[] = {
    "<Cameras>\n",
    "  <Camera id=\"1\">\n",
    "    <Position>0 0 0</Position>\n",             /* 3 */
    "    <Gaze>0 0 -1</Gaze>\n",                    /* 4 */
    "    <Up>0 1 0</Up>\n",                         /* 5 */
    "    <NearPlane>-1 1 -1 1</NearPlane>\n",       /* 6 */
    "    <NearDistance>1</NearDistance>\n",         /* 7 */
    "    <ImageResolution>8 8</ImageResolution>\n", /* 8 */
    "    <ImageName>t.png</ImageName>\n",           /* 9 */
    "  </Camera>\n",
    "</Cameras>\n",
    NULL,
};
static const char *const CAM_LOOKAT[] = {
    "<Cameras>\n",
    "  <Camera id=\"1\" type=\"lookAt\">\n",
    "    <Position>0 0 0</Position>\n",             /* 3 */
    "    <GazePoint>0 0 -1</GazePoint>\n",          /* 4 */
    "    <Up>0 1 0</Up>\n",                         /* 5 */
    "    <FovY>45</FovY>\n",                        /* 6 */
    "    <NearDistance>1</NearDistance>\n",         /* 7 */
    "    <ImageResolution>8 8</ImageResolution>\n", /* 8 */
    "    <ImageName>t.png</ImageName>\n",           /* 9 */
    "  </Camera>\n",
    "</Cameras>\n",
    NULL,
};

static char *s_camera_frag(const char *const *lines, const char *tag, const char *repl)
{
    char open[64];
    snprintf(open, sizeof open, "<%s>", tag ? tag : "");
    char *r = s_cat("", (const char *)NULL);
    for (int i = 0; lines[i]; i++) {
        char *next;
        if (tag && strstr(lines[i], open))
            next = s_cat(r, repl, "\n", (const char *)NULL);
        else
            next = s_cat(r, lines[i], (const char *)NULL);
        free(r);
        r = next;
    }
    return r;
}

/* ---------------------------------------------------------------- PLY callback */

struct ply_lib {
    int calls;
    char last[512];         /* the last path asked for */
    struct mesh *last_mesh; /* the last mesh handed out (the scene owns it) */
};
static struct ply_lib g_lib;

static struct mesh *s_mesh_of(const float *pos, uint32_t nv, const uint32_t *tris, uint32_t nt)
{
    struct mesh *m = mesh_new(nv, nt);
    for (uint32_t i = 0; i < nv; i++)
        m->pos[i] = vec3_make(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]);
    memcpy(m->tris, tris, 3 * sizeof *tris * nt);
    return m;
}

static const float TRI_POS[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
static const uint32_t TRI_IDX[] = {0, 1, 2};
static const float QUAD_POS[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
static const uint32_t QUAD_IDX[] = {0, 1, 2, 0, 2, 3};

/* Meshes by the exact plyFile string; unknown names fail as a missing file does. */
static struct mesh *s_ply_cb(void *ctx, const char *path, struct diag *d)
{
    struct ply_lib *lib = ctx;
    lib->calls++;
    snprintf(lib->last, sizeof lib->last, "%s", path);
    struct mesh *m = NULL;
    if (!strcmp(path, "tri.ply") || !strcmp(path, "../windmill_smooth_ply_ply/mesh_1.ply"))
        m = s_mesh_of(TRI_POS, 3, TRI_IDX, 1);
    else if (!strcmp(path, "ply/quad.ply"))
        m = s_mesh_of(QUAD_POS, 4, QUAD_IDX, 2);
    else if (!strcmp(path, "bad.ply"))
        diag_set(d, DIAG_EINPUT, path, 7, "face 2 has vertex index 9, past the 3 vertices");
    else
        diag_set(d, DIAG_ENOENT, NULL, 0, "cannot open %s: No such file or directory", path);
    lib->last_mesh = m;
    return m;
}

/* ---------------------------------------------------------------- parsing and checking */

static struct scene *s_parse_doc(const char *xml, struct diag *d)
{
    diag_clear(d);
    return scene_file_parse(xml, strlen(xml), "t.xml", s_ply_cb, &g_lib, d);
}

static struct scene *s_parse_frag(int flags, const char *frag, struct diag *d)
{
    char *xml = s_wrap(flags, frag);
    struct scene *s = s_parse_doc(xml, d);
    free(xml);
    return s;
}

/* Parses and requires success, printing the diagnostic otherwise. */
static struct scene *s_ok_frag(int flags, const char *frag)
{
    struct diag d;
    struct scene *s = s_parse_frag(flags, frag, &d);
    if (!s)
        fprintf(stderr, "  unexpected error %d at %s:%d: %s\n  for fragment:\n%s\n", d.code, d.file,
                d.line, d.msg, frag);
    return s;
}

static struct scene *s_ok_doc(const char *xml)
{
    struct diag d;
    struct scene *s = s_parse_doc(xml, &d);
    if (!s)
        fprintf(stderr, "  unexpected error %d at %s:%d: %s\n  for document:\n%s\n", d.code, d.file,
                d.line, d.msg, xml);
    return s;
}

/* A parse that must fail with `code` at absolute line `line` (-1: any) in t.xml, the message
 * containing n1 and n2 (either may be NULL). */
static void s_expect_doc(const char *xml, int code, int line, const char *n1, const char *n2,
                         int at)
{
    struct diag d;
    struct scene *s = s_parse_doc(xml, &d);
    int bad = s != NULL || d.code != code || (line >= 0 && d.line != line) ||
              strcmp(d.file, "t.xml") != 0 || (n1 && !strstr(d.msg, n1)) ||
              (n2 && !strstr(d.msg, n2));
    if (bad) {
        fprintf(stderr,
                "  %s:%d: expected error %d at line %d containing \"%s\" and \"%s\"\n"
                "    got %s, code %d at %s:%d: %s\n  for document:\n%s\n",
                __FILE__, at, code, line, n1 ? n1 : "", n2 ? n2 : "", s ? "a scene" : "no scene",
                d.code, d.file, d.line, d.msg, xml);
        test_failures_in_this_test++;
    }
    scene_destroy(&s);
}

/* Same for a fragment; `frag_line` counts from the fragment's first line. */
static void s_expect_frag(int flags, const char *frag, int code, int frag_line, const char *n1,
                          const char *n2, int at)
{
    char *xml = s_wrap(flags, frag);
    s_expect_doc(xml, code, frag_line < 0 ? -1 : PRE_LINES + frag_line, n1, n2, at);
    free(xml);
}

#define EXPECT_DOC_ERROR(xml, code, line, n1, n2) s_expect_doc(xml, code, line, n1, n2, __LINE__)
#define EXPECT_ERROR(flags, frag, code, frag_line, n1, n2) \
    s_expect_frag(flags, frag, code, frag_line, n1, n2, __LINE__)

/* The nth object (0-based) with this shape and id, or NULL. */
static const struct scene_object *s_obj(const struct scene *s, int shape, int id, int nth)
{
    for (int i = 0; i < s->nobjects; i++)
        if (s->objects[i].shape == shape && s->objects[i].id == id && nth-- == 0)
            return &s->objects[i];
    return NULL;
}

/* File id of an object's material, or -1 when its index is out of range. */
static int s_mat_id(const struct scene *s, const struct scene_object *o)
{
    if (o->material < 0 || o->material >= s->nmaterials)
        return -1;
    return s->materials[o->material].id;
}

static const struct material *s_material(const struct scene *s, int id)
{
    for (int i = 0; i < s->nmaterials; i++)
        if (s->materials[i].id == id)
            return &s->materials[i];
    return NULL;
}

static void s_check_mat(mat4 m, const double want[16], int at)
{
    int bad = 0;
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++)
            bad |= !(fabs(m.m[i][j] - want[4 * i + j]) <= 1e-6);
    if (!bad)
        return;
    fprintf(stderr, "  %s:%d: matrix differs:\n", __FILE__, at);
    for (int i = 0; i < 4; i++)
        fprintf(stderr, "    got % 9.5f % 9.5f % 9.5f % 9.5f   want % 9.5f % 9.5f % 9.5f % 9.5f\n",
                m.m[i][0], m.m[i][1], m.m[i][2], m.m[i][3], want[4 * i], want[4 * i + 1],
                want[4 * i + 2], want[4 * i + 3]);
    test_failures_in_this_test++;
}

#define CHECK_MAT(m, ...)                       \
    do {                                        \
        const double want_[16] = {__VA_ARGS__}; \
        s_check_mat((m), want_, __LINE__);      \
    } while (0)

#define CHECK_V3(v, X, Y, Z, tol)     \
    do {                              \
        vec3 v_ = (v);                \
        CHECK_NEAR(v_.x, (X), (tol)); \
        CHECK_NEAR(v_.y, (Y), (tol)); \
        CHECK_NEAR(v_.z, (Z), (tol)); \
    } while (0)

#define IDENTITY 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1

/* ================================================================ §3 scene-level values */

TEST_NO_LEAK(scene_level_values_are_read)
{
    struct scene *s = s_ok_frag(W_BOTH, "<BackgroundColor>10 20 30.5</BackgroundColor>\n"
                                        "<ShadowRayEpsilon>1e-2</ShadowRayEpsilon>\n"
                                        "<IntersectionTestEpsilon>1e-5</IntersectionTestEpsilon>\n"
                                        "<MaxRecursionDepth>6</MaxRecursionDepth>\n");
    REQUIRE(s);
    CHECK_V3(s->background, 10, 20, 30.5, 0);
    CHECK(s->shadow_eps == 1e-2f);
    CHECK(s->isect_eps == 1e-5f);
    CHECK_INT(s->max_depth, 6);
    scene_destroy(&s);
}

TEST_NO_LEAK(scene_level_defaults_when_absent)
{
    struct scene *s = s_ok_frag(W_BOTH, "");
    REQUIRE(s);
    CHECK_V3(s->background, 0, 0, 0, 0);
    CHECK_V3(s->ambient, 0, 0, 0, 0);
    CHECK(s->shadow_eps == 1e-3f);
    CHECK(s->isect_eps == 1e-6f);
    CHECK_INT(s->max_depth, 6); /* the course's images bounce in such scenes */
    CHECK_INT(s->ncameras, 1);
    CHECK_INT(s->nlights, 0);
    CHECK_INT(s->nobjects, 0);
    scene_destroy(&s);
}

/* §2: hw1/inputs/spheres.xml has "<ImageResolution> 720 720 </ImageResolution>" and
 * "<ImageName> spheres.png </ImageName>"; every value is trimmed. */
TEST_NO_LEAK(values_with_whitespace_and_newlines_are_trimmed)
{
    struct scene *s = s_ok_frag(W_MATERIAL, "<Cameras>\n"
                                            "  <Camera id=\" 4 \">\n"
                                            "    <Position> 1 2 3 </Position>\n"
                                            "    <Gaze>\n      0 0 -1\n    </Gaze>\n"
                                            "    <Up>\t0 1 0\t</Up>\n"
                                            "    <NearPlane> -1 1 -1 1 </NearPlane>\n"
                                            "    <NearDistance>\n1\n</NearDistance>\n"
                                            "    <ImageResolution> 720 720 </ImageResolution>\n"
                                            "    <ImageName> spheres.png </ImageName>\n"
                                            "  </Camera>\n"
                                            "</Cameras>\n"
                                            "<BackgroundColor>\n  1\n  2 3  \n</BackgroundColor>\n"
                                            "<MaxRecursionDepth> 6 </MaxRecursionDepth>\n"
                                            "<ShadowRayEpsilon>\n\t1e-3\n</ShadowRayEpsilon>\n");
    REQUIRE(s);
    REQUIRE(s->ncameras == 1);
    const struct camera *c = &s->cameras[0];
    CHECK_INT(c->id, 4);
    CHECK_INT(c->width, 720);
    CHECK_INT(c->height, 720);
    CHECK(!strcmp(c->image_name, "spheres.png"));
    CHECK_V3(c->pos, 1, 2, 3, 0);
    CHECK_NEAR(c->dist, 1, 0);
    CHECK_V3(s->background, 1, 2, 3, 0);
    CHECK_INT(s->max_depth, 6);
    CHECK(s->shadow_eps == 1e-3f);
    scene_destroy(&s);

    s = s_ok_frag(W_MATERIAL, "<Cameras><Camera id=\"1\"><Position>0 0 0</Position>"
                              "<Gaze>0 0 -1</Gaze><Up>0 1 0</Up><NearPlane>-1 1 -1 1</NearPlane>"
                              "<NearDistance>1</NearDistance><ImageResolution>4 4</ImageResolution>"
                              "<ImageName>\n\t out.png \n</ImageName></Camera></Cameras>\n");
    REQUIRE(s);
    CHECK(!strcmp(s->cameras[0].image_name, "out.png"));
    scene_destroy(&s);
}

/* §2: order is not fixed: VertexData after Objects, Radius before Center, Transformations
 * after Objects and before Material inside an object, Materials and Cameras last. */
TEST_NO_LEAK(elements_in_any_order)
{
    static const char xml[] =
        "<Scene>\n"
        "  <Objects>\n"
        "    <Sphere id=\"1\"><Radius>2</Radius><Transformations>t1</Transformations>"
        "<Center>2</Center><Material>3</Material></Sphere>\n"
        "    <MeshInstance id=\"2\" baseMeshId=\"1\"><Transformations>t1</Transformations>"
        "<Material>3</Material></MeshInstance>\n"
        "    <Mesh id=\"1\"><Faces>1 2 3</Faces><Material>3</Material></Mesh>\n"
        "  </Objects>\n"
        "  <VertexData>0 0 0  1 0 0  0 1 0</VertexData>\n"
        "  <Transformations><Translation id=\"1\">0 0 -5</Translation></Transformations>\n"
        "  <Lights><PointLight id=\"1\"><Intensity>1 2 3</Intensity><Position>0 5 0</Position>"
        "</PointLight><AmbientLight>4 5 6</AmbientLight></Lights>\n"
        "  <Cameras><Camera id=\"1\"><ImageName>o.png</ImageName>"
        "<ImageResolution>4 2</ImageResolution><NearDistance>1</NearDistance>"
        "<NearPlane>-2 2 -1 1</NearPlane><Up>0 1 0</Up><Gaze>0 0 -1</Gaze>"
        "<Position>0 0 1</Position></Camera></Cameras>\n"
        "  <MaxRecursionDepth>2</MaxRecursionDepth>\n"
        "  <Materials><Material id=\"3\"><SpecularReflectance>0 0 0</SpecularReflectance>"
        "<DiffuseReflectance>1 1 1</DiffuseReflectance><AmbientReflectance>1 1 1"
        "</AmbientReflectance></Material></Materials>\n"
        "</Scene>\n";
    struct scene *s = s_ok_doc(xml);
    REQUIRE(s);
    const struct scene_object *sp = s_obj(s, SCENE_SPHERE, 1, 0);
    REQUIRE(sp);
    CHECK_V3(sp->p[0], 1, 0, 0, 0);
    CHECK_NEAR(sp->radius, 2, 0);
    CHECK_INT(s_mat_id(s, sp), 3);
    CHECK_MAT(sp->world_from_object, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, -5, 0, 0, 0, 1);
    const struct scene_object *me = s_obj(s, SCENE_MESH, 1, 0);
    const struct scene_object *in = s_obj(s, SCENE_MESH, 2, 0);
    REQUIRE(me && in);
    CHECK_INT(s_mat_id(s, me), 3);
    CHECK_INT(in->mesh, me->mesh);
    CHECK_MAT(in->world_from_object, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, -5, 0, 0, 0, 1);
    REQUIRE(s->nlights == 1);
    CHECK_V3(s->lights[0].pos, 0, 5, 0, 0);
    CHECK_V3(s->lights[0].intensity, 1, 2, 3, 0);
    CHECK_V3(s->ambient, 4, 5, 6, 0);
    REQUIRE(s->ncameras == 1);
    CHECK_V3(s->cameras[0].pos, 0, 0, 1, 0);
    CHECK_INT(s->cameras[0].width, 4);
    CHECK_NEAR(s->cameras[0].l, -2, 0);
    CHECK_INT(s->max_depth, 2);
    scene_destroy(&s);
}

/* §2: empty elements (<TexCoordData />) and elements of later homeworks are ignored. */
TEST_NO_LEAK(empty_and_unknown_elements_are_ignored)
{
    struct scene *s = s_ok_frag(W_BOTH, "<TexCoordData />\n"
                                        "<Lights/>\n"
                                        "<Transformations></Transformations>\n"
                                        "<Textures><Texture id=\"1\">x</Texture></Textures>\n"
                                        "<Objects/>\n");
    REQUIRE(s);
    CHECK_INT(s->nobjects, 0);
    CHECK_INT(s->nlights, 0);
    scene_destroy(&s);
}

/* ================================================================ §5 cameras */

TEST_NO_LEAK(camera_standard_basis_and_near_plane)
{
    struct scene *s =
        s_ok_frag(W_MATERIAL, "<Cameras>\n"
                              "  <Camera id=\"7\">\n"
                              "    <Position>1 2 3</Position><Gaze>0 0 -2</Gaze><Up>0 1 0</Up>\n"
                              "    <NearPlane>-0.12 0.12 -0.0675 0.0675</NearPlane>\n"
                              "    <NearDistance>0.5</NearDistance>\n"
                              "    <ImageResolution>1920 1080</ImageResolution>\n"
                              "    <ImageName>a.png</ImageName>\n"
                              "  </Camera>\n"
                              "</Cameras>\n");
    REQUIRE(s);
    REQUIRE(s->ncameras == 1);
    const struct camera *c = &s->cameras[0];
    CHECK_INT(c->id, 7);
    CHECK_V3(c->pos, 1, 2, 3, 0);
    CHECK_V3(c->w, 0, 0, 1, 1e-7);
    CHECK_V3(c->u, 1, 0, 0, 1e-7);
    CHECK_V3(c->v, 0, 1, 0, 1e-7);
    CHECK_NEAR(c->l, -0.12, 1e-7);
    CHECK_NEAR(c->r, 0.12, 1e-7);
    CHECK_NEAR(c->b, -0.0675, 1e-7);
    CHECK_NEAR(c->t, 0.0675, 1e-7);
    CHECK_NEAR(c->dist, 0.5, 1e-7);
    CHECK_INT(c->width, 1920);
    CHECK_INT(c->height, 1080);
    CHECK(!strcmp(c->image_name, "a.png"));
    scene_destroy(&s);
}

/* §5: Up need not be perpendicular to Gaze (marching_dragons: Gaze 0 -0.55 -1, Up 0 1 0);
 * v is Up re-orthogonalised. */
TEST_NO_LEAK(camera_up_not_perpendicular_is_reorthogonalised)
{
    char *f = s_camera_frag(CAM_STD, "Gaze", "<Gaze>0 -0.55 -1</Gaze>");
    struct scene *s = s_ok_frag(W_MATERIAL, f);
    free(f);
    REQUIRE(s);
    const struct camera *c = &s->cameras[0];
    double L = sqrt(1.0 + 0.55 * 0.55);
    CHECK_V3(c->w, 0, 0.55 / L, 1 / L, 1e-6);
    CHECK_V3(c->u, 1, 0, 0, 1e-6);
    CHECK_V3(c->v, 0, 1 / L, -0.55 / L, 1e-6);
    scene_destroy(&s);
}

/* §5: spheres.xml has NearPlane "-1 1 -1 1 10"; the 5th value is ignored. */
TEST_NO_LEAK(camera_near_plane_with_five_values_uses_first_four)
{
    char *f = s_camera_frag(CAM_STD, "NearPlane", "<NearPlane>-2 2 -1 1 10</NearPlane>");
    struct scene *s = s_ok_frag(W_MATERIAL, f);
    free(f);
    REQUIRE(s);
    const struct camera *c = &s->cameras[0];
    CHECK_NEAR(c->l, -2, 0);
    CHECK_NEAR(c->r, 2, 0);
    CHECK_NEAR(c->b, -1, 0);
    CHECK_NEAR(c->t, 1, 0);
    CHECK_NEAR(c->dist, 1, 0);
    scene_destroy(&s);
}

/* §5: Gaze = GazePoint - Position, t = d tan(FovY/2), r = t W/H, l = -r, b = -t. */
TEST_NO_LEAK(camera_lookat_uses_fovy_and_aspect)
{
    struct scene *s =
        s_ok_frag(W_MATERIAL, "<Cameras>\n"
                              "  <Camera id=\"1\" type=\"lookAt\">\n"
                              "    <Position>5 0 0</Position><GazePoint>5 0 -10</GazePoint>\n"
                              "    <Up>0 1 0</Up><FovY>32</FovY><NearDistance>2</NearDistance>\n"
                              "    <ImageResolution>800 480</ImageResolution>\n"
                              "    <ImageName>dragon.png</ImageName>\n"
                              "  </Camera>\n"
                              "  <Camera id=\"2\" type=\"lookAt\">\n"
                              "    <Position>0 0 0</Position><GazePoint>-3 0 0</GazePoint>\n"
                              "    <Up>0 1 0</Up><FovY>45</FovY><NearDistance>1</NearDistance>\n"
                              "    <ImageResolution>1024 1024</ImageResolution>\n"
                              "    <ImageName>lobster.png</ImageName>\n"
                              "  </Camera>\n"
                              "</Cameras>\n");
    REQUIRE(s);
    REQUIRE(s->ncameras == 2);
    const struct camera *c = &s->cameras[0];
    double t = 2.0 * tan(16.0 * M_PI / 180.0), r = t * 800.0 / 480.0;
    CHECK_V3(c->pos, 5, 0, 0, 0);
    CHECK_V3(c->w, 0, 0, 1, 1e-7);
    CHECK_V3(c->u, 1, 0, 0, 1e-7);
    CHECK_V3(c->v, 0, 1, 0, 1e-7);
    CHECK_NEAR(c->t, t, 1e-6);
    CHECK_NEAR(c->b, -t, 1e-6);
    CHECK_NEAR(c->r, r, 1e-6);
    CHECK_NEAR(c->l, -r, 1e-6);
    CHECK_NEAR(c->dist, 2, 1e-7);
    CHECK_INT(c->width, 800);
    CHECK_INT(c->height, 480);
    c = &s->cameras[1];
    t = tan(22.5 * M_PI / 180.0);
    CHECK_V3(c->w, 1, 0, 0, 1e-7);
    CHECK_NEAR(c->t, t, 1e-6);
    CHECK_NEAR(c->r, t, 1e-6);
    scene_destroy(&s);
}

/* §3: one image per camera; car_smooth_fixed has two. */
TEST_NO_LEAK(several_cameras_kept_in_document_order)
{
    struct scene *s = s_ok_frag(
        W_MATERIAL,
        "<Cameras>\n"
        "  <Camera id=\"2\"><Position>0 0 2</Position><Gaze>0 0 -1</Gaze><Up>0 1 0</Up>"
        "<NearPlane>-1 1 -1 1</NearPlane><NearDistance>1</NearDistance>"
        "<ImageResolution>8 8</ImageResolution><ImageName>Car_smooth.png</ImageName></Camera>\n"
        "  <Camera id=\"1\"><Position>0 0 1</Position><Gaze>0 0 -1</Gaze><Up>0 1 0</Up>"
        "<NearPlane>-1 1 -1 1</NearPlane><NearDistance>1</NearDistance>"
        "<ImageResolution>16 8</ImageResolution><ImageName>Car_front.png</ImageName></Camera>\n"
        "  <Camera id=\"5\" type=\"lookAt\"><Position>0 0 5</Position><GazePoint>0 0 0"
        "</GazePoint><Up>0 1 0</Up><FovY>40</FovY><NearDistance>1</NearDistance>"
        "<ImageResolution>8 4</ImageResolution><ImageName>third.png</ImageName></Camera>\n"
        "</Cameras>\n");
    REQUIRE(s);
    REQUIRE(s->ncameras == 3);
    CHECK_INT(s->cameras[0].id, 2);
    CHECK_INT(s->cameras[1].id, 1);
    CHECK_INT(s->cameras[2].id, 5);
    CHECK(!strcmp(s->cameras[0].image_name, "Car_smooth.png"));
    CHECK(!strcmp(s->cameras[1].image_name, "Car_front.png"));
    CHECK(!strcmp(s->cameras[2].image_name, "third.png"));
    CHECK_NEAR(s->cameras[0].pos.z, 2, 0);
    CHECK_NEAR(s->cameras[1].pos.z, 1, 0);
    CHECK_INT(s->cameras[1].width, 16);
    CHECK_INT(s->cameras[2].height, 4);
    scene_destroy(&s);
}

/* §5: a camera's Transformations apply to Position as a point, Gaze and Up as directions. */
TEST_NO_LEAK(camera_transformations_move_position_gaze_and_up)
{
    struct scene *s =
        s_ok_frag(W_MATERIAL,
                  "<Transformations><Rotation id=\"1\">90 0 1 0</Rotation>"
                  "<Rotation id=\"2\">90 1 0 0</Rotation><Translation id=\"1\">0 0 3</Translation>"
                  "</Transformations>\n"
                  "<Cameras>\n"
                  "  <Camera id=\"1\"><Position>0 0 5</Position><Gaze>0 0 -1</Gaze><Up>0 1 0</Up>"
                  "<NearPlane>-1 1 -1 1</NearPlane><NearDistance>1</NearDistance>"
                  "<ImageResolution>8 8</ImageResolution><ImageName>a.png</ImageName>"
                  "<Transformations>r1</Transformations></Camera>\n"
                  "  <Camera id=\"2\"><Position>0 0 5</Position><Gaze>0 0 -1</Gaze><Up>0 1 0</Up>"
                  "<NearPlane>-1 1 -1 1</NearPlane><NearDistance>1</NearDistance>"
                  "<ImageResolution>8 8</ImageResolution><ImageName>b.png</ImageName>"
                  "<Transformations>r1 t1</Transformations></Camera>\n"
                  "  <Camera id=\"3\"><Position>0 0 5</Position><Gaze>0 0 -1</Gaze><Up>0 1 0</Up>"
                  "<NearPlane>-1 1 -1 1</NearPlane><NearDistance>1</NearDistance>"
                  "<ImageResolution>8 8</ImageResolution><ImageName>c.png</ImageName>"
                  "<Transformations>r2</Transformations></Camera>\n"
                  "</Cameras>\n");
    REQUIRE(s);
    REQUIRE(s->ncameras == 3);
    /* 90 degrees about y: (0,0,5) -> (5,0,0), gaze -z -> -x */
    const struct camera *c = &s->cameras[0];
    CHECK_V3(c->pos, 5, 0, 0, 1e-5);
    CHECK_V3(c->w, 1, 0, 0, 1e-6);
    CHECK_V3(c->u, 0, 0, -1, 1e-6);
    CHECK_V3(c->v, 0, 1, 0, 1e-6);
    CHECK_NEAR(c->dist, 1, 1e-6);
    /* rotate, then translate */
    c = &s->cameras[1];
    CHECK_V3(c->pos, 5, 0, 3, 1e-5);
    CHECK_V3(c->w, 1, 0, 0, 1e-6);
    /* 90 degrees about x: the up vector turns too (else it would be parallel to the gaze) */
    c = &s->cameras[2];
    CHECK_V3(c->pos, 0, -5, 0, 1e-5);
    CHECK_V3(c->w, 0, -1, 0, 1e-6);
    CHECK_V3(c->v, 0, 0, 1, 1e-6);
    CHECK_V3(c->u, 1, 0, 0, 1e-6);
    scene_destroy(&s);
}

/* §5 zoom (camera_zoom_david): a scaling along the gaze moves the image plane to s*d. */
TEST_NO_LEAK(camera_scaling_along_gaze_moves_image_plane)
{
    struct scene *s = s_ok_frag(
        W_MATERIAL,
        "<Transformations><Scaling id=\"3\">1 1 2</Scaling></Transformations>\n"
        "<Cameras><Camera id=\"1\"><Position>0 0 5</Position><Gaze>0 0 -1</Gaze><Up>0 1 0</Up>"
        "<NearPlane>-1 1 -1 1</NearPlane><NearDistance>3</NearDistance>"
        "<ImageResolution>8 8</ImageResolution><ImageName>z.png</ImageName>"
        "<Transformations>s3</Transformations></Camera></Cameras>\n");
    REQUIRE(s);
    const struct camera *c = &s->cameras[0];
    CHECK_V3(c->pos, 0, 0, 10, 1e-6);
    CHECK_V3(c->w, 0, 0, 1, 1e-6);
    CHECK_NEAR(c->dist, 6, 1e-5);
    CHECK_NEAR(c->r, 1, 0);
    CHECK_NEAR(c->t, 1, 0);
    scene_destroy(&s);
}

/* §5: NumSamples (bunny.xml, value 1) is ignored. */
TEST_NO_LEAK(camera_num_samples_ignored)
{
    char *f1 = s_camera_frag(CAM_STD, "NearDistance",
                             "<NearDistance>1</NearDistance><NumSamples>1</NumSamples>");
    char *f2 = s_camera_frag(CAM_STD, "NearDistance",
                             "<NearDistance>1</NearDistance><NumSamples>16</NumSamples>");
    char *f0 = s_camera_frag(CAM_STD, NULL, NULL);
    struct scene *s1 = s_ok_frag(W_MATERIAL, f1), *s2 = s_ok_frag(W_MATERIAL, f2),
                 *s0 = s_ok_frag(W_MATERIAL, f0);
    free(f0);
    free(f1);
    free(f2);
    CHECK(s0 && s1 && s2);
    if (s0 && s1 && s2) {
        CHECK_INT(s1->ncameras, 1);
        CHECK_INT(s2->ncameras, 1);
        CHECK(memcmp(&s0->cameras[0], &s1->cameras[0], sizeof(struct camera)) == 0);
        CHECK(memcmp(&s0->cameras[0], &s2->cameras[0], sizeof(struct camera)) == 0);
    }
    scene_destroy(&s0);
    scene_destroy(&s1);
    scene_destroy(&s2);
}

/* ================================================================ §6 lights */

TEST_NO_LEAK(ambient_and_point_lights_read_in_order)
{
    struct scene *s = s_ok_frag(W_BOTH, "<Lights>\n"
                                        "  <AmbientLight>25 25 25</AmbientLight>\n"
                                        "  <PointLight id=\"1\"><Position>0 5 0</Position>"
                                        "<Intensity>1000 1000 1000</Intensity></PointLight>\n"
                                        "  <PointLight id=\"3\"><Position>1 2 3</Position>"
                                        "<Intensity>5e7 0 1.5</Intensity></PointLight>\n"
                                        "  <PointLight id=\"2\"><Position>-1 -2 -3</Position>"
                                        "<Intensity>0 0 0</Intensity></PointLight>\n"
                                        "</Lights>\n");
    REQUIRE(s);
    CHECK_V3(s->ambient, 25, 25, 25, 0);
    REQUIRE(s->nlights == 3);
    CHECK_INT(s->lights[0].id, 1);
    CHECK_INT(s->lights[1].id, 3);
    CHECK_INT(s->lights[2].id, 2);
    CHECK_V3(s->lights[0].pos, 0, 5, 0, 0);
    CHECK_V3(s->lights[0].intensity, 1000, 1000, 1000, 0);
    CHECK_V3(s->lights[1].pos, 1, 2, 3, 0);
    CHECK_V3(s->lights[1].intensity, 5e7, 0, 1.5, 0);
    CHECK_V3(s->lights[2].pos, -1, -2, -3, 0);
    scene_destroy(&s);
}

/* §6: a PointLight's Transformations (translations, rotations) apply to its Position. */
TEST_NO_LEAK(point_light_transformations_move_position)
{
    struct scene *s = s_ok_frag(
        W_BOTH, "<Transformations><Translation id=\"1\">0 2 0</Translation>"
                "<Rotation id=\"1\">90 0 0 1</Rotation></Transformations>\n"
                "<Lights>\n"
                "  <PointLight id=\"1\"><Position>1 0 0</Position><Intensity>1 1 1</Intensity>"
                "<Transformations>t1</Transformations></PointLight>\n"
                "  <PointLight id=\"2\"><Position>1 0 0</Position><Intensity>1 1 1</Intensity>"
                "<Transformations>r1</Transformations></PointLight>\n"
                "  <PointLight id=\"3\"><Position>1 0 0</Position><Intensity>1 1 1</Intensity>"
                "<Transformations>r1 t1</Transformations></PointLight>\n"
                "  <PointLight id=\"4\"><Position>1 0 0</Position><Intensity>7 8 9</Intensity>"
                "<Transformations>t1 r1</Transformations></PointLight>\n"
                "</Lights>\n");
    REQUIRE(s);
    REQUIRE(s->nlights == 4);
    CHECK_V3(s->lights[0].pos, 1, 2, 0, 1e-6);
    CHECK_V3(s->lights[1].pos, 0, 1, 0, 1e-6);
    CHECK_V3(s->lights[2].pos, 0, 3, 0, 1e-6);
    CHECK_V3(s->lights[3].pos, -2, 1, 0, 1e-6);
    CHECK_V3(s->lights[3].intensity, 7, 8, 9, 0);
    scene_destroy(&s);
}

/* ================================================================ §7 materials */

TEST_NO_LEAK(material_types_and_coefficients)
{
    struct scene *s = s_ok_frag(
        W_CAMERA,
        "<Materials>\n"
        "  <Material id=\"1\"><AmbientReflectance>0.1 0.2 0.3</AmbientReflectance>"
        "<DiffuseReflectance>0.4 0.5 0.6</DiffuseReflectance>"
        "<SpecularReflectance>0.7 0.8 0.9</SpecularReflectance>"
        "<PhongExponent>50</PhongExponent></Material>\n"
        "  <Material id=\"2\" type=\"mirror\"><AmbientReflectance>0 0 0</AmbientReflectance>"
        "<DiffuseReflectance>0 0 0</DiffuseReflectance><SpecularReflectance>0 0 0"
        "</SpecularReflectance><MirrorReflectance>0.5 0.6 0.7</MirrorReflectance></Material>\n"
        "  <Material id=\"3\" type=\"conductor\"><AmbientReflectance>0 0 0</AmbientReflectance>"
        "<DiffuseReflectance>0 0 0</DiffuseReflectance><SpecularReflectance>1 1 1"
        "</SpecularReflectance><PhongExponent>300</PhongExponent>"
        "<MirrorReflectance>1 0.9 0.8</MirrorReflectance><RefractionIndex>0.370</RefractionIndex>"
        "<AbsorptionIndex>2.820</AbsorptionIndex></Material>\n"
        "  <Material id=\"4\" type=\"dielectric\"><AmbientReflectance>0 0 0</AmbientReflectance>"
        "<DiffuseReflectance>0 0 0</DiffuseReflectance><SpecularReflectance>0 0 0"
        "</SpecularReflectance><RefractionIndex>1.55</RefractionIndex>"
        "<AbsorptionCoefficient>0.1 0 0.1</AbsorptionCoefficient></Material>\n"
        "</Materials>\n");
    REQUIRE(s);
    REQUIRE(s->nmaterials == 4);
    const struct material *m = s_material(s, 1);
    REQUIRE(m);
    CHECK_INT(m->type, MATERIAL_PLAIN);
    CHECK_V3(m->ka, 0.1f, 0.2f, 0.3f, 0);
    CHECK_V3(m->kd, 0.4f, 0.5f, 0.6f, 0);
    CHECK_V3(m->ks, 0.7f, 0.8f, 0.9f, 0);
    CHECK_NEAR(m->phong, 50, 0);
    m = s_material(s, 2);
    REQUIRE(m);
    CHECK_INT(m->type, MATERIAL_MIRROR);
    CHECK_V3(m->km, 0.5f, 0.6f, 0.7f, 0);
    m = s_material(s, 3);
    REQUIRE(m);
    CHECK_INT(m->type, MATERIAL_CONDUCTOR);
    CHECK_V3(m->km, 1, 0.9f, 0.8f, 0);
    CHECK_NEAR(m->ior, 0.370f, 0);
    CHECK_NEAR(m->kappa, 2.820f, 0);
    CHECK_NEAR(m->phong, 300, 0);
    CHECK_V3(m->ks, 1, 1, 1, 0);
    m = s_material(s, 4);
    REQUIRE(m);
    CHECK_INT(m->type, MATERIAL_DIELECTRIC);
    CHECK_NEAR(m->ior, 1.55f, 0);
    CHECK_V3(m->absorption, 0.1f, 0, 0.1f, 0);
    scene_destroy(&s);
}

/* §7: cornellbox_recursive materials 1, 2, 3, 5, 6 have no PhongExponent: p = 1. */
TEST_NO_LEAK(material_missing_phong_exponent_is_one)
{
    struct scene *s =
        s_ok_frag(W_CAMERA, "<Materials>\n"
                            "  <Material id=\"5\"><AmbientReflectance>1 1 1</AmbientReflectance>"
                            "<DiffuseReflectance>0.5 0.5 1.5</DiffuseReflectance>"
                            "<SpecularReflectance>0 0 0</SpecularReflectance></Material>\n"
                            "  <Material id=\"6\"><AmbientReflectance>1 1 1</AmbientReflectance>"
                            "<DiffuseReflectance>1 1 1</DiffuseReflectance>"
                            "<SpecularReflectance>0 0 0</SpecularReflectance>"
                            "<PhongExponent>0</PhongExponent></Material>\n"
                            "</Materials>\n");
    REQUIRE(s);
    const struct material *m5 = s_material(s, 5), *m6 = s_material(s, 6);
    REQUIRE(m5 && m6);
    CHECK_NEAR(m5->phong, 1, 0);
    CHECK_V3(m5->kd, 0.5, 0.5, 1.5, 0); /* kd > 1 is allowed (lobster) */
    CHECK_NEAR(m6->phong, 0, 0);
    scene_destroy(&s);
}

/* §7: MirrorReflectance of an untyped material must not reflect (Car_smooth reference). */
TEST_NO_LEAK(untyped_material_mirror_reflectance_ignored)
{
    struct scene *s =
        s_ok_frag(W_CAMERA, "<Materials>\n"
                            "  <Material id=\"1\"><AmbientReflectance>1 1 1</AmbientReflectance>"
                            "<DiffuseReflectance>1 1 1</DiffuseReflectance>"
                            "<SpecularReflectance>0 0 0</SpecularReflectance>"
                            "<MirrorReflectance>0.85 0.85 0.85</MirrorReflectance></Material>\n"
                            "  <Material id=\"2\" type=\"mirror\"><AmbientReflectance>1 1 1"
                            "</AmbientReflectance><DiffuseReflectance>1 1 1</DiffuseReflectance>"
                            "<SpecularReflectance>0 0 0</SpecularReflectance>"
                            "<MirrorReflectance>0.85 0.85 0.85</MirrorReflectance></Material>\n"
                            "</Materials>\n");
    REQUIRE(s);
    const struct material *m1 = s_material(s, 1), *m2 = s_material(s, 2);
    REQUIRE(m1 && m2);
    CHECK_INT(m1->type, MATERIAL_PLAIN);
    CHECK_V3(m1->km, 0, 0, 0, 0);
    CHECK_INT(m2->type, MATERIAL_MIRROR);
    CHECK_V3(m2->km, 0.85f, 0.85f, 0.85f, 0);
    scene_destroy(&s);
}

TEST_NO_LEAK(material_unknown_type_rejected)
{
    EXPECT_ERROR(W_CAMERA,
                 "<Materials>\n"
                 "  <Material id=\"1\"><AmbientReflectance>1 1 1</AmbientReflectance></Material>\n"
                 "  <Material id=\"2\" type=\"glass\">\n"
                 "    <AmbientReflectance>1 1 1</AmbientReflectance>\n"
                 "  </Material>\n"
                 "</Materials>\n",
                 DIAG_EINPUT, 3, "Material 2", "'glass'");
}

TEST_NO_LEAK(material_defined_twice_rejected)
{
    EXPECT_ERROR(W_BOTH,
                 "<Materials>\n"
                 "  <Material id=\"1\"><AmbientReflectance>1 1 1</AmbientReflectance></Material>\n"
                 "</Materials>\n",
                 DIAG_EINPUT, 2, "Material 1", "line 3");
}

TEST_NO_LEAK(material_negative_coefficient_rejected)
{
    EXPECT_ERROR(W_CAMERA,
                 "<Materials>\n"
                 "  <Material id=\"4\">\n"
                 "    <DiffuseReflectance>0.5 -0.1 0.5</DiffuseReflectance>\n"
                 "  </Material>\n"
                 "</Materials>\n",
                 DIAG_EINPUT, 3, "DiffuseReflectance", "Material 4");
}

/* ================================================================ §9 transformations */

TEST_NO_LEAK(transformation_primitives_give_their_matrices)
{
    struct scene *s = s_ok_frag(
        W_BOTH,
        "<Transformations>\n"
        "  <Translation id=\"1\">1 -2 3.5</Translation>\n"
        "  <Scaling id=\"1\">2 3 -4</Scaling>\n"
        "  <Rotation id=\"1\">90 0 0 1</Rotation>\n"
        "  <Rotation id=\"2\">180 0 2 0</Rotation>\n"
        "  <Composite id=\"1\">1 0 0 4  0 1 0 8  0 0 1 12  0 0 0 1</Composite>\n"
        "  <Composite id=\"2\">1 2 3 0  0 1 0 0  0 0 1 0  0 0 0 1</Composite>\n"
        "</Transformations>\n"
        "<VertexData>0 0 0</VertexData>\n"
        "<Objects>\n"
        "  <Sphere id=\"1\"><Material>1</Material><Center>1</Center><Radius>1</Radius>"
        "<Transformations>t1</Transformations></Sphere>\n"
        "  <Sphere id=\"2\"><Material>1</Material><Center>1</Center><Radius>1</Radius>"
        "<Transformations>s1</Transformations></Sphere>\n"
        "  <Sphere id=\"3\"><Material>1</Material><Center>1</Center><Radius>1</Radius>"
        "<Transformations>r1</Transformations></Sphere>\n"
        "  <Sphere id=\"4\"><Material>1</Material><Center>1</Center><Radius>1</Radius>"
        "<Transformations>r2</Transformations></Sphere>\n"
        "  <Sphere id=\"5\"><Material>1</Material><Center>1</Center><Radius>1</Radius>"
        "<Transformations>c1</Transformations></Sphere>\n"
        "  <Sphere id=\"6\"><Material>1</Material><Center>1</Center><Radius>1</Radius>"
        "<Transformations>c2</Transformations></Sphere>\n"
        "  <Sphere id=\"7\"><Material>1</Material><Center>1</Center><Radius>1</Radius></Sphere>\n"
        "</Objects>\n");
    REQUIRE(s);
    const struct scene_object *o[8];
    for (int i = 1; i <= 7; i++) {
        o[i] = s_obj(s, SCENE_SPHERE, i, 0);
        REQUIRE(o[i]);
    }
    CHECK_MAT(o[1]->world_from_object, 1, 0, 0, 1, 0, 1, 0, -2, 0, 0, 1, 3.5, 0, 0, 0, 1);
    CHECK_MAT(o[2]->world_from_object, 2, 0, 0, 0, 0, 3, 0, 0, 0, 0, -4, 0, 0, 0, 0, 1);
    /* counter-clockwise: x -> y */
    CHECK_MAT(o[3]->world_from_object, 0, -1, 0, 0, 1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1);
    /* the axis is normalised */
    CHECK_MAT(o[4]->world_from_object, -1, 0, 0, 0, 0, 1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 1);
    /* row-major: translation in elements 4, 8, 12 (E19 veach-ajar) */
    CHECK_MAT(o[5]->world_from_object, 1, 0, 0, 4, 0, 1, 0, 8, 0, 0, 1, 12, 0, 0, 0, 1);
    CHECK_MAT(o[6]->world_from_object, 1, 2, 3, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1);
    CHECK_MAT(o[7]->world_from_object, IDENTITY);
    scene_destroy(&s);
}

/* §9: "r1 t1 s2" applies R1, then T1, then S2: M = S2 T1 R1 (hand-computed). */
TEST_NO_LEAK(transformation_references_apply_left_to_right)
{
    struct scene *s = s_ok_frag(
        W_BOTH, "<Transformations><Rotation id=\"1\">90 0 0 1</Rotation>"
                "<Translation id=\"1\">1 0 0</Translation><Scaling id=\"2\">2 3 4</Scaling>"
                "</Transformations>\n"
                "<VertexData>0 0 0  1 0 0  0 1 0</VertexData>\n"
                "<Objects>\n"
                "  <Mesh id=\"1\"><Material>1</Material><Faces>1 2 3</Faces>"
                "<Transformations>r1 t1 s2</Transformations></Mesh>\n"
                "  <Triangle id=\"1\"><Material>1</Material><Indices>1 2 3</Indices>"
                "<Transformations>r1 t1 s2</Transformations></Triangle>\n"
                "  <Plane id=\"1\"><Material>1</Material><Point>1</Point><Normal>0 0 1</Normal>"
                "<Transformations>s2 t1 r1</Transformations></Plane>\n"
                "</Objects>\n");
    REQUIRE(s);
    const struct scene_object *me = s_obj(s, SCENE_MESH, 1, 0);
    const struct scene_object *tr = s_obj(s, SCENE_TRIANGLE, 1, 0);
    const struct scene_object *pl = s_obj(s, SCENE_PLANE, 1, 0);
    REQUIRE(me && tr && pl);
    CHECK_MAT(me->world_from_object, 0, -2, 0, 2, 3, 0, 0, 0, 0, 0, 4, 0, 0, 0, 0, 1);
    CHECK_MAT(tr->world_from_object, 0, -2, 0, 2, 3, 0, 0, 0, 0, 0, 4, 0, 0, 0, 0, 1);
    /* the other order: M = R1 T1 S2 */
    CHECK_MAT(pl->world_from_object, 0, -3, 0, 0, 2, 0, 0, 1, 0, 0, 4, 0, 0, 0, 0, 1);
    /* triangle corners stay in object space */
    CHECK_V3(tr->p[1], 1, 0, 0, 0);
    scene_destroy(&s);
}

/* §2: david frames carry two <Transformations> blocks; the second repeats some definitions
 * (identical values, written here in another spelling) and adds others. All are merged. */
TEST_NO_LEAK(duplicate_transformations_blocks_merged)
{
    struct scene *s = s_ok_frag(
        W_BOTH,
        "<Transformations><Scaling id=\"1\">2 2 2</Scaling><Translation id=\"1\">1 0 0"
        "</Translation><Rotation id=\"1\">90 0 0 1</Rotation></Transformations>\n"
        "<VertexData>0 0 0</VertexData>\n"
        "<Objects><Sphere id=\"1\"><Material>1</Material><Center>1</Center><Radius>1</Radius>"
        "<Transformations>r1 s1 t1 t2</Transformations></Sphere></Objects>\n"
        "<Transformations><Scaling id=\"1\">2.0 2 2e0</Scaling><Translation id=\"1\">1 0 0"
        "</Translation><Translation id=\"2\">0 0 5</Translation></Transformations>\n");
    REQUIRE(s);
    const struct scene_object *o = s_obj(s, SCENE_SPHERE, 1, 0);
    REQUIRE(o);
    CHECK_MAT(o->world_from_object, 0, -2, 0, 1, 2, 0, 0, 0, 0, 0, 2, 5, 0, 0, 0, 1);
    scene_destroy(&s);
}

TEST_NO_LEAK(conflicting_duplicate_transformation_rejected)
{
    char first[32];
    snprintf(first, sizeof first, "line %d", PRE_LINES + 1);
    EXPECT_ERROR(W_BOTH,
                 "<Transformations><Translation id=\"1\">1 0 0</Translation></Transformations>\n"
                 "<Objects/>\n"
                 "<Transformations>\n"
                 "  <Translation id=\"1\">2 0 0</Translation>\n"
                 "</Transformations>\n",
                 DIAG_EINPUT, 4, "Translation 1", first);
    /* same id, other kind: no conflict */
    struct scene *s = s_ok_frag(W_BOTH, "<Transformations><Translation id=\"1\">1 0 0"
                                        "</Translation></Transformations>\n"
                                        "<Transformations><Scaling id=\"1\">2 0.5 1</Scaling>"
                                        "</Transformations>\n");
    CHECK(s);
    scene_destroy(&s);
}

TEST_NO_LEAK(transformation_wrong_value_count_rejected)
{
    EXPECT_ERROR(W_BOTH,
                 "<Transformations>\n  <Rotation id=\"1\">90 0 1</Rotation>\n"
                 "</Transformations>\n",
                 DIAG_EINPUT, 2, "Rotation 1", NULL);
    EXPECT_ERROR(W_BOTH,
                 "<Transformations>\n  <Composite id=\"2\">1 0 0 0 0 1 0 0</Composite>\n"
                 "</Transformations>\n",
                 DIAG_EINPUT, 2, "Composite 2", NULL);
    EXPECT_ERROR(W_BOTH,
                 "<Transformations>\n  <Translation id=\"3\">1 0 0 1</Translation>\n"
                 "</Transformations>\n",
                 DIAG_EINPUT, 2, "Translation 3", NULL);
}

/* ================================================================ §10 geometry */

static const float V6[6][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {5, 5, 5}, {1, 1, 0}};
#define V6_XML "<VertexData>\n  0 0 0\n  1 0 0\n  0 1 0\n  0 0 1\n  5 5 5\n  1 1 0\n</VertexData>\n"

/* Checks that mesh m holds the triangles of the 1-based VertexData ids `ids` (V6), compacted
 * to the nv vertices it uses. */
static void s_check_compact(const struct mesh *m, const int *ids, int n, uint32_t nv, int at)
{
    int bad = m->ntris != (uint32_t)(n / 3) || m->nverts != nv;
    for (int i = 0; !bad && i < n; i++) {
        uint32_t k = m->tris[i];
        bad |= k >= m->nverts;
        if (!bad) {
            const float *want = V6[ids[i] - 1];
            bad |= m->pos[k].x != want[0] || m->pos[k].y != want[1] || m->pos[k].z != want[2];
        }
        /* equal ids share one vertex (smooth normals need it) */
        for (int j = 0; !bad && j < i; j++)
            bad |= (ids[j] == ids[i]) != (m->tris[j] == m->tris[i]);
    }
    if (bad) {
        fprintf(stderr, "  %s:%d: mesh (%u verts, %u tris) does not hold the expected faces\n",
                __FILE__, at, m->nverts, m->ntris);
        test_failures_in_this_test++;
    }
}

TEST_NO_LEAK(mesh_inline_faces_are_one_based_and_compacted)
{
    struct scene *s = s_ok_frag(W_BOTH, V6_XML "<Objects><Mesh id=\"3\"><Material>1</Material>"
                                               "<Faces>\n 2 3 6\n 6 3 4\n</Faces></Mesh>"
                                               "</Objects>\n");
    REQUIRE(s);
    REQUIRE(s->nobjects == 1);
    const struct scene_object *o = s_obj(s, SCENE_MESH, 3, 0);
    REQUIRE(o);
    CHECK_INT(s_mat_id(s, o), 1);
    CHECK_INT(o->smooth, 0);
    CHECK_MAT(o->world_from_object, IDENTITY);
    REQUIRE(o->mesh >= 0 && o->mesh < s->nmeshes);
    static const int ids[] = {2, 3, 6, 6, 3, 4};
    s_check_compact(s->meshes[o->mesh], ids, 6, 4, __LINE__);
    scene_destroy(&s);
}

TEST_NO_LEAK(meshes_sharing_vertices_are_compacted_independently)
{
    struct scene *s =
        s_ok_frag(W_BOTH, V6_XML "<Objects>\n"
                                 "  <Mesh id=\"1\"><Material>1</Material><Faces>1 2 3</Faces>"
                                 "</Mesh>\n"
                                 "  <Mesh id=\"2\"><Material>1</Material><Faces>3 4 5 5 4 1"
                                 "</Faces></Mesh>\n"
                                 "  <Mesh id=\"3\"><Material>1</Material><Faces>6 1 2</Faces>"
                                 "</Mesh>\n"
                                 "</Objects>\n");
    REQUIRE(s);
    const struct scene_object *a = s_obj(s, SCENE_MESH, 1, 0), *b = s_obj(s, SCENE_MESH, 2, 0),
                              *c = s_obj(s, SCENE_MESH, 3, 0);
    REQUIRE(a && b && c);
    CHECK(a->mesh != b->mesh && b->mesh != c->mesh);
    static const int ia[] = {1, 2, 3}, ib[] = {3, 4, 5, 5, 4, 1}, ic[] = {6, 1, 2};
    s_check_compact(s->meshes[a->mesh], ia, 3, 3, __LINE__);
    s_check_compact(s->meshes[b->mesh], ib, 6, 4, __LINE__);
    s_check_compact(s->meshes[c->mesh], ic, 3, 3, __LINE__);
    scene_destroy(&s);
}

/* §10, §2: <Faces plyFile="..."/> goes to the callback with the attribute exactly as written
 * (relative to the XML's directory, may start with ..); VertexData may be a placeholder. */
TEST_NO_LEAK(mesh_ply_file_goes_to_callback_verbatim)
{
    struct scene *s = s_ok_frag(W_BOTH, "<VertexData>0 0 0</VertexData>\n"
                                        "<Objects><Mesh id=\"5\" shadingMode=\"smooth\">"
                                        "<Material>1</Material>"
                                        "<Faces plyFile=\"../windmill_smooth_ply_ply/mesh_1.ply\""
                                        " />"
                                        "</Mesh></Objects>\n");
    REQUIRE(s);
    CHECK_INT(g_lib.calls, 1);
    CHECK(!strcmp(g_lib.last, "../windmill_smooth_ply_ply/mesh_1.ply"));
    const struct scene_object *o = s_obj(s, SCENE_MESH, 5, 0);
    REQUIRE(o);
    REQUIRE(o->mesh >= 0 && o->mesh < s->nmeshes);
    CHECK(s->meshes[o->mesh] == g_lib.last_mesh);
    CHECK_INT(o->smooth, 1);
    CHECK_INT(s->meshes[o->mesh]->ntris, 1);
    scene_destroy(&s);

    /* no VertexData at all: PLY meshes need none */
    s = s_ok_frag(W_BOTH, "<Objects><Mesh id=\"1\"><Material>1</Material>"
                          "<Faces plyFile=\"ply/quad.ply\"/></Mesh></Objects>\n");
    REQUIRE(s);
    CHECK(!strcmp(g_lib.last, "ply/quad.ply"));
    REQUIRE(s->nobjects == 1);
    CHECK_INT(s->meshes[s->objects[0].mesh]->ntris, 2);
    scene_destroy(&s);
}

TEST_NO_LEAK(mesh_with_ply_file_and_inline_faces_rejected)
{
    EXPECT_ERROR(W_BOTH,
                 V6_XML "<Objects>\n"
                        "  <Mesh id=\"2\"><Material>1</Material>\n"
                        "    <Faces plyFile=\"tri.ply\">1 2 3</Faces>\n"
                        "  </Mesh>\n"
                        "</Objects>\n",
                 DIAG_EINPUT, 11, "Mesh 2", "plyFile");
    CHECK_INT(g_lib.calls, 0);
}

TEST_NO_LEAK(mesh_shading_mode_smooth_flat_or_absent)
{
    struct scene *s = s_ok_frag(
        W_BOTH, V6_XML "<Objects>\n"
                       "  <Mesh id=\"1\" shadingMode=\"smooth\"><Material>1</Material>"
                       "<Faces>1 2 3</Faces></Mesh>\n"
                       "  <Mesh id=\"2\" shadingMode=\"flat\"><Material>1</Material>"
                       "<Faces>1 2 3</Faces></Mesh>\n"
                       "  <Mesh id=\"3\"><Material>1</Material><Faces>1 2 3</Faces></Mesh>\n"
                       "</Objects>\n");
    REQUIRE(s);
    const struct scene_object *a = s_obj(s, SCENE_MESH, 1, 0), *b = s_obj(s, SCENE_MESH, 2, 0),
                              *c = s_obj(s, SCENE_MESH, 3, 0);
    REQUIRE(a && b && c);
    CHECK_INT(a->smooth, 1);
    CHECK_INT(b->smooth, 0);
    CHECK_INT(c->smooth, 0);
    scene_destroy(&s);
}

TEST_NO_LEAK(mesh_unknown_shading_mode_rejected)
{
    EXPECT_ERROR(W_BOTH,
                 V6_XML "<Objects>\n"
                        "  <Mesh id=\"4\" shadingMode=\"phong\">\n"
                        "    <Material>1</Material><Faces>1 2 3</Faces>\n"
                        "  </Mesh>\n"
                        "</Objects>\n",
                 DIAG_EINPUT, 10, "Mesh 4", "'phong'");
}

/* §10: 2019 files write <Faces vertexOffset="1"> 0 1 2 ...; the offset is added to each id. */
TEST_NO_LEAK(faces_vertex_offset_added_to_indices)
{
    struct scene *s =
        s_ok_frag(W_BOTH, V6_XML "<Objects>\n"
                                 "  <Mesh id=\"1\"><Material>1</Material>"
                                 "<Faces vertexOffset=\"1\">0 1 2</Faces></Mesh>\n"
                                 "  <Mesh id=\"2\"><Material>1</Material>"
                                 "<Faces vertexOffset=\"3\">0 1 2 2 1 -1</Faces></Mesh>\n"
                                 "</Objects>\n");
    REQUIRE(s);
    const struct scene_object *a = s_obj(s, SCENE_MESH, 1, 0), *b = s_obj(s, SCENE_MESH, 2, 0);
    REQUIRE(a && b);
    static const int ia[] = {1, 2, 3}, ib[] = {3, 4, 5, 5, 4, 2};
    s_check_compact(s->meshes[a->mesh], ia, 3, 3, __LINE__);
    s_check_compact(s->meshes[b->mesh], ib, 6, 4, __LINE__);
    scene_destroy(&s);
}

TEST_NO_LEAK(triangle_indices_are_vertex_ids)
{
    struct scene *s = s_ok_frag(
        W_BOTH, "<Transformations><Translation id=\"1\">0 0 -2</Translation></Transformations>\n"
                "<VertexData>1 1 1  2 2 2  3 3 3</VertexData>\n"
                "<Objects><Triangle id=\"2\"><Material>1</Material><Indices> 3 1 2 </Indices>"
                "<Transformations>t1</Transformations></Triangle></Objects>\n");
    REQUIRE(s);
    const struct scene_object *o = s_obj(s, SCENE_TRIANGLE, 2, 0);
    REQUIRE(o);
    CHECK_V3(o->p[0], 3, 3, 3, 0);
    CHECK_V3(o->p[1], 1, 1, 1, 0);
    CHECK_V3(o->p[2], 2, 2, 2, 0);
    CHECK_INT(s_mat_id(s, o), 1);
    CHECK_MAT(o->world_from_object, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, -2, 0, 0, 0, 1);
    scene_destroy(&s);
}

/* §10: Center is a vertex id, not coordinates. */
TEST_NO_LEAK(sphere_center_is_a_vertex_id)
{
    struct scene *s = s_ok_frag(W_BOTH, "<VertexData>9 9 9  1 2 3</VertexData>\n"
                                        "<Objects><Sphere id=\"4\"><Material>1</Material>"
                                        "<Center>2</Center><Radius>0.5</Radius></Sphere>"
                                        "</Objects>\n");
    REQUIRE(s);
    const struct scene_object *o = s_obj(s, SCENE_SPHERE, 4, 0);
    REQUIRE(o);
    CHECK_V3(o->p[0], 1, 2, 3, 0);
    CHECK_NEAR(o->radius, 0.5, 0);
    CHECK_INT(s_mat_id(s, o), 1);
    CHECK_MAT(o->world_from_object, IDENTITY);
    scene_destroy(&s);
}

/* §10: Plane (mirror_room): Point is a vertex id, Normal literal x y z. */
TEST_NO_LEAK(plane_point_is_a_vertex_id_and_normal_literal)
{
    struct scene *s = s_ok_frag(W_BOTH, "<VertexData>7 7 7  0 -1 0</VertexData>\n"
                                        "<Objects><Plane id=\"1\"><Material>1</Material>"
                                        "<Point>2</Point><Normal>0 2 0</Normal></Plane>"
                                        "</Objects>\n");
    REQUIRE(s);
    const struct scene_object *o = s_obj(s, SCENE_PLANE, 1, 0);
    REQUIRE(o);
    CHECK_V3(o->p[0], 0, -1, 0, 0);
    CHECK_V3(vec3_normalize(o->normal), 0, 1, 0, 1e-7);
    scene_destroy(&s);
}

/* §2: mirror_room.xml has two <Sphere id="1">; both are objects. */
TEST_NO_LEAK(two_spheres_with_the_same_id_both_kept)
{
    struct scene *s = s_ok_frag(W_BOTH, "<VertexData>1 0 0  2 0 0</VertexData>\n"
                                        "<Objects>\n"
                                        "  <Sphere id=\"1\"><Material>1</Material>"
                                        "<Center>1</Center>"
                                        "<Radius>1</Radius></Sphere>\n"
                                        "  <Sphere id=\"1\"><Material>1</Material>"
                                        "<Center>2</Center>"
                                        "<Radius>2</Radius></Sphere>\n"
                                        "</Objects>\n");
    REQUIRE(s);
    CHECK_INT(s->nobjects, 2);
    const struct scene_object *a = s_obj(s, SCENE_SPHERE, 1, 0), *b = s_obj(s, SCENE_SPHERE, 1, 1);
    REQUIRE(a && b);
    CHECK_V3(a->p[0], 1, 0, 0, 0);
    CHECK_NEAR(a->radius, 1, 0);
    CHECK_V3(b->p[0], 2, 0, 0, 0);
    CHECK_NEAR(b->radius, 2, 0);
    scene_destroy(&s);
}

/* The two-material prelude for instance tests: Material 1 (wrapper) and Material 2. */
#define MAT2_XML                                                                   \
    "<Materials><Material id=\"2\"><AmbientReflectance>1 1 1</AmbientReflectance>" \
    "<DiffuseReflectance>1 1 1</DiffuseReflectance><SpecularReflectance>0 0 0"     \
    "</SpecularReflectance></Material></Materials>\n"

/* §10: Material is optional on a MeshInstance: absent, the base's (recursively). */
TEST_NO_LEAK(mesh_instance_material_inherited_or_overridden)
{
    struct scene *s = s_ok_frag(
        W_BOTH, MAT2_XML V6_XML
        "<Objects>\n"
        "  <Mesh id=\"1\"><Material>2</Material><Faces>1 2 3</Faces></Mesh>\n"
        "  <MeshInstance id=\"2\" baseMeshId=\"1\"></MeshInstance>\n"
        "  <MeshInstance id=\"3\" baseMeshId=\"1\"><Material>1</Material></MeshInstance>\n"
        "  <MeshInstance id=\"4\" baseMeshId=\"3\"/>\n"
        "  <MeshInstance id=\"5\" baseMeshId=\"2\"/>\n"
        "</Objects>\n");
    REQUIRE(s);
    CHECK_INT(s->nobjects, 5);
    const struct scene_object *o[6];
    for (int i = 1; i <= 5; i++) {
        o[i] = s_obj(s, SCENE_MESH, i, 0);
        REQUIRE(o[i]);
        CHECK_INT(o[i]->mesh, o[1]->mesh);
    }
    CHECK_INT(s_mat_id(s, o[1]), 2);
    CHECK_INT(s_mat_id(s, o[2]), 2);
    CHECK_INT(s_mat_id(s, o[3]), 1);
    CHECK_INT(s_mat_id(s, o[4]), 1);
    CHECK_INT(s_mat_id(s, o[5]), 2);
    CHECK_INT(s->nmeshes, 1);
    scene_destroy(&s);
}

/* §10: resetTransform false (the default): M = T M_base; true: M = T. */
TEST_NO_LEAK(mesh_instance_reset_transform)
{
    struct scene *s =
        s_ok_frag(W_BOTH, V6_XML
                  "<Transformations><Translation id=\"1\">1 0 0</Translation>"
                  "<Scaling id=\"1\">2 2 2</Scaling></Transformations>\n"
                  "<Objects>\n"
                  "  <Mesh id=\"1\"><Material>1</Material><Faces>1 2 3</Faces>"
                  "<Transformations>t1</Transformations></Mesh>\n"
                  "  <MeshInstance id=\"2\" baseMeshId=\"1\"><Transformations>s1</Transformations>"
                  "</MeshInstance>\n"
                  "  <MeshInstance id=\"3\" baseMeshId=\"1\" resetTransform=\"false\">"
                  "<Transformations>s1</Transformations></MeshInstance>\n"
                  "  <MeshInstance id=\"4\" baseMeshId=\"1\" resetTransform=\"true\">"
                  "<Transformations>s1</Transformations></MeshInstance>\n"
                  "  <MeshInstance id=\"5\" baseMeshId=\"1\" resetTransform=\"true\"/>\n"
                  "</Objects>\n");
    REQUIRE(s);
    const struct scene_object *o[6];
    for (int i = 1; i <= 5; i++) {
        o[i] = s_obj(s, SCENE_MESH, i, 0);
        REQUIRE(o[i]);
    }
    CHECK_MAT(o[1]->world_from_object, 1, 0, 0, 1, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1);
    CHECK_MAT(o[2]->world_from_object, 2, 0, 0, 2, 0, 2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1);
    CHECK_MAT(o[3]->world_from_object, 2, 0, 0, 2, 0, 2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1);
    CHECK_MAT(o[4]->world_from_object, 2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1);
    CHECK_MAT(o[5]->world_from_object, IDENTITY);
    scene_destroy(&s);
}

/* §10: an instance of an instance composes: M3 = S1 M2 = S1 R1 T1 (hand-computed), and a
 * marching_dragons-style chain accumulates offsets. */
TEST_NO_LEAK(mesh_instance_chain_composes)
{
    struct scene *s = s_ok_frag(
        W_BOTH,
        V6_XML "<Transformations><Translation id=\"1\">1 0 0</Translation>"
               "<Rotation id=\"1\">90 0 0 1</Rotation><Scaling id=\"1\">2 2 2</Scaling>"
               "<Translation id=\"2\">0 0 -1</Translation></Transformations>\n"
               "<Objects>\n"
               "  <Mesh id=\"1\"><Material>1</Material><Faces>1 2 3</Faces>"
               "<Transformations>t1</Transformations></Mesh>\n"
               "  <MeshInstance id=\"2\" baseMeshId=\"1\"><Transformations>r1</Transformations>"
               "</MeshInstance>\n"
               "  <MeshInstance id=\"3\" baseMeshId=\"2\"><Transformations>s1</Transformations>"
               "</MeshInstance>\n"
               "  <MeshInstance id=\"10\" baseMeshId=\"1\"><Transformations>t2</Transformations>"
               "</MeshInstance>\n"
               "  <MeshInstance id=\"11\" baseMeshId=\"10\"><Transformations>t2</Transformations>"
               "</MeshInstance>\n"
               "  <MeshInstance id=\"12\" baseMeshId=\"11\"><Transformations>t2</Transformations>"
               "</MeshInstance>\n"
               "  <MeshInstance id=\"13\" baseMeshId=\"12\"><Transformations>t2</Transformations>"
               "</MeshInstance>\n"
               "</Objects>\n");
    REQUIRE(s);
    const struct scene_object *o2 = s_obj(s, SCENE_MESH, 2, 0), *o3 = s_obj(s, SCENE_MESH, 3, 0),
                              *o13 = s_obj(s, SCENE_MESH, 13, 0);
    REQUIRE(o2 && o3 && o13);
    CHECK_MAT(o2->world_from_object, 0, -1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 0, 0, 1);
    CHECK_MAT(o3->world_from_object, 0, -2, 0, 0, 2, 0, 0, 2, 0, 0, 2, 0, 0, 0, 0, 1);
    CHECK_MAT(o13->world_from_object, 1, 0, 0, 1, 0, 1, 0, 0, 0, 0, 1, -4, 0, 0, 0, 1);
    scene_destroy(&s);
}

/* §10 grass_desert: instance 5 (base 4, reset, r1) has M = R1; instance 11 (base 5, no
 * reset, t3) has M = T3 R1: the reset cuts the chain below it, not above. */
TEST_NO_LEAK(mesh_instance_reset_inside_a_chain)
{
    struct scene *s =
        s_ok_frag(W_BOTH, V6_XML
                  "<Transformations><Translation id=\"1\">9 9 9</Translation>"
                  "<Rotation id=\"1\">90 0 0 1</Rotation><Translation id=\"3\">0 0 7</Translation>"
                  "</Transformations>\n"
                  "<Objects>\n"
                  "  <Mesh id=\"4\"><Material>1</Material><Faces>1 2 3</Faces>"
                  "<Transformations>t1</Transformations></Mesh>\n"
                  "  <MeshInstance id=\"5\" baseMeshId=\"4\" resetTransform=\"true\">"
                  "<Transformations>r1</Transformations></MeshInstance>\n"
                  "  <MeshInstance id=\"11\" baseMeshId=\"5\"><Transformations>t3</Transformations>"
                  "</MeshInstance>\n"
                  "  <MeshInstance id=\"12\" baseMeshId=\"11\" resetTransform=\"true\">"
                  "<Transformations>t3</Transformations></MeshInstance>\n"
                  "</Objects>\n");
    REQUIRE(s);
    const struct scene_object *o5 = s_obj(s, SCENE_MESH, 5, 0), *o11 = s_obj(s, SCENE_MESH, 11, 0),
                              *o12 = s_obj(s, SCENE_MESH, 12, 0);
    REQUIRE(o5 && o11 && o12);
    CHECK_MAT(o5->world_from_object, 0, -1, 0, 0, 1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1);
    CHECK_MAT(o11->world_from_object, 0, -1, 0, 0, 1, 0, 0, 0, 0, 0, 1, 7, 0, 0, 0, 1);
    CHECK_MAT(o12->world_from_object, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 7, 0, 0, 0, 1);
    scene_destroy(&s);
}

/* §2: references are resolved by id, wherever the base is in the file. */
TEST_NO_LEAK(mesh_instance_base_defined_after_the_instance)
{
    struct scene *s =
        s_ok_frag(W_BOTH, V6_XML
                  "<Transformations><Translation id=\"1\">1 0 0</Translation></Transformations>\n"
                  "<Objects>\n"
                  "  <MeshInstance id=\"3\" baseMeshId=\"2\"><Transformations>t1</Transformations>"
                  "</MeshInstance>\n"
                  "  <MeshInstance id=\"2\" baseMeshId=\"1\"><Transformations>t1</Transformations>"
                  "</MeshInstance>\n"
                  "  <Mesh id=\"1\"><Material>1</Material><Faces>4 5 6</Faces>"
                  "<Transformations>t1</Transformations></Mesh>\n"
                  "</Objects>\n");
    REQUIRE(s);
    const struct scene_object *o1 = s_obj(s, SCENE_MESH, 1, 0), *o2 = s_obj(s, SCENE_MESH, 2, 0),
                              *o3 = s_obj(s, SCENE_MESH, 3, 0);
    REQUIRE(o1 && o2 && o3);
    CHECK_INT(o2->mesh, o1->mesh);
    CHECK_INT(o3->mesh, o1->mesh);
    CHECK_INT(s_mat_id(s, o3), 1);
    CHECK_MAT(o3->world_from_object, 1, 0, 0, 3, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1);
    CHECK_MAT(o2->world_from_object, 1, 0, 0, 2, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1);
    scene_destroy(&s);
}

TEST_NO_LEAK(mesh_instance_cycle_rejected)
{
    EXPECT_ERROR(W_BOTH,
                 V6_XML "<Objects>\n"
                        "  <Mesh id=\"1\"><Material>1</Material><Faces>1 2 3</Faces></Mesh>\n"
                        "  <MeshInstance id=\"2\" baseMeshId=\"3\"/>\n"
                        "  <MeshInstance id=\"3\" baseMeshId=\"2\"/>\n"
                        "</Objects>\n",
                 DIAG_EINPUT, 11, "MeshInstance 2", "baseMeshId");
    EXPECT_ERROR(W_BOTH,
                 V6_XML "<Objects>\n"
                        "  <MeshInstance id=\"7\" baseMeshId=\"7\"/>\n"
                        "</Objects>\n",
                 DIAG_EINPUT, 10, "MeshInstance 7", "baseMeshId");
}

TEST_NO_LEAK(mesh_instance_undefined_base_rejected)
{
    EXPECT_ERROR(W_BOTH,
                 V6_XML "<Objects>\n"
                        "  <Mesh id=\"1\"><Material>1</Material><Faces>1 2 3</Faces></Mesh>\n"
                        "  <MeshInstance id=\"2\" baseMeshId=\"9\"/>\n"
                        "</Objects>\n",
                 DIAG_EINPUT, 11, "9 referenced by MeshInstance 2 is not defined", NULL);
    /* a Sphere's id is not in the Mesh/MeshInstance namespace */
    EXPECT_ERROR(W_BOTH,
                 V6_XML
                 "<Objects>\n"
                 "  <Sphere id=\"4\"><Material>1</Material><Center>1</Center><Radius>1</Radius>"
                 "</Sphere>\n"
                 "  <MeshInstance id=\"2\" baseMeshId=\"4\"/>\n"
                 "</Objects>\n",
                 DIAG_EINPUT, 11, "4 referenced by MeshInstance 2 is not defined", NULL);
    EXPECT_ERROR(W_BOTH,
                 V6_XML "<Objects>\n"
                        "  <MeshInstance id=\"2\"/>\n"
                        "</Objects>\n",
                 DIAG_EINPUT, 10, "MeshInstance 2", "baseMeshId");
}

/* §2 [H2-24]: meshes and instances share one id namespace; a baseMeshId that hits an id used
 * by both is ambiguous. */
TEST_NO_LEAK(mesh_instance_ambiguous_base_rejected)
{
    EXPECT_ERROR(W_BOTH,
                 V6_XML "<Objects>\n"
                        "  <Mesh id=\"1\"><Material>1</Material><Faces>1 2 3</Faces></Mesh>\n"
                        "  <Mesh id=\"2\"><Material>1</Material><Faces>1 2 3</Faces></Mesh>\n"
                        "  <MeshInstance id=\"1\" baseMeshId=\"2\"/>\n"
                        "  <MeshInstance id=\"3\" baseMeshId=\"1\"/>\n"
                        "</Objects>\n",
                 DIAG_EINPUT, 13, "MeshInstance 3", "ambiguous");
}

/* §10 two_berserkers: s2 = 0.75 -0.75 0.75 mirrors (det < 0); accepted. */
/* A long chain declared backwards (each instance before its base) is resolved or refused with
 * an error; it must not overflow the C stack (FORMAT §10 chains are resolved recursively). */
TEST_NO_LEAK(deep_instance_chain_does_not_overflow_the_stack)
{
    enum { N = 150000, LINE_MAX_BYTES = 128 };
    size_t cap = (size_t)N * LINE_MAX_BYTES + sizeof CAMERA_LINE + sizeof MATERIAL_LINE + 1024;
    char *xml = malloc(cap);
    REQUIRE(xml);
    size_t n = (size_t)snprintf(xml, cap,
                                "<Scene>\n%s%s<Transformations><Translation id=\"1\">1 0 0"
                                "</Translation></Transformations>\n"
                                "<VertexData>0 0 0 1 0 0 0 1 0</VertexData>\n<Objects>\n",
                                CAMERA_LINE, MATERIAL_LINE);
    for (int i = N; i >= 1 && n < cap; i--)
        n += (size_t)snprintf(xml + n, cap - n,
                              "<MeshInstance id=\"%d\" baseMeshId=\"%d\"><Transformations>t1"
                              "</Transformations></MeshInstance>\n",
                              i, i - 1);
    if (n < cap)
        n += (size_t)snprintf(xml + n, cap - n,
                              "<Mesh id=\"0\"><Material>1</Material><Faces>1 2 3</Faces></Mesh>\n"
                              "</Objects>\n</Scene>\n");
    REQUIRE(n < cap);
    struct diag d;
    struct scene *s = s_parse_doc(xml, &d);
    free(xml);
    if (s) {
        const struct scene_object *o = s_obj(s, SCENE_MESH, N, 0);
        REQUIRE(o);
        CHECK_NEAR(o->world_from_object.m[0][3], N, 0);
        CHECK_INT(s->nobjects, N + 1);
    } else {
        CHECK(d.code == DIAG_EINPUT || d.code == DIAG_ELIMIT);
        CHECK_CONTAINS(d.msg, "MeshInstance");
    }
    scene_destroy(&s);
}

TEST_NO_LEAK(mesh_instance_mirroring_accepted)
{
    struct scene *s =
        s_ok_frag(W_BOTH, V6_XML
                  "<Transformations><Scaling id=\"1\">-1 1 1</Scaling>"
                  "<Scaling id=\"2\">0.75 -0.75 0.75</Scaling></Transformations>\n"
                  "<Objects>\n"
                  "  <Mesh id=\"1\"><Material>1</Material><Faces>1 2 3</Faces></Mesh>\n"
                  "  <MeshInstance id=\"2\" baseMeshId=\"1\"><Transformations>s1</Transformations>"
                  "</MeshInstance>\n"
                  "  <MeshInstance id=\"3\" baseMeshId=\"1\" resetTransform=\"true\">"
                  "<Transformations>s2</Transformations></MeshInstance>\n"
                  "</Objects>\n");
    REQUIRE(s);
    const struct scene_object *o2 = s_obj(s, SCENE_MESH, 2, 0), *o3 = s_obj(s, SCENE_MESH, 3, 0);
    REQUIRE(o2 && o3);
    CHECK_MAT(o2->world_from_object, -1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1);
    CHECK(xform_det3(o3->world_from_object) < 0);
    struct diag d;
    diag_clear(&d);
    CHECK_INT(scene_commit(s, 1, &d), 0);
    scene_destroy(&s);
}

TEST_NO_LEAK(mesh_instance_bad_reset_transform_rejected)
{
    EXPECT_ERROR(W_BOTH,
                 V6_XML "<Objects>\n"
                        "  <Mesh id=\"1\"><Material>1</Material><Faces>1 2 3</Faces></Mesh>\n"
                        "  <MeshInstance id=\"2\" baseMeshId=\"1\" resetTransform=\"yes\"/>\n"
                        "</Objects>\n",
                 DIAG_EINPUT, 11, "MeshInstance 2", "'yes'");
}

/* ================================================================ errors, with lines */

TEST_NO_LEAK(undefined_material_names_material_and_object)
{
    static const char frag[] = "<VertexData>0 0 0 1 0 0 0 1 0</VertexData>\n"
                               "<Objects>\n"
                               "  <Mesh id=\"3\">\n"
                               "    <Material>7</Material>\n"
                               "    <Faces>1 2 3</Faces>\n"
                               "  </Mesh>\n"
                               "</Objects>\n";
    struct diag d;
    struct scene *s = s_parse_frag(W_BOTH, frag, &d);
    CHECK(s == NULL);
    CHECK_INT(d.code, DIAG_EINPUT);
    CHECK_INT(d.line, PRE_LINES + 4);
    CHECK(!strcmp(d.file, "t.xml"));
    CHECK(!strcmp(d.msg, "Material 7 referenced by Mesh 3 is not defined"));
    char line[DIAG_FILE_MAX + DIAG_MSG_MAX];
    diag_format(&d, line, sizeof line);
    CHECK(!strcmp(line, "t.xml:7: Material 7 referenced by Mesh 3 is not defined"));
    scene_destroy(&s);

    EXPECT_ERROR(W_BOTH,
                 "<VertexData>0 0 0</VertexData>\n"
                 "<Objects><Sphere id=\"2\"><Center>1</Center><Radius>1</Radius>\n"
                 "  <Material>8</Material></Sphere></Objects>\n",
                 DIAG_EINPUT, 3, "Material 8 referenced by Sphere 2 is not defined", NULL);
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>0 0 0 1 0 0 0 1 0</VertexData>\n"
                 "<Objects><Triangle id=\"5\"><Indices>1 2 3</Indices>\n"
                 "  <Material>0</Material></Triangle></Objects>\n",
                 DIAG_EINPUT, 3, "Material 0 referenced by Triangle 5 is not defined", NULL);
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>0 0 0</VertexData>\n"
                 "<Objects><Plane id=\"6\"><Point>1</Point><Normal>0 1 0</Normal>\n"
                 "  <Material>2</Material></Plane></Objects>\n",
                 DIAG_EINPUT, 3, "Material 2 referenced by Plane 6 is not defined", NULL);
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>0 0 0 1 0 0 0 1 0</VertexData>\n"
                 "<Objects><Mesh id=\"1\"><Material>1</Material><Faces>1 2 3</Faces>"
                 "</Mesh>\n"
                 "  <MeshInstance id=\"4\" baseMeshId=\"1\">\n"
                 "    <Material>3</Material></MeshInstance></Objects>\n",
                 DIAG_EINPUT, 4, "Material 3 referenced by MeshInstance 4 is not defined", NULL);
}

TEST_NO_LEAK(object_without_material_rejected)
{
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>0 0 0</VertexData>\n"
                 "<Objects>\n"
                 "  <Sphere id=\"2\"><Center>1</Center><Radius>1</Radius></Sphere>\n"
                 "</Objects>\n",
                 DIAG_EINPUT, 3, "Sphere 2", "Material");
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>0 0 0 1 0 0 0 1 0</VertexData>\n"
                 "<Objects>\n"
                 "  <Mesh id=\"2\"><Faces>1 2 3</Faces></Mesh>\n"
                 "</Objects>\n",
                 DIAG_EINPUT, 3, "Mesh 2", "Material");
}

TEST_NO_LEAK(undefined_transformation_rejected)
{
    EXPECT_ERROR(W_BOTH,
                 "<Transformations><Scaling id=\"1\">1 1 1</Scaling></Transformations>\n"
                 "<VertexData>0 0 0</VertexData>\n"
                 "<Objects><Sphere id=\"1\"><Material>1</Material><Center>1</Center>\n"
                 "  <Radius>1</Radius>\n"
                 "  <Transformations>s1 s4</Transformations>\n"
                 "</Sphere></Objects>\n",
                 DIAG_EINPUT, 5, "Scaling 4 referenced by Sphere 1 is not defined", NULL);
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>0 0 0 1 0 0 0 1 0</VertexData>\n"
                 "<Objects><Mesh id=\"3\"><Material>1</Material><Faces>1 2 3</Faces>\n"
                 "  <Transformations>\n"
                 "    t1\n"
                 "  </Transformations>\n"
                 "</Mesh></Objects>\n",
                 DIAG_EINPUT, 4, "Translation 1 referenced by Mesh 3 is not defined", NULL);
    char *f = s_camera_frag(CAM_STD, "ImageName",
                            "<ImageName>t.png</ImageName><Transformations>r2</Transformations>");
    EXPECT_ERROR(W_MATERIAL, f, DIAG_EINPUT, 9, "Rotation 2 referenced by Camera 1", NULL);
    free(f);
    EXPECT_ERROR(W_BOTH,
                 "<Lights><PointLight id=\"3\"><Position>0 0 0</Position>"
                 "<Intensity>1 1 1</Intensity>\n"
                 "  <Transformations>c1</Transformations></PointLight></Lights>\n",
                 DIAG_EINPUT, 2, "Composite 1 referenced by PointLight 3", NULL);
    /* not a reference at all */
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>0 0 0</VertexData>\n"
                 "<Objects><Sphere id=\"1\"><Material>1</Material><Center>1</Center>"
                 "<Radius>1</Radius>\n"
                 "  <Transformations>x1</Transformations></Sphere></Objects>\n",
                 DIAG_EINPUT, 3, "'x1'", "Sphere 1");
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>0 0 0</VertexData>\n"
                 "<Objects><Sphere id=\"1\"><Material>1</Material><Center>1</Center>"
                 "<Radius>1</Radius>\n"
                 "  <Transformations>t</Transformations></Sphere></Objects>\n",
                 DIAG_EINPUT, 3, "'t'", "Sphere 1");
}

TEST_NO_LEAK(bad_number_rejected_with_its_line)
{
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>\n"
                 "  0 0 0\n"
                 "  1 abc 0\n"
                 "</VertexData>\n",
                 DIAG_EINPUT, 3, "VertexData", "'abc'");
    EXPECT_ERROR(W_BOTH, "<BackgroundColor>1 2 three</BackgroundColor>\n", DIAG_EINPUT, 1,
                 "BackgroundColor", "'three'");
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>0 0 0</VertexData>\n"
                 "<Objects><Sphere id=\"1\"><Material>1</Material><Center>1</Center>\n"
                 "  <Radius>1,5</Radius></Sphere></Objects>\n",
                 DIAG_EINPUT, 3, "Radius of Sphere 1", "'1,5'");
    EXPECT_ERROR(W_CAMERA,
                 "<Materials><Material id=\"2\">\n"
                 "  <AmbientReflectance>0.1 0.1 O.1</AmbientReflectance>\n"
                 "</Material></Materials>\n",
                 DIAG_EINPUT, 2, "AmbientReflectance of Material 2", "'O.1'");
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>0 0 0 1 0 0 0 1 0</VertexData>\n"
                 "<Objects><Mesh id=\"1\"><Material>1</Material>\n"
                 "  <Faces>1 2 3.0</Faces></Mesh></Objects>\n",
                 DIAG_EINPUT, 3, "Faces of Mesh 1", "'3.0'");
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>0 0 0</VertexData>\n"
                 "<Objects>\n"
                 "  <Sphere id=\"x\"><Material>1</Material><Center>1</Center>"
                 "<Radius>1</Radius></Sphere>\n"
                 "</Objects>\n",
                 DIAG_EINPUT, 3, "Sphere", "'x'");
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>0 0 0</VertexData>\n"
                 "<Objects>\n"
                 "  <Sphere><Material>1</Material><Center>1</Center>"
                 "<Radius>1</Radius></Sphere>\n"
                 "</Objects>\n",
                 DIAG_EINPUT, 3, "Sphere", "id");
}

TEST_NO_LEAK(non_finite_and_out_of_range_numbers_rejected)
{
    static const struct {
        const char *frag;
        int line;
        const char *n1, *n2;
    } cases[] = {
        {"<VertexData>0 nan 0</VertexData>\n", 1, "VertexData", "finite"},
        {"<VertexData>0 0\n inf</VertexData>\n", 2, "VertexData", "finite"},
        {"<VertexData>-infinity 0 0</VertexData>\n", 1, "VertexData", "finite"},
        {"<VertexData>\n1e39 0 0</VertexData>\n", 2, "VertexData", "range"},
        {"<VertexData>0 -1e39 0</VertexData>\n", 1, "VertexData", "range"},
        {"<BackgroundColor>1e39 0 0</BackgroundColor>\n", 1, "BackgroundColor", "range"},
        {"<ShadowRayEpsilon>NaN</ShadowRayEpsilon>\n", 1, "ShadowRayEpsilon", "finite"},
        {"<IntersectionTestEpsilon>inf</IntersectionTestEpsilon>\n", 1, "IntersectionTestEpsilon",
         "finite"},
        {"<Transformations>\n<Translation id=\"1\">0 NaN 0</Translation></Transformations>\n", 2,
         "Translation 1", "finite"},
        {"<Transformations>\n<Rotation id=\"1\">1e39 0 0 1</Rotation></Transformations>\n", 2,
         "Rotation 1", "range"},
        {"<VertexData>0 0 0</VertexData>\n<Objects><Sphere id=\"1\"><Material>1</Material>"
         "<Center>1</Center>\n<Radius>inf</Radius></Sphere></Objects>\n",
         3, "Radius of Sphere 1", "finite"},
        {"<Lights><PointLight id=\"1\"><Position>0 0 0</Position>\n"
         "<Intensity>1e39 1 1</Intensity></PointLight></Lights>\n",
         2, "Intensity of PointLight 1", "range"},
        {"<Materials><Material id=\"2\"><AmbientReflectance>0 0 0</AmbientReflectance>\n"
         "<PhongExponent>inf</PhongExponent></Material></Materials>\n",
         2, "PhongExponent of Material 2", "finite"},
    };
    for (size_t i = 0; i < NELEM(cases); i++)
        EXPECT_ERROR(W_BOTH, cases[i].frag, DIAG_EINPUT, cases[i].line, cases[i].n1, cases[i].n2);
}

/* Float ray arithmetic overflows far out: coordinates beyond SCENE_FILE_MAX_COORD, as written or
 * after transforms, are refused on the element that puts them there. */
TEST_NO_LEAK(coordinates_beyond_the_supported_range_rejected)
{
    EXPECT_ERROR(W_BOTH, "<VertexData>\n0 0 0\n0 2e12 0\n</VertexData>\n", DIAG_EINPUT, 3,
                 "VertexData", "range");
    EXPECT_ERROR(W_BOTH,
                 "<Transformations><Translation id=\"1\">2e12 0 0</Translation>"
                 "</Transformations>\n"
                 "<VertexData>0 0 0</VertexData>\n"
                 "<Objects>\n"
                 "  <Sphere id=\"1\"><Material>1</Material><Center>1</Center>"
                 "<Radius>1</Radius><Transformations>t1</Transformations></Sphere>\n"
                 "</Objects>\n",
                 DIAG_EINPUT, 4, "Sphere 1", "range");
    EXPECT_ERROR(W_BOTH,
                 "<Transformations><Scaling id=\"1\">1e10 1e10 1e10</Scaling>"
                 "</Transformations>\n"
                 "<VertexData>0 0 0 1e6 0 0 0 1 0</VertexData>\n"
                 "<Objects>\n"
                 "  <Mesh id=\"1\"><Material>1</Material><Faces>1 2 3</Faces></Mesh>\n"
                 "  <MeshInstance id=\"2\" baseMeshId=\"1\">"
                 "<Transformations>s1</Transformations></MeshInstance>\n"
                 "</Objects>\n",
                 DIAG_EINPUT, 5, "MeshInstance 2", "range");
    /* just inside (SCENE_FILE_MAX_COORD is 1e12) */
    struct scene *s = s_ok_frag(W_BOTH, "<VertexData>0 0 0 9e11 0 0 0 1 0</VertexData>\n"
                                        "<Objects><Mesh id=\"1\"><Material>1</Material>"
                                        "<Faces>1 2 3</Faces></Mesh></Objects>\n");
    CHECK(s != NULL);
    scene_destroy(&s);
}

TEST_NO_LEAK(vertex_id_zero_or_past_the_end_rejected)
{
    static const struct {
        const char *objects;
        int line; /* of the fragment: VertexData is line 1, <Objects> line 2 */
        const char *n1, *n2;
    } cases[] = {
        {"<Mesh id=\"1\"><Material>1</Material><Faces>0 1 2</Faces></Mesh>\n", 3, "Faces of Mesh 1",
         "vertex 0"},
        {"<Mesh id=\"1\"><Material>1</Material><Faces>\n1 2 3\n1 2 4\n</Faces></Mesh>\n", 5,
         "Faces of Mesh 1", "vertex 4"},
        {"<Mesh id=\"1\"><Material>1</Material><Faces>-1 1 2</Faces></Mesh>\n", 3,
         "Faces of Mesh 1", "vertex -1"},
        {"<Mesh id=\"2\"><Material>1</Material><Faces vertexOffset=\"-1\">1 2 3</Faces></Mesh>\n",
         3, "Faces of Mesh 2", "vertex 0"},
        {"<Triangle id=\"1\"><Material>1</Material><Indices>1 2 4</Indices></Triangle>\n", 3,
         "Indices of Triangle 1", "vertex 4"},
        {"<Sphere id=\"1\"><Material>1</Material><Center>0</Center><Radius>1</Radius>"
         "</Sphere>\n",
         3, "Center of Sphere 1", "vertex 0"},
        {"<Sphere id=\"1\"><Material>1</Material><Center>4</Center><Radius>1</Radius>"
         "</Sphere>\n",
         3, "Center of Sphere 1", "vertex 4"},
        {"<Plane id=\"1\"><Material>1</Material><Point>4</Point><Normal>0 1 0</Normal>"
         "</Plane>\n",
         3, "Point of Plane 1", "vertex 4"},
    };
    for (size_t i = 0; i < NELEM(cases); i++) {
        char *f = s_cat("<VertexData>0 0 0 1 0 0 0 1 0</VertexData>\n<Objects>\n", cases[i].objects,
                        "</Objects>\n", (const char *)NULL);
        EXPECT_ERROR(W_BOTH, f, DIAG_EINPUT, cases[i].line, cases[i].n1, cases[i].n2);
        free(f);
    }
    /* no VertexData at all */
    EXPECT_ERROR(W_BOTH,
                 "<Objects>\n<Sphere id=\"1\"><Material>1</Material><Center>1</Center>"
                 "<Radius>1</Radius></Sphere>\n</Objects>\n",
                 DIAG_EINPUT, 2, "Center of Sphere 1", "vertex 1");
}

TEST_NO_LEAK(counts_not_multiple_of_three_rejected)
{
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>0 0 0 1 0 0 0 1 0</VertexData>\n"
                 "<Objects><Mesh id=\"1\"><Material>1</Material>\n"
                 "  <Faces>1 2 3 1 2</Faces></Mesh></Objects>\n",
                 DIAG_EINPUT, 3, "Faces of Mesh 1", "multiple of 3");
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>0 0 0 1 0 0 0 1 0</VertexData>\n"
                 "<Objects><Triangle id=\"1\"><Material>1</Material>\n"
                 "  <Indices>1 2</Indices></Triangle></Objects>\n",
                 DIAG_EINPUT, 3, "Indices of Triangle 1", NULL);
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>0 0 0 1 0 0 0 1 0</VertexData>\n"
                 "<Objects><Triangle id=\"1\"><Material>1</Material>\n"
                 "  <Indices>1 2 3 1</Indices></Triangle></Objects>\n",
                 DIAG_EINPUT, 3, "Indices of Triangle 1", NULL);
    EXPECT_ERROR(W_BOTH, "<VertexData>0 0 0 1</VertexData>\n", DIAG_EINPUT, 1, "VertexData",
                 "multiple of 3");
}

/* Parses a fragment that must fail with `needle`, at fragment line a or b. */
static void s_expect_line_either(const char *frag, const char *needle, int a, int b, int at)
{
    struct diag d;
    struct scene *s = s_parse_frag(W_BOTH, frag, &d);
    if (s || !strstr(d.msg, needle) || (d.line != PRE_LINES + a && d.line != PRE_LINES + b)) {
        fprintf(stderr,
                "  %s:%d: expected \"%s\" at line %d or %d, got %s at line %d: %s\n"
                "  for fragment:\n%s\n",
                __FILE__, at, needle, PRE_LINES + a, PRE_LINES + b, s ? "a scene" : "an error",
                d.line, d.msg, frag);
        test_failures_in_this_test++;
    }
    scene_destroy(&s);
}

/* A count error on text spanning several lines points at the element or at its last value,
 * not at the closing tag after trailing blank lines. */
TEST_NO_LEAK(count_error_on_multiline_text_points_into_the_values)
{
    s_expect_line_either("<VertexData>0 0 0 1 0 0 0 1 0</VertexData>\n"
                         "<Objects><Mesh id=\"1\"><Material>1</Material>\n"
                         "  <Faces>\n"
                         "    1 2 3\n"
                         "    1 2\n"
                         "\n"
                         "  </Faces>\n"
                         "</Mesh></Objects>\n",
                         "multiple of 3", 3, 5, __LINE__);
    s_expect_line_either("<VertexData>\n"
                         "  0 0 0\n"
                         "  1 0\n"
                         "\n"
                         "</VertexData>\n",
                         "multiple of 3", 1, 3, __LINE__);
}

/* Line numbers count the source lines: a comment spanning lines inside a value list must
 * not shift the line of a later error. */
TEST_NO_LEAK(error_lines_survive_comments_inside_values)
{
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>\n"
                 "  0 0 0 <!-- the first\n"
                 "  vertex -->\n"
                 "  1 abc 0\n"
                 "</VertexData>\n",
                 DIAG_EINPUT, 4, "VertexData", "'abc'");
}

TEST_NO_LEAK(image_resolution_invalid_rejected)
{
    static const struct {
        const char *value;
        int code;
        const char *needle;
    } cases[] = {
        {"0 0", DIAG_EINPUT, "range"},          {"100000 100000", DIAG_EINPUT, "range"},
        {"800.5 600", DIAG_EINPUT, "'800.5'"},  {"800", DIAG_EINPUT, "found 1"},
        {"", DIAG_EINPUT, "found 0"},           {"800 600 1", DIAG_EINPUT, "more than 2"},
        {"-800 600", DIAG_EINPUT, "range"},     {"800 0x10", DIAG_EINPUT, "'0x10'"},
        {"32768 32768", DIAG_ELIMIT, "pixels"},
    };
    for (size_t i = 0; i < NELEM(cases); i++) {
        char line[128];
        snprintf(line, sizeof line, "<ImageResolution>%s</ImageResolution>", cases[i].value);
        char *f = s_camera_frag(CAM_STD, "ImageResolution", line);
        EXPECT_ERROR(W_MATERIAL, f, cases[i].code, 8, "ImageResolution of Camera 1",
                     cases[i].needle);
        free(f);
    }
}

TEST_NO_LEAK(camera_missing_children_rejected)
{
    static const char *const std_tags[] = {
        "Position", "Gaze", "Up", "NearPlane", "NearDistance", "ImageResolution", "ImageName"};
    static const char *const lookat_tags[] = {"Position",     "GazePoint",       "Up",       "FovY",
                                              "NearDistance", "ImageResolution", "ImageName"};
    for (size_t i = 0; i < NELEM(std_tags); i++) {
        char *f = s_camera_frag(CAM_STD, std_tags[i], "");
        char needle[64];
        snprintf(needle, sizeof needle, "Camera 1 has no %s", std_tags[i]);
        EXPECT_ERROR(W_MATERIAL, f, DIAG_EINPUT, 2, needle, NULL);
        free(f);
    }
    for (size_t i = 0; i < NELEM(lookat_tags); i++) {
        char *f = s_camera_frag(CAM_LOOKAT, lookat_tags[i], "");
        char needle[64];
        snprintf(needle, sizeof needle, "Camera 1 has no %s", lookat_tags[i]);
        EXPECT_ERROR(W_MATERIAL, f, DIAG_EINPUT, 2, needle, NULL);
        free(f);
    }
    /* a look-at camera has a GazePoint, not a Gaze */
    char *f = s_camera_frag(CAM_LOOKAT, "GazePoint", "<Gaze>0 0 -1</Gaze>");
    EXPECT_ERROR(W_MATERIAL, f, DIAG_EINPUT, 2, "Camera 1 has no GazePoint", NULL);
    free(f);
}

TEST_NO_LEAK(camera_invalid_values_rejected)
{
    static const struct {
        const char *const *cam;
        const char *tag, *repl;
        int line;
        const char *needle;
    } cases[] = {
        {CAM_STD, "NearDistance", "<NearDistance>0</NearDistance>", 7, "NearDistance of Camera 1"},
        {CAM_STD, "NearDistance", "<NearDistance>-1</NearDistance>", 7, "NearDistance of Camera 1"},
        {CAM_STD, "NearPlane", "<NearPlane>-1 1 -1</NearPlane>", 6, "NearPlane of Camera 1"},
        {CAM_STD, "NearPlane", "<NearPlane>-1 1 -1 1 1 1</NearPlane>", 6, "NearPlane of Camera 1"},
        {CAM_STD, "NearPlane", "<NearPlane>1 1 -1 1</NearPlane>", 6, "NearPlane of Camera 1"},
        {CAM_STD, "Position", "<Position>0 0</Position>", 3, "Position of Camera 1"},
        {CAM_STD, "Gaze", "<Gaze>0 0 0</Gaze>", 2, "Camera 1"},
        {CAM_STD, "Up", "<Up>0 0 5</Up>", 2, "Camera 1"},
        {CAM_LOOKAT, "GazePoint", "<GazePoint>0 0 0</GazePoint>", 2, "Camera 1"},
        {CAM_LOOKAT, "FovY", "<FovY>0</FovY>", 6, "FovY of Camera 1"},
        {CAM_LOOKAT, "FovY", "<FovY>180</FovY>", 6, "FovY of Camera 1"},
        {CAM_LOOKAT, "FovY", "<FovY>-30</FovY>", 6, "FovY of Camera 1"},
    };
    for (size_t i = 0; i < NELEM(cases); i++) {
        char *f = s_camera_frag(cases[i].cam, cases[i].tag, cases[i].repl);
        EXPECT_ERROR(W_MATERIAL, f, DIAG_EINPUT, cases[i].line, cases[i].needle, NULL);
        free(f);
    }
    /* an unknown camera type */
    char *f = s_camera_frag(CAM_STD, NULL, NULL);
    const char *p = strstr(f, "<Camera id=\"1\">\n");
    char *g = s_cat("<Cameras>\n  <Camera id=\"1\" type=\"orthographic\">\n",
                    p ? p + strlen("<Camera id=\"1\">\n") : "", (const char *)NULL);
    free(f);
    EXPECT_ERROR(W_MATERIAL, g, DIAG_EINPUT, 2, "Camera 1", "'orthographic'");
    free(g);
}

/* The output is written under ImageName: it must be a plain file name. */
TEST_NO_LEAK(image_name_must_be_a_plain_file_name)
{
    static const char *const bad[] = {"a/b.png", "..",  ".",    "../up.png", "/tmp/x.png",
                                      "",        "   ", " .. ", "a\tb.png"};
    for (size_t i = 0; i < NELEM(bad); i++) {
        char line[128];
        snprintf(line, sizeof line, "<ImageName>%s</ImageName>", bad[i]);
        char *f = s_camera_frag(CAM_STD, "ImageName", line);
        EXPECT_ERROR(W_MATERIAL, f, DIAG_EINPUT, 9, "ImageName", NULL);
        free(f);
    }
    char *f = s_camera_frag(CAM_STD, "ImageName", "<ImageName>..png</ImageName>");
    struct scene *s = s_ok_frag(W_MATERIAL, f);
    free(f);
    CHECK(s && !strcmp(s->cameras[0].image_name, "..png"));
    scene_destroy(&s);
}

TEST_NO_LEAK(duplicate_image_name_across_cameras_rejected)
{
    EXPECT_ERROR(W_MATERIAL,
                 "<Cameras>\n"
                 "  <Camera id=\"1\"><Position>0 0 0</Position><Gaze>0 0 -1</Gaze><Up>0 1 0</Up>"
                 "<NearPlane>-1 1 -1 1</NearPlane><NearDistance>1</NearDistance>"
                 "<ImageResolution>8 8</ImageResolution><ImageName>a.png</ImageName></Camera>\n"
                 "  <Camera id=\"2\"><Position>0 0 0</Position><Gaze>0 0 -1</Gaze><Up>0 1 0</Up>"
                 "<NearPlane>-1 1 -1 1</NearPlane><NearDistance>1</NearDistance>"
                 "<ImageResolution>8 8</ImageResolution>\n"
                 "    <ImageName> a.png </ImageName></Camera>\n"
                 "</Cameras>\n",
                 DIAG_EINPUT, 4, "Camera 2", "Camera 1");
}

TEST_NO_LEAK(scene_without_camera_rejected)
{
    EXPECT_ERROR(W_MATERIAL, "<Lights><AmbientLight>1 1 1</AmbientLight></Lights>\n", DIAG_EINPUT,
                 -1, "Camera", NULL);
    EXPECT_ERROR(W_MATERIAL, "<Cameras>\n</Cameras>\n", DIAG_EINPUT, -1, "Camera", NULL);
    EXPECT_DOC_ERROR("<Scene>\n</Scene>\n", DIAG_EINPUT, 1, "Camera", NULL);
}

TEST_NO_LEAK(root_element_must_be_scene)
{
    EXPECT_DOC_ERROR("<Scenes><Cameras/></Scenes>\n", DIAG_EINPUT, 1, "<Scene>", NULL);
    EXPECT_DOC_ERROR("\n\n<scene/>\n", DIAG_EINPUT, 3, "<Scene>", NULL);
}

TEST_NO_LEAK(malformed_xml_reports_the_line)
{
    /* the unclosed <Position> is found at the </Camera> of line 5 */
    EXPECT_DOC_ERROR("<Scene>\n"
                     "  <Cameras>\n"
                     "    <Camera id=\"1\">\n"
                     "      <Position>0 0 0\n"
                     "    </Camera>\n"
                     "  </Cameras>\n"
                     "</Scene>\n",
                     DIAG_EINPUT, 5, "malformed XML", "Position");
    EXPECT_DOC_ERROR("<Scene>\n<Cameras>\n<Camera id=1>\n</Camera>\n</Cameras>\n</Scene>\n",
                     DIAG_EINPUT, 3, "malformed XML", NULL);
    EXPECT_DOC_ERROR("<Scene>\n</Scene>\n<Scene/>\n", DIAG_EINPUT, 3, "malformed XML", NULL);
    EXPECT_DOC_ERROR("<Scene>\n<VertexData>1 &amp 2</VertexData>\n</Scene>\n", DIAG_EINPUT, 2,
                     "malformed XML", NULL);
}

/* The "billion laughs": a few hundred bytes of entity declarations that expand a million-fold
 * (18 MB of VertexData here; two more levels give 1.8 GB) must be refused, not expanded. */
TEST_NO_LEAK(entity_expansion_is_bounded)
{
#if !TEST_UNDER_SHADOW_SANITIZER
    struct rlimit rl = {(rlim_t)1 << 30, (rlim_t)1 << 30};
    CHECK(setrlimit(RLIMIT_AS, &rl) == 0);
#endif
    char xml[4096], *w = xml;
    w += sprintf(w, "<!DOCTYPE Scene [<!ENTITY l0 \"1 2 3 4 5 6 7 8 9 \">");
    for (int i = 1; i <= 6; i++) {
        w += sprintf(w, "<!ENTITY l%d \"", i);
        for (int k = 0; k < 10; k++)
            w += sprintf(w, "&l%d;", i - 1);
        w += sprintf(w, "\">");
    }
    sprintf(w, "]>\n<Scene>\n%s%s<VertexData>&l6;</VertexData>\n</Scene>\n", CAMERA_LINE,
            MATERIAL_LINE);
    struct diag d;
    struct scene *s = s_parse_doc(xml, &d);
    CHECK(s == NULL);
    if (s)
        fprintf(stderr, "  a %zu-byte document expanding 10^6-fold was accepted\n", strlen(xml));
    CHECK(d.code == DIAG_EINPUT || d.code == DIAG_ELIMIT);
    scene_destroy(&s);
}

TEST_NO_LEAK(empty_document_rejected)
{
    struct diag d;
    diag_clear(&d);
    struct scene *s = scene_file_parse("", 0, "t.xml", s_ply_cb, &g_lib, &d);
    CHECK(s == NULL);
    CHECK_INT(d.code, DIAG_EINPUT);
    CHECK(!strcmp(d.file, "t.xml"));
    CHECK(d.msg[0] != '\0');
    scene_destroy(&s);
    CHECK_CONTAINS(d.msg, "the scene file is empty");
    EXPECT_DOC_ERROR("  \n\n", DIAG_EINPUT, -1, "the scene file is empty", NULL);
    /* a buffer that is not NUL-terminated is read only up to len */
    diag_clear(&d);
    static const char buf[] = "<Scene>"; /* len 0 of a non-empty buffer */
    s = scene_file_parse(buf, 0, "t.xml", s_ply_cb, &g_lib, &d);
    CHECK(s == NULL);
    CHECK_INT(d.code, DIAG_EINPUT);
    scene_destroy(&s);
}

TEST_NO_LEAK(max_recursion_depth_limits)
{
    char frag[128];
    snprintf(frag, sizeof frag, "<MaxRecursionDepth>%d</MaxRecursionDepth>\n",
             SCENE_FILE_MAX_DEPTH);
    struct scene *s = s_ok_frag(W_BOTH, frag);
    CHECK(s && s->max_depth == SCENE_FILE_MAX_DEPTH);
    scene_destroy(&s);
    s = s_ok_frag(W_BOTH, "<MaxRecursionDepth>0</MaxRecursionDepth>\n"); /* given: no bounce */
    CHECK(s && s->max_depth == 0);
    scene_destroy(&s);
    snprintf(frag, sizeof frag, "<MaxRecursionDepth>\n%d\n</MaxRecursionDepth>\n",
             SCENE_FILE_MAX_DEPTH + 1);
    EXPECT_ERROR(W_BOTH, frag, DIAG_EINPUT, 2, "MaxRecursionDepth", "range");
    EXPECT_ERROR(W_BOTH, "<MaxRecursionDepth>-1</MaxRecursionDepth>\n", DIAG_EINPUT, 1,
                 "MaxRecursionDepth", "range");
    EXPECT_ERROR(W_BOTH, "<MaxRecursionDepth>99999999999999999999</MaxRecursionDepth>\n",
                 DIAG_EINPUT, 1, "MaxRecursionDepth", "range");
    EXPECT_ERROR(W_BOTH, "<MaxRecursionDepth>2.5</MaxRecursionDepth>\n", DIAG_EINPUT, 1,
                 "MaxRecursionDepth", "'2.5'");
    EXPECT_ERROR(W_BOTH, "<MaxRecursionDepth>2 3</MaxRecursionDepth>\n", DIAG_EINPUT, 1,
                 "MaxRecursionDepth", NULL);
    EXPECT_ERROR(W_BOTH, "<MaxRecursionDepth></MaxRecursionDepth>\n", DIAG_EINPUT, 1,
                 "MaxRecursionDepth", NULL);
}

TEST_NO_LEAK(sphere_radius_must_be_positive)
{
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>0 0 0</VertexData>\n"
                 "<Objects><Sphere id=\"3\"><Material>1</Material><Center>1</Center>\n"
                 "  <Radius>-1</Radius></Sphere></Objects>\n",
                 DIAG_EINPUT, 3, "Radius of Sphere 3", NULL);
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>0 0 0</VertexData>\n"
                 "<Objects><Sphere id=\"3\"><Material>1</Material><Center>1</Center>\n"
                 "  <Radius>0</Radius></Sphere></Objects>\n",
                 DIAG_EINPUT, 3, "Radius of Sphere 3", NULL);
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>0 0 0</VertexData>\n"
                 "<Objects>\n"
                 "  <Sphere id=\"3\"><Material>1</Material><Center>1</Center></Sphere>\n"
                 "</Objects>\n",
                 DIAG_EINPUT, 3, "Sphere 3 has no Radius", NULL);
}

TEST_NO_LEAK(plane_normal_must_be_non_zero)
{
    EXPECT_ERROR(W_BOTH,
                 "<VertexData>0 0 0</VertexData>\n"
                 "<Objects><Plane id=\"2\"><Material>1</Material><Point>1</Point>\n"
                 "  <Normal>0 0 0</Normal></Plane></Objects>\n",
                 DIAG_EINPUT, 3, "Normal of Plane 2", NULL);
}

/* A scaling by zero cannot be inverted (rays are transformed by M^-1): error on the object. */
TEST_NO_LEAK(singular_transformation_on_an_object_rejected)
{
    static const struct {
        const char *object;
        const char *owner;
    } cases[] = {
        {"<Sphere id=\"1\"><Material>1</Material><Center>1</Center><Radius>1</Radius>"
         "<Transformations>t1 s1</Transformations></Sphere>\n",
         "Sphere 1"},
        {"<Triangle id=\"2\"><Material>1</Material><Indices>1 2 3</Indices>"
         "<Transformations>s1</Transformations></Triangle>\n",
         "Triangle 2"},
        {"<Plane id=\"3\"><Material>1</Material><Point>1</Point><Normal>0 1 0</Normal>"
         "<Transformations>s1</Transformations></Plane>\n",
         "Plane 3"},
        {"<Mesh id=\"4\"><Material>1</Material><Faces>1 2 3</Faces>"
         "<Transformations>s1</Transformations></Mesh>\n",
         "Mesh 4"},
        {"<Mesh id=\"4\"><Material>1</Material><Faces>1 2 3</Faces>"
         "<Transformations>c1</Transformations></Mesh>\n",
         "Mesh 4"},
        {"<MeshInstance id=\"5\" baseMeshId=\"9\"><Transformations>s1</Transformations>"
         "</MeshInstance>\n",
         "MeshInstance 5"},
        {"<MeshInstance id=\"5\" baseMeshId=\"9\" resetTransform=\"true\">"
         "<Transformations>t1 s1</Transformations></MeshInstance>\n",
         "MeshInstance 5"},
    };
    for (size_t i = 0; i < NELEM(cases); i++) {
        char *f = s_cat("<Transformations><Scaling id=\"1\">0 1 1</Scaling>"
                        "<Translation id=\"1\">1 2 3</Translation>"
                        "<Composite id=\"1\">0 0 0 1 0 0 0 2 0 0 0 3 0 0 0 1</Composite>"
                        "</Transformations>\n"
                        "<VertexData>0 0 0 1 0 0 0 1 0</VertexData>\n"
                        "<Objects>\n"
                        "<Mesh id=\"9\"><Material>1</Material><Faces>1 2 3</Faces></Mesh>\n",
                        cases[i].object, "</Objects>\n", (const char *)NULL);
        EXPECT_ERROR(W_BOTH, f, DIAG_EINPUT, 5, cases[i].owner, "singular");
        free(f);
    }
}

/* A missing PLY keeps DIAG_ENOENT (exit status, retry policy) and names the path and the
 * Mesh that wanted it. */
TEST_NO_LEAK(missing_ply_is_enoent_naming_path_and_mesh)
{
    struct diag d;
    struct scene *s = s_parse_frag(W_BOTH,
                                   "<Objects>\n"
                                   "  <Mesh id=\"4\"><Material>1</Material>\n"
                                   "    <Faces plyFile=\"ply/missing.ply\"/>\n"
                                   "  </Mesh>\n"
                                   "</Objects>\n",
                                   &d);
    CHECK(s == NULL);
    CHECK_INT(d.code, DIAG_ENOENT);
    CHECK_INT(d.line, PRE_LINES + 3);
    CHECK(!strcmp(d.file, "t.xml"));
    CHECK_CONTAINS(d.msg, "ply/missing.ply");
    CHECK_CONTAINS(d.msg, "No such file or directory");
    CHECK_CONTAINS(d.msg, "Mesh 4");
    CHECK_INT(g_lib.calls, 1);
    scene_destroy(&s);
    /* a mesh loaded before the failure is released (the leak check would see it) */
    s = s_parse_frag(W_BOTH,
                     "<Objects>\n"
                     "  <Mesh id=\"1\"><Material>1</Material><Faces plyFile=\"tri.ply\"/></Mesh>\n"
                     "  <Mesh id=\"2\"><Material>1</Material><Faces plyFile=\"gone.ply\"/></Mesh>\n"
                     "</Objects>\n",
                     &d);
    CHECK(s == NULL);
    CHECK_INT(d.code, DIAG_ENOENT);
    CHECK_CONTAINS(d.msg, "gone.ply");
    CHECK_CONTAINS(d.msg, "Mesh 2");
    scene_destroy(&s);
}

/* A PLY that fails to parse keeps the PLY's own location and names the Mesh and scene line. */
TEST_NO_LEAK(broken_ply_keeps_its_location_and_names_the_mesh)
{
    struct diag d;
    struct scene *s = s_parse_frag(W_BOTH,
                                   "<Objects>\n"
                                   "  <Mesh id=\"2\"><Material>1</Material>\n"
                                   "    <Faces plyFile=\"bad.ply\"/></Mesh>\n"
                                   "</Objects>\n",
                                   &d);
    CHECK(s == NULL);
    CHECK_INT(d.code, DIAG_EINPUT);
    CHECK(!strcmp(d.file, "bad.ply"));
    CHECK_INT(d.line, 7);
    CHECK_CONTAINS(d.msg, "vertex index 9");
    CHECK_CONTAINS(d.msg, "Mesh 2");
    char where[32];
    snprintf(where, sizeof where, "t.xml:%d", PRE_LINES + 3);
    CHECK_CONTAINS(d.msg, where);
    scene_destroy(&s);
}

TEST_NO_LEAK(negative_light_values_rejected)
{
    EXPECT_ERROR(W_BOTH, "<Lights>\n  <AmbientLight>1 -1 1</AmbientLight>\n</Lights>\n",
                 DIAG_EINPUT, 2, "AmbientLight", NULL);
    EXPECT_ERROR(W_BOTH,
                 "<Lights><PointLight id=\"2\"><Position>0 0 0</Position>\n"
                 "  <Intensity>1 1 -5</Intensity></PointLight></Lights>\n",
                 DIAG_EINPUT, 2, "Intensity of PointLight 2", NULL);
    EXPECT_ERROR(W_BOTH,
                 "<Lights>\n  <PointLight id=\"2\"><Intensity>1 1 1</Intensity>"
                 "</PointLight>\n</Lights>\n",
                 DIAG_EINPUT, 2, "PointLight 2 has no Position", NULL);
}

TEST_NO_LEAK(mesh_without_faces_rejected)
{
    EXPECT_ERROR(W_BOTH, "<Objects>\n  <Mesh id=\"6\"><Material>1</Material></Mesh>\n</Objects>\n",
                 DIAG_EINPUT, 2, "Mesh 6", "Faces");
    EXPECT_ERROR(W_BOTH,
                 "<Objects>\n  <Mesh id=\"6\"><Material>1</Material>\n"
                 "    <Faces plyFile=\"\"/></Mesh>\n</Objects>\n",
                 DIAG_EINPUT, 3, "Mesh 6", "plyFile");
}

/* ================================================================ scene_file_list_plys */

struct ply_list {
    int n;
    char path[4][64];
    int line[4];
};

static void s_list_cb(void *ctx, const char *rel_path, int line)
{
    struct ply_list *l = ctx;
    if (l->n < 4) {
        snprintf(l->path[l->n], sizeof l->path[l->n], "%s", rel_path);
        l->line[l->n] = line;
    }
    l->n++;
}

TEST_NO_LEAK(list_plys_reports_every_ply_file_in_order)
{
    static const char xml[] = "<Scene>\n"
                              "  <Objects>\n"
                              "    <Mesh id=\"1\"><Faces plyFile=\"b.ply\"/></Mesh>\n"
                              "    <Mesh id=\"2\"><Faces>1 2 3</Faces></Mesh>\n"
                              "    <Mesh id=\"3\">\n"
                              "      <Faces plyFile=\"../x/a.ply\"/></Mesh>\n"
                              "  </Objects>\n"
                              "</Scene>\n";
    struct ply_list l;
    memset(&l, 0, sizeof l);
    struct diag d;
    diag_clear(&d);
    CHECK_INT(scene_file_list_plys(xml, strlen(xml), "t.xml", s_list_cb, &l, &d), 0);
    REQUIRE(l.n == 2);
    CHECK(!strcmp(l.path[0], "b.ply"));
    CHECK_INT(l.line[0], 3);
    CHECK(!strcmp(l.path[1], "../x/a.ply"));
    CHECK_INT(l.line[1], 6);
    memset(&l, 0, sizeof l);
    diag_clear(&d);
    CHECK(scene_file_list_plys("<Scene>\n<Objects>", 17, "t.xml", s_list_cb, &l, &d) != 0);
    CHECK_INT(d.code, DIAG_EINPUT);
    CHECK_INT(l.n, 0);
}

/* ================================================================ scene_file_load */

static int s_write(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    if (!f)
        return -1;
    int ok = fputs(text, f) >= 0;
    return fclose(f) == 0 && ok ? 0 : -1;
}

/* plyFile is resolved against the directory of the XML file (§2). */
TEST_NO_LEAK(load_file_resolves_ply_against_the_xml_directory)
{
    char dir[] = "/tmp/tessera_sxml_XXXXXX";
    REQUIRE(mkdtemp(dir));
    char sub[512], ply[512], xmlp[512], missing[512];
    snprintf(sub, sizeof sub, "%s/ply", dir);
    snprintf(ply, sizeof ply, "%s/ply/tri.ply", dir);
    snprintf(xmlp, sizeof xmlp, "%s/scene.xml", dir);
    snprintf(missing, sizeof missing, "%s/ply/none.ply", dir);
    REQUIRE(mkdir(sub, 0700) == 0);
    REQUIRE(s_write(ply, "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                         "property float y\nproperty float z\nelement face 1\n"
                         "property list uchar int vertex_indices\nend_header\n"
                         "0 0 0\n2 0 0\n0 2 0\n3 0 1 2\n") == 0);
    char *xml = s_wrap(W_BOTH, "<Objects><Mesh id=\"1\"><Material>1</Material>"
                               "<Faces plyFile=\"ply/tri.ply\"/></Mesh></Objects>\n");
    REQUIRE(s_write(xmlp, xml) == 0);
    free(xml);
    struct diag d;
    diag_clear(&d);
    struct scene *s = scene_file_load(xmlp, &d);
    CHECK(s != NULL);
    if (s) {
        REQUIRE(s->nobjects == 1);
        const struct mesh *m = s->meshes[s->objects[0].mesh];
        CHECK_INT(m->nverts, 3);
        CHECK_INT(m->ntris, 1);
        CHECK_V3(m->pos[1], 2, 0, 0, 0);
    } else {
        fprintf(stderr, "  %s:%d: %s\n", d.file, d.line, d.msg);
    }
    scene_destroy(&s);

    xml = s_wrap(W_BOTH, "<Objects><Mesh id=\"8\"><Material>1</Material>"
                         "<Faces plyFile=\"ply/none.ply\"/></Mesh></Objects>\n");
    REQUIRE(s_write(xmlp, xml) == 0);
    free(xml);
    diag_clear(&d);
    s = scene_file_load(xmlp, &d);
    CHECK(s == NULL);
    CHECK_INT(d.code, DIAG_ENOENT);
    CHECK_CONTAINS(d.msg, missing);
    CHECK_CONTAINS(d.msg, "Mesh 8");
    CHECK(!strcmp(d.file, xmlp));
    CHECK_INT(d.line, PRE_LINES + 1);
    scene_destroy(&s);

    remove(ply);
    remove(xmlp);
    rmdir(sub);
    rmdir(dir);
}

TEST_NO_LEAK(load_file_missing_xml_is_enoent)
{
    struct diag d;
    diag_clear(&d);
    struct scene *s = scene_file_load("/nonexistent/tessera/none.xml", &d);
    CHECK(s == NULL);
    CHECK_INT(d.code, DIAG_ENOENT);
    CHECK_CONTAINS(d.msg, "/nonexistent/tessera/none.xml");
    scene_destroy(&s);
}

TEST_MAIN(
    RUN(scene_level_values_are_read); RUN(scene_level_defaults_when_absent);
    RUN(values_with_whitespace_and_newlines_are_trimmed); RUN(elements_in_any_order);
    RUN(empty_and_unknown_elements_are_ignored); RUN(camera_standard_basis_and_near_plane);
    RUN(camera_up_not_perpendicular_is_reorthogonalised);
    RUN(camera_near_plane_with_five_values_uses_first_four);
    RUN(camera_lookat_uses_fovy_and_aspect); RUN(several_cameras_kept_in_document_order);
    RUN(camera_transformations_move_position_gaze_and_up);
    RUN(camera_scaling_along_gaze_moves_image_plane); RUN(camera_num_samples_ignored);
    RUN(ambient_and_point_lights_read_in_order); RUN(point_light_transformations_move_position);
    RUN(material_types_and_coefficients); RUN(material_missing_phong_exponent_is_one);
    RUN(untyped_material_mirror_reflectance_ignored); RUN(material_unknown_type_rejected);
    RUN(material_defined_twice_rejected); RUN(material_negative_coefficient_rejected);
    RUN(transformation_primitives_give_their_matrices);
    RUN(transformation_references_apply_left_to_right);
    RUN(duplicate_transformations_blocks_merged);
    RUN(conflicting_duplicate_transformation_rejected);
    RUN(transformation_wrong_value_count_rejected);
    RUN(mesh_inline_faces_are_one_based_and_compacted);
    RUN(meshes_sharing_vertices_are_compacted_independently);
    RUN(mesh_ply_file_goes_to_callback_verbatim); RUN(mesh_with_ply_file_and_inline_faces_rejected);
    RUN(mesh_shading_mode_smooth_flat_or_absent); RUN(mesh_unknown_shading_mode_rejected);
    RUN(faces_vertex_offset_added_to_indices); RUN(triangle_indices_are_vertex_ids);
    RUN(sphere_center_is_a_vertex_id); RUN(plane_point_is_a_vertex_id_and_normal_literal);
    RUN(two_spheres_with_the_same_id_both_kept);
    RUN(mesh_instance_material_inherited_or_overridden); RUN(mesh_instance_reset_transform);
    RUN(mesh_instance_chain_composes); RUN(mesh_instance_reset_inside_a_chain);
    RUN(mesh_instance_base_defined_after_the_instance); RUN(mesh_instance_cycle_rejected);
    RUN(mesh_instance_undefined_base_rejected); RUN(mesh_instance_ambiguous_base_rejected);
    RUN(deep_instance_chain_does_not_overflow_the_stack); RUN(mesh_instance_mirroring_accepted);
    RUN(mesh_instance_bad_reset_transform_rejected);
    RUN(undefined_material_names_material_and_object); RUN(object_without_material_rejected);
    RUN(undefined_transformation_rejected); RUN(bad_number_rejected_with_its_line);
    RUN(non_finite_and_out_of_range_numbers_rejected);
    RUN(coordinates_beyond_the_supported_range_rejected);
    RUN(vertex_id_zero_or_past_the_end_rejected); RUN(counts_not_multiple_of_three_rejected);
    RUN(count_error_on_multiline_text_points_into_the_values);
    RUN(error_lines_survive_comments_inside_values); RUN(image_resolution_invalid_rejected);
    RUN(camera_missing_children_rejected); RUN(camera_invalid_values_rejected);
    RUN(image_name_must_be_a_plain_file_name); RUN(duplicate_image_name_across_cameras_rejected);
    RUN(scene_without_camera_rejected); RUN(root_element_must_be_scene);
    RUN(malformed_xml_reports_the_line); RUN(entity_expansion_is_bounded);
    RUN(empty_document_rejected); RUN(max_recursion_depth_limits);
    RUN(sphere_radius_must_be_positive); RUN(plane_normal_must_be_non_zero);
    RUN(singular_transformation_on_an_object_rejected);
    RUN(missing_ply_is_enoent_naming_path_and_mesh);
    RUN(broken_ply_keeps_its_location_and_names_the_mesh); RUN(negative_light_values_rejected);
    RUN(mesh_without_faces_rejected); RUN(list_plys_reports_every_ply_file_in_order);
    RUN(load_file_resolves_ply_against_the_xml_directory); RUN(load_file_missing_xml_is_enoent))
