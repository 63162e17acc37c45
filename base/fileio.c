/* base/fileio.c: see fileio.h. */
#include "base/fileio.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "base/xmalloc.h"

/* What a file that is not a regular one is, for a message. */
static const char *s_kind(mode_t m)
{
    return S_ISDIR(m)    ? "a directory"
           : S_ISFIFO(m) ? "a FIFO"
           : S_ISCHR(m)  ? "a character device"
           : S_ISBLK(m)  ? "a block device"
           : S_ISSOCK(m) ? "a socket"
                         : "not a regular file";
}

int fileio_open_regular(const char *path, struct stat *st, struct diag *d)
{
    /* O_NONBLOCK: opening a FIFO for reading would otherwise wait for a writer */
    int fd = open(path, O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
    if (fd < 0) {
        int e = errno;
        int code = e == ENOENT || e == ENOTDIR                             ? DIAG_ENOENT
                   : e == EIO || e == ENOMEM || e == EMFILE || e == ENFILE ? DIAG_EIO
                                                                           : DIAG_EINPUT;
        return diag_set(d, code, NULL, 0, "cannot open %s: %s", path, strerror(e));
    }
    if (fstat(fd, st) != 0) {
        int e = errno;
        close(fd);
        return diag_set(d, DIAG_EIO, NULL, 0, "cannot stat %s: %s", path, strerror(e));
    }
    if (!S_ISREG(st->st_mode)) {
        close(fd);
        if (S_ISDIR(st->st_mode))
            return diag_set(d, DIAG_EINPUT, NULL, 0, "%s is a directory, not a file", path);
        return diag_set(d, DIAG_EINPUT, NULL, 0, "%s is %s, not a regular file", path,
                        s_kind(st->st_mode));
    }
    int fl = fcntl(fd, F_GETFL);
    if (fl >= 0)
        (void)fcntl(fd, F_SETFL, fl & ~O_NONBLOCK);
    return fd;
}

int fileio_read_all(const char *path, size_t max_bytes, char **buf, size_t *len, struct diag *d)
{
    *buf = NULL;
    *len = 0;
    struct stat st;
    int fd = fileio_open_regular(path, &st, d);
    if (fd < 0)
        return fd;
    /* Read exactly st_size; a regular file that says it is empty may be one
     * the kernel makes as it is read (/proc, /sys): read it to its end, up to
     * max_bytes, and one byte past it tells "exactly at the limit" from "over". */
    int regular = st.st_size > 0;
    if ((size_t)st.st_size > max_bytes) {
        close(fd);
        return diag_set(d, DIAG_ELIMIT, NULL, 0, "%s is %lld bytes, more than the limit of %zu",
                        path, (long long)st.st_size, max_bytes);
    }
    size_t cap = regular ? (size_t)st.st_size : (max_bytes < 65536 ? max_bytes : 65536);
    char *p = xmalloc(cap + 2);
    size_t n = 0;
    for (;;) {
        if (n == cap) {
            if (regular)
                break; /* the file may have grown; stop at the size we were promised */
            if (cap >= max_bytes) {
                /* full at the limit: end of stream, or one byte too many? */
                ssize_t r;
                do
                    r = read(fd, p + n, 1);
                while (r < 0 && errno == EINTR);
                if (r > 0) {
                    free(p);
                    close(fd);
                    return diag_set(d, DIAG_ELIMIT, NULL, 0,
                                    "%s is larger than the limit of %zu bytes", path, max_bytes);
                }
                break;
            }
            cap = cap > max_bytes / 2 ? max_bytes : cap * 2;
            p = xreallocarray(p, cap + 2, 1);
        }
        ssize_t r = read(fd, p + n, cap - n);
        if (r < 0) {
            if (errno == EINTR)
                continue;
            int e = errno;
            free(p);
            close(fd);
            return diag_set(d, DIAG_EIO, NULL, 0, "cannot read %s: %s", path, strerror(e));
        }
        if (r == 0)
            break;
        n += (size_t)r;
    }
    close(fd);
    p[n] = '\0';
    *buf = p;
    *len = n;
    return 0;
}

void fileio_dirname(const char *path, char *out, size_t n)
{
    const char *slash = strrchr(path, '/');
    if (!slash) {
        snprintf(out, n, ".");
    } else if (slash == path) {
        snprintf(out, n, "/");
    } else {
        snprintf(out, n, "%.*s", (int)(slash - path), path);
    }
}

int fileio_mkdirs(const char *dir, struct diag *d)
{
    char tmp[4096];
    if (snprintf(tmp, sizeof tmp, "%s", dir) >= (int)sizeof tmp)
        return diag_set(d, DIAG_EUSAGE, NULL, 0, "directory name too long: %s", dir);
    size_t len = strlen(tmp);
    for (size_t i = 1; i <= len; i++) {
        if (tmp[i] == '/' || tmp[i] == '\0') {
            char c = tmp[i];
            tmp[i] = '\0';
            if (mkdir(tmp, 0777) != 0 && errno != EEXIST) {
                int e = errno;
                return diag_set(d, DIAG_EIO, NULL, 0, "cannot create directory %s: %s", tmp,
                                strerror(e));
            }
            tmp[i] = c;
        }
    }
    struct stat st;
    if (stat(dir, &st) != 0 || !S_ISDIR(st.st_mode))
        return diag_set(d, DIAG_EIO, NULL, 0, "%s is not a directory", dir);
    return 0;
}

static atomic_uint s_tmp_counter;

void fileio_remove_files(const char *dir)
{
    DIR *dp = opendir(dir);
    if (!dp)
        return;
    struct dirent *e;
    while ((e = readdir(dp)) != NULL) {
        char path[4096];
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..") &&
            snprintf(path, sizeof path, "%s/%s", dir, e->d_name) < (int)sizeof path)
            unlink(path);
    }
    closedir(dp);
}

