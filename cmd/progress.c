/* cmd/progress.c: see progress.h. */
#include "cmd/progress.h"

#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "base/log.h"
#include "cmd/jobview.h"

#define PROGRESS_BAR_WIDTH 28

static int s_bar;   /* status lines are drawn */
static int s_drawn; /* one is on the screen (under the log's lock) */

/* The terminal's sink: a status line in place, anything else on a clean line. */
static void s_sink(void *ctx, int level, const char *line)
{
    (void)ctx;
    if (level == LOG_STATUS) {
        if (!s_bar)
            return;
        fprintf(stderr, "\r\033[K%s", line);
        s_drawn = 1;
    } else {
        if (s_drawn)
            fputs("\r\033[K", stderr);
        s_drawn = 0;
        fprintf(stderr, "%s\n", line);
    }
    fflush(stderr);
}

void progress_install(int bar)
{
    s_bar = bar && isatty(STDERR_FILENO);
    s_drawn = 0;
    log_set_sink(s_sink, NULL, NULL, NULL);
}

static void s_fmt_time(char *buf, size_t n, double s)
{
    if (s < 60)
        snprintf(buf, n, "%.1fs", s);
    else if (s < 3600)
        snprintf(buf, n, "%dm%02ds", (int)(s / 60), (int)s % 60);
    else
        snprintf(buf, n, "%dh%02dm", (int)(s / 3600), ((int)s % 3600) / 60);
}

/* The bar of done out of total tiles. */
static void s_fill(char bar[PROGRESS_BAR_WIDTH + 1], uint64_t done, uint64_t total)
{
    double frac = total ? (double)done / (double)total : 1.0;
    int fill = (int)(frac * PROGRESS_BAR_WIDTH);
    for (int i = 0; i < PROGRESS_BAR_WIDTH; i++)
        bar[i] = i < fill ? '=' : i == fill ? '>' : ' ';
    bar[PROGRESS_BAR_WIDTH] = '\0';
}

void progress_clear(void)
{
    if (s_bar)
        log_msg(LOG_STATUS, "%s", ""); /* an empty line in place: the bar goes */
}

void progress_show(void *ctx, const struct coord_progress *p)
{
    (void)ctx;
    if (!s_bar)
        return;
    if (p->final) {
        progress_clear();
        return;
    }
    char bar[PROGRESS_BAR_WIDTH + 1];
    s_fill(bar, p->tiles_done, p->tiles_total);
    char els[32], etas[32] = "-";
    s_fmt_time(els, sizeof els, p->elapsed_s);
    if (p->eta_s >= 0)
        s_fmt_time(etas, sizeof etas, p->eta_s);
    log_msg(LOG_STATUS, "[%s] %llu/%llu tiles  %s  ETA %s  %u/%u images  %u workers  %.1f Mrays/s",
            bar, (unsigned long long)p->tiles_done, (unsigned long long)p->tiles_total, els, etas,
            p->images_done, p->images_total, p->workers, p->rays_per_s / 1e6);
}

void progress_show_job(const struct msg_job *j, double elapsed_s)
{
    if (!s_bar)
        return;
    char bar[PROGRESS_BAR_WIDTH + 1];
    s_fill(bar, j->tiles_done, j->tiles_total);
    char els[32], etas[32] = "-";
    s_fmt_time(els, sizeof els, elapsed_s);
    if (j->eta_s != PROTO_NO_ETA)
        s_fmt_time(etas, sizeof etas, j->eta_s);
    log_msg(LOG_STATUS, "[%s] %llu/%llu tiles  %s  ETA %s  %u/%u images  %s", bar,
            (unsigned long long)j->tiles_done, (unsigned long long)j->tiles_total, els, etas,
            j->images_done, j->images_total, jobview_job_state(j->state));
}
