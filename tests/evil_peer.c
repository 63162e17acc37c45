/* tests/evil_peer.c: a hostile peer for the fault-injection tests (tests/e2e_faults.sh).
 *
 *   evil_peer ENDPOINT MODE...        against a coordinator (connects)
 *   evil_peer --coordinator ENDPOINT SCENE_XML   a hostile coordinator (binds) for a worker
 *
 * Coordinator modes, run in order, each on fresh connections:
 *   garbage     frames of random bytes and lengths (seeded: reproducible)
 *   truncated   every prefix of a valid HELLO and of a valid RESULT
 *   giant       headers whose length fields claim huge sizes, a frame over the
 *               coordinator's size cap, a message of two frames
 *   wrongtype   coordinator-only messages (WELCOME, TILE, BLOB, MANIFEST) sent to it
 *   forged      HELLO, take a tile, then RESULTs for leases never issued (later epochs,
 *               other tiles, out of range) and for the wrong rectangle, up to 6 rounds;
 *               stops when the coordinator answers its HELLO with GOODBYE (blocklisted)
 *   flood       thousands of HELLOs on one connection, then HELLOs from a hundred
 *               connections
 *   fail=W      a worker that asks for tiles 1 s after its WELCOME (other workers
 *               started with it are welcomed first), reports an ERROR for every tile of
 *               an image W pixels wide and holds the others, sends no heartbeat and says
 *               GOODBYE after 3 s (its held tiles go back)
 *   failstay=W  the same, but it sends heartbeats (it never goes silent) and stays until
 *               the coordinator says GOODBYE (blocklisted, job done), at most 30 s
 *   duplicate   take a tile, stay silent past the coordinator's deadline (its tile
 *               goes to an honest worker), then return it with pixels that differ
 *               (needs --timeout-ms well under EVIL_SILENT_MS on the coordinator)
 *   pingreset=N[:US]  N raw ZMTP connections, each 200 HELLO frames, a ZMTP PING, 20 more
 *               frames and a TCP reset (US: up to that many microseconds before it)
 *   hellostorm=N  N raw ZMTP connections, each saying HELLO once and hanging up
 *   hoard       HELLO with 4096 threads, CREDIT 600, then heartbeats only: it holds what
 *               it is given and renders nothing (60 s, or until GOODBYE)
 *   strangers=N:PUB  N CURVE clients with keys of their own (refused) and the
 *               coordinator's public key read from the file PUB
 *   rehello     two HELLOs back to back (what a worker sends when WORKER_HELLO_MS
 *               pass unanswered, say while the coordinator plans its job), then it
 *               waits for the WELCOMEs and says GOODBYE
 * Each mode prints one line of what it sent. The peer judges nothing: the test checks
 * that the coordinator stayed up, finished the honest workers' job and logged the faults.
 *
 * As a coordinator it waits for one worker's HELLO, asks it for a tile of a scene whose
 * XML is SCENE_XML and whose manifest lists no files, and serves only that XML: a plyFile
 * in it must not be opened by the worker (it refuses the scene). It prints the worker's
 * answer, "ERROR: ..." or "RESULT", then "manifest fetches: N" (the FETCHes of the
 * scene's MANIFEST), and exits 0 when it got an answer. With a last argument `offer`
 * the MANIFEST goes ahead of the TILE unasked, as the real coordinator sends it; with
 * `badoffer` what goes ahead is a MANIFEST whose content does not match its scene hash
 * (the worker must drop it and fetch the real one). With `badblob` the first BLOB it
 * serves holds other bytes than its hash says (the worker must find out and fetch it
 * again); it then also prints "blob fetches: N". */
#include <arpa/inet.h>
#include <netinet/in.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>
#include <zmq.h>

#include "base/fileio.h"
#include "proto/msg.h"
#include "proto/wire.h"

#define EVIL_SILENT_MS 2500

static uint64_t s_rng = 0x243f6a8885a308d3u;

static uint64_t s_rand(void)
{
    uint64_t z = (s_rng += 0x9e3779b97f4a7c15u);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9u;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebu;
    return z ^ (z >> 31);
}

static void *s_dealer(void *ctx, const char *ep, const char *id)
{
    void *s = zmq_socket(ctx, ZMQ_DEALER);
    int linger = 2000, hwm = 100000; /* what was sent is delivered before close */
    zmq_setsockopt(s, ZMQ_LINGER, &linger, sizeof linger);
    zmq_setsockopt(s, ZMQ_SNDHWM, &hwm, sizeof hwm);
    if (id)
        zmq_setsockopt(s, ZMQ_ROUTING_ID, id, strlen(id));
    if (zmq_connect(s, ep) != 0) {
        fprintf(stderr, "evil_peer: cannot connect to %s\n", ep);
        exit(1);
    }
    return s;
}

static void s_send_msg(void *s, const struct msg *m)
{
    struct wire_w w;
    wire_w_init(&w);
    msg_encode(m, &w);
    zmq_send(s, w.buf, w.len, 0);
    wire_w_free(&w);
}

