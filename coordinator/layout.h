/* coordinator/layout.h: a job's images, laid out from its scenes.
 *
 * Owns: loading every scene given (assets.c: a bad one is said in one line
 * and left out), refusing what no job may be (an image under a name the
 * coordinator keeps for itself, two scenes writing one file, a job past its
 * bounds: COORD_MAX_JOB_PIXELS, JOBS_MAX_IMAGES, JOBS_MAX_TILES), skipping the
 * images --resume finds complete on disk, adding the rest to the job table
 * and the image assembly, and the job's identity for its journal.
 *
 * Not here: rendering them (dispatch.c), writing them (assembly.c). */
#ifndef TESSERA_COORDINATOR_LAYOUT_H
#define TESSERA_COORDINATOR_LAYOUT_H

#include "coordinator/farm.h"
#include "coordinator/journal.h"

/* Whether an image name is one Tessera keeps for its own files in an output
 * folder (its journal, temporaries): no image may be called so. */
int layout_name_reserved(const char *name);
/* Returns how many images --resume found complete on disk. */
int layout_job(struct farm *F, struct farm_job *J, char *const *scenes, int nscenes,
               farm_load_fn load, void *ctx);
/* The job's identity: the scenes' content, in order, and everything else that
 * decides the pixels. */
void layout_fingerprint(const struct farm_job *J, const struct assets *a, int nscenes,
                        uint8_t fp[JOURNAL_FINGERPRINT_SIZE]);

#endif
