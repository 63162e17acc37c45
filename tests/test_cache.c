/* tests/test_cache.c: worker/cache.h. Building a scene checks the bytes that
 * came for its blobs against their hashes (bytes that do not match make it
 * answer CACHE_REFETCH and go, so the blob is fetched again), writes them to
 * the cache directory (named by their hex hash, holding their bytes) and
 * drops a PLY's bytes for its mesh; a restarted worker finds the files without
 * reading them, and a file damaged meanwhile is found out and removed the
 * same way; two loaders building scenes that share a PLY at once both
 * succeed. */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "base/fileio.h"
#include "proto/msg.h"
#include "tests/test.h"
#include "worker/cache.h"

struct s_blobs {
    char *xml, *ply;
    size_t xml_len, ply_len;
    uint8_t xml_hash[PROTO_HASH_SIZE], ply_hash[PROTO_HASH_SIZE];
    struct msg_file file;
    struct msg manifest;
};

static void s_load(struct s_blobs *b)
{
    struct diag d;
    diag_clear(&d);
    REQUIRE(fileio_read_all("tests/data/ok_scene.xml", 1 << 20, &b->xml, &b->xml_len, &d) == 0);
    REQUIRE(fileio_read_all("tests/data/ok_tetra.ply", 1 << 20, &b->ply, &b->ply_len, &d) == 0);
    msg_hash(b->xml, b->xml_len, b->xml_hash);
    msg_hash(b->ply, b->ply_len, b->ply_hash);
    b->file.path.p = "ok_tetra.ply";
    b->file.path.len = (uint16_t)strlen(b->file.path.p);
    memcpy(b->file.hash, b->ply_hash, PROTO_HASH_SIZE);
    memset(&b->manifest, 0, sizeof b->manifest);
    b->manifest.type = MSG_MANIFEST;
    memcpy(b->manifest.u.manifest.xml, b->xml_hash, PROTO_HASH_SIZE);
    b->manifest.u.manifest.name.p = "ok_scene.xml";
    b->manifest.u.manifest.name.len = (uint16_t)strlen("ok_scene.xml");
    b->manifest.u.manifest.count = 1;
    b->manifest.u.manifest.files = &b->file;
    msg_manifest_hash(&b->manifest, b->manifest.u.manifest.scene);
}

/* cache_put_blob of a copy (the cache frees it) */
static void s_put(struct cache *c, const uint8_t *hash, const char *p, size_t n)
{
    uint8_t *copy = malloc(n ? n : 1);
    if (!copy)
        abort();
    memcpy(copy, p, n);
    cache_put_blob(c, hash, copy, n, free, copy);
}

static void s_path(const char *dir, const uint8_t *hash, char *out, size_t n)
{
    char hex[2 * PROTO_HASH_SIZE + 1];
    msg_hash_hex(hash, hex);
    snprintf(out, n, "%s/%s.blob", dir, hex);
}

/* 1 if the file at path holds exactly len bytes p */
static int s_holds(const char *path, const char *p, size_t len)
{
    char *buf = NULL;
    size_t n = 0;
    struct diag d;
    diag_clear(&d);
    if (fileio_read_all(path, 1 << 20, &buf, &n, &d) != 0)
        return 0;
    int same = n == len && !memcmp(buf, p, len);
    free(buf);
    return same;
}