static void s_hello(void *s, const char *name)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_HELLO;
    m.u.hello.version_min = m.u.hello.version_max = PROTO_VERSION;
    m.u.hello.threads = 1;
    m.u.hello.name.p = name;
    m.u.hello.name.len = (uint16_t)strlen(name);
    s_send_msg(s, &m);
}

static void s_goodbye(void *s, const char *reason)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_GOODBYE;
    m.u.goodbye.reason.p = reason;
    m.u.goodbye.reason.len = (uint16_t)strlen(reason);
    s_send_msg(s, &m);
}

static void s_credit(void *s, uint32_t n)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_CREDIT;
    m.u.credit.tiles = n;
    s_send_msg(s, &m);
}

/* Waits up to ms for a message of `type` (0: any; -1: WELCOME or GOODBYE); 1 and
 * *out (decoded from *frame, which the caller frees) when it came. */
static int s_wait_for(void *s, int type, int ms, struct msg *out, void **frame)
{
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (;;) {
        clock_gettime(CLOCK_MONOTONIC, &t1);
        long el = (t1.tv_sec - t0.tv_sec) * 1000 + (t1.tv_nsec - t0.tv_nsec) / 1000000;
        if (el >= ms)
            return 0;
        zmq_pollitem_t it = {s, 0, ZMQ_POLLIN, 0};
        if (zmq_poll(&it, 1, ms - el) <= 0)
            continue;
        zmq_msg_t f;
        zmq_msg_init(&f);
        if (zmq_msg_recv(&f, s, 0) < 0) {
            zmq_msg_close(&f);
            continue;
        }
        size_t n = zmq_msg_size(&f);
        void *copy = malloc(n ? n : 1);
        memcpy(copy, zmq_msg_data(&f), n);
        zmq_msg_close(&f);
        struct diag d;
        diag_clear(&d);
        if (msg_decode(copy, n, out, &d) == 0) {
            if (out->type == type || type == 0 ||
                (type < 0 && (out->type == MSG_WELCOME || out->type == MSG_GOODBYE))) {
                *frame = copy;
                return 1;
            }
            msg_release(out);
        }
        free(copy);
    }
}

static void s_result(void *s, uint64_t lease, uint32_t x, uint32_t y, uint32_t w, uint32_t h,
                     float value)
{
    float *px = malloc((size_t)3 * w * h * sizeof(float));
    for (size_t i = 0; i < (size_t)3 * w * h; i++)
        px[i] = value;
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_RESULT;
    m.u.result.lease = lease;
    m.u.result.x = x, m.u.result.y = y, m.u.result.w = w, m.u.result.h = h;
    m.u.result.pixels = px;
    s_send_msg(s, &m);
    free(px);
}

static void s_settle(void) { usleep(200 * 1000); }

static void s_garbage(void *ctx, const char *ep)
{
    void *s = s_dealer(ctx, ep, NULL);
    uint8_t buf[4096];
    int n = 0;
    for (; n < 2000; n++) {
        size_t len = (size_t)(s_rand() % sizeof buf);
        for (size_t i = 0; i < len; i++)
            buf[i] = (uint8_t)s_rand();
        if (n % 3 == 0 && len >= 8) { /* a plausible header over random bodies */
            buf[0] = 0x54, buf[1] = 0x53, buf[2] = PROTO_VERSION;
            buf[3] = (uint8_t)(1 + s_rand() % 12);
            uint32_t body = (uint32_t)(len - 8);
            memcpy(buf + 4, &body, 4);
        }
        zmq_send(s, buf, len, 0);
    }
    s_settle();
    zmq_close(s);
    printf("evil_peer: garbage: sent %d random frames\n", n);
}

static void s_truncated(void *ctx, const char *ep)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_HELLO;
    m.u.hello.version_min = m.u.hello.version_max = PROTO_VERSION;
    m.u.hello.threads = 1;
    m.u.hello.name.p = "evil-truncated";
    m.u.hello.name.len = 14;
    struct wire_w hello, result;
    wire_w_init(&hello);
    wire_w_init(&result);
    msg_encode(&m, &hello);
    float px[3 * 4 * 4] = {0};
    memset(&m, 0, sizeof m);
    m.type = MSG_RESULT;
    m.u.result.lease = (uint64_t)1 << 32;
    m.u.result.w = m.u.result.h = 4;
    m.u.result.pixels = px;
    msg_encode(&m, &result);
    int n = 0;
    void *s = s_dealer(ctx, ep, NULL);
    for (size_t k = 0; k < hello.len; k++, n++)
        zmq_send(s, hello.buf, k, 0);
    for (size_t k = 0; k < result.len; k++, n++)
        zmq_send(s, result.buf, k, 0);
    s_settle();
    zmq_close(s);
    wire_w_free(&hello);
    wire_w_free(&result);
    printf("evil_peer: truncated: sent %d truncated frames\n", n);
}

