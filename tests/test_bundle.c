/* tests/test_bundle.c: cmd/bundle.h, what `tessera submit` reads before it
 * sends anything: each scene's plyFile names resolved beside the scene (or
 * absolute) as the coordinator resolves them, every file a blob by content,
 * each kept once however many scenes or names lead to it, the SUBMIT records
 * that name them, and a bad scene refused with its file and line. cmd/ is not
 * in libtessera, so the file under test is compiled in here. */
#include <sys/stat.h>

#include "cmd/bundle.c"
#include "tests/test.h"

static char *s_dir;

static void s_write(const char *rel, const char *text)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", s_dir, rel);
    FILE *f = fopen(path, "w");
    fputs(text, f);
    fclose(f);
}

/* A scene whose meshes name these plyFile attributes (NULL-terminated). */
static void s_scene(const char *rel, const char *const *plys)
{
    char text[4096];
    size_t n = (size_t)snprintf(text, sizeof text, "<Scene>\n  <Objects>\n");
    for (int i = 0; plys[i]; i++)
        n += (size_t)snprintf(text + n, sizeof text - n,
                              "    <Mesh id=\"%d\">\n      <Material>1</Material>\n"
                              "      <Faces plyFile=\"%s\"/>\n    </Mesh>\n",
                              i + 1, plys[i]);
    snprintf(text + n, sizeof text - n, "  </Objects>\n</Scene>\n");
    s_write(rel, text);
}

static void s_setup(void)
{
    s_dir = test_tmpdir("bundle");
    char sub[1024];
    snprintf(sub, sizeof sub, "%s/meshes", s_dir);
    mkdir(sub, 0777);
    s_write("meshes/a.ply", "ply a\n");
    s_write("meshes/b.ply", "ply b\n");
    s_write("meshes/a_copy.ply", "ply a\n"); /* the same bytes as a.ply */
}

static int s_add(struct bundle *b, const char *rel, struct diag *d)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", s_dir, rel);
    diag_clear(d);
    return bundle_add_scene(b, path, d);
}

static int s_same_hash(const uint8_t *h, const char *text)
{
    uint8_t want[PROTO_HASH_SIZE];
    msg_hash(text, strlen(text), want);
    return !memcmp(h, want, PROTO_HASH_SIZE);
}

TEST_NO_LEAK(scenes_sharing_a_mesh_send_it_once)
{
    s_setup();
    s_scene("frame_1.xml", (const char *const[]){"meshes/a.ply", "meshes/b.ply", NULL});
    s_scene("frame_2.xml", (const char *const[]){"meshes/a.ply", NULL});
    struct bundle *b = bundle_new();
    struct diag d;
    REQUIRE(s_add(b, "frame_1.xml", &d) == 0);
    REQUIRE(s_add(b, "frame_2.xml", &d) == 0);
    CHECK_INT(bundle_scene_count(b), 2);
    CHECK_INT(bundle_blob_count(b), 4); /* two scene files, a.ply, b.ply */
    struct msg m;
    memset(&m, 0, sizeof m);
    bundle_submit(b, &m);
    REQUIRE(m.u.submit.nscenes == 2 && m.u.submit.nfiles == 3);
    const struct msg_scene *s = m.u.submit.scenes;
    CHECK(s[0].name.len == 11 && !memcmp(s[0].name.p, "frame_1.xml", 11));
    CHECK_INT(s[0].first_file, 0);
    CHECK_INT(s[0].nfiles, 2);
    CHECK_INT(s[1].first_file, 2);
    CHECK_INT(s[1].nfiles, 1);
    const struct msg_file *f = m.u.submit.files;
    CHECK(f[0].path.len == 12 && !memcmp(f[0].path.p, "meshes/a.ply", 12));
    CHECK(s_same_hash(f[0].hash, "ply a\n") && s_same_hash(f[1].hash, "ply b\n"));
    CHECK(!memcmp(f[0].hash, f[2].hash, PROTO_HASH_SIZE));
    struct bundle_blob *bb = bundle_find(b, f[1].hash);
    REQUIRE(bb != NULL);
    CHECK(bb->size == 6 && !memcmp(bb->data, "ply b\n", 6));
    CHECK(bundle_find(b, s[0].xml) != NULL && bundle_find(b, s[1].xml) != NULL);
    uint8_t other[PROTO_HASH_SIZE] = {1};
    CHECK(bundle_find(b, other) == NULL);
    bundle_destroy(&b);
    bundle_destroy(&b); /* safe twice */
    test_rmtree(&s_dir);
}

