/* coordinator/journal.c: see journal.h. */
#include "coordinator/journal.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/uio.h>
#include <time.h>
#include <unistd.h>

#include "base/digest.h"
#include "base/fileio.h"
#include "base/xmalloc.h"

#define J_MAGIC "TSRJ"
#define J_VERSION 2u /* 1: BLAKE2b-128 checksums */
#define J_HEADER (8 + JOURNAL_FINGERPRINT_SIZE)
#define J_SUM 8
#define J_TILE_FIXED 24
#define J_IMAGE_FIXED 8

struct journal {
    int fd;
    char path[4096];
    char tmp[4096];
    int committed;
    uint64_t bytes, live;
    int dirty;
    int dir_dirty; /* committed by a rename not yet fsync'ed */
    double last_sync;
    /* records not yet written: one writev per turn of the coordinator's loop
     * instead of one per tile (130,000 system calls for a 4K frame of 8x8
     * tiles); journal_sync, journal_commit and journal_close write them */
    uint8_t *buf;
    size_t nbuf;
};

#define J_BUFFER (1u << 20)

static void s_put32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v, p[1] = (uint8_t)(v >> 8), p[2] = (uint8_t)(v >> 16),
    p[3] = (uint8_t)(v >> 24);
}

static uint32_t s_get32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

/* A record's checksum: the 8 bytes before its payload, its fixed fields and
 * its pixels (base/digest.h), little endian. */
static void s_sum(const uint8_t *head, const uint8_t *fixed, size_t nfixed, const uint8_t *rgb,
                  size_t nrgb, uint8_t out[J_SUM])
{
    uint64_t h = digest64(fixed, nfixed, digest64(head, 8, 0));
    if (nrgb)
        h = digest64(rgb, nrgb, h);
    for (int i = 0; i < J_SUM; i++)
        out[i] = (uint8_t)(h >> (8 * i));
}

uint64_t journal_record_bytes(const struct journal_entry *e)
{
    if (e->type == JOURNAL_TILE)
        return 8 + J_TILE_FIXED + (uint64_t)e->w * e->h * 3 + J_SUM;
    return 8 + J_IMAGE_FIXED + J_SUM;
}

/* One record at p (n bytes left): 1 and *e, *len when intact, else 0. */
static int s_parse(const uint8_t *p, size_t n, struct journal_entry *e, size_t *len)
{
    if (n < 8)
        return 0;
    uint32_t plen = s_get32(p), type = s_get32(p + 4);
    if ((uint64_t)plen + 8 + J_SUM > n)
        return 0;
    const uint8_t *pl = p + 8;
    memset(e, 0, sizeof *e);
    e->type = (int)type;
    if (type == JOURNAL_TILE) {
        if (plen < J_TILE_FIXED)
            return 0;
        e->scene = s_get32(pl), e->camera = s_get32(pl + 4);
        e->x = s_get32(pl + 8), e->y = s_get32(pl + 12);
        e->w = s_get32(pl + 16), e->h = s_get32(pl + 20);
        if (e->w == 0 || e->h == 0 || (uint64_t)e->w * e->h > JOURNAL_MAX_TILE_PIXELS ||
            plen != J_TILE_FIXED + (uint64_t)e->w * e->h * 3)
            return 0;
        e->rgb = pl + J_TILE_FIXED;
    } else if (type == JOURNAL_IMAGE) {
        if (plen != J_IMAGE_FIXED)
            return 0;
        e->scene = s_get32(pl), e->camera = s_get32(pl + 4);
    } else {
        return 0;
    }
    uint8_t sum[J_SUM];
    size_t nfixed = type == JOURNAL_TILE ? J_TILE_FIXED : J_IMAGE_FIXED;
    s_sum(p, pl, nfixed, pl + nfixed, plen - nfixed, sum);
    if (memcmp(sum, pl + plen, J_SUM) != 0)
        return 0;
    *len = 8 + (size_t)plen + J_SUM;
    return 1;
}