static void s_giant(void *ctx, const char *ep)
{
    void *s = s_dealer(ctx, ep, NULL);
    int n = 0;
    /* headers claiming 4 GiB, 1 GiB, 64 MiB bodies on short frames */
    static const uint32_t lens[] = {0xffffffffu, 1u << 30, 1u << 26, 0x7fffffffu};
    for (int t = 1; t <= 12; t++)
        for (size_t k = 0; k < sizeof lens / sizeof lens[0]; k++, n++) {
            uint8_t b[64] = {0x54, 0x53, PROTO_VERSION, (uint8_t)t};
            memcpy(b + 4, &lens[k], 4);
            zmq_send(s, b, sizeof b, 0);
        }
    /* a HELLO whose name length says 65535 */
    uint8_t h[24] = {0x54, 0x53, PROTO_VERSION, MSG_HELLO, 16,  0,  0, 0, 1, 0, 1, 0, 1, 0,
                     0,    0,    0xff,          0xff,      'x', 'y'};
    zmq_send(s, h, sizeof h, 0);
    n++;
    /* a frame larger than any message a worker may send */
    size_t big = (size_t)64 << 20;
    uint8_t *g = calloc(big, 1);
    g[0] = 0x54, g[1] = 0x53, g[2] = PROTO_VERSION, g[3] = MSG_RESULT;
    uint32_t body = (uint32_t)(big - 8);
    memcpy(g + 4, &body, 4);
    zmq_send(s, g, big, 0);
    free(g);
    n++;
    s_settle();
    zmq_close(s);
    /* two frames in one message, on a fresh connection */
    s = s_dealer(ctx, ep, NULL);
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_HEARTBEAT;
    struct wire_w w;
    wire_w_init(&w);
    msg_encode(&m, &w);
    zmq_send(s, w.buf, w.len, ZMQ_SNDMORE);
    zmq_send(s, w.buf, w.len, 0);
    wire_w_free(&w);
    n++;
    s_settle();
    zmq_close(s);
    printf("evil_peer: giant: sent %d frames with huge length fields or sizes\n", n);
}

static void s_wrongtype(void *ctx, const char *ep)
{
    int n = 0;
    for (int t = 0; t < 4; t++) {
        void *s = s_dealer(ctx, ep, NULL);
        char name[32];
        snprintf(name, sizeof name, "evil-wrongtype-%d", t);
        s_hello(s, name);
        struct msg w;
        void *f;
        if (s_wait_for(s, MSG_WELCOME, 3000, &w, &f)) {
            msg_release(&w);
            free(f);
        }
        struct msg m;
        memset(&m, 0, sizeof m);
        static const uint8_t blob[4] = {1, 2, 3, 4};
        switch (t) {
        case 0:
            m.type = MSG_WELCOME;
            m.u.welcome.version = PROTO_VERSION;
            m.u.welcome.heartbeat_ms = 1000;
            m.u.welcome.timeout_ms = 2000;
            break;
        case 1:
            m.type = MSG_TILE;
            m.u.tile.lease = 1;
            m.u.tile.w = m.u.tile.h = m.u.tile.image_w = m.u.tile.image_h = 8;
            break;
        case 2:
            m.type = MSG_BLOB;
            m.u.blob.size = 4;
            m.u.blob.data = blob;
            msg_hash(blob, 4, m.u.blob.hash);
            break;
        default:
            m.type = MSG_MANIFEST;
            m.u.manifest.name.p = "x.xml";
            m.u.manifest.name.len = 5;
            break;
        }
        s_send_msg(s, &m);
        n++;
        s_settle();
        zmq_close(s);
    }
    printf("evil_peer: wrongtype: sent %d coordinator-only messages\n", n);
}

static void s_forged(void *ctx, const char *ep)
{
    int n = 0, got = 0, refused = 0;
    for (int round = 0; round < 6 && !refused; round++) {
        void *s = s_dealer(ctx, ep, NULL);
        s_hello(s, "evil-forged");
        struct msg w, t;
        void *f;
        int any = s_wait_for(s, -1, 3000, &w, &f);
        if (any && w.type == MSG_GOODBYE) {
            refused = 1; /* blocklisted by now: it says GOODBYE instead of WELCOME */
            msg_release(&w);
            free(f);
            zmq_close(s);
            break;
        }
        if (any && w.type != MSG_WELCOME) {
            msg_release(&w);
            free(f);
            any = s_wait_for(s, MSG_WELCOME, 3000, &w, &f);
        }
        if (!any) {
            zmq_close(s);
            continue;
        }
        msg_release(&w);
        free(f);
        s_credit(s, 1);
        if (!s_wait_for(s, MSG_TILE, 5000, &t, &f)) {
            zmq_close(s);
            continue;
        }
        got++;
        uint64_t l = t.u.tile.lease;
        uint32_t x = t.u.tile.x, y = t.u.tile.y, tw = t.u.tile.w, th = t.u.tile.h;
        msg_release(&t);
        free(f);
        switch (round % 3) {
        case 0: /* a lease of the next epoch, and of tiles never issued */
            s_result(s, l + ((uint64_t)1 << 32), x, y, tw, th, 7.0f);
            s_result(s, (l & ~(uint64_t)0xffffffffu) | 0xfffffff0u, 0, 0, 1, 1, 7.0f);
            n += 2;
            break;
        case 1: /* the right lease, the wrong rectangle */
            s_result(s, l, x, y, tw > 1 ? tw - 1 : 1, th, 7.0f);
            n++;
            break;
        default: /* epoch 0 */
            s_result(s, l & 0xffffffffu, x, y, tw, th, 7.0f);
            n++;
            break;
        }
        s_settle();
        zmq_close(s);
    }
    printf("evil_peer: forged: took %d tiles, sent %d forged results%s\n", got, n,
           refused ? ", then was turned away (GOODBYE to its HELLO)" : "");
}

