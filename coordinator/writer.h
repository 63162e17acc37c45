/* coordinator/writer.h: the image writer, a thread beside the coordinator's
 * loop.
 *
 * Owns: encoding finished films as PNG and committing them under their final
 * names (film_write_png: a temporary, then rename), one at a time, in the
 * order they were handed over, on its own thread. Encoding a frame takes as
 * long as many tiles do; done in the loop, it would leave every worker
 * without new tiles for that long at the end of each image.
 *
 * The caller keeps the film and must not change or free it until the write
 * is reported done (the film is complete, so nothing writes to it; reading it
 * meanwhile, e.g. for the journal, is fine).
 *
 * Not here: what a written image means for the job (journal, report): the
 * coordinator does that when writer_done hands the result back. */
#ifndef TESSERA_COORDINATOR_WRITER_H
#define TESSERA_COORDINATOR_WRITER_H

#include <stdint.h>

#include "base/diag.h"
#include "core/film.h"

struct writer;

/* NULL if the thread cannot be started (d says why). */
struct writer *writer_new(struct diag *d);
/* Waits for the writes handed over, then stops the thread; NULL-safe, sets *w
 * to NULL. Results not yet collected by writer_done are dropped. */
void writer_destroy(struct writer **w);

/* Hands over one write; tag comes back with its result. path is copied. */
void writer_submit(struct writer *w, const struct film *f, const char *path, uint32_t tag);

/* A file descriptor that is readable while results wait for writer_done
 * (for zmq_poll). */
int writer_fd(const struct writer *w);

/* One finished write: returns 1 and fills *tag, *rc (0, or the diag code)
 * and *d; 0 when none is waiting. With wait, blocks until one is (returns 0
 * at once if nothing is pending at all). */
int writer_done(struct writer *w, int wait, uint32_t *tag, int *rc, struct diag *d);

/* Writes handed over and not yet collected by writer_done. */
uint32_t writer_pending(const struct writer *w);

#endif
