/* tests/test_remote.c: cmd/remote.h and cmd/transfer.h against a fake service
 * (a ROUTER on inproc:// in a thread of the test, scripted per test): replies
 * count only with their request's number, idempotent requests are sent again
 * when a reply is lost and CONTROL is not, an ERROR becomes the caller's
 * code and a printable line, silence becomes "no answer" within the timeout
 * (or, patient, one line when lost and one when back); a blob goes up in
 * chunks with at most TRANSFER_WINDOW unanswered, and whole after the service
 * lost part of it or ignored it for a while; an image comes down whole into
 * its final name, or not at all. cmd/ is not in libtessera, so the files under
 * test are compiled in here. */
#include <dirent.h>
#include <pthread.h>
#include <stdatomic.h>
#include <zmq.h>

#include "cmd/remote.c"
#include "cmd/transfer.c"
#include "tests/test.h"

/* ---- the fake service --------------------------------------------------------- */

struct fake {
    void *zctx;
    char ep[64];
    pthread_t th;
    atomic_int stop, ready;
    double bind_after_ms; /* bind this late (a service that is not up yet) */
    /* how it answers requests */
    int drop_first;  /* the first copy of every request number is ignored */
    int stale_first; /* each reply follows one numbered request - 1 */
    int silent;      /* no reply to any request */
    int wrong_type;  /* QUERY answered by WORKERS */
    int error_code;  /* nonzero: every request answered ERROR(error_code, error_text) */
    const char *error_text;
    int bad_offset; /* DATA a byte past the offset asked for */
    /* how it takes PUTs */
    uint32_t lose_at;     /* once it holds this much of a blob, it loses it all (once) */
    double deaf_until_ms; /* PUTs before then are ignored */
    /* GET's image */
    const uint8_t *image;
    uint64_t image_len;
    /* what it saw (read after fake_stop) */
    int requests, controls, puts, max_batch;
    uint32_t first_request, dropped_upto;
    uint8_t *store;
    uint32_t have, total;
    int lost, stored_ok;
    double t0;
};

static void s_send(void *sock, const struct link_in *in, const struct msg *m)
{
    struct diag d;
    diag_clear(&d);
    link_send(sock, in->peer, in->peer_len, m, &d);
}

static struct msg_str S(const char *s) {
    return (struct msg_str){s, (uint16_t)strlen(s)};
}

static void
s_reply_jobs(void *sock, const struct link_in *in, uint32_t n, uint64_t id)
{
    struct msg_job j;
    memset(&j, 0, sizeof j);
    j.id = id;
    j.name = S("anim");
    j.owner = S("alice");
    j.state = PROTO_JOB_RUNNING;
    j.images_done = 1;
    j.images_total = 2;
    j.tiles_done = 5;
    j.tiles_total = 10;
    j.eta_s = 3;
    j.submitted_us = 1;
    j.tile = 64;
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_JOBS;
    m.u.jobs.request = n;
    m.u.jobs.count = 1;
    m.u.jobs.jobs = &j;
    s_send(sock, in, &m);
}

static void s_reply_data(struct fake *F, void *sock, const struct link_in *in, uint32_t n)
{
    uint64_t off = in->m.u.get.offset + (F->bad_offset ? 1 : 0);
    uint64_t left = off < F->image_len ? F->image_len - off : 0;
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_DATA;
    m.u.data.request = n;
    m.u.data.total = F->image_len;
    m.u.data.offset = off < F->image_len ? off : F->image_len;
    m.u.data.len = (uint32_t)(left < PROTO_MAX_CHUNK ? left : PROTO_MAX_CHUNK);
    m.u.data.data = F->image + m.u.data.offset;
    s_send(sock, in, &m);
}

static uint32_t s_request_of(const struct msg *m)
{
    switch (m->type) {
    case MSG_SUBMIT:
        return m->u.submit.request;
    case MSG_QUERY:
        return m->u.query.request;
    case MSG_CONTROL:
        return m->u.control.request;
    default:
        return m->u.get.request;
    }
}