static void s_flood(void *ctx, const char *ep)
{
    void *s = s_dealer(ctx, ep, NULL);
    int n = 0;
    for (; n < 5000; n++)
        s_hello(s, "evil-flood");
    s_settle();
    zmq_close(s);
    void *many[100];
    for (int i = 0; i < 100; i++) {
        char id[32];
        snprintf(id, sizeof id, "evil-%d", i);
        many[i] = s_dealer(ctx, ep, id);
        for (int k = 0; k < 10; k++, n++)
            s_hello(many[i], id);
    }
    s_settle();
    for (int i = 0; i < 100; i++)
        zmq_close(many[i]);
    printf("evil_peer: flood: sent %d HELLOs from 101 connections\n", n);
}

static void s_duplicate(void *ctx, const char *ep)
{
    void *s = s_dealer(ctx, ep, NULL);
    s_hello(s, "evil-duplicate");
    struct msg w, t;
    void *f;
    int sent = 0;
    if (s_wait_for(s, MSG_WELCOME, 3000, &w, &f)) {
        msg_release(&w);
        free(f);
        s_credit(s, 1);
        if (s_wait_for(s, MSG_TILE, 5000, &t, &f)) {
            uint64_t l = t.u.tile.lease;
            uint32_t x = t.u.tile.x, y = t.u.tile.y, tw = t.u.tile.w, th = t.u.tile.h;
            msg_release(&t);
            free(f);
            /* silent (no heartbeat) past the deadline: the tile goes to another worker */
            usleep(EVIL_SILENT_MS * 1000);
            s_result(s, l, x, y, tw, th, 123.0f);
            sent = 1;
            s_settle();
        }
    }
    zmq_close(s);
    printf("evil_peer: duplicate: %s\n",
           sent ? "returned a re-issued tile with other pixels" : "got no tile");
}

static void s_rehello(void *ctx, const char *ep)
{
    void *s = s_dealer(ctx, ep, NULL);
    s_hello(s, "evil-rehello");
    s_hello(s, "evil-rehello");
    int n = 0;
    struct msg w;
    void *f;
    while (n < 2 && s_wait_for(s, MSG_WELCOME, 3000, &w, &f)) {
        msg_release(&w);
        free(f);
        n++;
    }
    s_goodbye(s, "done");
    s_settle();
    zmq_close(s);
    printf("evil_peer: rehello: two HELLOs, %d WELCOME%s\n", n, n == 1 ? "" : "s");
}

static void s_error(void *s, uint64_t lease, const char *text)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_ERROR;
    m.u.error.lease = lease;
    m.u.error.code = 6; /* -DIAG_EINTERNAL */
    m.u.error.text.p = text;
    m.u.error.text.len = (uint16_t)strlen(text);
    s_send_msg(s, &m);
}

/* Both wait 1 s after WELCOME (so that the other failers, or an honest worker, started
 * at the same time are welcomed too, even in a sanitizer build), credit 256, fail the
 * tiles W wide and hold the others.
 * fail=W (stay 0) sends nothing else (no heartbeat) and says GOODBYE after 3 s.
 * failstay=W (stay 1) sends a HEARTBEAT every 100 ms (it never goes silent) and stays
 * until the coordinator says GOODBYE (blocklisted, job done), at most 30 s. */
