/* base/log.c: see log.h. */
#include "base/log.h"

#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>

/* Longest line kept whole; a longer one is cut (messages are one line). */
#define LOG_LINE_MAX 4096

static pthread_mutex_t s_mu = PTHREAD_MUTEX_INITIALIZER;
static log_sink_fn s_sink = log_stderr;
static void *s_ctx;
static atomic_int s_level = LOG_WARN;

void log_stderr(void *ctx, int level, const char *line)
{
    (void)ctx;
    if (level == LOG_STATUS)
        return;
    fputs(line, stderr);
    fputc('\n', stderr);
}

void log_set_sink(log_sink_fn fn, void *ctx, log_sink_fn *prev, void **prev_ctx)
{
    pthread_mutex_lock(&s_mu);
    if (prev)
        *prev = s_sink;
    if (prev_ctx)
        *prev_ctx = s_ctx;
    s_sink = fn ? fn : log_stderr;
    s_ctx = fn ? ctx : NULL;
    pthread_mutex_unlock(&s_mu);
}

void log_set_level(int level) { atomic_store(&s_level, level); }

int log_level(void) { return atomic_load(&s_level); }

void log_msg(int level, const char *fmt, ...)
{
    if (level != LOG_STATUS && level > atomic_load(&s_level))
        return;
    char line[LOG_LINE_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(line, sizeof line, fmt, ap);
    va_end(ap);
    pthread_mutex_lock(&s_mu);
    s_sink(s_ctx, level, line);
    pthread_mutex_unlock(&s_mu);
}
