/* coordinator/store.c: see store.h. */
#include "coordinator/store.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <sodium.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "base/fileio.h"
#include "base/xmalloc.h"

/* snprintf for paths: a path too long for its buffer is cut (and then not found). */
static void s_fmt(char *out, size_t n, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(out, n, fmt, ap);
    va_end(ap);
}

struct s_upload {
    uint8_t hash[PROTO_HASH_SIZE];
    uint32_t total, have;
    int fd;
    crypto_generichash_state st;
    uint64_t seq; /* age: the oldest goes first */
};

struct store {
    char dir[4096];
    struct s_upload up[STORE_MAX_UPLOADS];
    int nup;
    uint64_t seq, bytes;
};

static void s_path(const struct store *s, const uint8_t hash[PROTO_HASH_SIZE], char *out, size_t n)
{
    char hex[2 * PROTO_HASH_SIZE + 1];
    msg_hash_hex(hash, hex);
    s_fmt(out, n, "%s/%.2s/%s", s->dir, hex, hex);
}

static void s_part(const struct store *s, const uint8_t hash[PROTO_HASH_SIZE], char *out, size_t n)
{
    char hex[2 * PROTO_HASH_SIZE + 1];
    msg_hash_hex(hash, hex);
    s_fmt(out, n, "%s/incoming/%s", s->dir, hex);
}

/* The bytes of the blobs already stored (a walk at start). */
static uint64_t s_walk(const char *dir)
{
    uint64_t total = 0;
    DIR *d = opendir(dir);
    if (!d)
        return 0;
    struct dirent *e;
    while ((e = readdir(d))) {
        if (strlen(e->d_name) != 2 || e->d_name[0] == '.')
            continue; /* the XX folders only (not "..") */
        char sub[4200];
        s_fmt(sub, sizeof sub, "%s/%s", dir, e->d_name);
        DIR *d2 = opendir(sub);
        if (!d2)
            continue;
        struct dirent *f;
        while ((f = readdir(d2))) {
            char p[8400];
            struct stat st;
            s_fmt(p, sizeof p, "%s/%s", sub, f->d_name);
            if (f->d_name[0] != '.' && stat(p, &st) == 0 && S_ISREG(st.st_mode))
                total += (uint64_t)st.st_size;
        }
        closedir(d2);
    }
    closedir(d);
    return total;
}

struct store *store_open(const char *dir, struct diag *d)
{
    struct store *s = xcalloc(1, sizeof *s);
    s_fmt(s->dir, sizeof s->dir, "%s", dir);
    char inc[4200];
    s_fmt(inc, sizeof inc, "%s/incoming", dir);
    if (fileio_mkdirs(inc, d) != 0) {
        free(s);
        return NULL;
    }
    fileio_remove_files(inc); /* partial uploads of a service that was stopped */
    s->bytes = s_walk(dir);
    return s;
}

static void s_drop(struct store *s, int i, int unlink_part)
{
    struct s_upload *u = &s->up[i];
    close(u->fd);
    if (unlink_part) {
        char p[4200];
        s_part(s, u->hash, p, sizeof p);
        unlink(p);
    }
    s->up[i] = s->up[--s->nup];
}

void store_close(struct store **sp)
{
    if (!sp || !*sp)
        return;
    struct store *s = *sp;
    while (s->nup)
        s_drop(s, 0, 1);
    free(s);
    *sp = NULL;
}

int store_has(const struct store *s, const uint8_t hash[PROTO_HASH_SIZE], uint64_t *size)
{
    char p[4200];
    struct stat st;
    s_path(s, hash, p, sizeof p);
    if (stat(p, &st) != 0 || !S_ISREG(st.st_mode))
        return 0;
    if (size)
        *size = (uint64_t)st.st_size;
    return 1;
}

uint8_t *store_read(const struct store *s, const uint8_t hash[PROTO_HASH_SIZE], size_t max,
                    size_t *len, struct diag *d)
{
    char p[4200];
    s_path(s, hash, p, sizeof p);
    char *buf;
    if (fileio_read_all(p, max, &buf, len, d) != 0)
        return NULL;
    return (uint8_t *)buf;
}

