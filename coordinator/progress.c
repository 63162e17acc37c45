/* coordinator/progress.c: see progress.h. */
#include "coordinator/progress.h"

#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define PROGRESS_BAR_WIDTH 28
#define PROGRESS_MIN_INTERVAL_MS 100.0

double progress_now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

void progress_init(struct progress *p, int force)
{
    memset(p, 0, sizeof *p);
    p->enabled = force > 0 || (force == 0 && isatty(STDERR_FILENO));
    p->t0_ms = progress_now_ms();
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

double progress_eta_s(double elapsed_s, long long base, long long done, long long total)
{
    if (done >= total)
        return 0.0;
    if (done <= base)
        return -1.0;
    return elapsed_s * (double)(total - done) / (double)(done - base);
}

void progress_update(struct progress *p, const char *label, long long base, long long done,
                     long long total, const char *unit, const char *extra)
{
    if (!p->enabled)
        return;
    double now = progress_now_ms();
    if (done < total && now - p->last_ms < PROGRESS_MIN_INTERVAL_MS)
        return;
    p->last_ms = now;
    double frac = total > 0 ? (double)done / (double)total : 1.0;
    char bar[PROGRESS_BAR_WIDTH + 1];
    int fill = (int)(frac * PROGRESS_BAR_WIDTH);
    for (int i = 0; i < PROGRESS_BAR_WIDTH; i++)
        bar[i] = i < fill ? '=' : i == fill ? '>' : ' ';
    bar[PROGRESS_BAR_WIDTH] = '\0';
    double el = (now - p->t0_ms) / 1e3;
    char els[32], etas[32] = "-";
    s_fmt_time(els, sizeof els, el);
    double eta = progress_eta_s(el, base, done, total);
    if (eta >= 0)
        s_fmt_time(etas, sizeof etas, eta);
    fprintf(stderr, "\r\033[K%s [%s] %lld/%lld %s  %s  ETA %s%s%s", label ? label : "", bar, done,
            total, unit, els, etas, extra && *extra ? "  " : "", extra ? extra : "");
    fflush(stderr);
    p->drawn = 1;
}

void progress_clear(struct progress *p)
{
    if (p->enabled && p->drawn) {
        fprintf(stderr, "\r\033[K");
        fflush(stderr);
        p->drawn = 0;
    }
}
