/* cmd/inputs.h: the scene arguments of render and coordinator.
 *
 * Owns: turning SCENE arguments into the list of scene files of a job: a file
 * stands for itself, a directory for the *.xml files in it, and an argument
 * with glob characters (* ? [) for the files it matches (for patterns the
 * shell did not expand, e.g. quoted). The whole list is ordered by natural
 * sort of the paths (frame_2 before frame_10), which is frame order for an
 * animation given as one XML per frame.
 *
 * Not here: reading the files (coordinator/assets.c). */
#ifndef TESSERA_CMD_INPUTS_H
#define TESSERA_CMD_INPUTS_H

#include "base/diag.h"

/* Fills *out with n_out new strings (free with inputs_free). Returns 0, or
 * DIAG_EUSAGE with *d set when a directory or pattern matches nothing. */
int inputs_expand(char *const *args, int nargs, char ***out, int *n_out, struct diag *d);
void inputs_free(char **list, int n);

/* Natural order: runs of digits compare as numbers, the rest byte by byte. */
int inputs_natural_cmp(const char *a, const char *b);

#endif
