/* proto/security.h: CURVE keys, the allow-list and the ZAP handler.
 *
 * Owns: key pairs on disk (`tessera keygen`), reading a public key given as
 * a file or as text, the coordinator's allow-list file, the ZAP handler
 * thread that lets a CURVE client in only when its public key is on that
 * list (CURVE alone accepts any client that knows the server's public key),
 * putting the CURVE options on a socket, and the rule of which endpoints may
 * be used in plain text.
 *
 * Files (text, one item per line; a line starting with '#' and a space, or
 * empty, is a comment):
 *   NAME.key   "public = <Z85>" and "secret = <Z85>" (mode 0600)
 *   NAME.pub   "<Z85>"
 *   allow-list "<Z85> [anything]" per worker: a .pub file appended as is
 *              is a valid entry
 * Z85 keys are 40 characters (32 bytes). A key file is refused when its
 * public key does not belong to its secret key.
 *
 * Not here: which messages flow (link.c, msg.c). */
#ifndef TESSERA_PROTO_SECURITY_H
#define TESSERA_PROTO_SECURITY_H

#include <stddef.h>

#include "base/diag.h"

#define SECURITY_Z85_LEN 40
#define SECURITY_MAX_ALLOW 65536
/* The ZAP domain the coordinator's socket names. */
#define SECURITY_ZAP_DOMAIN "tessera"

struct security_keypair {
    char pub[SECURITY_Z85_LEN + 1];
    char sec[SECURITY_Z85_LEN + 1];
};

/* Writes BASE.key (mode 0600) and BASE.pub; refuses to overwrite either. */
int security_keygen(const char *base, struct security_keypair *kp, struct diag *d);
int security_read_keypair(const char *path, struct security_keypair *kp, struct diag *d);
/* A public key: `arg` is a file holding one (a .pub file, or a .key file
 * whose public half is used) or, when no such file exists, a 40-character
 * Z85 key. */
int security_read_public(const char *arg, char out[SECURITY_Z85_LEN + 1], struct diag *d);

struct security_allow {
    char (*keys)[SECURITY_Z85_LEN + 1];
    int n;
    char path[1024];
};
int security_read_allow(const char *path, struct security_allow *a, struct diag *d);
void security_allow_free(struct security_allow *a);

/* The ZAP handler: a thread answering ZeroMQ's authentication requests in
 * `zctx`. Accepts CURVE clients on the allow-list (their key becomes the
 * connection's User-Id) and refuses everything else, saying each refused key
 * once per SECURITY_LOG_REPEAT_S (base/log.h), and at most SECURITY_LOG_BURST
 * keys a window: more are summed up in one line at the next. */
#define SECURITY_LOG_REPEAT_S 10
#define SECURITY_LOG_BURST 5
struct security_zap;
struct security_zap *security_zap_start(void *zctx, const struct security_allow *a, struct diag *d);
/* Refusals so far. */
unsigned long security_zap_refused(const struct security_zap *z);
void security_zap_stop(struct security_zap **z);

/* CURVE server options on `sock` (before binding the endpoints that should
 * use it), or client options (before connecting). */
int security_server(void *sock, const struct security_keypair *kp, struct diag *d);
int security_client(void *sock, const struct security_keypair *kp, const char *server_pub,
                    struct diag *d);

/* 1 when plain text is acceptable on `endpoint` without --insecure:
 * inproc://, ipc://, and TCP on a loopback address (127.0.0.0/8, localhost,
 * [::1]). */
int security_endpoint_is_local(const char *endpoint);

#endif