uint64_t store_bytes(const struct store *s) { return s->bytes; }

/* The upload of that hash, begun if new (the oldest ends to make room); -1 and *d. */
static int s_upload(struct store *s, const uint8_t hash[PROTO_HASH_SIZE], uint32_t total,
                    struct diag *d)
{
    for (int i = 0; i < s->nup; i++)
        if (!memcmp(s->up[i].hash, hash, PROTO_HASH_SIZE) && s->up[i].total == total)
            return i;
    if (s->nup == STORE_MAX_UPLOADS) {
        int old = 0;
        for (int i = 1; i < s->nup; i++)
            if (s->up[i].seq < s->up[old].seq)
                old = i;
        s_drop(s, old, 1);
    }
    char p[4200];
    s_part(s, hash, p, sizeof p);
    int fd = open(p, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) {
        diag_set(d, DIAG_EIO, p, 0, "cannot make an upload: %s", strerror(errno));
        return -1;
    }
    struct s_upload *u = &s->up[s->nup];
    memset(u, 0, sizeof *u);
    memcpy(u->hash, hash, PROTO_HASH_SIZE);
    u->total = total;
    u->fd = fd;
    u->seq = ++s->seq;
    crypto_generichash_init(&u->st, NULL, 0, PROTO_HASH_SIZE);
    return s->nup++;
}

/* A complete upload: checked, synced and renamed into place. */
static int s_finish(struct store *s, int i, struct diag *d)
{
    struct s_upload *u = &s->up[i];
    uint8_t got[PROTO_HASH_SIZE];
    crypto_generichash_final(&u->st, got, PROTO_HASH_SIZE);
    if (memcmp(got, u->hash, PROTO_HASH_SIZE) != 0) {
        s_drop(s, i, 1);
        return diag_set(d, DIAG_EINPUT, NULL, 0, "an uploaded blob does not match its hash");
    }
    char part[4200], path[4200], dir[4200];
    s_part(s, u->hash, part, sizeof part);
    s_path(s, u->hash, path, sizeof path);
    fileio_dirname(path, dir, sizeof dir);
    uint32_t total = u->total;
    if (fsync(u->fd) != 0 || fileio_mkdirs(dir, d) != 0 || rename(part, path) != 0) {
        if (!d->code)
            diag_set(d, DIAG_EIO, path, 0, "cannot store a blob: %s", strerror(errno));
        s_drop(s, i, 1);
        return d->code;
    }
    s_drop(s, i, 0);
    s->bytes += total;
    return 0;
}

int64_t store_put(struct store *s, const uint8_t hash[PROTO_HASH_SIZE], uint32_t total,
                  uint32_t offset, const uint8_t *data, uint32_t len, uint64_t max_bytes,
                  struct diag *d)
{
    if (store_has(s, hash, NULL))
        return total;
    if (max_bytes && s->bytes + total > max_bytes)
        return diag_set(d, DIAG_ELIMIT, NULL, 0,
                        "the service's store would pass its bound of %llu bytes (--max-disk)",
                        (unsigned long long)max_bytes);
    int i = s_upload(s, hash, total, d);
    if (i < 0)
        return d->code;
    struct s_upload *u = &s->up[i];
    if (offset != u->have)
        return u->have; /* not the next chunk: the client goes on from here */
    for (uint32_t done = 0; done < len;) {
        ssize_t w = write(u->fd, data + done, len - done);
        if (w < 0 && errno == EINTR)
            continue;
        if (w < 0) {
            diag_set(d, DIAG_EIO, NULL, 0, "cannot write an upload: %s", strerror(errno));
            s_drop(s, i, 1);
            return d->code;
        }
        done += (uint32_t)w;
    }
    crypto_generichash_update(&u->st, data, len);
    u->have += len;
    u->seq = ++s->seq;
    if (u->have < u->total)
        return u->have;
    if (s_finish(s, i, d) != 0)
        return d->code;
    return total;
}
