/* base/diag.h: error codes and the diagnostic record every parser fills.
 *
 * Owns: the one table of error codes (DIAG_CODES), their message text and the
 * process exit status each maps to; `struct diag`, the (file, line, message)
 * record that travels from the place an error is found to the one line the user
 * sees ("scenes/x.xml:42: Material 7 referenced by Mesh 3 is not defined").
 *
 * Not here: printing policy (cmd/ decides where a diagnostic goes) and exiting
 * (only main() exits). */
#ifndef TESSERA_BASE_DIAG_H
#define TESSERA_BASE_DIAG_H

#include <stddef.h>

/* X(name, value, text, exit_status). Exit 2 = bad input or usage, 1 = other. */
#define DIAG_CODES(X)                              \
    X(DIAG_OK, 0, "success", 0)                    \
    X(DIAG_EINPUT, -1, "malformed input", 2)       \
    X(DIAG_ENOENT, -2, "no such file", 2)          \
    X(DIAG_ELIMIT, -3, "input exceeds a limit", 2) \
    X(DIAG_EUSAGE, -4, "bad usage", 2)             \
    X(DIAG_EIO, -5, "input/output error", 1)       \
    X(DIAG_EINTERNAL, -6, "internal error", 1)     \
    X(DIAG_EAUTH, -7, "not authorised", 1)

enum diag_code {
#define DIAG_X_ENUM(name, value, text, status) name = value,
    DIAG_CODES(DIAG_X_ENUM)
#undef DIAG_X_ENUM
};

#define DIAG_FILE_MAX 1024
#define DIAG_MSG_MAX 512

struct diag {
    int code;                 /* DIAG_OK or a negative DIAG_E* */
    int line;                 /* 1-based line in file, 0 when none applies */
    int col;                  /* 1-based column in that line, 0 when none is known */
    int err;                  /* the system's errno behind it (diag_set_errno), or 0 */
    char file[DIAG_FILE_MAX]; /* "" when the error is not about a file */
    char msg[DIAG_MSG_MAX];
};

/* Resets d to "no error". */
void diag_clear(struct diag *d);

/* Records an error and returns `code` so callers can `return diag_set(...)`.
 * `file` may be NULL. The first error wins: a diag that already holds an error
 * is left unchanged, so the most specific (innermost) message survives. */
int diag_set(struct diag *d, int code, const char *file, int line, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));

/* diag_set with a column as well: "file:line:col: msg" (a column without a line is
 * dropped). */
int diag_set_at(struct diag *d, int code, const char *file, int line, int col, const char *fmt, ...)
    __attribute__((format(printf, 6, 7)));

/* diag_set for a failed system call: also records its errno in d->err, so that a
 * caller can tell a full disk from a name in the way. */
int diag_set_errno(struct diag *d, int code, int err, const char *file, int line, const char *fmt,
                   ...) __attribute__((format(printf, 6, 7)));

/* Writes "file:line:col: msg", "file:line: msg", "file: msg" or "msg" into buf (always
 * terminated). */
void diag_format(const struct diag *d, char *buf, size_t n);

/* Text of a code from the table; "unknown error" for a value not in it. */
const char *diag_strerror(int code);

/* Process exit status for a code (0 for DIAG_OK, 2 for input/usage, 1 other). */
int diag_exit_status(int code);

#endif