static void s_on_request(struct fake *F, void *sock, const struct link_in *in)
{
    uint32_t n = s_request_of(&in->m);
    F->requests++;
    F->controls += in->m.type == MSG_CONTROL;
    if (!F->first_request)
        F->first_request = n;
    if (F->drop_first && n > F->dropped_upto) {
        F->dropped_upto = n; /* the first copy of n: lost */
        return;
    }
    if (F->silent)
        return;
    if (F->stale_first)
        s_reply_jobs(sock, in, n - 1, 999);
    struct msg m;
    memset(&m, 0, sizeof m);
    if (F->error_code) {
        m.type = MSG_ERROR;
        m.u.error.lease = n;
        m.u.error.code = (uint32_t)F->error_code;
        m.u.error.text = S(F->error_text);
        s_send(sock, in, &m);
    } else if (in->m.type == MSG_GET) {
        s_reply_data(F, sock, in, n);
    } else if (F->wrong_type) {
        m.type = MSG_WORKERS;
        m.u.workers.request = n;
        s_send(sock, in, &m);
    } else {
        s_reply_jobs(sock, in, n, 12);
    }
}

static double s_ms(void) { return remote_now_ms(); }

static void s_on_put(struct fake *F, void *sock, const struct link_in *in)
{
    const struct msg *p = &in->m;
    if (s_ms() - F->t0 < F->deaf_until_ms)
        return;
    F->puts++;
    if (!F->store) {
        F->total = p->u.put.total;
        F->store = calloc(1, (size_t)F->total + 1);
    }
    if (p->u.put.offset == F->have) {
        memcpy(F->store + F->have, p->u.put.data, p->u.put.len);
        F->have += p->u.put.len;
    }
    if (F->lose_at && F->have >= F->lose_at && !F->lost) {
        F->lost = 1; /* a restart: the partial upload is gone */
        F->have = 0;
    }
    if (F->have == F->total) {
        uint8_t h[PROTO_HASH_SIZE];
        msg_hash(F->store, F->total, h);
        F->stored_ok = !memcmp(h, p->u.put.hash, PROTO_HASH_SIZE);
    }
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_STORED;
    memcpy(m.u.stored.hash, p->u.put.hash, PROTO_HASH_SIZE);
    m.u.stored.have = F->have;
    s_send(sock, in, &m);
}

/* Takes what has arrived (a window of PUTs together) and answers it in order. */
static void s_serve_batch(struct fake *F, void *sock)
{
    enum { MAX = 64 };
    static struct link_in batch[MAX];
    int n = 0, puts = 0;
    struct diag d;
    usleep(2000); /* the rest of a window on its way */
    while (n < MAX) {
        diag_clear(&d);
        int got = link_recv(sock, LINK_ROUTER, &batch[n], &d);
        if (got == 1) {
            puts += batch[n].m.type == MSG_PUT;
            n++;
            continue;
        }
        link_in_release(&batch[n]);
        break;
    }
    F->max_batch = puts > F->max_batch ? puts : F->max_batch;
    for (int i = 0; i < n; i++) {
        if (batch[i].m.type == MSG_PUT)
            s_on_put(F, sock, &batch[i]);
        else
            s_on_request(F, sock, &batch[i]);
        link_in_release(&batch[i]);
    }
}

static void *s_fake_main(void *arg)
{
    struct fake *F = arg;
    struct diag d;
    diag_clear(&d);
    while (s_ms() - F->t0 < F->bind_after_ms && !F->stop)
        usleep(1000);
    void *sock = link_socket(F->zctx, LINK_ROUTER, &d);
    if (!sock || link_bind(sock, F->ep, &d) != 0) {
        fprintf(stderr, "  fake service: %s\n", d.msg);
        F->ready = -1;
        return NULL;
    }
    F->ready = 1;
    while (!F->stop) {
        zmq_pollitem_t it = {sock, 0, ZMQ_POLLIN, 0};
        if (zmq_poll(&it, 1, 20) > 0 && (it.revents & ZMQ_POLLIN))
            s_serve_batch(F, sock);
    }
    link_close(&sock);
    return NULL;
}