static void s_fail_width(void *ctx, const char *ep, uint32_t width, int stay)
{
    char name[64];
    snprintf(name, sizeof name, "evil-fail-%ld", (long)getpid());
    void *s = s_dealer(ctx, ep, NULL);
    s_hello(s, name);
    struct msg w;
    void *f;
    int failed = 0, held = 0;
    char left[PROTO_MAX_STRING + 64] = "said GOODBYE on its own";
    struct timespec t0, t1, beat;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    if (s_wait_for(s, MSG_WELCOME, 3000, &w, &f)) {
        msg_release(&w);
        free(f);
        usleep(1000 * 1000); /* the other workers are welcomed too */
        s_credit(s, 256);
        clock_gettime(CLOCK_MONOTONIC, &t0);
        beat = t0;
        for (;;) {
            clock_gettime(CLOCK_MONOTONIC, &t1);
            if (t1.tv_sec - t0.tv_sec >= (stay ? 30 : 3))
                break;
            if (stay &&
                (t1.tv_sec - beat.tv_sec) * 1000 + (t1.tv_nsec - beat.tv_nsec) / 1000000 >= 100) {
                struct msg hb;
                memset(&hb, 0, sizeof hb);
                hb.type = MSG_HEARTBEAT;
                s_send_msg(s, &hb);
                beat = t1;
            }
            struct msg t;
            if (!s_wait_for(s, stay ? 0 : MSG_TILE, 100, &t, &f))
                continue;
            if (t.type == MSG_GOODBYE) {
                snprintf(left, sizeof left, "was told GOODBYE (%.*s)", (int)t.u.goodbye.reason.len,
                         t.u.goodbye.reason.p);
                msg_release(&t);
                free(f);
                break;
            }
            if (t.type == MSG_TILE) {
                if (t.u.tile.image_w == width) {
                    s_error(s, t.u.tile.lease, "injected failure (tests/evil_peer fail=W)");
                    failed++;
                } else {
                    held++;
                }
            }
            msg_release(&t);
            free(f);
        }
        if (!strncmp(left, "said", 4))
            s_goodbye(s, "done failing");
        s_settle();
    } else {
        snprintf(left, sizeof left, "got no WELCOME");
    }
    zmq_close(s);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("evil_peer: %s=%u: failed %d tiles, held %d, %s after %.1f s\n",
           stay ? "failstay" : "fail", width, failed, held, left,
           (double)(t1.tv_sec - t0.tv_sec) + (t1.tv_nsec - t0.tv_nsec) / 1e9);
}

/* ---- as a coordinator ----------------------------------------------------------- */

/* to one peer of a ROUTER */
static void s_send_to(void *r, const uint8_t *id, int idlen, const struct msg *m)
{
    struct wire_w w;
    wire_w_init(&w);
    msg_encode(m, &w);
    zmq_send(r, id, (size_t)idlen, ZMQ_SNDMORE);
    zmq_send(r, w.buf, w.len, 0);
    wire_w_free(&w);
}

static int s_as_coordinator(void *ctx, const char *ep, const char *xml_path, const char *offer)
{
    char *xml;
    size_t xlen;
    struct diag d;
    diag_clear(&d);
    if (fileio_read_all(xml_path, 1 << 20, &xml, &xlen, &d) != 0) {
        fprintf(stderr, "evil_peer: cannot read %s\n", xml_path);
        return 1;
    }
    void *r = zmq_socket(ctx, ZMQ_ROUTER);
    int linger = 0;
    zmq_setsockopt(r, ZMQ_LINGER, &linger, sizeof linger);
    if (zmq_bind(r, ep) != 0) {
        fprintf(stderr, "evil_peer: cannot bind %s\n", ep);
        return 1;
    }
    /* the manifest: the XML, no files */
    struct msg man;
    memset(&man, 0, sizeof man);
    man.type = MSG_MANIFEST;
    msg_hash(xml, xlen, man.u.manifest.xml);
    man.u.manifest.name.p = "evil.xml";
    man.u.manifest.name.len = 8;
    man.u.manifest.count = 0;
    msg_manifest_hash(&man, man.u.manifest.scene);
    struct msg bad = man; /* the scene's hash over other content */
    bad.u.manifest.name.p = "evil2.xml";
    bad.u.manifest.name.len = 9;
    int manifest_fetches = 0, blob_fetches = 0;
    int badblob = offer && !strcmp(offer, "badblob");
    int rc = 1;
    uint8_t id[256];
    int idlen = -1;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (;;) {
        clock_gettime(CLOCK_MONOTONIC, &t1);
        if (t1.tv_sec - t0.tv_sec > 20) {
            printf("evil_peer: no answer from the worker\n");
            break;
        }
        zmq_pollitem_t it = {r, 0, ZMQ_POLLIN, 0};
        if (zmq_poll(&it, 1, 200) <= 0)
            continue;
        uint8_t pid[256];
        int pl = zmq_recv(r, pid, sizeof pid, 0);
        zmq_msg_t f;
        zmq_msg_init(&f);
        zmq_msg_recv(&f, r, 0);
        struct msg m;
        diag_clear(&d);
        int ok = msg_decode(zmq_msg_data(&f), zmq_msg_size(&f), &m, &d) == 0;
        if (!ok || pl <= 0) {
            zmq_msg_close(&f);
            continue;
        }
        idlen = pl;
        memcpy(id, pid, (size_t)pl);
        struct msg out;
        memset(&out, 0, sizeof out);
        int send = 1;
        if (m.type == MSG_HELLO) {
            out.type = MSG_WELCOME;
            out.u.welcome.version = PROTO_VERSION;
            out.u.welcome.heartbeat_ms = 1000;
            out.u.welcome.timeout_ms = 10000;
            out.u.welcome.session = 42;
        } else if (m.type == MSG_CREDIT) {
            if (offer && !strcmp(offer, "offer"))
                s_send_to(r, id, idlen, &man);
            else if (offer && !strcmp(offer, "badoffer"))
                s_send_to(r, id, idlen, &bad);
            out.type = MSG_TILE;
            out.u.tile.lease = (uint64_t)1 << 32;
            memcpy(out.u.tile.scene, man.u.manifest.scene, PROTO_HASH_SIZE);
            out.u.tile.w = out.u.tile.h = 8;
            out.u.tile.image_w = out.u.tile.image_h = 8;
        } else if (m.type == MSG_FETCH) {
            if (!memcmp(m.u.fetch.hash, man.u.manifest.scene, PROTO_HASH_SIZE)) {
                out = man;
                manifest_fetches++;
            } else {
                out.type = MSG_BLOB;
                memcpy(out.u.blob.hash, man.u.manifest.xml, PROTO_HASH_SIZE);
                out.u.blob.size = (uint32_t)xlen;
                out.u.blob.data = (const uint8_t *)xml;
                if (badblob && blob_fetches == 0)
                    out.u.blob.size = (uint32_t)(xlen / 2); /* not the bytes of the hash */
                blob_fetches++;
            }
        } else if (m.type == MSG_ERROR && m.u.error.lease) {
            printf("ERROR: %.*s\n", (int)m.u.error.text.len, m.u.error.text.p);
            rc = 0;
            send = 0;
        } else if (m.type == MSG_RESULT) {
            printf("RESULT\n");
            rc = 0;
            send = 0;
        } else {
            send = 0;
        }
        if (send)
            s_send_to(r, id, idlen, &out);
        msg_release(&m);
        zmq_msg_close(&f);
        if (!rc)
            break;
    }
    printf("manifest fetches: %d\n", manifest_fetches);
    if (badblob)
        printf("blob fetches: %d\n", blob_fetches);
    if (idlen > 0) { /* let the worker go */
        struct msg g;
        memset(&g, 0, sizeof g);
        g.type = MSG_GOODBYE;
        g.u.goodbye.reason.p = "done";
        g.u.goodbye.reason.len = 4;
        s_send_to(r, id, idlen, &g);
        s_settle();
    }
    zmq_close(r);
    free(xml);
    return rc;
}

