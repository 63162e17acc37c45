/* cmd/progress.h: how far a job is, as one line on a terminal.
 *
 * Owns: the terminal's status line: "[=====>    ] done/total tiles  elapsed
 * ETA  images  workers  Mrays/s" drawn in place (base/log.h LOG_STATUS) at
 * most 10 times a second, below the log lines, which clear it first. Nothing
 * is drawn when stderr is not a terminal or with -q (logs and CI stay clean).
 *
 * Not here: the figures (coordinator/status.h, or a service's JOBS record). */
#ifndef TESSERA_CMD_PROGRESS_H
#define TESSERA_CMD_PROGRESS_H

#include "coordinator/coordinator.h"
#include "proto/msg.h"

/* Makes the log sink the terminal's: with `bar`, status lines are drawn (if
 * stderr is a terminal); every other line is written as it comes. */
void progress_install(int bar);
/* The coordinator's progress callback (coord_opts.on_progress; ctx unused). */
void progress_show(void *ctx, const struct coord_progress *p);
/* A service's job (tessera submit --wait): the same bar, with the job's
 * tiles, images, ETA and state (queued, running, paused). */
void progress_show_job(const struct msg_job *j, double elapsed_s);
/* The bar goes (before the last lines of a job). */
void progress_clear(void);

#endif
