/* worker/pool.h: the render thread pool of a worker.
 *
 * Owns: N render threads and the two queues between them and the thread that
 * owns the pool: jobs in (a tile of a committed scene and the buffer to render
 * it into) and finished jobs out. Render threads share nothing but these
 * queues; each renders whole tiles with integrator_render_tile. The owner
 * learns of finished jobs by pool_pop (blocking with a timeout) or by polling
 * pool_fd (an eventfd readable while finished jobs wait), so a worker can wait
 * on its network socket and its pool at once.
 *
 * Not here: what a tile is for (coordinator), sockets. */
#ifndef TESSERA_WORKER_POOL_H
#define TESSERA_WORKER_POOL_H

#include "core/integrator.h"
#include "core/scene.h"

struct pool_job {
    const struct scene *scene; /* borrowed; must stay alive until the job is popped */
    struct integrator_tile tile;
    /* 3 * tile.w * tile.h floats: the caller's buffer, or NULL for the render
     * thread's own, which is valid until `after` returns and NULL again when
     * the job is popped (a buffer per thread, reused for every job: no job
     * holds one while it waits in the queue) */
    float *rgb;
    struct integrator_stats stats; /* rays traced for this job (filled by the pool) */
    double render_ms;
    /* called on the render thread once the tile is rendered (render_ms and
     * stats set), before the job is handed back; may be NULL. For work on the
     * pixels best done while they are in this thread's cache. */
    void (*after)(struct pool_job *job);
    void *user;
    struct pool_job *next; /* queue link, owned by the pool while queued */
};

/* Starts `nthreads` render threads (at least 1). */
struct pool *pool_new(int nthreads);
/* Stops the threads after the job each is rendering; queued jobs are dropped
 * (their memory belongs to the caller). */
void pool_destroy(struct pool **p);

int pool_threads(const struct pool *p);
/* Queues a job; the pool holds the pointer until pool_pop returns it. */
void pool_push(struct pool *p, struct pool_job *job);
/* A finished job, or NULL after timeout_ms (-1 waits forever, 0 polls). */
struct pool_job *pool_pop(struct pool *p, int timeout_ms);
/* Jobs pushed and not yet popped. */
int pool_pending(const struct pool *p);
/* A file descriptor that is readable while finished jobs wait. */
int pool_fd(const struct pool *p);

#endif
