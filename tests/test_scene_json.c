/* tests/test_scene_json.c: the JSON form of scene files (core/scene_json.c, read through
 * core/scene_file.c). The central check is equivalence: a scene written in XML and the
 * same scene in the course's JSON layout must give the same struct scene, field by field.
 * Then the JSON-only rules (an object or an array for any element, numbers as written,
 * null, positions with columns), hostile documents, conversion both ways and sniffing. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/mesh.h"
#include "core/scene_file.h"
#include "core/scene_json.h"
#include "tests/test.h"

/* ---------------------------------------------------------------- helpers */

static int g_ply_calls;

/* Every plyFile is the same single triangle; "missing.ply" fails as a missing file. */
static struct mesh *s_ply(void *ctx, const char *path, struct diag *d)
{
    (void)ctx;
    g_ply_calls++;
    if (!strcmp(path, "missing.ply")) {
        diag_set(d, DIAG_ENOENT, NULL, 0, "cannot open %s: No such file or directory", path);
        return NULL;
    }
    struct mesh *m = mesh_new(3, 1);
    m->pos[0] = vec3_make(0, 0, 0);
    m->pos[1] = vec3_make(1, 0, 0);
    m->pos[2] = vec3_make(0, 1, 0);
    m->tris[0] = 0, m->tris[1] = 1, m->tris[2] = 2;
    return m;
}

static struct scene *s_parse(const char *text, const char *name, struct diag *d)
{
    diag_clear(d);
    return scene_file_parse(text, strlen(text), name, s_ply, NULL, d);
}

static struct scene *s_ok(const char *text, const char *name)
{
    struct diag d;
    struct scene *s = s_parse(text, name, &d);
    if (!s)
        fprintf(stderr, "  unexpected error at %s:%d:%d: %s\n", d.file, d.line, d.col, d.msg);
    return s;
}

/* The formatted one-line diagnostic of a document that must fail. */
static void s_fails(const char *text, const char *name, char *line, size_t n)
{
    struct diag d;
    struct scene *s = s_parse(text, name, &d);
    if (s) {
        scene_destroy(&s);
        snprintf(line, n, "(accepted)");
        return;
    }
    diag_format(&d, line, n);
}

