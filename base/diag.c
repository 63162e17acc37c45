/* base/diag.c: see diag.h. */
#include "base/diag.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

void diag_clear(struct diag *d)
{
    d->code = DIAG_OK;
    d->line = 0;
    d->col = 0;
    d->err = 0;
    d->file[0] = '\0';
    d->msg[0] = '\0';
}

static int s_set(struct diag *d, int code, int err, const char *file, int line, int col,
                 const char *fmt, va_list ap)
{
    if (!d || d->code != DIAG_OK)
        return code;
    d->code = code;
    d->line = line;
    d->col = line > 0 && col > 0 ? col : 0;
    d->err = err;
    snprintf(d->file, sizeof d->file, "%s", file ? file : "");
    vsnprintf(d->msg, sizeof d->msg, fmt, ap);
    /* one line, always: a message built from input text must not break it */
    for (char *p = d->msg; *p; p++)
        if (*p == '\n' || *p == '\r' || *p == '\t')
            *p = ' ';
    return code;
}

int diag_set(struct diag *d, int code, const char *file, int line, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int rc = s_set(d, code, 0, file, line, 0, fmt, ap);
    va_end(ap);
    return rc;
}

int diag_set_errno(struct diag *d, int code, int err, const char *file, int line, const char *fmt,
                   ...)
{
    va_list ap;
    va_start(ap, fmt);
    int rc = s_set(d, code, err, file, line, 0, fmt, ap);
    va_end(ap);
    return rc;
}

int diag_set_at(struct diag *d, int code, const char *file, int line, int col, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int rc = s_set(d, code, 0, file, line, col, fmt, ap);
    va_end(ap);
    return rc;
}

void diag_format(const struct diag *d, char *buf, size_t n)
{
    if (n == 0)
        return;
    if (d->file[0] && d->line > 0 && d->col > 0)
        snprintf(buf, n, "%s:%d:%d: %s", d->file, d->line, d->col, d->msg);
    else if (d->file[0] && d->line > 0)
        snprintf(buf, n, "%s:%d: %s", d->file, d->line, d->msg);
    else if (d->file[0])
        snprintf(buf, n, "%s: %s", d->file, d->msg);
    else
        snprintf(buf, n, "%s", d->msg);
}

const char *diag_strerror(int code)
{
    switch (code) {
#define DIAG_X_TEXT(name, value, text, status) \
    case value:                                \
        return text;
        DIAG_CODES(DIAG_X_TEXT)
#undef DIAG_X_TEXT
    }
    return "unknown error";
}

int diag_exit_status(int code)
{
    switch (code) {
#define DIAG_X_STATUS(name, value, text, status) \
    case value:                                  \
        return status;
        DIAG_CODES(DIAG_X_STATUS)
#undef DIAG_X_STATUS
    }
    return 1;
}