/* ---- raw ZMTP peers (no libzmq): what a peer past the handshake can send ---- */

static int s_tcp_connect(const char *ep)
{
    const char *hp = ep + 6, *colon = strrchr(hp, ':');
    if (strncmp(ep, "tcp://", 6) != 0 || !colon)
        return -1;
    char host[64];
    snprintf(host, sizeof host, "%.*s", (int)(colon - hp), hp);
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_port = htons((uint16_t)atoi(colon + 1));
    if (inet_pton(AF_INET, host, &a.sin_addr) != 1)
        return -1;
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0)
        return -1;
    if (connect(fd, (struct sockaddr *)&a, sizeof a) != 0) {
        close(fd);
        return -1;
    }
    return fd;
}

static void s_put(uint8_t *b, size_t *n, const void *p, size_t len)
{
    memcpy(b + *n, p, len);
    *n += len;
}

/* A raw TCP connection (no libzmq) that has completed a plain ZMTP 3.1 handshake
 * as a DEALER, or -1. */
static int s_zmtp_open(const char *ep)
{
    int fd = s_tcp_connect(ep);
    if (fd < 0)
        return -1;
    uint8_t g[64];
    memset(g, 0, sizeof g);
    g[0] = 0xff, g[9] = 0x7f, g[10] = 3, g[11] = 1;
    memcpy(g + 12, "NULL", 4);
    uint8_t buf[128];
    size_t n = 0;
    s_put(buf, &n, g, sizeof g);
    /* READY: Socket-Type DEALER */
    static const uint8_t ready[] = {0x04, 28,  5,   'R', 'E', 'A', 'D', 'Y', 11,  'S',
                                    'o',  'c', 'k', 'e', 't', '-', 'T', 'y', 'p', 'e',
                                    0,    0,   0,   6,   'D', 'E', 'A', 'L', 'E', 'R'};
    s_put(buf, &n, ready, sizeof ready);
    if (write(fd, buf, n) != (ssize_t)n) {
        close(fd);
        return -1;
    }
    /* the coordinator's greeting and READY */
    uint8_t in[512];
    size_t got = 0;
    for (int k = 0; k < 50 && got < 64 + 2; k++) {
        ssize_t m = read(fd, in + got, sizeof in - got);
        if (m <= 0)
            break;
        got += (size_t)m;
    }
    if (got < 64) {
        close(fd);
        return -1;
    }
    return fd;
}