int journal_replay(const char *path, const uint8_t fp[JOURNAL_FINGERPRINT_SIZE],
                   journal_visit_fn visit, void *ctx, struct journal_replay *r, struct diag *d)
{
    memset(r, 0, sizeof *r);
    char *buf;
    size_t n;
    struct diag rd;
    diag_clear(&rd);
    if (fileio_read_all(path, FILEIO_MAX_READ, &buf, &n, &rd) != 0) {
        if (rd.code == DIAG_ENOENT)
            return 0;
        *d = rd;
        return d->code;
    }
    r->found = 1;
    const uint8_t *p = (const uint8_t *)buf;
    if (n < J_HEADER || memcmp(p, J_MAGIC, 4) || s_get32(p + 4) != J_VERSION ||
        memcmp(p + 8, fp, JOURNAL_FINGERPRINT_SIZE)) {
        r->mismatch = 1;
        free(buf);
        return 0;
    }
    size_t off = J_HEADER;
    while (off < n) {
        struct journal_entry e;
        size_t len;
        if (!s_parse(p + off, n - off, &e, &len))
            break;
        r->records++;
        if (visit(ctx, &e) != 0)
            break;
        off += len;
    }
    r->dropped = n - off;
    free(buf);
    return 0;
}

static int s_write_all(int fd, struct iovec *iov, int niov)
{
    while (niov > 0) {
        ssize_t w = writev(fd, iov, niov);
        if (w < 0) {
            if (errno == EINTR)
                continue;
            return -1;
        }
        size_t left = (size_t)w;
        while (niov > 0 && left >= iov->iov_len) {
            left -= iov->iov_len;
            iov++, niov--;
        }
        if (niov > 0) {
            iov->iov_base = (char *)iov->iov_base + left;
            iov->iov_len -= left;
        }
    }
    return 0;
}

struct journal *journal_create(const char *path, const uint8_t fp[JOURNAL_FINGERPRINT_SIZE],
                               struct diag *d)
{
    struct journal *j = xcalloc(1, sizeof *j);
    snprintf(j->path, sizeof j->path, "%s", path);
    snprintf(j->tmp, sizeof j->tmp, "%s.tmp.%ld", path, (long)getpid());
    j->fd = open(j->tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (j->fd < 0) {
        diag_set(d, DIAG_EIO, path, 0, "cannot create the journal: %s", strerror(errno));
        free(j);
        return NULL;
    }
    uint8_t h[J_HEADER];
    memcpy(h, J_MAGIC, 4);
    s_put32(h + 4, J_VERSION);
    memcpy(h + 8, fp, JOURNAL_FINGERPRINT_SIZE);
    struct iovec iov = {h, sizeof h};
    if (s_write_all(j->fd, &iov, 1) != 0) {
        diag_set(d, DIAG_EIO, path, 0, "cannot write the journal: %s", strerror(errno));
        journal_close(&j, 0);
        return NULL;
    }
    j->bytes = J_HEADER;
    j->dirty = 1;
    return j;
}

static int s_flush(struct journal *j, struct diag *d)
{
    if (!j->nbuf)
        return 0;
    struct iovec iov = {j->buf, j->nbuf};
    j->nbuf = 0;
    if (s_write_all(j->fd, &iov, 1) != 0)
        return diag_set(d, DIAG_EIO, j->path, 0, "cannot write the journal: %s", strerror(errno));
    return 0;
}

static double s_mono_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

/* fsync of the journal's folder: what makes a rename durable. */
static void s_sync_dir(struct journal *j)
{
    char dir[4096];
    fileio_dirname(j->path, dir, sizeof dir);
    int dfd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
        fsync(dfd);
        close(dfd);
    }
    j->dir_dirty = 0;
}

int journal_commit(struct journal *j, int sync, struct diag *d)
{
    if (s_flush(j, d) != 0)
        return d->code;
    if ((sync && fdatasync(j->fd) != 0) || rename(j->tmp, j->path) != 0)
        return diag_set(d, DIAG_EIO, j->path, 0, "cannot commit the journal: %s", strerror(errno));
    j->committed = 1;
    /* either way the next sync is due JOURNAL_SYNC_MS later: after a synced
     * commit there is nothing to sync, after an unsynced one this much may go */
    j->last_sync = s_mono_ms();
    j->dirty = !sync;
    j->dir_dirty = 1;
    if (sync)
        s_sync_dir(j); /* the rename itself must reach the disk */
    return 0;
}

