/* tests/test_link.c: proto/link.h's sends against a peer that does not read, over
 * inproc://: a full queue is LINK_BUSY, on a ROUTER (to a peer) and on a DEALER; a busy
 * send sends nothing and keeps nothing (no leak: checked by LeakSanitizer in the
 * sanitizer build); once the peer reads, sends go through again and every message
 * that was accepted arrives, whole and in order. */
#include <string.h>
#include <zmq.h>

#include "proto/link.h"
#include "proto/msg.h"
#include "tests/test.h"

/* Most sends tried before a queue must have filled: far above the queues' HWMs. */
#define MAX_TRIES 200000

struct s_pair {
    void *zctx, *router, *dealer;
    uint8_t peer[LINK_MAX_PEER_ID];
    size_t peer_len;
};

static struct msg s_heartbeat(void)
{
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_HEARTBEAT;
    return m;
}

/* A ROUTER bound and a DEALER connected on inproc://, the DEALER's identity known to
 * the ROUTER from one message. */
static int s_pair_open(struct s_pair *p, const char *name)
{
    struct diag d;
    diag_clear(&d);
    memset(p, 0, sizeof *p);
    p->zctx = zmq_ctx_new();
    p->router = link_socket(p->zctx, LINK_ROUTER, &d);
    p->dealer = link_socket(p->zctx, LINK_DEALER, &d);
    if (!p->router || !p->dealer || link_bind(p->router, name, &d) != 0 ||
        link_connect(p->dealer, name, &d) != 0)
        return -1;
    struct msg hb = s_heartbeat();
    if (link_send(p->dealer, NULL, 0, &hb, &d) != 0)
        return -1;
    zmq_pollitem_t it = {p->router, 0, ZMQ_POLLIN, 0};
    if (zmq_poll(&it, 1, 5000) != 1)
        return -1;
    struct link_in in;
    int rc = link_recv(p->router, LINK_ROUTER, &in, &d);
    if (rc == 1) {
        memcpy(p->peer, in.peer, in.peer_len);
        p->peer_len = in.peer_len;
    }
    link_in_release(&in);
    return rc == 1 ? 0 : -1;
}

static void s_pair_close(struct s_pair *p)
{
    link_close(&p->router);
    link_close(&p->dealer);
    zmq_ctx_term(p->zctx);
}

/* Receives every waiting message on sock: how many, -1 if one did not decode as a
 * GOODBYE whose reason is the decimal of its place in the order sent. */
static long s_drain(void *sock, int kind, long first)
{
    long n = 0;
    struct diag d;
    diag_clear(&d);
    for (;;) {
        zmq_pollitem_t it = {sock, 0, ZMQ_POLLIN, 0};
        if (zmq_poll(&it, 1, 200) != 1)
            return n;
        struct link_in in;
        int rc = link_recv(sock, kind, &in, &d);
        char want[32];
        snprintf(want, sizeof want, "%ld", first + n);
        int ok = rc == 1 && in.m.type == MSG_GOODBYE && in.m.u.goodbye.reason.len == strlen(want) &&
                 memcmp(in.m.u.goodbye.reason.p, want, strlen(want)) == 0;
        link_in_release(&in);
        if (!ok)
            return -1;
        n++;
    }
}

/* Sends numbered GOODBYEs from `from` until LINK_BUSY; returns how many went. */
static long s_fill(void *from, const uint8_t *peer, size_t peer_len, long first, int *busy)
{
    struct diag d;
    diag_clear(&d);
    *busy = 0;
    for (long i = 0; i < MAX_TRIES; i++) {
        char reason[32];
        int len = snprintf(reason, sizeof reason, "%ld", first + i);
        struct msg m;
        memset(&m, 0, sizeof m);
        m.type = MSG_GOODBYE;
        m.u.goodbye.reason.p = reason;
        m.u.goodbye.reason.len = (uint16_t)len;
        int rc = link_send(from, peer, peer_len, &m, &d);
        if (rc == LINK_BUSY) {
            *busy = 1;
            /* busy again at once: nothing was half sent */
            if (link_send(from, peer, peer_len, &m, &d) != LINK_BUSY)
                *busy = 2;
            return i;
        }
        if (rc != 0)
            return -1;
    }
    return MAX_TRIES;
}

TEST_NO_LEAK(router_send_to_a_full_peer_is_busy_then_goes_on)
{
    struct s_pair p;
    REQUIRE(s_pair_open(&p, "inproc://test-link-router") == 0);
    int busy;
    long sent = s_fill(p.router, p.peer, p.peer_len, 0, &busy);
    CHECK(sent > 0 && sent < MAX_TRIES);
    CHECK_INT(busy, 1);
    CHECK(s_drain(p.dealer, LINK_DEALER, 0) == sent); /* all of them, in order */
    long more = s_fill(p.router, p.peer, p.peer_len, sent, &busy);
    CHECK(more > 0);
    CHECK(s_drain(p.dealer, LINK_DEALER, sent) == more);
    s_pair_close(&p);
}

TEST_NO_LEAK(dealer_send_to_a_full_peer_is_busy_then_goes_on)
{
    struct s_pair p;
    REQUIRE(s_pair_open(&p, "inproc://test-link-dealer") == 0);
    int busy;
    long sent = s_fill(p.dealer, NULL, 0, 0, &busy);
    CHECK(sent > 0 && sent < MAX_TRIES);
    CHECK_INT(busy, 1);
    CHECK(s_drain(p.router, LINK_ROUTER, 0) == sent);
    long more = s_fill(p.dealer, NULL, 0, sent, &busy);
    CHECK(more > 0);
    CHECK(s_drain(p.router, LINK_ROUTER, sent) == more);
    s_pair_close(&p);
}

TEST_NO_LEAK(a_frame_kept_on_busy_is_sent_later_whole)
{
    struct s_pair p;
    REQUIRE(s_pair_open(&p, "inproc://test-link-frame") == 0);
    int busy;
    long sent = s_fill(p.router, p.peer, p.peer_len, 0, &busy);
    REQUIRE(busy == 1);
    char reason[32];
    int len = snprintf(reason, sizeof reason, "%ld", sent);
    struct msg m;
    memset(&m, 0, sizeof m);
    m.type = MSG_GOODBYE;
    m.u.goodbye.reason.p = reason;
    m.u.goodbye.reason.len = (uint16_t)len;
    struct link_frame f;
    link_frame_encode(&m, &f);
    struct diag d;
    diag_clear(&d);
    CHECK_INT(link_send_frame(p.router, p.peer, p.peer_len, &f, &d), LINK_BUSY);
    CHECK(f.buf != NULL); /* still the caller's */
    CHECK(s_drain(p.dealer, LINK_DEALER, 0) == sent);
    CHECK_INT(link_send_frame(p.router, p.peer, p.peer_len, &f, &d), 0);
    CHECK(f.buf == NULL); /* handed over */
    CHECK(s_drain(p.dealer, LINK_DEALER, sent) == 1);
    s_pair_close(&p);
}

TEST_MAIN(RUN(router_send_to_a_full_peer_is_busy_then_goes_on);
          RUN(dealer_send_to_a_full_peer_is_busy_then_goes_on);
          RUN(a_frame_kept_on_busy_is_sent_later_whole))