static int s_v3eq(vec3 a, vec3 b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

/* 1 when two parsed scenes are the same scene: every value the renderer reads. */
static int s_same_scene(const struct scene *a, const struct scene *b)
{
    int ok = s_v3eq(a->background, b->background) && s_v3eq(a->ambient, b->ambient) &&
             a->shadow_eps == b->shadow_eps && a->isect_eps == b->isect_eps &&
             a->max_depth == b->max_depth && a->ncameras == b->ncameras &&
             a->nlights == b->nlights && a->nmaterials == b->nmaterials &&
             a->nmeshes == b->nmeshes && a->nobjects == b->nobjects;
    for (int i = 0; ok && i < a->ncameras; i++) {
        const struct camera *x = &a->cameras[i], *y = &b->cameras[i];
        ok = x->id == y->id && x->width == y->width && x->height == y->height &&
             s_v3eq(x->pos, y->pos) && s_v3eq(x->u, y->u) && s_v3eq(x->v, y->v) &&
             s_v3eq(x->w, y->w) && x->l == y->l && x->r == y->r && x->b == y->b && x->t == y->t &&
             x->dist == y->dist && !strcmp(x->image_name, y->image_name);
    }
    for (int i = 0; ok && i < a->nlights; i++)
        ok = a->lights[i].id == b->lights[i].id && s_v3eq(a->lights[i].pos, b->lights[i].pos) &&
             s_v3eq(a->lights[i].intensity, b->lights[i].intensity);
    for (int i = 0; ok && i < a->nmaterials; i++) {
        const struct material *x = &a->materials[i], *y = &b->materials[i];
        ok = x->type == y->type && s_v3eq(x->ka, y->ka) && s_v3eq(x->kd, y->kd) &&
             s_v3eq(x->ks, y->ks) && s_v3eq(x->km, y->km) && x->phong == y->phong &&
             x->ior == y->ior && x->kappa == y->kappa && s_v3eq(x->absorption, y->absorption) &&
             x->id == y->id;
    }
    for (int i = 0; ok && i < a->nmeshes; i++) {
        const struct mesh *x = a->meshes[i], *y = b->meshes[i];
        ok = x->nverts == y->nverts && x->ntris == y->ntris &&
             !memcmp(x->pos, y->pos, x->nverts * sizeof *x->pos) &&
             !memcmp(x->tris, y->tris, 3 * sizeof *x->tris * x->ntris);
    }
    for (int i = 0; ok && i < a->nobjects; i++) {
        const struct scene_object *x = &a->objects[i], *y = &b->objects[i];
        ok = x->shape == y->shape && x->id == y->id && x->material == y->material &&
             x->smooth == y->smooth && x->mesh == y->mesh &&
             !memcmp(&x->world_from_object, &y->world_from_object, sizeof x->world_from_object) &&
             s_v3eq(x->p[0], y->p[0]) && s_v3eq(x->p[1], y->p[1]) && s_v3eq(x->p[2], y->p[2]) &&
             s_v3eq(x->normal, y->normal) && x->radius == y->radius;
    }
    return ok;
}

/* A scene that uses most of the format: every kind of object, material and light,
 * transformations, an instance chain, a look-at camera and a plyFile. */
static const char XML_FULL[] =
    "<Scene>\n"
    "  <MaxRecursionDepth>4</MaxRecursionDepth>\n"
    "  <BackgroundColor>10 20 30</BackgroundColor>\n"
    "  <ShadowRayEpsilon>1e-3</ShadowRayEpsilon>\n"
    "  <Cameras>\n"
    "    <Camera id=\"1\"><Position>0 1 9</Position><Gaze>0 0 -1</Gaze><Up>0 1 0</Up>\n"
    "      <NearPlane>-1 1 -0.75 0.75</NearPlane><NearDistance>1.5</NearDistance>\n"
    "      <ImageResolution>40 30</ImageResolution><ImageName>a.png</ImageName></Camera>\n"
    "    <Camera id=\"2\" type=\"lookAt\"><Position>5 5 5</Position><GazePoint>0 0 0</GazePoint>\n"
    "      <Up>0 1 0</Up><FovY>40</FovY><NearDistance>1</NearDistance>\n"
    "      <ImageResolution>32 32</ImageResolution><ImageName>b.png</ImageName></Camera>\n"
    "  </Cameras>\n"
    "  <Lights><AmbientLight>20 20 20</AmbientLight>\n"
    "    <PointLight id=\"1\"><Position>0 5 5</Position><Intensity>1000 900 800</Intensity>"
    "</PointLight>\n"
    "    <PointLight id=\"2\"><Position>-3 2 1</Position><Intensity>50 50 50</Intensity>"
    "</PointLight>\n"
    "  </Lights>\n"
    "  <Materials>\n"
    "    <Material id=\"1\"><AmbientReflectance>0.1 0.1 0.1</AmbientReflectance>"
    "<DiffuseReflectance>0.5 0.4 0.3</DiffuseReflectance><SpecularReflectance>1 1 1"
    "</SpecularReflectance><PhongExponent>20</PhongExponent></Material>\n"
    "    <Material id=\"2\" type=\"mirror\"><AmbientReflectance>0 0 0</AmbientReflectance>"
    "<DiffuseReflectance>0.1 0.1 0.1</DiffuseReflectance><SpecularReflectance>0 0 0"
    "</SpecularReflectance><MirrorReflectance>0.9 0.9 0.9</MirrorReflectance></Material>\n"
    "    <Material id=\"3\" type=\"dielectric\"><AmbientReflectance>0 0 0</AmbientReflectance>"
    "<DiffuseReflectance>0 0 0</DiffuseReflectance><SpecularReflectance>0 0 0"
    "</SpecularReflectance><AbsorptionCoefficient>0.01 0.02 0.03</AbsorptionCoefficient>"
    "<RefractionIndex>1.5</RefractionIndex></Material>\n"
    "    <Material id=\"4\" type=\"conductor\"><AmbientReflectance>0 0 0</AmbientReflectance>"
    "<DiffuseReflectance>0 0 0</DiffuseReflectance><SpecularReflectance>0 0 0"
    "</SpecularReflectance><MirrorReflectance>1 0.8 0.6</MirrorReflectance>"
    "<RefractionIndex>0.37</RefractionIndex><AbsorptionIndex>2.82</AbsorptionIndex>"
    "</Material>\n"
    "  </Materials>\n"
    "  <Transformations>\n"
    "    <Translation id=\"1\">0 1 0</Translation><Translation id=\"2\">2 0 -1</Translation>\n"
    "    <Scaling id=\"1\">2 2 2</Scaling><Rotation id=\"1\">30 0 1 0</Rotation>\n"
    "  </Transformations>\n"
    "  <VertexData>\n    0 0 0\n    1 0 0\n    1 1 0\n    0 1 0\n    0 0.5 -2\n  </VertexData>\n"
    "  <Objects>\n"
    "    <Mesh id=\"1\" shadingMode=\"smooth\"><Material>1</Material>"
    "<Transformations>t1 s1</Transformations><Faces>\n      1 2 3\n      1 3 4\n    </Faces>"
    "</Mesh>\n"
    "    <Mesh id=\"2\"><Material>2</Material><Faces plyFile=\"tri.ply\"/></Mesh>\n"
    "    <MeshInstance id=\"3\" baseMeshId=\"1\"><Material>4</Material>"
    "<Transformations>r1 t2</Transformations></MeshInstance>\n"
    "    <MeshInstance id=\"4\" baseMeshId=\"3\" resetTransform=\"true\">"
    "<Transformations>t1</Transformations></MeshInstance>\n"
    "    <Triangle id=\"1\"><Material>1</Material><Indices>1 2 5</Indices></Triangle>\n"
    "    <Sphere id=\"1\"><Material>3</Material><Center>5</Center><Radius>0.5</Radius>"
    "<Transformations>s1</Transformations></Sphere>\n"
    "    <Plane id=\"1\"><Material>1</Material><Point>1</Point><Normal>0 1 0</Normal></Plane>\n"
    "  </Objects>\n"
    "</Scene>\n";

/* ---------------------------------------------------------------- equivalence */

TEST_NO_LEAK(json_from_convert_is_the_same_scene_as_its_xml)
{
    char *json;
    size_t len;
    struct diag d;
    diag_clear(&d);
    REQUIRE(scene_file_convert(XML_FULL, strlen(XML_FULL), "full.xml", 1, &json, &len, &d) == 0);
    CHECK(len == strlen(json));
    CHECK(scene_json_sniff(json, len));
    /* the course's layout: arrays for repeated elements, "_" attributes, _type defaults */
    CHECK_CONTAINS(json, "\"Camera\": [");
    CHECK_CONTAINS(json, "\"_id\": \"1\"");
    CHECK_CONTAINS(json, "\"_type\": \"xyz\"");
    CHECK_CONTAINS(json, "\"_type\": \"triangle\"");
    CHECK_CONTAINS(json, "\"_plyFile\": \"tri.ply\"");
    CHECK_CONTAINS(json, "\"_data\": \"0 0 0 1 0 0 1 1 0 0 1 0 0 0.5 -2\"");
    struct scene *x = s_ok(XML_FULL, "full.xml"), *j = s_ok(json, "full.json");
    REQUIRE(x && j);
    CHECK_INT(x->nobjects, 7);
    CHECK(s_same_scene(x, j));
    scene_destroy(&x);
    scene_destroy(&j);
    free(json);
}

TEST_NO_LEAK(conversion_round_trips_are_stable)
{
    char *j1, *x1, *j2;
    size_t l1, l2, l3;
    struct diag d;
    diag_clear(&d);
    REQUIRE(scene_file_convert(XML_FULL, strlen(XML_FULL), "f.xml", 1, &j1, &l1, &d) == 0);
    REQUIRE(scene_file_convert(j1, l1, "f.json", 0, &x1, &l2, &d) == 0);
    REQUIRE(scene_file_convert(x1, l2, "f2.xml", 1, &j2, &l3, &d) == 0);
    CHECK(l1 == l3 && !strcmp(j1, j2));             /* JSON -> XML -> JSON gives the same text */
    CHECK(strstr(x1, "type=\"xyz\"") == NULL);      /* the course JSON's defaults go */
    CHECK(strstr(x1, "type=\"triangle\"") == NULL); /* back out in XML */
    struct scene *a = s_ok(XML_FULL, "f.xml"), *b = s_ok(x1, "f2.xml");
    REQUIRE(a && b);
    CHECK(s_same_scene(a, b));
    scene_destroy(&a);
    scene_destroy(&b);
    free(j1);
    free(x1);
    free(j2);
}

static const char JSON_MIN_HEAD[] =
    "{\"Scene\": {\n"
    " \"Cameras\": {\"Camera\": {\"_id\": \"1\", \"Position\": \"0 0 5\", \"Gaze\": \"0 0 -1\",\n"
    "   \"Up\": \"0 1 0\", \"NearPlane\": \"-1 1 -1 1\", \"NearDistance\": \"1\",\n"
    "   \"ImageResolution\": \"8 8\", \"ImageName\": \"m.png\"}},\n"
    " \"Lights\": {\"AmbientLight\": \"1 1 1\"},\n";

static char *s_min(const char *rest)
{
    size_t a = strlen(JSON_MIN_HEAD), b = strlen(rest);
    char *s = malloc(a + b + 1);
    if (!s)
        abort();
    memcpy(s, JSON_MIN_HEAD, a);
    memcpy(s + a, rest, b + 1);
    return s;
}

TEST_NO_LEAK(one_element_may_be_an_object_or_an_array_of_one)
{
    char *one = s_min(" \"Materials\": {\"Material\": {\"_id\": \"1\", \"DiffuseReflectance\": "
                      "\"1 0 0\"}},\n"
                      " \"VertexData\": {\"_data\": \"0 0 0 1 0 0 0 1 0\"},\n"
                      " \"Objects\": {\"Triangle\": {\"_id\": \"1\", \"Material\": \"1\", "
                      "\"Indices\": \"1 2 3\"}}}}\n");
    char *arr = s_min(" \"Materials\": [{\"Material\": [{\"_id\": \"1\", \"DiffuseReflectance\": "
                      "\"1 0 0\"}]}],\n"
                      " \"VertexData\": [{\"_data\": \"0 0 0 1 0 0 0 1 0\"}],\n"
                      " \"Objects\": {\"Triangle\": [{\"_id\": \"1\", \"Material\": [\"1\"], "
                      "\"Indices\": \"1 2 3\"}]}}}\n");
    struct scene *a = s_ok(one, "one.json"), *b = s_ok(arr, "arr.json");
    REQUIRE(a && b);
    CHECK_INT(a->nobjects, 1);
    CHECK(s_same_scene(a, b));
    scene_destroy(&a);
    scene_destroy(&b);
    free(one);
    free(arr);
}

TEST_NO_LEAK(numbers_are_read_as_written_and_null_is_an_empty_element)
{
    char *str = s_min(" \"MaxRecursionDepth\": \"3\", \"ShadowRayEpsilon\": \"0.1\",\n"
                      " \"Materials\": {\"Material\": {\"_id\": \"7\", \"PhongExponent\": "
                      "\"12.5\"}},\n"
                      " \"VertexData\": \"0 0 0\",\n \"TexCoordData\": \"\",\n"
                      " \"Objects\": {\"Sphere\": {\"_id\": \"1\", \"Material\": \"7\", "
                      "\"Center\": \"1\", \"Radius\": \"0.30000001\"}}}}\n");
    char *num = s_min(" \"MaxRecursionDepth\": 3, \"ShadowRayEpsilon\": 0.1,\n"
                      " \"Materials\": {\"Material\": {\"_id\": 7, \"PhongExponent\": 12.5}},\n"
                      " \"VertexData\": \"0 0 0\",\n \"TexCoordData\": null,\n"
                      " \"Objects\": {\"Sphere\": {\"_id\": 1, \"Material\": 7, \"Center\": 1, "
                      "\"Radius\": 0.30000001}}}}\n");
    struct scene *a = s_ok(str, "str.json"), *b = s_ok(num, "num.json");
    REQUIRE(a && b);
    CHECK_INT(b->max_depth, 3);
    CHECK_INT(b->materials[0].id, 7);
    CHECK(b->shadow_eps == 0.1f);
    CHECK(s_same_scene(a, b));
    scene_destroy(&a);
    scene_destroy(&b);
    free(str);
    free(num);
}

TEST_NO_LEAK(max_recursion_depth_defaults_to_six_in_both_forms)
{
    char *j = s_min(" \"Materials\": {\"Material\": {\"_id\": \"1\"}},\n"
                    " \"VertexData\": \"0 0 0\",\n"
                    " \"Objects\": {\"Sphere\": {\"_id\": \"1\", \"Material\": \"1\", "
                    "\"Center\": \"1\", \"Radius\": \"1\"}}}}\n");
    char *x, *back;
    size_t n;
    struct diag d;
    diag_clear(&d);
    REQUIRE(scene_file_convert(j, strlen(j), "d.json", 0, &x, &n, &d) == 0);
    REQUIRE(scene_file_convert(x, n, "d.xml", 1, &back, &n, &d) == 0);
    struct scene *a = s_ok(j, "d.json"), *b = s_ok(x, "d.xml");
    REQUIRE(a && b);
    CHECK_INT(a->max_depth, 6);
    CHECK_INT(b->max_depth, 6);
    CHECK(strstr(x, "MaxRecursionDepth") == NULL);
    scene_destroy(&a);
    scene_destroy(&b);
    free(j);
    free(x);
    free(back);
}

TEST_NO_LEAK(camera_path_in_json_gives_the_cameras_of_its_xml_twin)
{
    static const char xml[] =
        "<Scene><Cameras><CameraPath id=\"1\" frames=\"5\" interpolation=\"linear\">"
        "<FovY>50</FovY><NearDistance>1</NearDistance><ImageResolution>16 12</ImageResolution>"
        "<ImageName>p_%d.png</ImageName>"
        "<Key frame=\"0\"><Position>0 1 5</Position><GazePoint>0 0 0</GazePoint><Up>0 1 0</Up>"
        "</Key><Key frame=\"4\"><Position>4 1 2</Position><GazePoint>0 0 0</GazePoint>"
        "<Up>0 1 0</Up></Key></CameraPath></Cameras>"
        "<Materials><Material id=\"1\"/></Materials><VertexData>0 0 0</VertexData>"
        "<Objects><Sphere id=\"1\"><Material>1</Material><Center>1</Center><Radius>1</Radius>"
        "</Sphere></Objects></Scene>";
    static const char json[] =
        "{\"Scene\": {\"Cameras\": {\"CameraPath\": {\"_id\": \"1\", \"_frames\": 5,\n"
        "  \"_interpolation\": \"linear\", \"FovY\": 50, \"NearDistance\": \"1\",\n"
        "  \"ImageResolution\": \"16 12\", \"ImageName\": \"p_%d.png\",\n"
        "  \"Key\": [{\"_frame\": 0, \"Position\": \"0 1 5\", \"GazePoint\": \"0 0 0\", "
        "\"Up\": \"0 1 0\"},\n"
        "          {\"_frame\": \"4\", \"Position\": \"4 1 2\", \"GazePoint\": \"0 0 0\", "
        "\"Up\": \"0 1 0\"}]}},\n"
        " \"Materials\": {\"Material\": {\"_id\": \"1\"}}, \"VertexData\": \"0 0 0\",\n"
        " \"Objects\": {\"Sphere\": {\"_id\": \"1\", \"Material\": \"1\", \"Center\": \"1\", "
        "\"Radius\": \"1\"}}}}";
    struct scene *a = s_ok(xml, "p.xml"), *b = s_ok(json, "p.json");
    REQUIRE(a && b);
    CHECK_INT(b->ncameras, 5);
    CHECK(!strcmp(b->cameras[3].image_name, "p_3.png"));
    CHECK(s_same_scene(a, b));
    scene_destroy(&a);
    scene_destroy(&b);
}

TEST_NO_LEAK(long_strings_read_the_same_whether_or_not_they_need_decoding)
{
    /* the first VertexData is plain ASCII (taken from the text as it is), the second
     * holds escapes (decoded by jansson): the same numbers */
    char *plain =
        s_min(" \"Materials\": {\"Material\": {\"_id\": \"1\"}},\n"
              " \"VertexData\": \"0 0 0 1 0 0 0 1 0 0.25 0.25 0.125 0.5 0.5 0.5 0.75 0.75 "
              "0.75 1 1 1\",\n"
              " \"Objects\": {\"Triangle\": {\"_id\": \"1\", \"Material\": \"1\", "
              "\"Indices\": \"1 2 3\"}}}}\n");
    char *esc = s_min(" \"Materials\": {\"Material\": {\"_id\": \"1\"}},\n"
                      " \"VertexData\": \"0 0 0 1 0 0 0 1 0 0.25 0.25 0.125 0.5\\u0020"
                      "0.5 0.5 0.75 0.75\\t0.75 1 1 1\",\n"
                      " \"Objects\": {\"Triangle\": {\"_id\": \"1\", \"Material\": \"1\", "
                      "\"Indices\": \"1 2 3\"}}}}\n");
    struct scene *a = s_ok(plain, "p.json"), *b = s_ok(esc, "e.json");
    REQUIRE(a && b);
    CHECK(s_same_scene(a, b));
    scene_destroy(&a);
    scene_destroy(&b);
    /* an error after a long string keeps its position in the text as written */
    char line[DIAG_FILE_MAX + DIAG_MSG_MAX];
    static const char bad[] = "{\"Scene\": {\"VertexData\": \"0 1 2 3 4 5 6 7 8 9 0 1 2 3 4 5 6 "
                              "7 8 9 0 1 2 3 4 5 6 7 8 9 0 1 2 3 4\", \"A\": tru}}";
    s_fails(bad, "b.json", line, sizeof line);
    CHECK_CONTAINS(line, "b.json:1:");
    CHECK_CONTAINS(line, "malformed JSON");
    char expect[64];
    snprintf(expect, sizeof expect, "b.json:1:%d:", (int)(strstr(bad, "tru") - bad) + 3);
    CHECK_CONTAINS(line, expect);
    free(plain);
    free(esc);
}

/* ---------------------------------------------------------------- positions and errors */

TEST_NO_LEAK(semantic_errors_name_the_line_and_column_of_the_value)
{
    char *j = s_min(" \"Materials\": {\"Material\": {\"_id\": \"1\"}},\n"
                    " \"VertexData\": \"0 0 0 1 0 0 0 1 0\",\n"
                    " \"Objects\": {\"Mesh\": [\n"
                    "   {\"_id\": \"1\", \"Material\": \"1\", \"Faces\": \"1 2 3\"},\n"
                    "   {\"_id\": \"3\", \"Material\": \"7\", \"Faces\": \"1 2 3\"}]}}}\n");
    char line[DIAG_FILE_MAX + DIAG_MSG_MAX];
    s_fails(j, "s.json", line, sizeof line);
    /* line 10, the "7": column 29 */
    CHECK_CONTAINS(line, "s.json:10:29: Material 7 referenced by Mesh 3 is not defined");
    free(j);
    /* columns count characters, not bytes: two 2-byte characters before the value */
    static const char utf8[] = "{\"Scene\": {\"\xc3\xa9\xc3\xa9\": 1, \"Cameras\": \"x\"}}";
    s_fails(utf8, "u.json", line, sizeof line);
    CHECK_CONTAINS(line, "u.json:1:1");
}

TEST_NO_LEAK(token_errors_in_a_string_point_at_the_string)
{
    char *j = s_min(" \"Materials\": {\"Material\": {\"_id\": \"1\"}},\n"
                    " \"VertexData\": {\"_type\": \"xyz\",\n"
                    "                 \"_data\": \"0 0 0 1 x 0\"}}}\n");
    char line[DIAG_FILE_MAX + DIAG_MSG_MAX];
    s_fails(j, "t.json", line, sizeof line);
    CHECK_CONTAINS(line, "t.json:8:36: VertexData: 'x' is not a number");
    free(j);
}

TEST_NO_LEAK(malformed_json_reports_jansson_position)
{
    char line[DIAG_FILE_MAX + DIAG_MSG_MAX];
    s_fails("{\"Scene\": {\n  \"Cameras\": {,}\n}}", "m.json", line, sizeof line);
    CHECK_CONTAINS(line, "m.json:2:");
    CHECK_CONTAINS(line, "malformed JSON");
    s_fails("{\"Scene\": {\"A\": 1, \"A\": 2}}", "dup.json", line, sizeof line);
    CHECK_CONTAINS(line, "duplicate object key");
    s_fails("{\"Scene\": {\"MaxRecursionDepth\": 1e400}}", "big.json", line, sizeof line);
    CHECK_CONTAINS(line, "big.json:1:");
    CHECK_CONTAINS(line, "overflow");
}

TEST_NO_LEAK(shapes_json_cannot_take_are_refused_clearly)
{
    static const struct {
        const char *doc, *want;
    } cases[] = {
        {"null", "x.json:1:1: the document is null: expected {\"Scene\": {...}}"},
        {"[1]", "x.json:1:1: the document is an array"},
        {"{}", "x.json:1:1: the document has no \"Scene\" key"},
        {"{\"Scene\": {}, \"Other\": 1}", "the key \"Other\" beside \"Scene\""},
        {"{\"Scene\": [{}]}", "x.json:1:11: Scene is an array: expected an object"},
        {"{\"Scene\": {\"Cameras\": [[{}]]}}", "x.json:1:24: Cameras: an array inside an array"},
        {"{\"Scene\": {\"Cameras\": true}}", "x.json:1:23: Cameras is true"},
        {"{\"Scene\": {\"Cameras\": {\"Camera\": {\"_id\": {}}}}}",
         "x.json:1:42: _id of Camera is an object"},
        {"{\"Scene\": {\"Cameras\": {\"_\": \"1\"}}}", "'_' is not an attribute name"},
        {"{\"Scene\": {\"\": \"1\"}}", "x.json:1:16: an empty key"},
        {"{\"Scene\": {}}", "x.json:1:11: the scene has no Camera"},
    };
    char line[DIAG_FILE_MAX + DIAG_MSG_MAX];
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        s_fails(cases[i].doc, "x.json", line, sizeof line);
        CHECK_CONTAINS(line, cases[i].want);
    }
}