static int s_fake_count;

static void fake_start(struct fake *F, void *zctx)
{
    F->zctx = zctx;
    snprintf(F->ep, sizeof F->ep, "inproc://tessera-test-remote-%d", s_fake_count++);
    F->t0 = s_ms();
    pthread_create(&F->th, NULL, s_fake_main, F);
    while (!F->ready && F->bind_after_ms == 0)
        usleep(100);
}

static void fake_stop(struct fake *F)
{
    F->stop = 1;
    pthread_join(F->th, NULL);
}

static struct remote *s_remote(void *zctx, const char *ep, double timeout_ms, int patient)
{
    struct remote_opts o = {ep, NULL, NULL, timeout_ms, patient, NULL};
    struct diag d;
    diag_clear(&d);
    struct remote *r = remote_new(zctx, &o, &d);
    if (!r)
        fprintf(stderr, "  remote_new: %s\n", d.msg);
    return r;
}

static int s_query(struct remote *r, struct link_in *in, struct diag *d)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_QUERY;
    m.u.query.what = PROTO_QUERY_JOB;
    m.u.query.job = 12;
    diag_clear(d);
    return remote_call(r, &m, REMOTE_REPLY(MSG_JOBS), in, d);
}

/* ---- requests and replies ----------------------------------------------------- */

TEST_NO_LEAK(a_reply_counts_only_with_its_request_number)
{
    void *zctx = zmq_ctx_new();
    struct fake F = {0};
    F.stale_first = 1;
    fake_start(&F, zctx);
    struct remote *r = s_remote(zctx, F.ep, 2000, 0);
    REQUIRE(r != NULL);
    struct link_in in;
    struct diag d;
    for (int k = 0; k < 3; k++) {
        CHECK_INT(s_query(r, &in, &d), 0);
        CHECK_INT(in.m.u.jobs.jobs[0].id, 12); /* never the stale 999 */
        CHECK_INT(in.m.u.jobs.request, k + 1);
        link_in_release(&in);
    }
    remote_destroy(&r);
    fake_stop(&F);
    CHECK_INT(F.first_request, 1);
    CHECK_INT(F.requests, 3);
    zmq_ctx_term(zctx);
}

TEST_NO_LEAK(a_lost_reply_is_asked_again_with_the_same_number)
{
    void *zctx = zmq_ctx_new();
    struct fake F = {0};
    F.drop_first = 1;
    fake_start(&F, zctx);
    struct remote *r = s_remote(zctx, F.ep, 900, 0); /* sent again after 300 ms */
    REQUIRE(r != NULL);
    struct link_in in;
    struct diag d;
    double t0 = s_ms();
    CHECK_INT(s_query(r, &in, &d), 0);
    double took = s_ms() - t0;
    link_in_release(&in);
    CHECK(took >= 250 && took < 900);
    remote_destroy(&r);
    fake_stop(&F);
    CHECK_INT(F.requests, 2);
    zmq_ctx_term(zctx);
}

TEST_NO_LEAK(control_is_sent_once)
{
    void *zctx = zmq_ctx_new();
    struct fake F = {0};
    F.drop_first = 1;
    fake_start(&F, zctx);
    struct remote *r = s_remote(zctx, F.ep, 600, 0);
    REQUIRE(r != NULL);
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_CONTROL;
    m.u.control.job = 12;
    m.u.control.action = PROTO_ACT_PAUSE;
    struct link_in in;
    struct diag d;
    diag_clear(&d);
    CHECK_INT(remote_call(r, &m, REMOTE_REPLY(MSG_JOBS), &in, &d), DIAG_EIO);
    CHECK_CONTAINS(d.msg, "no answer from inproc://");
    remote_destroy(&r);
    fake_stop(&F);
    CHECK_INT(F.controls, 1);
    zmq_ctx_term(zctx);
}