TEST(blobs_go_to_disk_when_built_and_damage_is_refetched)
{
    struct s_blobs b;
    s_load(&b);
    char dir[] = "/tmp/tessera-test-cache-XXXXXX";
    REQUIRE(mkdtemp(dir) != NULL);
    struct diag d;
    diag_clear(&d);
    struct cache *c = cache_new(dir, &d);
    REQUIRE(c != NULL);
    CHECK(cache_has_blob(c, b.xml_hash) == 0);
    s_put(c, b.xml_hash, b.xml, b.xml_len);
    /* bytes that are not the PLY's came for it: found out when building */
    s_put(c, b.ply_hash, b.xml, b.xml_len);
    CHECK(cache_has_blob(c, b.ply_hash) == 1); /* held, not yet checked */
    char xml_path[4096], ply_path[4096];
    s_path(dir, b.xml_hash, xml_path, sizeof xml_path);
    s_path(dir, b.ply_hash, ply_path, sizeof ply_path);
    CHECK_INT(cache_build_scene(c, &b.manifest, 1, &d), CACHE_REFETCH);
    CHECK(strstr(d.msg, "do not match") != NULL);
    CHECK(cache_has_blob(c, b.ply_hash) == 0); /* gone: fetched again */
    CHECK(access(ply_path, F_OK) != 0);        /* and never written */
    CHECK(cache_blob_bytes(c) == b.xml_len);
    s_put(c, b.ply_hash, b.ply, b.ply_len);
    CHECK(cache_blob_bytes(c) == b.xml_len + b.ply_len);
    diag_clear(&d);
    REQUIRE(cache_build_scene(c, &b.manifest, 1, &d) == 0);
    CHECK(s_holds(xml_path, b.xml, b.xml_len));
    CHECK(s_holds(ply_path, b.ply, b.ply_len));
    CHECK(cache_blob_bytes(c) == b.xml_len); /* the PLY's bytes went for its mesh */
    CHECK(cache_scene_get(c, b.manifest.u.manifest.scene) != NULL);
    cache_scene_release(c, b.manifest.u.manifest.scene);
    cache_scene_release(c, b.manifest.u.manifest.scene); /* the build's hold */
    cache_destroy(&c);

    /* a restarted worker: the files count as held, unread */
    c = cache_new(dir, &d);
    REQUIRE(c != NULL);
    CHECK(cache_has_blob(c, b.xml_hash) == 1);
    CHECK(cache_has_blob(c, b.ply_hash) == 1);
    CHECK(cache_blob_bytes(c) == 0);
    /* damaged meanwhile: the build says fetch again, and the file goes */
    FILE *f = fopen(ply_path, "r+b");
    REQUIRE(f != NULL);
    fseek(f, 40, SEEK_SET);
    fputc('#', f);
    fclose(f);
    diag_clear(&d);
    CHECK_INT(cache_build_scene(c, &b.manifest, 1, &d), CACHE_REFETCH);
    CHECK(strstr(d.msg, "missing") != NULL);
    CHECK(access(ply_path, F_OK) != 0);
    CHECK(cache_has_blob(c, b.ply_hash) == 0);
    CHECK(cache_has_blob(c, b.xml_hash) == 1);
    /* fetched again: built, and the file is right again */
    s_put(c, b.ply_hash, b.ply, b.ply_len);
    REQUIRE(cache_build_scene(c, &b.manifest, 1, &d) == 0);
    CHECK(s_holds(ply_path, b.ply, b.ply_len));
    cache_scene_release(c, b.manifest.u.manifest.scene);
    cache_destroy(&c);
    unlink(xml_path);
    unlink(ply_path);
    rmdir(dir);
    free(b.xml);
    free(b.ply);
}

struct s_build {
    struct cache *c;
    const struct msg *manifest;
    int rc;
};

static void *s_builder(void *arg)
{
    struct s_build *B = arg;
    struct diag d;
    diag_clear(&d);
    B->rc = cache_build_scene(B->c, B->manifest, 1, &d);
    return NULL;
}

TEST(two_loaders_share_a_ply)
{
    struct s_blobs b;
    s_load(&b);
    /* a second scene: the same XML with a comment, the same PLY */
    size_t len2 = b.xml_len + 16;
    char *xml2 = malloc(len2);
    REQUIRE(xml2 != NULL);
    memcpy(xml2, b.xml, b.xml_len);
    memcpy(xml2 + b.xml_len, "\n<!-- two -->\n\n", 16);
    struct s_blobs b2 = b;
    msg_hash(xml2, len2, b2.xml_hash);
    memcpy(b2.manifest.u.manifest.xml, b2.xml_hash, PROTO_HASH_SIZE);
    b2.manifest.u.manifest.files = &b2.file;
    msg_manifest_hash(&b2.manifest, b2.manifest.u.manifest.scene);
    struct diag d;
    diag_clear(&d);
    for (int round = 0; round < 20; round++) {
        struct cache *c = cache_new(NULL, &d);
        REQUIRE(c != NULL);
        s_put(c, b.xml_hash, b.xml, b.xml_len);
        s_put(c, b2.xml_hash, xml2, len2);
        s_put(c, b.ply_hash, b.ply, b.ply_len);
        s_put(c, b.ply_hash, b.ply, b.ply_len); /* a second copy: let go at once */
        struct s_build B1 = {c, &b.manifest, -99}, B2 = {c, &b2.manifest, -99};
        pthread_t t1, t2;
        REQUIRE(pthread_create(&t1, NULL, s_builder, &B1) == 0);
        REQUIRE(pthread_create(&t2, NULL, s_builder, &B2) == 0);
        pthread_join(t1, NULL);
        pthread_join(t2, NULL);
        CHECK_INT(B1.rc, 0);
        CHECK_INT(B2.rc, 0);
        CHECK(cache_blob_bytes(c) == b.xml_len + len2); /* the PLY's bytes went once */
        CHECK_INT(cache_scene_count(c), 2);
        cache_destroy(&c);
    }
    free(xml2);
    free(b.xml);
    free(b.ply);
}

TEST_MAIN(RUN(blobs_go_to_disk_when_built_and_damage_is_refetched); RUN(two_loaders_share_a_ply))