int journal_append(struct journal *j, const struct journal_entry *e, struct diag *d)
{
    uint8_t head[8], fixed[J_TILE_FIXED], sum[J_SUM];
    size_t nfixed, nrgb = 0;
    s_put32(fixed, e->scene);
    s_put32(fixed + 4, e->camera);
    if (e->type == JOURNAL_TILE) {
        s_put32(fixed + 8, e->x), s_put32(fixed + 12, e->y);
        s_put32(fixed + 16, e->w), s_put32(fixed + 20, e->h);
        nfixed = J_TILE_FIXED;
        nrgb = (size_t)e->w * e->h * 3;
    } else {
        nfixed = J_IMAGE_FIXED;
    }
    s_put32(head, (uint32_t)(nfixed + nrgb));
    s_put32(head + 4, (uint32_t)e->type);
    s_sum(head, fixed, nfixed, e->rgb, nrgb, sum);
    uint64_t n = 8 + nfixed + nrgb + J_SUM;
    if (j->nbuf + n > J_BUFFER && s_flush(j, d) != 0)
        return d->code;
    if (n > J_BUFFER) {
        struct iovec iov[4] = {
            {head, 8},
            {fixed, nfixed},
            {(void *)e->rgb, nrgb},
            {sum, J_SUM},
        };
        if (s_write_all(j->fd, iov, 4) != 0)
            return diag_set(d, DIAG_EIO, j->path, 0, "cannot write the journal: %s",
                            strerror(errno));
    } else {
        if (!j->buf)
            j->buf = xmalloc(J_BUFFER);
        uint8_t *p = j->buf + j->nbuf;
        memcpy(p, head, 8);
        memcpy(p + 8, fixed, nfixed);
        if (nrgb)
            memcpy(p + 8 + nfixed, e->rgb, nrgb);
        memcpy(p + 8 + nfixed + nrgb, sum, J_SUM);
        j->nbuf += n;
    }
    j->bytes += n;
    j->live += n;
    j->dirty = 1;
    return 0;
}

int journal_sync(struct journal *j, double now_ms, int force, struct diag *d)
{
    if (s_flush(j, d) != 0)
        return d->code;
    if (!j->dirty || (!force && now_ms - j->last_sync < JOURNAL_SYNC_MS))
        return 0;
    j->last_sync = now_ms;
    j->dirty = 0;
    if (fdatasync(j->fd) != 0)
        return diag_set(d, DIAG_EIO, j->path, 0, "cannot sync the journal: %s", strerror(errno));
    if (j->dir_dirty)
        s_sync_dir(j);
    return 0;
}

uint64_t journal_bytes(const struct journal *j) { return j->bytes; }
uint64_t journal_live_bytes(const struct journal *j) { return j->live; }

void journal_forget(struct journal *j, uint64_t record_bytes)
{
    j->live = record_bytes > j->live ? 0 : j->live - record_bytes;
}

/* Whether `path` names the file open as fd (same device and inode). */
static int s_holds(const char *path, int fd)
{
    struct stat a, b;
    return fstat(fd, &a) == 0 && lstat(path, &b) == 0 && a.st_dev == b.st_dev &&
           a.st_ino == b.st_ino;
}

void journal_close(struct journal **jp, int remove)
{
    struct journal *j = *jp;
    if (!j)
        return;
    if (!remove && j->fd >= 0) {
        struct diag d;
        diag_clear(&d);
        s_flush(j, &d); /* best effort: the caller synced if it cared */
    }
    const char *name = !j->committed ? j->tmp : remove ? j->path : NULL;
    if (name && j->fd >= 0 && s_holds(name, j->fd))
        unlink(name);
    if (j->fd >= 0)
        close(j->fd);
    free(j->buf);
    free(j);
    *jp = NULL;
}
