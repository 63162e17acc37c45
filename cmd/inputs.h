/* cmd/inputs.h: the scene arguments of render and coordinator.
 *
 * Owns: turning SCENE arguments into the list of scene files of a job: a file
 * stands for itself, a directory for the *.xml and *.json files in it, and an
 * argument with glob characters (* ? [) for the files it matches (for patterns
 * the shell did not expand, e.g. quoted). A directory that holds one scene in both
 * forms (frame_7.xml and frame_7.json) gives the .json alone, the course's
 * current form, so that no frame is rendered twice; the caller says how many
 * .xml twins were left out. The whole list is ordered by natural sort of the
 * paths (frame_2 before frame_10), which is frame order for an animation given
 * as one file per frame.
 *
 * Not here: reading the files (coordinator/assets.c). */
#ifndef TESSERA_CMD_INPUTS_H
#define TESSERA_CMD_INPUTS_H

#include "base/diag.h"

/* Fills *out with n_out new strings (free with inputs_free) and *twins (may be
 * NULL) with the number of .xml files left out for their .json twins. Returns 0,
 * or DIAG_EUSAGE with *d set when a directory or pattern matches nothing. */
int inputs_expand(char *const *args, int nargs, char ***out, int *n_out, int *twins,
                  struct diag *d);
void inputs_free(char **list, int n);

/* 1 if name ends in suffix. */
int inputs_has_suffix(const char *name, const char *suffix);

/* Natural order: runs of digits compare as numbers, the rest byte by byte. */
int inputs_natural_cmp(const char *a, const char *b);

#endif