TEST_NO_LEAK(a_name_used_twice_is_one_file_and_equal_bytes_one_blob)
{
    s_setup();
    s_scene("s.xml",
            (const char *const[]){"meshes/a.ply", "meshes/a.ply", "meshes/a_copy.ply", NULL});
    struct bundle *b = bundle_new();
    struct diag d;
    REQUIRE(s_add(b, "s.xml", &d) == 0);
    struct msg m;
    memset(&m, 0, sizeof m);
    bundle_submit(b, &m);
    CHECK_INT(m.u.submit.nfiles, 2); /* a.ply and a_copy.ply: two names */
    CHECK(!memcmp(m.u.submit.files[0].hash, m.u.submit.files[1].hash, PROTO_HASH_SIZE));
    CHECK_INT(bundle_blob_count(b), 2); /* the scene and one PLY content */
    bundle_destroy(&b);
    test_rmtree(&s_dir);
}

TEST_NO_LEAK(absolute_ply_names_are_read_where_they_say)
{
    s_setup();
    char abs_name[1024];
    snprintf(abs_name, sizeof abs_name, "%s/meshes/b.ply", s_dir);
    s_scene("meshes/s.xml", (const char *const[]){abs_name, "a.ply", NULL});
    struct bundle *b = bundle_new();
    struct diag d;
    REQUIRE(s_add(b, "meshes/s.xml", &d) == 0); /* a.ply beside the scene */
    struct msg m;
    memset(&m, 0, sizeof m);
    bundle_submit(b, &m);
    REQUIRE(m.u.submit.nfiles == 2);
    CHECK(s_same_hash(m.u.submit.files[0].hash, "ply b\n"));
    CHECK(s_same_hash(m.u.submit.files[1].hash, "ply a\n"));
    CHECK(m.u.submit.scenes[0].name.len == 5); /* "s.xml": no folders */
    bundle_destroy(&b);
    test_rmtree(&s_dir);
}

TEST_NO_LEAK(a_missing_ply_names_the_scene_and_its_line)
{
    s_setup();
    s_scene("s.xml", (const char *const[]){"meshes/a.ply", "meshes/gone.ply", NULL});
    struct bundle *b = bundle_new();
    struct diag d;
    CHECK_INT(s_add(b, "s.xml", &d), DIAG_ENOENT);
    CHECK(strlen(d.file) > 6 && !strcmp(d.file + strlen(d.file) - 6, "/s.xml"));
    CHECK_INT(d.line, 9);
    CHECK_CONTAINS(d.msg, "meshes/gone.ply: No such file or directory (plyFile)");
    bundle_destroy(&b);
    test_rmtree(&s_dir);
}

TEST_NO_LEAK(unreadable_and_malformed_scenes_are_refused)
{
    s_setup();
    struct bundle *b = bundle_new();
    struct diag d;
    CHECK_INT(s_add(b, "none.xml", &d), DIAG_ENOENT);
    CHECK_CONTAINS(d.msg, "none.xml");
    s_write("bad.xml", "<Scene>\n  <Objects\n");
    CHECK(s_add(b, "bad.xml", &d) < 0);
    CHECK(d.line > 0);
    CHECK_CONTAINS(d.file, "bad.xml");
    CHECK(s_add(b, "meshes", &d) < 0); /* a folder, not a file */
    s_scene("empty_ply.xml", (const char *const[]){"", NULL});
    CHECK_INT(s_add(b, "empty_ply.xml", &d), DIAG_EINPUT);
    CHECK_CONTAINS(d.msg, "empty plyFile name");
    bundle_destroy(&b);
    test_rmtree(&s_dir);
}

TEST_NO_LEAK(json_scenes_list_their_plys_too)
{
    s_setup();
    s_write("s.json", "{\"Scene\": {\"Objects\": {\"Mesh\": {\"_id\": \"1\", \"Material\": \"1\", "
                      "\"Faces\": {\"_plyFile\": \"meshes/b.ply\"}}}}}\n");
    struct bundle *b = bundle_new();
    struct diag d;
    REQUIRE(s_add(b, "s.json", &d) == 0);
    struct msg m;
    memset(&m, 0, sizeof m);
    bundle_submit(b, &m);
    REQUIRE(m.u.submit.nfiles == 1);
    CHECK(s_same_hash(m.u.submit.files[0].hash, "ply b\n"));
    bundle_destroy(&b);
    test_rmtree(&s_dir);
}

TEST_MAIN(RUN(scenes_sharing_a_mesh_send_it_once);
          RUN(a_name_used_twice_is_one_file_and_equal_bytes_one_blob);
          RUN(absolute_ply_names_are_read_where_they_say);
          RUN(a_missing_ply_names_the_scene_and_its_line);
          RUN(unreadable_and_malformed_scenes_are_refused); RUN(json_scenes_list_their_plys_too))