/* A HELLO as one short ZMTP frame into frame[], its length returned. */
static size_t s_hello_frame(uint8_t *frame, const char *name, uint32_t threads)
{
    struct msg h;
    memset(&h, 0, sizeof h);
    h.type = MSG_HELLO;
    h.u.hello.version_min = h.u.hello.version_max = PROTO_VERSION;
    h.u.hello.threads = threads;
    h.u.hello.name.p = name;
    h.u.hello.name.len = (uint16_t)strlen(name);
    struct wire_w hw;
    wire_w_init(&hw);
    msg_encode(&h, &hw);
    size_t n = 0;
    frame[n++] = 0x00;
    frame[n++] = (uint8_t)hw.len;
    memcpy(frame + n, hw.buf, hw.len);
    n += hw.len;
    wire_w_free(&hw);
    return n;
}

/* pingreset=N: N times, a connection that sends 200 small frames, one ZMTP PING
 * and 20 more frames in one write, then closes with a TCP reset (SO_LINGER 0). In
 * libzmq 4.3.4 the frames fill the connection's receive queue (its input stops
 * with the PING still in the engine's buffer), the reset marks the engine's I/O
 * failed, and the PING, decoded when the queue drains, makes the engine write its
 * PONG: "Assertion failed: !_io_error (stream_engine_base.cpp)" (proto/ioguard.h). */
static void s_pingreset(const char *ep, int rounds, int delay_us)
{
    int done = 0;
    for (int r = 0; r < rounds; r++) {
        int fd = s_zmtp_open(ep);
        if (fd < 0)
            continue;
        /* each frame a HELLO: the coordinator answers every one, so its queue
         * drains no faster than it can answer */
        uint8_t frame[64], buf[16384];
        size_t flen = s_hello_frame(frame, "evil-pingreset", 1), n = 0;
        for (int k = 0; k < 200; k++)
            s_put(buf, &n, frame, flen);
        static const uint8_t ping[] = {0x04, 7, 4, 'P', 'I', 'N', 'G', 0, 0};
        s_put(buf, &n, ping, sizeof ping);
        for (int k = 0; k < 20; k++)
            s_put(buf, &n, frame, flen);
        ssize_t w = write(fd, buf, n);
        if (delay_us > 0)
            usleep((useconds_t)(delay_us * (r % 8)) / 4);
        struct linger lg = {1, 0};
        setsockopt(fd, SOL_SOCKET, SO_LINGER, &lg, sizeof lg);
        close(fd); /* a reset */
        done += w == (ssize_t)n;
        usleep(20 * 1000);
    }
    printf("evil_peer: pingreset: %d connections reset after 220 frames and a PING\n", done);
}

/* hellostorm=N: N short connections (raw ZMTP, as many as it takes), each saying
 * HELLO once and closing after its WELCOME has had a moment to come: every one a
 * session that never says another word. */
static void s_hellostorm(const char *ep, int n)
{
    int done = 0;
    for (int i = 0; i < n; i++) {
        int fd = s_zmtp_open(ep);
        if (fd < 0)
            continue;
        uint8_t frame[64];
        char name[32];
        snprintf(name, sizeof name, "evil-storm-%d", i);
        size_t flen = s_hello_frame(frame, name, 1);
        if (write(fd, frame, flen) == (ssize_t)flen)
            done++;
        uint8_t in[256];
        struct timeval tv = {0, 20000};
        setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
        (void)read(fd, in, sizeof in); /* its WELCOME, or 20 ms */
        close(fd);
    }
    printf("evil_peer: hellostorm: %d connections said HELLO once and hung up\n", done);
}

/* hoard: HELLO with 4096 threads, CREDIT 600, then heartbeats only for 60 s (or
 * until told GOODBYE): it takes what it is given and renders nothing. */
static void s_hoard(void *ctx, const char *ep)
{
    void *s = s_dealer(ctx, ep, NULL);
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_HELLO;
    m.u.hello.version_min = m.u.hello.version_max = PROTO_VERSION;
    m.u.hello.threads = 4096;
    m.u.hello.name.p = "evil-hoard";
    m.u.hello.name.len = 10;
    s_send_msg(s, &m);
    struct msg w;
    void *f;
    int tiles = 0;
    char left[PROTO_MAX_STRING + 64] = "stopped after 60 s";
    if (s_wait_for(s, MSG_WELCOME, 3000, &w, &f)) {
        msg_release(&w);
        free(f);
        s_credit(s, 600);
        struct timespec t0, t1, beat;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        beat = t0;
        for (;;) {
            clock_gettime(CLOCK_MONOTONIC, &t1);
            if (t1.tv_sec - t0.tv_sec >= 60)
                break;
            if ((t1.tv_sec - beat.tv_sec) * 1000 + (t1.tv_nsec - beat.tv_nsec) / 1000000 >= 100) {
                struct msg hb;
                memset(&hb, 0, sizeof hb);
                hb.type = MSG_HEARTBEAT;
                s_send_msg(s, &hb);
                beat = t1;
            }
            struct msg t;
            if (!s_wait_for(s, 0, 100, &t, &f))
                continue;
            int bye = t.type == MSG_GOODBYE;
            if (bye)
                snprintf(left, sizeof left, "was told GOODBYE (%.*s)", (int)t.u.goodbye.reason.len,
                         t.u.goodbye.reason.p);
            tiles += t.type == MSG_TILE;
            msg_release(&t);
            free(f);
            if (bye)
                break;
        }
    } else {
        snprintf(left, sizeof left, "got no WELCOME");
    }
    zmq_close(s);
    printf("evil_peer: hoard: held %d tiles, rendered none, %s\n", tiles, left);
}

