/* tests/test_security.c: CURVE keys and the allow-list. keygen writes a secret file only its
 * owner can read and never overwrites; key files read back; a key file whose halves do not
 * belong together, a truncated key and a stray line are refused with the file and line; an
 * allow-list takes comments, .pub files appended as they are, and keys holding '#';
 * the plain-text rule knows loopback from the rest; and the ZAP handler, over a real TCP
 * connection on 127.0.0.1, lets in a listed key (as the connection's User-Id) and refuses an
 * unlisted one. */
#include "proto/security.h"

#include <stdint.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zmq.h>

#include "base/xmalloc.h"
#include "tests/test.h"

static void s_dir(char *out, size_t n)
{
    snprintf(out, n, "/tmp/tessera-test-security.XXXXXX");
    REQUIRE(mkdtemp(out) != NULL);
}

static void s_write(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    REQUIRE(f != NULL);
    fputs(text, f);
    fclose(f);
}

TEST(security_keygen_writes_a_private_pair_and_never_overwrites)
{
    char dir[64], base[128], kpath[160], ppath[160];
    s_dir(dir, sizeof dir);
    snprintf(base, sizeof base, "%s/w1", dir);
    snprintf(kpath, sizeof kpath, "%s.key", base);
    snprintf(ppath, sizeof ppath, "%s.pub", base);
    struct security_keypair kp, back;
    struct diag d;
    diag_clear(&d);
    CHECK_INT(security_keygen(base, &kp, &d), 0);
    struct stat st;
    REQUIRE(stat(kpath, &st) == 0);
    CHECK_INT(st.st_mode & 0777, 0600);
    CHECK_INT(security_read_keypair(kpath, &back, &d), 0);
    CHECK(!strcmp(back.pub, kp.pub));
    CHECK(!strcmp(back.sec, kp.sec));
    char pub[SECURITY_Z85_LEN + 1];
    CHECK_INT(security_read_public(ppath, pub, &d), 0);
    CHECK(!strcmp(pub, kp.pub));
    CHECK_INT(security_read_public(kpath, pub, &d), 0); /* the public half of a .key */
    CHECK(!strcmp(pub, kp.pub));
    CHECK_INT(security_read_public(kp.pub, pub, &d), 0); /* the key itself */
    CHECK(!strcmp(pub, kp.pub));
    /* again: refused, and the files are unchanged */
    struct security_keypair other;
    diag_clear(&d);
    CHECK(security_keygen(base, &other, &d) != 0);
    CHECK_CONTAINS(d.msg, "not overwritten");
    CHECK_INT(security_read_keypair(kpath, &back, &d), 0);
    CHECK(!strcmp(back.sec, kp.sec));
    unlink(kpath);
    unlink(ppath);
    CHECK_INT(rmdir(dir), 0); /* no temporaries left */
}

TEST(security_bad_key_files_are_refused_with_file_and_line)
{
    char dir[64], path[160];
    s_dir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/bad.key", dir);
    struct security_keypair a, b, kp;
    REQUIRE(zmq_curve_keypair(a.pub, a.sec) == 0 && zmq_curve_keypair(b.pub, b.sec) == 0);
    char text[512];
    struct diag d;
    /* halves of two different pairs */
    snprintf(text, sizeof text, "public = %s\nsecret = %s\n", a.pub, b.sec);
    s_write(path, text);
    diag_clear(&d);
    CHECK(security_read_keypair(path, &kp, &d) != 0);
    CHECK_CONTAINS(d.msg, "does not belong");
    /* a truncated secret on line 3 */
    snprintf(text, sizeof text, "# comment\npublic = %s\nsecret = %.30s\n", a.pub, a.sec);
    s_write(path, text);
    diag_clear(&d);
    CHECK(security_read_keypair(path, &kp, &d) != 0);
    CHECK_INT(d.line, 3);
    CHECK(!strcmp(d.file, path));
    /* a public key only: not a pair */
    snprintf(text, sizeof text, "%s\n", a.pub);
    s_write(path, text);
    diag_clear(&d);
    CHECK(security_read_keypair(path, &kp, &d) != 0);
    CHECK_CONTAINS(d.msg, "secret");
    /* a secret only is enough: the public half is derived */
    snprintf(text, sizeof text, "secret = %s\n", a.sec);
    s_write(path, text);
    diag_clear(&d);
    CHECK_INT(security_read_keypair(path, &kp, &d), 0);
    CHECK(!strcmp(kp.pub, a.pub));
    /* not a key at all */
    char pub[SECURITY_Z85_LEN + 1];
    diag_clear(&d);
    CHECK(security_read_public("tooshort", pub, &d) != 0);
    unlink(path);
    rmdir(dir);
}