/* The diagnostic of a QUERY answered ERROR(code, text); its return in *rc. */
static struct diag s_error_for(int code, const char *text, int *rc)
{
    void *zctx = zmq_ctx_new();
    struct fake F = {0};
    F.error_code = code;
    F.error_text = text;
    fake_start(&F, zctx);
    struct remote *r = s_remote(zctx, F.ep, 2000, 0);
    struct link_in in;
    struct diag d;
    diag_clear(&d);
    *rc = r ? s_query(r, &in, &d) : -100;
    remote_destroy(&r);
    fake_stop(&F);
    zmq_ctx_term(zctx);
    return d;
}

TEST_NO_LEAK(an_error_reply_is_the_callers_code_and_a_clean_line)
{
    int rc;
    struct diag d = s_error_for(-DIAG_ENOENT, "no job 12\x1b[2J", &rc);
    CHECK_INT(rc, 1);
    CHECK_INT(d.code, DIAG_ENOENT);
    CHECK(!strcmp(d.msg, "no job 12?[2J"));
    d = s_error_for(99, "", &rc); /* not a code of ours, and no text */
    CHECK_INT(rc, 1);
    CHECK_INT(d.code, DIAG_EINTERNAL);
    CHECK(!strcmp(d.msg, "internal error"));
    d = s_error_for(-DIAG_EAUTH, "job 12 belongs to bob", &rc);
    CHECK_INT(d.code, DIAG_EAUTH);
}

TEST_NO_LEAK(a_reply_of_another_type_is_refused)
{
    void *zctx = zmq_ctx_new();
    struct fake F = {0};
    F.wrong_type = 1;
    fake_start(&F, zctx);
    struct remote *r = s_remote(zctx, F.ep, 2000, 0);
    REQUIRE(r != NULL);
    struct link_in in;
    struct diag d;
    CHECK_INT(s_query(r, &in, &d), DIAG_EIO);
    CHECK_CONTAINS(d.msg, "answered QUERY with WORKERS");
    remote_destroy(&r);
    fake_stop(&F);
    zmq_ctx_term(zctx);
}

TEST_NO_LEAK(no_service_is_no_answer_within_the_timeout)
{
    void *zctx = zmq_ctx_new();
    struct remote *r = s_remote(zctx, "inproc://tessera-test-nobody", 200, 0);
    REQUIRE(r != NULL);
    struct link_in in;
    struct diag d;
    double t0 = s_ms();
    CHECK_INT(s_query(r, &in, &d), DIAG_EIO);
    double took = s_ms() - t0;
    CHECK(!strcmp(d.msg, "no answer from inproc://tessera-test-nobody within 0.2 s"));
    CHECK(took >= 200 && took < 1000);
    remote_destroy(&r);
    zmq_ctx_term(zctx);
}

static atomic_int s_lost_lines, s_back_lines;

static void s_count_lines(void *ctx, int level, const char *line)
{
    (void)ctx, (void)level;
    if (strstr(line, "no answer from"))
        s_lost_lines++;
    if (strstr(line, "answers again"))
        s_back_lines++;
}

TEST_NO_LEAK(a_patient_remote_says_lost_once_and_back_once)
{
    log_set_sink(s_count_lines, NULL, NULL, NULL);
    void *zctx = zmq_ctx_new();
    struct fake F = {0};
    F.bind_after_ms = 700; /* a service that is being restarted */
    fake_start(&F, zctx);
    struct remote *r = s_remote(zctx, F.ep, 150, 1);
    REQUIRE(r != NULL);
    struct link_in in;
    struct diag d;
    CHECK_INT(s_query(r, &in, &d), 0);
    link_in_release(&in);
    CHECK_INT(s_lost_lines, 1);
    CHECK_INT(s_back_lines, 1);
    CHECK_INT(s_query(r, &in, &d), 0); /* and quiet from then on */
    link_in_release(&in);
    CHECK_INT(s_lost_lines, 1);
    remote_destroy(&r);
    fake_stop(&F);
    zmq_ctx_term(zctx);
    log_set_sink(NULL, NULL, NULL, NULL);
}

