/* coordinator/status.h: how far a job is, for a person and for a script.
 *
 * Owns: the figures of coord_progress (tiles, images, workers, rays per
 * second, the ETA at this run's own rate), handed to coord_opts.on_progress at
 * most every COORD_PROGRESS_MS, and the JSON status file (--status), rewritten
 * at most every COORD_STATUS_MS by temporary name and rename.
 *
 * Not here: drawing them (cmd/). */
#ifndef TESSERA_COORDINATOR_STATUS_H
#define TESSERA_COORDINATOR_STATUS_H

#include "coordinator/farm.h"

/* Seconds left at this run's rate: elapsed_s for done - base tiles (`base` were
 * restored from a journal: they shorten the work left but took no time); 0 when
 * done >= total; -1 while this run has done none (no rate yet). */
double status_eta_s(double elapsed_s, uint64_t base, uint64_t done, uint64_t total);

/* `final` at the job's end; `stopped` if it ended before every image was settled. */
void status_update(struct farm *F, struct farm_job *J, double now_ms, int final, int stopped);

#endif