TEST(security_allow_list_takes_comments_pub_files_and_hash_keys)
{
    char dir[64], path[160];
    s_dir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/allow", dir);
    /* keys may hold '#' (Z85), so only "# " starts a comment */
    char hashkey[SECURITY_Z85_LEN + 1], k2[SECURITY_Z85_LEN + 1], sec[SECURITY_Z85_LEN + 1];
    int tries = 0;
    do {
        REQUIRE(zmq_curve_keypair(hashkey, sec) == 0);
    } while (!strchr(hashkey, '#') && ++tries < 100000);
    REQUIRE(strchr(hashkey, '#') != NULL);
    REQUIRE(zmq_curve_keypair(k2, sec) == 0);
    char text[1024];
    snprintf(text, sizeof text,
             "# Tessera CURVE public key (tessera keygen): ...\n%s\n\n#\n   %s   render-box-7\n",
             hashkey, k2);
    s_write(path, text);
    struct security_allow a;
    struct diag d;
    diag_clear(&d);
    CHECK_INT(security_read_allow(path, &a, &d), 0);
    REQUIRE(a.n == 2);
    CHECK(!strcmp(a.keys[0], hashkey));
    CHECK(!strcmp(a.keys[1], k2));
    security_allow_free(&a);
    /* a stray line is an error at its line */
    snprintf(text, sizeof text, "%s\nnot-a-key\n", k2);
    s_write(path, text);
    diag_clear(&d);
    CHECK(security_read_allow(path, &a, &d) != 0);
    CHECK_INT(d.line, 2);
    /* an empty list lets nobody in: refused */
    s_write(path, "# nobody\n");
    diag_clear(&d);
    CHECK(security_read_allow(path, &a, &d) != 0);
    CHECK_CONTAINS(d.msg, "no keys");
    unlink(path);
    rmdir(dir);
}

TEST(security_plain_text_only_where_no_other_machine_listens)
{
    static const char *local[] = {"inproc://x",           "ipc:///tmp/s",
                                  "tcp://127.0.0.1:5555", "tcp://127.1.2.3:1",
                                  "tcp://localhost:5555", "tcp://[::1]:5555"};
    static const char *remote[] = {"tcp://0.0.0.0:5555",  "tcp://*:5555",
                                   "tcp://10.0.0.1:5555", "tcp://127.0.0.1.evil.com:5555",
                                   "tcp://1270.0.0.1:5",  "tcp://host:5555",
                                   "tcp://eth0:5555",     "pgm://x",
                                   "tcp://127.0.0:5"};
    for (size_t i = 0; i < sizeof local / sizeof *local; i++)
        if (!security_endpoint_is_local(local[i])) {
            fprintf(stderr, "  %s not taken as local\n", local[i]);
            test_failures_in_this_test++;
        }
    for (size_t i = 0; i < sizeof remote / sizeof *remote; i++)
        if (security_endpoint_is_local(remote[i])) {
            fprintf(stderr, "  %s taken as local\n", remote[i]);
            test_failures_in_this_test++;
        }
}

TEST(security_zap_lets_in_listed_keys_only)
{
    void *ctx = zmq_ctx_new();
    struct security_keypair server, good, bad;
    REQUIRE(zmq_curve_keypair(server.pub, server.sec) == 0);
    REQUIRE(zmq_curve_keypair(good.pub, good.sec) == 0);
    REQUIRE(zmq_curve_keypair(bad.pub, bad.sec) == 0);
    struct security_allow a;
    memset(&a, 0, sizeof a);
    a.keys = xcalloc(1, sizeof *a.keys);
    memcpy(a.keys[0], good.pub, sizeof good.pub);
    a.n = 1;
    struct diag d;
    diag_clear(&d);
    struct security_zap *z = security_zap_start(ctx, &a, &d);
    REQUIRE(z != NULL);
    void *r = zmq_socket(ctx, ZMQ_ROUTER);
    int linger = 0;
    zmq_setsockopt(r, ZMQ_LINGER, &linger, sizeof linger);
    CHECK_INT(security_server(r, &server, &d), 0);
    REQUIRE(zmq_bind(r, "tcp://127.0.0.1:*") == 0);
    char ep[128];
    size_t epl = sizeof ep;
    REQUIRE(zmq_getsockopt(r, ZMQ_LAST_ENDPOINT, ep, &epl) == 0);
    for (int round = 0; round < 2; round++) {
        const struct security_keypair *kp = round == 0 ? &bad : &good;
        void *c = zmq_socket(ctx, ZMQ_DEALER);
        zmq_setsockopt(c, ZMQ_LINGER, &linger, sizeof linger);
        CHECK_INT(security_client(c, kp, server.pub, &d), 0);
        CHECK_INT(zmq_connect(c, ep), 0);
        zmq_send(c, "hi", 2, 0);
        zmq_pollitem_t it = {r, 0, ZMQ_POLLIN, 0};
        int got = zmq_poll(&it, 1, 1500);
        if (round == 0) {
            CHECK_INT(got, 0); /* nothing from an unlisted key */
        } else {
            REQUIRE(got == 1);
            zmq_msg_t id, m;
            zmq_msg_init(&id);
            zmq_msg_init(&m);
            CHECK(zmq_msg_recv(&id, r, 0) >= 0);
            CHECK_INT(zmq_msg_recv(&m, r, 0), 2);
            const char *uid = zmq_msg_gets(&m, "User-Id");
            CHECK(uid && !strcmp(uid, good.pub));
            zmq_msg_close(&id);
            zmq_msg_close(&m);
        }
        zmq_close(c);
    }
    CHECK(security_zap_refused(z) >= 1);
    zmq_close(r);
    security_zap_stop(&z);
    CHECK(z == NULL);
    security_allow_free(&a);
    zmq_ctx_term(ctx);
}

TEST_MAIN(RUN(security_keygen_writes_a_private_pair_and_never_overwrites);
          RUN(security_bad_key_files_are_refused_with_file_and_line);
          RUN(security_allow_list_takes_comments_pub_files_and_hash_keys);
          RUN(security_plain_text_only_where_no_other_machine_listens);
          RUN(security_zap_lets_in_listed_keys_only))
