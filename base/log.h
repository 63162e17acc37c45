/* base/log.h: messages for people.
 *
 * Owns: the one way a module below cmd/ says something to a person: log_msg
 * with a level and a printf format (checked by the compiler), one line per
 * call, no newline in the format. Lines below the threshold are dropped;
 * the rest go to the sink, which cmd/ sets (a terminal, a file, a test's
 * buffer). The default sink writes the line and a newline to stderr. Calls
 * from any thread are serialised, so lines never interleave.
 *
 * A status line on a terminal (cmd/progress.h) is a sink that draws
 * LOG_STATUS lines in place and clears them before any other line.
 *
 * A sink must not log (it is called under the lock).
 *
 * Not here: what the messages say (their modules), errors returned to a
 * caller (base/diag.h: a diagnostic becomes a line only where cmd/ or the
 * module that owns the failure decides to say it). */
#ifndef TESSERA_BASE_LOG_H
#define TESSERA_BASE_LOG_H

enum log_level {
    LOG_ERROR,  /* something failed: always said */
    LOG_WARN,   /* the job goes on, but a person should know */
    LOG_INFO,   /* events (a worker joined, a session ended): with -v */
    LOG_DEBUG,  /* more than a person wants, for a developer */
    LOG_STATUS, /* how far the work is, redrawn in place: never filtered; a sink
                   that cannot redraw (the default) drops it */
};

typedef void (*log_sink_fn)(void *ctx, int level, const char *line);

/* Sets the sink (NULL: the default, stderr) and returns the previous one in
 * *prev / *prev_ctx (either may be NULL), so that a sink may pass lines on. */
void log_set_sink(log_sink_fn fn, void *ctx, log_sink_fn *prev, void **prev_ctx);
/* Lines of a level above this are dropped (default LOG_WARN). */
void log_set_level(int level);
int log_level(void);

void log_msg(int level, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* The default sink, for a sink that passes lines on. */
void log_stderr(void *ctx, int level, const char *line);

#endif