TEST_NO_LEAK(nesting_is_bounded_without_recursion_trouble)
{
    /* 70 levels of objects: past the reader's 64 */
    char doc[2048];
    size_t n = 0;
    n += (size_t)snprintf(doc + n, sizeof doc - n, "{\"Scene\": ");
    for (int i = 0; i < 70; i++)
        n += (size_t)snprintf(doc + n, sizeof doc - n, "{\"a\": ");
    n += (size_t)snprintf(doc + n, sizeof doc - n, "1");
    for (int i = 0; i < 71; i++)
        doc[n++] = '}';
    doc[n] = '\0';
    char line[DIAG_FILE_MAX + DIAG_MSG_MAX];
    s_fails(doc, "n.json", line, sizeof line);
    CHECK_CONTAINS(line, "nested more than 64 levels deep");
    /* 100,000 levels: jansson's own depth limit answers */
    size_t deep = 100000;
    char *big = malloc(2 * deep + 1);
    REQUIRE(big);
    memset(big, '[', deep);
    memset(big + deep, ']', deep);
    big[2 * deep] = '\0';
    s_fails(big, "deep.json", line, sizeof line);
    CHECK_CONTAINS(line, "deep.json:1:");
    CHECK_CONTAINS(line, "depth");
    free(big);
}