/* ---- blobs up ------------------------------------------------------------------- */

static uint8_t *s_random_bytes(size_t n, uint64_t seed)
{
    struct rng g = rng_seed(seed);
    uint8_t *p = malloc(n ? n : 1);
    for (size_t i = 0; i < n; i++)
        p[i] = (uint8_t)rng_u64(&g);
    return p;
}

/* Uploads n random bytes to a fake set up by `setup`; 1 when it holds them. */
static int s_upload(size_t n, void (*setup)(struct fake *), double timeout_ms, struct fake *out)
{
    void *zctx = zmq_ctx_new();
    struct fake F = {0};
    if (setup)
        setup(&F);
    fake_start(&F, zctx);
    struct remote *r = s_remote(zctx, F.ep, timeout_ms, 0);
    uint8_t *data = s_random_bytes(n, n), hash[PROTO_HASH_SIZE];
    msg_hash(data, n, hash);
    struct diag d;
    diag_clear(&d);
    int rc = r ? transfer_put(r, hash, data, (uint32_t)n, &d) : -1;
    if (rc)
        fprintf(stderr, "  transfer_put: %s\n", d.msg);
    remote_destroy(&r);
    fake_stop(&F);
    int ok = rc == 0 && F.stored_ok && F.have == n && !memcmp(F.store, data, n);
    free(data);
    free(F.store);
    F.store = NULL;
    *out = F;
    zmq_ctx_term(zctx);
    return ok;
}

TEST_NO_LEAK(a_blob_goes_up_in_chunks_a_window_at_a_time)
{
    struct fake F;
    size_t n = 3 * PROTO_MAX_CHUNK + PROTO_MAX_CHUNK / 2 + 7;
    CHECK(s_upload(n, NULL, 2000, &F));
    CHECK_INT(F.puts, 4);
    CHECK(F.max_batch >= 2 && F.max_batch <= TRANSFER_WINDOW);
    CHECK(s_upload(0, NULL, 2000, &F)); /* an empty file is one empty PUT */
    CHECK_INT(F.puts, 1);
    CHECK(s_upload(10 * PROTO_MAX_CHUNK, NULL, 2000, &F));
    CHECK(F.max_batch <= TRANSFER_WINDOW);
}

static void s_loses_at_2_chunks(struct fake *F) { F->lose_at = 2 * PROTO_MAX_CHUNK; }

TEST_NO_LEAK(a_service_that_lost_part_of_a_blob_gets_it_again_from_what_it_has)
{
    struct fake F;
    CHECK(s_upload(5 * PROTO_MAX_CHUNK + 3, s_loses_at_2_chunks, 2000, &F));
    CHECK(F.lost);
}

static void s_deaf_for_a_while(struct fake *F) { F->deaf_until_ms = 300; }

TEST_NO_LEAK(a_silent_service_gets_the_chunks_again)
{
    struct fake F;
    CHECK(s_upload(3 * PROTO_MAX_CHUNK, s_deaf_for_a_while, 900, &F));
}

/* ---- images down ---------------------------------------------------------------- */

static int s_entries(const char *dir)
{
    DIR *dp = opendir(dir);
    int n = 0;
    for (struct dirent *e; dp && (e = readdir(dp));)
        n += e->d_name[0] != '.' || (e->d_name[1] && strcmp(e->d_name, ".."));
    if (dp)
        closedir(dp);
    return n;
}

