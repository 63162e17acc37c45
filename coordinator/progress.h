/* coordinator/progress.h: a one-line progress bar on a terminal.
 *
 * Owns: drawing "label [=====>    ] done/total unit  elapsed  ETA" on stderr at
 * most 10 times a second, and clearing it. Draws nothing when stderr is not a
 * terminal (logs and CI stay clean).
 *
 * Not here: what is being counted. */
#ifndef TESSERA_CMD_PROGRESS_H
#define TESSERA_CMD_PROGRESS_H

struct progress {
    int enabled;
    double t0_ms, last_ms;
    int drawn;
};

/* Enabled only if stderr is a terminal (or force > 0; force < 0 disables). */
void progress_init(struct progress *p, int force);
/* Redraws if 100 ms passed since the last draw or done == total. `base` of
 * `done` were done before this run began (restored from a journal): they count
 * towards the bar but not towards the rate the ETA is taken from. */
void progress_update(struct progress *p, const char *label, long long base, long long done,
                     long long total, const char *unit, const char *extra);
/* Seconds left at this run's rate: elapsed_s for done - base units; 0 when
 * done >= total; -1 while this run has done none (no rate yet). */
double progress_eta_s(double elapsed_s, long long base, long long done, long long total);
/* Clears the line (so the next message starts at column 0). */
void progress_clear(struct progress *p);
double progress_now_ms(void);

#endif