int fileio_remove_stale(const char *dir, const char *prefix)
{
    DIR *dp = opendir(dir);
    if (!dp)
        return 0;
    size_t pl = strlen(prefix);
    int removed = 0;
    struct dirent *e;
    while ((e = readdir(dp)) != NULL) {
        if (strncmp(e->d_name, prefix, pl) != 0)
            continue;
        const char *p = e->d_name + pl;
        char *end;
        errno = 0;
        long pid = strtol(p, &end, 10);
        if (end == p || errno || pid <= 0 || (*end && *end != '.'))
            continue;
        if (pid == (long)getpid() || kill((pid_t)pid, 0) == 0 || errno != ESRCH)
            continue; /* its writer may still be at work */
        char path[4096];
        if (snprintf(path, sizeof path, "%s/%s", dir, e->d_name) < (int)sizeof path &&
            unlink(path) == 0)
            removed++;
    }
    closedir(dp);
    return removed;
}

int fileio_remove_stale_tmp(const char *final_path)
{
    char dir[4096], prefix[256];
    fileio_dirname(final_path, dir, sizeof dir);
    const char *slash = strrchr(final_path, '/');
    const char *base = slash ? slash + 1 : final_path;
    snprintf(prefix, sizeof prefix, ".%.200s.tmp.", base);
    return fileio_remove_stale(dir, prefix);
}

int fileio_tmp_open(struct fileio_tmp *t, const char *final_path, struct diag *d)
{
    memset(t, 0, sizeof *t);
    if (snprintf(t->final_path, sizeof t->final_path, "%s", final_path) >=
        (int)sizeof t->final_path)
        return diag_set(d, DIAG_EUSAGE, NULL, 0, "output path too long: %s", final_path);
    /* rename() would replace a device, FIFO or directory entry by a regular
     * file (root writing "/dev/null" would destroy the device node) */
    struct stat st;
    if (stat(final_path, &st) == 0 && !S_ISREG(st.st_mode))
        return diag_set_errno(d, DIAG_EIO, EEXIST, NULL, 0,
                              "cannot write %s: it exists and is not a regular file", final_path);
    char dir[4096];
    fileio_dirname(final_path, dir, sizeof dir);
    const char *slash = strrchr(final_path, '/');
    const char *base = slash ? slash + 1 : final_path;
    unsigned n = atomic_fetch_add(&s_tmp_counter, 1);
    /* the base is cut to 200 bytes so that the temporary name stays within
     * NAME_MAX (255) whatever the final name's length; pid and counter keep it
     * unique */
    if (snprintf(t->tmp_path, sizeof t->tmp_path, "%s/.%.200s.tmp.%ld.%u", dir, base,
                 (long)getpid(), n) >= (int)sizeof t->tmp_path)
        return diag_set(d, DIAG_EUSAGE, NULL, 0, "output path too long: %s", final_path);
    int fd = open(t->tmp_path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0) {
        int e = errno;
        return diag_set_errno(d, DIAG_EIO, e, NULL, 0, "cannot write %s: %s", final_path,
                              strerror(e));
    }
    t->f = fdopen(fd, "wb");
    if (!t->f) {
        close(fd);
        unlink(t->tmp_path);
        return diag_set(d, DIAG_EIO, NULL, 0, "cannot write %s", final_path);
    }
    return 0;
}

int fileio_tmp_commit(struct fileio_tmp *t, struct diag *d)
{
    int bad = fflush(t->f) != 0 || ferror(t->f);
    if (!bad && fsync(fileno(t->f)) != 0)
        bad = 1;
    int e = errno;
    if (fclose(t->f) != 0)
        bad = 1;
    t->f = NULL;
    if (bad) {
        unlink(t->tmp_path);
        return diag_set_errno(d, DIAG_EIO, e ? e : EIO, NULL, 0, "cannot write %s: %s",
                              t->final_path, strerror(e ? e : EIO));
    }
    if (rename(t->tmp_path, t->final_path) != 0) {
        e = errno;
        unlink(t->tmp_path);
        return diag_set_errno(d, DIAG_EIO, e, NULL, 0, "cannot rename onto %s: %s", t->final_path,
                              strerror(e));
    }
    return 0;
}

void fileio_tmp_abort(struct fileio_tmp *t)
{
    if (t->f) {
        fclose(t->f);
        t->f = NULL;
    }
    if (t->tmp_path[0])
        unlink(t->tmp_path);
}
