/* cmd/transfer.c: see transfer.h. A STORED answers the PUTs of one
 * connection in order, so the PUTs in flight are a queue: each STORED answers
 * the oldest. After a loss the ones still in flight were sent past what the
 * service holds; their STOREDs are stale and only a have == total among
 * them counts. */
#include "cmd/transfer.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "base/fileio.h"

#define S_QUEUE (2 * TRANSFER_WINDOW) /* the window, and as many stale PUTs */

struct s_flight {
    uint32_t end; /* offset + len of the PUT */
    int stale;    /* sent before the last loss */
};

struct s_put {
    struct remote *r;
    const uint8_t *hash, *data;
    uint32_t size;
    struct s_flight q[S_QUEUE];
    unsigned qhead, qn;
    unsigned fresh; /* PUTs in the queue that are not stale */
    uint32_t next;  /* the next offset to send */
    uint32_t acked; /* what the service said it holds, as far as it follows our PUTs */
    int empty_sent; /* a 0-byte blob: its one PUT went */
    int losses;     /* in a row */
};

static void s_send_chunks(struct s_put *P)
{
    while (P->fresh < TRANSFER_WINDOW && P->qn < S_QUEUE &&
           (P->next < P->size || (P->size == 0 && !P->empty_sent))) {
        uint32_t len = P->size - P->next < PROTO_MAX_CHUNK ? P->size - P->next : PROTO_MAX_CHUNK;
        struct msg m;
        memset(&m, 0, sizeof m);
        m.type = MSG_PUT;
        memcpy(m.u.put.hash, P->hash, PROTO_HASH_SIZE);
        m.u.put.total = P->size;
        m.u.put.offset = P->next;
        m.u.put.len = len;
        m.u.put.data = P->data + P->next;
        remote_send(P->r, &m);
        P->q[(P->qhead + P->qn++) % S_QUEUE] = (struct s_flight){P->next + len, 0};
        P->fresh++;
        P->next += len;
        P->empty_sent = 1;
    }
}

/* The service holds only `have` bytes: what is in flight is stale, and
 * sending goes on from there. */
static void s_lost(struct s_put *P, uint32_t have)
{
    for (unsigned k = 0; k < P->qn; k++)
        P->q[(P->qhead + k) % S_QUEUE].stale = 1;
    P->fresh = 0;
    P->next = P->acked = have;
    P->empty_sent = 0;
}

/* A STORED of this blob: 1 the blob is stored, 0 go on, or a negative code. */
static int s_stored(struct s_put *P, uint32_t have, struct diag *d)
{
    if (have > P->size)
        return diag_set(d, DIAG_EIO, NULL, 0, "%s says it holds %u bytes of a %u-byte blob",
                        remote_endpoint(P->r), have, P->size);
    if (have == P->size)
        return 1;
    if (P->qn == 0)
        return 0; /* answers a PUT of a connection given up */
    struct s_flight e = P->q[P->qhead];
    P->qhead = (P->qhead + 1) % S_QUEUE;
    P->qn--;
    if (e.stale)
        return 0;
    P->fresh--;
    if (have >= e.end) { /* as sent, or more (someone else sends it too) */
        P->losses = 0;
        P->acked = have;
        if (P->next < have)
            P->next = have;
        return 0;
    }
    if (++P->losses > TRANSFER_MAX_LOSSES) {
        char hex[2 * PROTO_HASH_SIZE + 1];
        msg_hash_hex(P->hash, hex);
        return diag_set(d, DIAG_EIO, NULL, 0, "%s keeps losing the upload of blob %.16s",
                        remote_endpoint(P->r), hex);
    }
    s_lost(P, have);
    return 0;
}

/* Silence: what was in flight is given up; sending goes on from the last
 * byte the service said it holds. */
static void s_silence(struct s_put *P)
{
    remote_drop_unsent(P->r);
    P->qn = 0;
    P->fresh = 0;
    P->next = P->acked;
    P->empty_sent = 0;
}

