/* proto/security.c: see security.h. ZAP is ZeroMQ RFC 27. */
#include "proto/security.h"

#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <sodium.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>
#include <zmq.h>

#include "base/fileio.h"
#include "base/log.h"
#include "base/xmalloc.h"

#define S_MAX_KEYFILE (64 * 1024)

static int s_is_z85_key(const char *s, size_t n)
{
    if (n != SECURITY_Z85_LEN)
        return 0;
    static const char alphabet[] = "0123456789abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                   ".-:+=^!/*?&<>()[]{}@%$#";
    for (size_t i = 0; i < n; i++)
        if (!s[i] || !strchr(alphabet, s[i]))
            return 0;
    uint8_t raw[32];
    char tmp[SECURITY_Z85_LEN + 1];
    memcpy(tmp, s, n);
    tmp[n] = '\0';
    return zmq_z85_decode(raw, tmp) != NULL;
}

/* Splits text into lines; calls fn(line, len, lineno) for each non-comment
 * line with surrounding blanks trimmed. Stops at the first non-zero return. */
static int s_lines(const char *text, size_t n, int (*fn)(void *, const char *, size_t, int),
                   void *ctx)
{
    size_t i = 0;
    int line = 0;
    while (i < n) {
        size_t e = i;
        while (e < n && text[e] != '\n')
            e++;
        line++;
        size_t a = i, b = e;
        while (a < b && (text[a] == ' ' || text[a] == '\t' || text[a] == '\r'))
            a++;
        while (b > a && (text[b - 1] == ' ' || text[b - 1] == '\t' || text[b - 1] == '\r'))
            b--;
        i = e + 1;
        if (a == b)
            continue;
        /* a comment: "#" alone or followed by a blank (a Z85 key may begin with '#') */
        if (text[a] == '#' && (b - a == 1 || text[a + 1] == ' ' || text[a + 1] == '\t'))
            continue;
        int rc = fn(ctx, text + a, b - a, line);
        if (rc)
            return rc;
    }
    return 0;
}

/* The first blank-separated token of a line. */
static size_t s_token(const char *s, size_t n)
{
    size_t k = 0;
    while (k < n && s[k] != ' ' && s[k] != '\t')
        k++;
    return k;
}

struct s_keyfile {
    const char *path;
    struct security_keypair *kp;
    int have_pub, have_sec, only_key;
    struct diag *d;
};

static int s_keyfile_line(void *ctx, const char *s, size_t n, int line)
{
    struct s_keyfile *k = ctx;
    size_t t = s_token(s, n);
    if (t == n && s_is_z85_key(s, n) && !k->have_pub) { /* a .pub file */
        memcpy(k->kp->pub, s, n);
        k->kp->pub[n] = '\0';
        k->have_pub = k->only_key = 1;
        return 0;
    }
    const char *eq = memchr(s, '=', n);
    if (eq) {
        size_t name = (size_t)(eq - s);
        while (name > 0 && (s[name - 1] == ' ' || s[name - 1] == '\t'))
            name--;
        const char *v = eq + 1;
        while (v < s + n && (*v == ' ' || *v == '\t'))
            v++;
        size_t vn = (size_t)(s + n - v);
        int pub = name == 6 && !memcmp(s, "public", 6);
        int sec = name == 6 && !memcmp(s, "secret", 6);
        if ((pub || sec) && s_is_z85_key(v, vn)) {
            char *dst = pub ? k->kp->pub : k->kp->sec;
            memcpy(dst, v, vn);
            dst[vn] = '\0';
            if (pub)
                k->have_pub = 1;
            else
                k->have_sec = 1;
            return 0;
        }
    }
    return diag_set(k->d, DIAG_EINPUT, k->path, line,
                    "expected 'public = KEY', 'secret = KEY' or a 40-character Z85 key");
}

static int s_read_keyfile(const char *path, struct s_keyfile *k, struct diag *d)
{
    char *buf;
    size_t n;
    if (fileio_read_all(path, S_MAX_KEYFILE, &buf, &n, d) != 0)
        return d->code;
    k->path = path;
    k->d = d;
    int rc = s_lines(buf, n, s_keyfile_line, k);
    sodium_memzero(buf, n);
    free(buf);
    return rc;
}

int security_read_keypair(const char *path, struct security_keypair *kp, struct diag *d)
{
    memset(kp, 0, sizeof *kp);
    struct s_keyfile k = {0};
    k.kp = kp;
    if (s_read_keyfile(path, &k, d) != 0)
        return d->code;
    if (!k.have_sec)
        return diag_set(d, DIAG_EINPUT, path, 0,
                        "no 'secret = KEY' line: not a key pair (made by tessera keygen)");
    char derived[SECURITY_Z85_LEN + 1];
    if (zmq_curve_public(derived, kp->sec) != 0)
        return diag_set(d, DIAG_EINPUT, path, 0, "the secret key is not a valid CURVE key");
    if (k.have_pub && strcmp(derived, kp->pub) != 0)
        return diag_set(d, DIAG_EINPUT, path, 0,
                        "the public key does not belong to the secret key");
    memcpy(kp->pub, derived, sizeof derived);
    struct stat st;
    if (stat(path, &st) == 0 && (st.st_mode & 077))
        log_msg(LOG_WARN,
                "tessera: warning: %s holds a secret key and is readable by others "
                "(chmod 600 it)",
                path);
    return 0;
}

int security_read_public(const char *arg, char out[SECURITY_Z85_LEN + 1], struct diag *d)
{
    /* a file first: a 40-character path can look like a Z85 key */
    if (access(arg, F_OK) != 0 && s_is_z85_key(arg, strlen(arg))) {
        memcpy(out, arg, SECURITY_Z85_LEN + 1);
        return 0;
    }
    struct security_keypair kp;
    memset(&kp, 0, sizeof kp);
    struct s_keyfile k = {0};
    k.kp = &kp;
    if (s_read_keyfile(arg, &k, d) != 0)
        return d->code;
    if (k.have_sec && zmq_curve_public(kp.pub, kp.sec) == 0)
        k.have_pub = 1;
    sodium_memzero(kp.sec, sizeof kp.sec);
    if (!k.have_pub)
        return diag_set(d, DIAG_EINPUT, arg, 0, "no public key in the file");
    memcpy(out, kp.pub, SECURITY_Z85_LEN + 1);
    return 0;
}

/* Writes `text` to `path`, which must not exist yet, with `mode`. */
static int s_write_new(const char *path, const char *text, mode_t mode, struct diag *d)
{
    char tmp[4200];
    snprintf(tmp, sizeof tmp, "%s.tmp.%ld", path, (long)getpid());
    int fd = open(tmp, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, mode);
    if (fd < 0)
        return diag_set(d, DIAG_EIO, path, 0, "cannot create: %s", strerror(errno));
    size_t n = strlen(text);
    int ok = write(fd, text, n) == (ssize_t)n && fsync(fd) == 0;
    ok &= close(fd) == 0;
    /* link() fails when the final name exists: no key is ever overwritten */
    if (!ok || link(tmp, path) != 0) {
        int e = errno;
        unlink(tmp);
        return diag_set(d, e == EEXIST ? DIAG_EUSAGE : DIAG_EIO, path, 0, "%s",
                        e == EEXIST ? "exists already: not overwritten" : strerror(e));
    }
    unlink(tmp);
    return 0;
}

int security_keygen(const char *base, struct security_keypair *kp, struct diag *d)
{
    if (zmq_curve_keypair(kp->pub, kp->sec) != 0)
        return diag_set(d, DIAG_EINTERNAL, NULL, 0, "this libzmq cannot make CURVE keys");
    char kpath[4096], ppath[4096], text[512];
    snprintf(kpath, sizeof kpath, "%s.key", base);
    snprintf(ppath, sizeof ppath, "%s.pub", base);
    if (access(kpath, F_OK) == 0 || access(ppath, F_OK) == 0)
        return diag_set(d, DIAG_EUSAGE, access(kpath, F_OK) == 0 ? kpath : ppath, 0,
                        "exists already: not overwritten");
    snprintf(text, sizeof text,
             "# Tessera CURVE key pair (tessera keygen): keep this file secret\n"
             "public = %s\nsecret = %s\n",
             kp->pub, kp->sec);
    int rc = s_write_new(kpath, text, 0600, d);
    sodium_memzero(text, sizeof text);
    if (rc)
        return rc;
    snprintf(text, sizeof text,
             "# Tessera CURVE public key (tessera keygen): a worker's goes on the "
             "coordinator's --allow list, the coordinator's to workers as --server-key\n%s\n",
             kp->pub);
    if ((rc = s_write_new(ppath, text, 0644, d)) != 0)
        unlink(kpath);
    return rc;
}

static int s_allow_line(void *ctx, const char *s, size_t n, int line)
{
    struct security_allow *a = ctx;
    size_t t = s_token(s, n);
    if (!s_is_z85_key(s, t))
        return line; /* reported by the caller, with the line */
    if (a->n >= SECURITY_MAX_ALLOW)
        return -line;
    a->keys = xreallocarray(a->keys, (size_t)a->n + 1, sizeof *a->keys);
    memcpy(a->keys[a->n], s, SECURITY_Z85_LEN);
    a->keys[a->n][SECURITY_Z85_LEN] = '\0';
    a->n++;
    return 0;
}

int security_read_allow(const char *path, struct security_allow *a, struct diag *d)
{
    memset(a, 0, sizeof *a);
    snprintf(a->path, sizeof a->path, "%s", path);
    char *buf;
    size_t n;
    if (fileio_read_all(path, (size_t)SECURITY_MAX_ALLOW * 256, &buf, &n, d) != 0)
        return d->code;
    int rc = s_lines(buf, n, s_allow_line, a);
    free(buf);
    if (rc > 0) {
        security_allow_free(a);
        return diag_set(d, DIAG_EINPUT, path, rc,
                        "expected a worker's 40-character Z85 public key (a .pub file's line)");
    }
    if (rc < 0) {
        security_allow_free(a);
        return diag_set(d, DIAG_ELIMIT, path, -rc, "more than %d keys", SECURITY_MAX_ALLOW);
    }
    if (a->n == 0)
        return diag_set(d, DIAG_EINPUT, path, 0, "no keys: no worker could connect");
    return 0;
}

void security_allow_free(struct security_allow *a)
{
    free(a->keys);
    a->keys = NULL;
    a->n = 0;
}

/* ---- the ZAP handler ------------------------------------------------------------ */

#define S_LOG_SLOTS 32

struct security_zap {
    void *zctx;
    const struct security_allow *allow;
    pthread_t th;
    volatile int stop;
    int ready_rc;
    char ready_msg[128];
    pthread_mutex_t mu;
    pthread_cond_t cv;
    int ready;
    unsigned long refused;
    struct {
        char key[SECURITY_Z85_LEN + 1];
        time_t at;
    } logged[S_LOG_SLOTS];
    int nlogged;
    time_t window_at;         /* the current window of SECURITY_LOG_REPEAT_S */
    unsigned in_window;       /* refusal lines in it */
    unsigned long suppressed; /* refusals past SECURITY_LOG_BURST in it */
};

static int s_allowed(const struct security_allow *a, const char *key)
{
    for (int i = 0; i < a->n; i++)
        if (!strcmp(a->keys[i], key))
            return 1;
    return 0;
}

/* Logs a refusal unless the same key was logged in the last few seconds (a
 * refused worker retries ten times a second), and at most
 * SECURITY_LOG_BURST refusals of different keys a window: a crowd of
 * refused keys is summed up in one line at the next window. */
static void s_log_refusal(struct security_zap *z, const char *key, const char *addr,
                          const char *why)
{
    time_t now = time(NULL);
    if (now - z->window_at >= SECURITY_LOG_REPEAT_S) {
        if (z->suppressed)
            log_msg(LOG_WARN,
                    "tessera: refused %lu more connection%s in the last %d s "
                    "(not listed one by one)",
                    z->suppressed, z->suppressed == 1 ? "" : "s", SECURITY_LOG_REPEAT_S);
        z->window_at = now;
        z->in_window = 0;
        z->suppressed = 0;
    }
    for (int i = 0; i < z->nlogged; i++)
        if (!strcmp(z->logged[i].key, key)) {
            if (now - z->logged[i].at < SECURITY_LOG_REPEAT_S)
                return;
            z->logged[i].at = now;
            goto print;
        }
    {
        int slot = z->nlogged < S_LOG_SLOTS ? z->nlogged++ : (int)(z->refused % S_LOG_SLOTS);
        snprintf(z->logged[slot].key, sizeof z->logged[slot].key, "%s", key);
        z->logged[slot].at = now;
    }
print:
    if (z->in_window++ >= SECURITY_LOG_BURST) {
        z->suppressed++;
        return;
    }
    log_msg(LOG_WARN, "tessera: refused a worker from %s: %s", addr, why);
}

static void *s_zap_main(void *arg)
{
    struct security_zap *z = arg;
    pthread_setname_np(pthread_self(), "tessera-zap");
    void *rep = zmq_socket(z->zctx, ZMQ_REP);
    int linger = 0;
    int rc = rep ? zmq_setsockopt(rep, ZMQ_LINGER, &linger, sizeof linger) : -1;
    if (rc == 0)
        rc = zmq_bind(rep, "inproc://zeromq.zap.01");
    pthread_mutex_lock(&z->mu);
    z->ready = 1;
    z->ready_rc = rc;
    if (rc)
        snprintf(z->ready_msg, sizeof z->ready_msg, "%s", zmq_strerror(zmq_errno()));
    pthread_cond_signal(&z->cv);
    pthread_mutex_unlock(&z->mu);
    if (rc) {
        if (rep)
            zmq_close(rep);
        return NULL;
    }
    while (!z->stop) {
        zmq_pollitem_t it = {rep, 0, ZMQ_POLLIN, 0};
        if (zmq_poll(&it, 1, 100) <= 0)
            continue;
        /* version, request id, domain, address, routing id, mechanism, credentials */
        zmq_msg_t f[8];
        int nf = 0, more = 1;
        while (more) {
            zmq_msg_t m;
            zmq_msg_init(&m);
            if (zmq_msg_recv(&m, rep, 0) < 0) {
                zmq_msg_close(&m);
                break;
            }
            more = zmq_msg_more(&m);
            if (nf < 8)
                f[nf++] = m;
            else
                zmq_msg_close(&m);
        }
        if (nf < 6) {
            for (int i = 0; i < nf; i++)
                zmq_msg_close(&f[i]);
            continue;
        }
        char mech[16] = "", addr[64] = "", key[SECURITY_Z85_LEN + 1] = "";
        size_t ml = zmq_msg_size(&f[5]) < sizeof mech - 1 ? zmq_msg_size(&f[5]) : sizeof mech - 1;
        memcpy(mech, zmq_msg_data(&f[5]), ml);
        size_t al = zmq_msg_size(&f[3]) < sizeof addr - 1 ? zmq_msg_size(&f[3]) : sizeof addr - 1;
        memcpy(addr, zmq_msg_data(&f[3]), al);
        for (char *p = addr; *p; p++)
            if ((unsigned char)*p < 0x20)
                *p = '?';
        int ok = 0;
        const char *why = "it does not use CURVE (give the worker --key and --server-key)";
        if (!strcmp(mech, "CURVE") && nf >= 7 && zmq_msg_size(&f[6]) == 32) {
            zmq_z85_encode(key, zmq_msg_data(&f[6]), 32);
            ok = s_allowed(z->allow, key);
            why = "its key is not on the allow-list";
        }
        const char *status = ok ? "200" : "400";
        const char *text = ok ? "OK" : "not on the allow-list";
        zmq_send(rep, "1.0", 3, ZMQ_SNDMORE);
        zmq_send(rep, zmq_msg_data(&f[1]), zmq_msg_size(&f[1]), ZMQ_SNDMORE);
        zmq_send(rep, status, 3, ZMQ_SNDMORE);
        zmq_send(rep, text, strlen(text), ZMQ_SNDMORE);
        zmq_send(rep, ok ? key : "", ok ? SECURITY_Z85_LEN : 0, ZMQ_SNDMORE);
        zmq_send(rep, "", 0, 0);
        if (!ok) {
            z->refused++;
            char line[256];
            snprintf(line, sizeof line, "%s%s%s", why, *key ? ": " : "", key);
            s_log_refusal(z, *key ? key : mech, addr, line);
        }
        for (int i = 0; i < nf; i++)
            zmq_msg_close(&f[i]);
    }
    zmq_close(rep);
    return NULL;
}

struct security_zap *security_zap_start(void *zctx, const struct security_allow *a, struct diag *d)
{
    struct security_zap *z = xcalloc(1, sizeof *z);
    z->zctx = zctx;
    z->allow = a;
    pthread_mutex_init(&z->mu, NULL);
    pthread_cond_init(&z->cv, NULL);
    if (pthread_create(&z->th, NULL, s_zap_main, z) != 0) {
        diag_set(d, DIAG_EINTERNAL, NULL, 0, "cannot start the authentication thread");
        free(z);
        return NULL;
    }
    /* the handler must be bound before the first connection arrives */
    pthread_mutex_lock(&z->mu);
    while (!z->ready)
        pthread_cond_wait(&z->cv, &z->mu);
    pthread_mutex_unlock(&z->mu);
    if (z->ready_rc) {
        pthread_join(z->th, NULL);
        diag_set(d, DIAG_EINTERNAL, NULL, 0, "cannot start the ZAP handler: %s", z->ready_msg);
        free(z);
        return NULL;
    }
    return z;
}

unsigned long security_zap_refused(const struct security_zap *z) { return z->refused; }

void security_zap_stop(struct security_zap **zp)
{
    struct security_zap *z = *zp;
    if (!z)
        return;
    z->stop = 1;
    pthread_join(z->th, NULL);
    pthread_mutex_destroy(&z->mu);
    pthread_cond_destroy(&z->cv);
    free(z);
    *zp = NULL;
}

/* ---- socket options ------------------------------------------------------------- */

int security_server(void *sock, const struct security_keypair *kp, struct diag *d)
{
    int one = 1;
    if (zmq_setsockopt(sock, ZMQ_CURVE_SERVER, &one, sizeof one) != 0 ||
        zmq_setsockopt(sock, ZMQ_CURVE_SECRETKEY, kp->sec, SECURITY_Z85_LEN + 1) != 0 ||
        zmq_setsockopt(sock, ZMQ_ZAP_DOMAIN, SECURITY_ZAP_DOMAIN, strlen(SECURITY_ZAP_DOMAIN)) != 0)
        return diag_set(d, DIAG_EINTERNAL, NULL, 0, "cannot enable CURVE: %s",
                        zmq_strerror(zmq_errno()));
    return 0;
}

int security_client(void *sock, const struct security_keypair *kp, const char *server_pub,
                    struct diag *d)
{
    if (zmq_setsockopt(sock, ZMQ_CURVE_SERVERKEY, server_pub, SECURITY_Z85_LEN + 1) != 0 ||
        zmq_setsockopt(sock, ZMQ_CURVE_PUBLICKEY, kp->pub, SECURITY_Z85_LEN + 1) != 0 ||
        zmq_setsockopt(sock, ZMQ_CURVE_SECRETKEY, kp->sec, SECURITY_Z85_LEN + 1) != 0)
        return diag_set(d, DIAG_EINTERNAL, NULL, 0, "cannot enable CURVE: %s",
                        zmq_strerror(zmq_errno()));
    return 0;
}

int security_endpoint_is_local(const char *ep)
{
    if (!strncmp(ep, "inproc://", 9) || !strncmp(ep, "ipc://", 6))
        return 1;
    if (strncmp(ep, "tcp://", 6) != 0)
        return 0;
    const char *h = ep + 6;
    /* "tcp://src;dst" names a source address first: judge the destination */
    const char *semi = strchr(h, ';');
    if (semi)
        h = semi + 1;
    if (!strncmp(h, "localhost:", 10) || !strncmp(h, "[::1]:", 6))
        return 1;
    if (strncmp(h, "127.", 4) != 0)
        return 0;
    /* 127.a.b.c:port with decimal parts */
    int dots = 0;
    const char *p = h + 4;
    for (; *p && *p != ':'; p++) {
        if (*p == '.')
            dots++;
        else if (*p < '0' || *p > '9')
            return 0;
    }
    return dots == 2 && *p == ':';
}