/* strangers=N:KEYFILE  N CURVE clients, each with a key pair of its own (not on any
 * allow-list) and the coordinator's public key from KEYFILE (a .pub file), each
 * saying HELLO once: every one refused by the coordinator's ZAP handler. */
static void s_strangers(void *ctx, const char *ep, const char *arg)
{
    int n = atoi(arg);
    const char *path = strchr(arg, ':') ? strchr(arg, ':') + 1 : "";
    char server[512] = "";
    FILE *f = fopen(path, "r");
    while (f && fgets(server, sizeof server, f) && server[0] == '#') /* comment lines first */
        ;
    if (!f || strlen(server) < 40) {
        fprintf(stderr, "evil_peer: strangers: cannot read the server key from %s\n", path);
        if (f)
            fclose(f);
        return;
    }
    fclose(f);
    server[strcspn(server, " \r\n")] = '\0';
    int made = 0;
    void **socks = calloc((size_t)(n > 0 ? n : 1), sizeof *socks);
    for (int i = 0; i < n; i++) { /* all at once: each handshake is refused meanwhile */
        char pub[41], sec[41];
        if (zmq_curve_keypair(pub, sec) != 0)
            break;
        void *s = zmq_socket(ctx, ZMQ_DEALER);
        int linger = 0;
        zmq_setsockopt(s, ZMQ_LINGER, &linger, sizeof linger);
        zmq_setsockopt(s, ZMQ_CURVE_SERVERKEY, server, 40);
        zmq_setsockopt(s, ZMQ_CURVE_PUBLICKEY, pub, 40);
        zmq_setsockopt(s, ZMQ_CURVE_SECRETKEY, sec, 40);
        if (zmq_connect(s, ep) == 0) {
            s_hello(s, "evil-stranger");
            made++;
        }
        socks[i] = s;
    }
    usleep(2000 * 1000);
    for (int i = 0; i < n; i++)
        if (socks[i])
            zmq_close(socks[i]);
    free(socks);
    printf("evil_peer: strangers: %d connections with keys of their own\n", made);
}

int main(int argc, char **argv)
{
    if (argc < 3) {
        fprintf(stderr, "usage: evil_peer ENDPOINT MODE... | evil_peer --coordinator EP XML "
                        "[offer|badoffer|badblob]\n");
        return 2;
    }
    void *ctx = zmq_ctx_new();
    int rc = 0;
    if (!strcmp(argv[1], "--coordinator")) {
        rc = argc == 4 || argc == 5
                 ? s_as_coordinator(ctx, argv[2], argv[3], argc == 5 ? argv[4] : NULL)
                 : 2;
    } else {
        for (int i = 2; i < argc; i++) {
            const char *m = argv[i];
            if (!strcmp(m, "garbage"))
                s_garbage(ctx, argv[1]);
            else if (!strcmp(m, "truncated"))
                s_truncated(ctx, argv[1]);
            else if (!strcmp(m, "giant"))
                s_giant(ctx, argv[1]);
            else if (!strcmp(m, "wrongtype"))
                s_wrongtype(ctx, argv[1]);
            else if (!strcmp(m, "forged"))
                s_forged(ctx, argv[1]);
            else if (!strcmp(m, "flood"))
                s_flood(ctx, argv[1]);
            else if (!strcmp(m, "duplicate"))
                s_duplicate(ctx, argv[1]);
            else if (!strcmp(m, "rehello"))
                s_rehello(ctx, argv[1]);
            else if (!strncmp(m, "hellostorm=", 11))
                s_hellostorm(argv[1], atoi(m + 11));
            else if (!strncmp(m, "strangers=", 10))
                s_strangers(ctx, argv[1], m + 10);
            else if (!strcmp(m, "hoard"))
                s_hoard(ctx, argv[1]);
            else if (!strncmp(m, "pingreset=", 10))
                s_pingreset(argv[1], atoi(m + 10), strchr(m, ':') ? atoi(strchr(m, ':') + 1) : 0);
            else if (!strncmp(m, "fail=", 5))
                s_fail_width(ctx, argv[1], (uint32_t)strtoul(m + 5, NULL, 10), 0);
            else if (!strncmp(m, "failstay=", 9))
                s_fail_width(ctx, argv[1], (uint32_t)strtoul(m + 9, NULL, 10), 1);
            else {
                fprintf(stderr, "evil_peer: unknown mode %s\n", m);
                rc = 2;
            }
            fflush(stdout);
        }
    }
    zmq_ctx_term(ctx);
    return rc;
}