int transfer_put(struct remote *r, const uint8_t hash[PROTO_HASH_SIZE], const uint8_t *data,
                 uint32_t size, struct diag *d)
{
    struct s_put P;
    memset(&P, 0, sizeof P);
    P.r = r;
    P.hash = hash;
    P.data = data;
    P.size = size;
    struct remote_wait w;
    remote_wait_start(r, &w);
    for (;;) {
        s_send_chunks(&P);
        struct link_in in;
        int got = remote_next(r, remote_wait_ms(r, &w), &in, d);
        if (got < 0)
            return got;
        if (got == 1 && in.m.type == MSG_ERROR && in.m.u.error.lease == 0) {
            /* the service refuses the upload (its bound, the key) */
            char text[DIAG_MSG_MAX];
            remote_clean(in.m.u.error.text.p, in.m.u.error.text.len, text, sizeof text);
            int code = -(int)in.m.u.error.code;
            link_in_release(&in);
            return diag_set(d, code < 0 && code >= DIAG_EAUTH ? code : DIAG_EINTERNAL, NULL, 0,
                            "%s", text);
        }
        if (got == 1) {
            int ours =
                in.m.type == MSG_STORED && !memcmp(in.m.u.stored.hash, hash, PROTO_HASH_SIZE);
            int rc = ours ? s_stored(&P, in.m.u.stored.have, d) : 0;
            link_in_release(&in);
            if (rc != 0)
                return rc < 0 ? rc : 0;
            if (ours)
                remote_wait_start(r, &w);
            continue;
        }
        int due = remote_wait_due(r, &w, d);
        if (due < 0)
            return due;
        if (due) {
            remote_renew(r, &w);
            s_silence(&P);
        }
    }
}

int transfer_name_ok(const char *name)
{
    size_t len = strlen(name);
    char clean[PROTO_MAX_STRING + 1];
    if (!len || len > PROTO_MAX_STRING || !strcmp(name, ".") || !strcmp(name, "..") ||
        strchr(name, '/'))
        return 0;
    /* printable as it is: what remote_clean leaves alone */
    return remote_clean(name, len, clean, sizeof clean) == len && !memcmp(clean, name, len);
}

/* Whether a DATA follows the download so far: 0 or DIAG_EIO. */
static int s_data_follows(const struct remote *r, const struct msg *m, const char *name,
                          uint64_t offset, uint64_t *total, struct diag *d)
{
    if (m->u.data.offset != offset)
        return diag_set(d, DIAG_EIO, NULL, 0, "%s sent %s from byte %llu, not %llu",
                        remote_endpoint(r), name, (unsigned long long)m->u.data.offset,
                        (unsigned long long)offset);
    if (*total && m->u.data.total != *total)
        return diag_set(d, DIAG_EIO, NULL, 0, "%s gives %s as %llu bytes, and %llu before",
                        remote_endpoint(r), name, (unsigned long long)m->u.data.total,
                        (unsigned long long)*total);
    *total = m->u.data.total;
    return 0;
}

/* The chunks of the image into f, from offset 0 to the end; *bytes its size.
 * Returns as transfer_get. */
static int s_get_chunks(struct remote *r, uint64_t job, const char *name, uint64_t expect, FILE *f,
                        uint64_t *bytes, struct diag *d)
{
    uint64_t offset = 0, total = expect;
    do {
        struct msg m;
        memset(&m, 0, sizeof m);
        m.type = MSG_GET;
        m.u.get.job = job;
        m.u.get.name.p = name;
        m.u.get.name.len = (uint16_t)strlen(name);
        m.u.get.offset = offset;
        struct link_in in;
        int rc = remote_call(r, &m, REMOTE_REPLY(MSG_DATA), &in, d);
        if (rc)
            return rc;
        uint32_t len = in.m.u.data.len;
        if (s_data_follows(r, &in.m, name, offset, &total, d) != 0)
            rc = 1; /* this image only */
        else if (len && fwrite(in.m.u.data.data, 1, len, f) != len)
            rc = diag_set_errno(d, DIAG_EIO, errno, NULL, 0, "cannot write %s: %s", name,
                                strerror(errno));
        link_in_release(&in);
        if (rc)
            return rc;
        offset += len;
    } while (offset < total);
    *bytes = offset;
    return 0;
}

int transfer_get(struct remote *r, uint64_t job, const char *name, uint64_t expect,
                 const char *path, uint64_t *bytes, struct diag *d)
{
    struct fileio_tmp t;
    if (!transfer_name_ok(name)) {
        char shown[256];
        remote_clean(name, strlen(name), shown, sizeof shown);
        diag_set(d, DIAG_EIO, NULL, 0, "%s names an image '%s', not a file name",
                 remote_endpoint(r), shown);
        return 1;
    }
    if (fileio_tmp_open(&t, path, d) != 0)
        return d->code;
    int rc = s_get_chunks(r, job, name, expect, t.f, bytes, d);
    if (rc) {
        fileio_tmp_abort(&t);
        return rc;
    }
    return fileio_tmp_commit(&t, d);
}