TEST_NO_LEAK(missing_ply_names_the_path_and_the_json_position)
{
    char *j = s_min(" \"Materials\": {\"Material\": {\"_id\": \"1\"}},\n"
                    " \"Objects\": {\"Mesh\": {\"_id\": \"2\", \"Material\": \"1\",\n"
                    "   \"Faces\": {\"_plyFile\": \"missing.ply\"}}}}}\n");
    struct diag d;
    struct scene *s = s_parse(j, "p.json", &d);
    CHECK(s == NULL);
    CHECK_INT(d.code, DIAG_ENOENT);
    char line[DIAG_FILE_MAX + DIAG_MSG_MAX];
    diag_format(&d, line, sizeof line);
    CHECK_CONTAINS(line, "p.json:8:13: cannot open missing.ply");
    CHECK_CONTAINS(line, "Mesh 2");
    free(j);
}

TEST_NO_LEAK(json_that_xml_cannot_hold_is_refused_by_convert)
{
    static const struct {
        const char *doc, *want;
    } cases[] = {
        {"{\"Scene\": {\n \"a b\": \"1\"}}",
         "x.json:2:9: the key \"a b\" cannot be an XML element name"},
        {"{\"Scene\": {\"Camera\": {\"_1d\": \"1\"}}}",
         "the key \"_1d\" cannot be an XML attribute name"},
        {"{\"Scene\": {\"ImageName\": \"a\\u0001b\"}}", "a control character XML cannot carry"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char *out = (char *)1;
        size_t n = 1;
        struct diag d;
        diag_clear(&d);
        CHECK_INT(scene_file_convert(cases[i].doc, strlen(cases[i].doc), "x.json", 0, &out, &n, &d),
                  DIAG_EINPUT);
        CHECK(out == NULL && n == 0);
        char line[DIAG_FILE_MAX + DIAG_MSG_MAX];
        diag_format(&d, line, sizeof line);
        CHECK_CONTAINS(line, cases[i].want);
    }
}

/* ---------------------------------------------------------------- plys, sniffing, BOM */

static int g_seen;
static int g_seen_line;
static void s_seen(void *ctx, const char *rel, int line)
{
    (void)ctx;
    if (!strcmp(rel, "tri.ply"))
        g_seen++, g_seen_line = line;
}

TEST_NO_LEAK(list_plys_reads_json_too)
{
    static const char j[] = "{\"Scene\": {\n\"Objects\": {\"Mesh\": [\n"
                            "  {\"_id\": \"1\", \"Faces\": {\"_plyFile\": \"tri.ply\"}}]}}}";
    struct diag d;
    diag_clear(&d);
    g_seen = 0;
    CHECK_INT(scene_file_list_plys(j, strlen(j), "l.json", s_seen, NULL, &d), 0);
    CHECK_INT(g_seen, 1);
    CHECK_INT(g_seen_line, 3);
}

TEST_NO_LEAK(the_form_is_told_by_content)
{
    CHECK(scene_json_sniff("  \n{", 4));
    CHECK(scene_json_sniff("\xEF\xBB\xBF{", 4));
    CHECK(scene_json_sniff("null", 4));
    CHECK(!scene_json_sniff("<Scene/>", 8));
    CHECK(!scene_json_sniff("\xEF\xBB\xBF<Scene/>", 11));
    CHECK(!scene_json_sniff("   ", 3));
    /* a .xml name holding JSON is read as JSON, a .json name holding XML as XML */
    char *j = s_min(" \"Materials\": {\"Material\": {\"_id\": \"1\"}}, \"VertexData\": \"0 0 0\",\n"
                    " \"Objects\": {\"Sphere\": {\"_id\": \"1\", \"Material\": \"1\", "
                    "\"Center\": \"1\", \"Radius\": \"1\"}}}}\n");
    struct scene *a = s_ok(j, "named.xml");
    CHECK(a != NULL);
    scene_destroy(&a);
    /* a byte order mark is skipped */
    size_t n = strlen(j);
    char *bom = malloc(n + 4);
    REQUIRE(bom);
    memcpy(bom, "\xEF\xBB\xBF", 3);
    memcpy(bom + 3, j, n + 1);
    struct scene *b = s_ok(bom, "bom.json");
    CHECK(b != NULL);
    scene_destroy(&b);
    free(bom);
    free(j);
    /* UTF-16 JSON is refused with a reason */
    static const char u16[] = "\xFF\xFE{\0\"\0S\0";
    struct diag d;
    diag_clear(&d);
    CHECK(scene_file_parse(u16, sizeof u16 - 1, "w.json", s_ply, NULL, &d) == NULL);
    CHECK_CONTAINS(d.msg, "UTF-8");
}

TEST_MAIN(RUN(json_from_convert_is_the_same_scene_as_its_xml);
          RUN(conversion_round_trips_are_stable);
          RUN(one_element_may_be_an_object_or_an_array_of_one);
          RUN(numbers_are_read_as_written_and_null_is_an_empty_element);
          RUN(max_recursion_depth_defaults_to_six_in_both_forms);
          RUN(camera_path_in_json_gives_the_cameras_of_its_xml_twin);
          RUN(long_strings_read_the_same_whether_or_not_they_need_decoding);
          RUN(semantic_errors_name_the_line_and_column_of_the_value);
          RUN(token_errors_in_a_string_point_at_the_string);
          RUN(malformed_json_reports_jansson_position);
          RUN(shapes_json_cannot_take_are_refused_clearly);
          RUN(nesting_is_bounded_without_recursion_trouble);
          RUN(missing_ply_names_the_path_and_the_json_position);
          RUN(json_that_xml_cannot_hold_is_refused_by_convert); RUN(list_plys_reads_json_too);
          RUN(the_form_is_told_by_content))