TEST_NO_LEAK(an_image_comes_down_whole_under_its_name)
{
    void *zctx = zmq_ctx_new();
    struct fake F = {0};
    size_t n = 2 * PROTO_MAX_CHUNK + 12345;
    uint8_t *img = s_random_bytes(n, 7);
    F.image = img;
    F.image_len = n;
    fake_start(&F, zctx);
    struct remote *r = s_remote(zctx, F.ep, 2000, 0);
    char *dir = test_tmpdir("remote_get"), path[512];
    snprintf(path, sizeof path, "%s/f_1.png", dir);
    struct diag d;
    diag_clear(&d);
    uint64_t bytes = 0;
    CHECK_INT(transfer_get(r, 12, "f_1.png", n, path, &bytes, &d), 0);
    CHECK_INT(bytes, n);
    char *got;
    size_t len = 0;
    REQUIRE(fileio_read_all(path, n + 1, &got, &len, &d) == 0);
    CHECK(len == n && !memcmp(got, img, n));
    free(got);
    CHECK_INT(s_entries(dir), 1); /* no temporary left */
    CHECK_INT(F.requests, 3);
    remote_destroy(&r);
    fake_stop(&F);
    test_rmtree(&dir);
    free(img);
    zmq_ctx_term(zctx);
}

TEST_NO_LEAK(an_image_that_does_not_follow_is_not_written)
{
    void *zctx = zmq_ctx_new();
    struct fake F = {0};
    uint8_t *img = s_random_bytes(1000, 3);
    F.image = img;
    F.image_len = 1000;
    F.bad_offset = 1;
    fake_start(&F, zctx);
    struct remote *r = s_remote(zctx, F.ep, 2000, 0);
    char *dir = test_tmpdir("remote_get_bad"), path[512];
    snprintf(path, sizeof path, "%s/f_1.png", dir);
    struct diag d;
    diag_clear(&d);
    uint64_t bytes = 0;
    CHECK_INT(transfer_get(r, 12, "f_1.png", 0, path, &bytes, &d), 1);
    CHECK_CONTAINS(d.msg, "from byte 1, not 0");
    diag_clear(&d);
    CHECK_INT(transfer_get(r, 12, "../f_1.png", 0, path, &bytes, &d), 1);
    CHECK_CONTAINS(d.msg, "not a file name");
    CHECK_INT(s_entries(dir), 0);
    remote_destroy(&r);
    fake_stop(&F);
    CHECK_INT(F.requests, 1); /* the bad name never went out */
    test_rmtree(&dir);
    free(img);
    zmq_ctx_term(zctx);
}

TEST(image_names_are_file_names_never_paths)
{
    CHECK(transfer_name_ok("f_001.png"));
    CHECK(transfer_name_ok(".hidden.png"));
    CHECK(!transfer_name_ok(""));
    CHECK(!transfer_name_ok("."));
    CHECK(!transfer_name_ok(".."));
    CHECK(!transfer_name_ok("../x.png"));
    CHECK(!transfer_name_ok("a/b.png"));
    CHECK(!transfer_name_ok("/etc/passwd"));
    CHECK(!transfer_name_ok("a\nb.png"));
    CHECK(!transfer_name_ok("a\x7f"));
    CHECK(!transfer_name_ok("a\xc2\x9b"
                            "2J.png"));    /* a C1 control character */
    CHECK(!transfer_name_ok("a\xff.png")); /* not UTF-8 */
    CHECK(transfer_name_ok("caf\xc3\xa9.png"));
}

TEST_MAIN(RUN(a_reply_counts_only_with_its_request_number);
          RUN(a_lost_reply_is_asked_again_with_the_same_number); RUN(control_is_sent_once);
          RUN(an_error_reply_is_the_callers_code_and_a_clean_line);
          RUN(a_reply_of_another_type_is_refused); RUN(no_service_is_no_answer_within_the_timeout);
          RUN(a_patient_remote_says_lost_once_and_back_once);
          RUN(a_blob_goes_up_in_chunks_a_window_at_a_time);
          RUN(a_service_that_lost_part_of_a_blob_gets_it_again_from_what_it_has);
          RUN(a_silent_service_gets_the_chunks_again);
          RUN(an_image_comes_down_whole_under_its_name);
          RUN(an_image_that_does_not_follow_is_not_written);
          RUN(image_names_are_file_names_never_paths))
