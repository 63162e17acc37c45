/* worker/pool.c: see pool.h. */
#include "worker/pool.h"

#include <errno.h>
#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <sys/eventfd.h>
#include <time.h>
#include <unistd.h>

#include "base/xmalloc.h"

struct pool {
    pthread_mutex_t mu;
    pthread_cond_t work_cv, done_cv;
    struct pool_job *todo_head, *todo_tail;
    struct pool_job *done_head, *done_tail;
    int pending; /* pushed, not popped */
    int stop;
    int nthreads;
    int efd;
    pthread_t *threads;
};

static double s_now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

static void *s_thread(void *arg)
{
    struct pool *p = arg;
    pthread_setname_np(pthread_self(), "tessera-render");
    /* this thread's pixel buffer (pool_job.rgb NULL): xbig, so its pages are
     * faulted in once, not for every job (base/xmalloc.h) */
    float *own = NULL;
    size_t own_cap = 0; /* bytes */
    pthread_mutex_lock(&p->mu);
    for (;;) {
        while (!p->todo_head && !p->stop)
            pthread_cond_wait(&p->work_cv, &p->mu);
        if (p->stop)
            break;
        struct pool_job *j = p->todo_head;
        p->todo_head = j->next;
        if (!p->todo_head)
            p->todo_tail = NULL;
        pthread_mutex_unlock(&p->mu);

        int lend = j->rgb == NULL;
        if (lend) {
            size_t need = (size_t)3 * j->tile.w * j->tile.h * sizeof(float);
            if (need > own_cap) {
                if (own)
                    xbig_free(own, own_cap, 1);
                own = xbig(need, 1);
                own_cap = xbig_capacity(need, 1);
            }
            j->rgb = own;
        }
        struct integrator_stats st = {0, 0, 0};
        double t0 = s_now_ms();
        integrator_render_tile(j->scene, &j->tile, j->rgb, &st);
        j->render_ms = s_now_ms() - t0;
        j->stats = st;
        j->next = NULL;
        if (j->after)
            j->after(j);
        if (lend)
            j->rgb = NULL;

        pthread_mutex_lock(&p->mu);
        if (p->done_tail)
            p->done_tail->next = j;
        else
            p->done_head = j;
        p->done_tail = j;
        uint64_t one = 1;
        ssize_t w = write(p->efd, &one, sizeof one);
        (void)w;
        pthread_cond_signal(&p->done_cv);
    }
    pthread_mutex_unlock(&p->mu);
    if (own)
        xbig_free(own, own_cap, 1);
    return NULL;
}

struct pool *pool_new(int nthreads)
{
    struct pool *p = xcalloc(1, sizeof *p);
    pthread_mutex_init(&p->mu, NULL);
    pthread_cond_init(&p->work_cv, NULL);
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    pthread_cond_init(&p->done_cv, &ca);
    pthread_condattr_destroy(&ca);
    p->efd = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK | EFD_SEMAPHORE);
    p->nthreads = nthreads < 1 ? 1 : nthreads;
    p->threads = xmallocarray((size_t)p->nthreads, sizeof *p->threads);
    int started = 0;
    for (int i = 0; i < p->nthreads; i++)
        if (pthread_create(&p->threads[i], NULL, s_thread, p) == 0)
            started++;
    p->nthreads = started;
    if (started == 0) {
        /* a pool with no threads could never finish a job */
        pool_destroy(&p);
        return NULL;
    }
    return p;
}

void pool_destroy(struct pool **pp)
{
    if (!pp || !*pp)
        return;
    struct pool *p = *pp;
    pthread_mutex_lock(&p->mu);
    p->stop = 1;
    pthread_cond_broadcast(&p->work_cv);
    pthread_mutex_unlock(&p->mu);
    for (int i = 0; i < p->nthreads; i++)
        pthread_join(p->threads[i], NULL);
    free(p->threads);
    if (p->efd >= 0)
        close(p->efd);
    pthread_mutex_destroy(&p->mu);
    pthread_cond_destroy(&p->work_cv);
    pthread_cond_destroy(&p->done_cv);
    free(p);
    *pp = NULL;
}

int pool_threads(const struct pool *p) { return p->nthreads; }

void pool_push(struct pool *p, struct pool_job *job)
{
    job->next = NULL;
    pthread_mutex_lock(&p->mu);
    if (p->todo_tail)
        p->todo_tail->next = job;
    else
        p->todo_head = job;
    p->todo_tail = job;
    p->pending++;
    pthread_cond_signal(&p->work_cv);
    pthread_mutex_unlock(&p->mu);
}

struct pool_job *pool_pop(struct pool *p, int timeout_ms)
{
    pthread_mutex_lock(&p->mu);
    if (!p->done_head && timeout_ms != 0) {
        struct timespec until;
        clock_gettime(CLOCK_MONOTONIC, &until);
        if (timeout_ms > 0) {
            until.tv_sec += timeout_ms / 1000;
            until.tv_nsec += (long)(timeout_ms % 1000) * 1000000L;
            if (until.tv_nsec >= 1000000000L) {
                until.tv_sec++;
                until.tv_nsec -= 1000000000L;
            }
        }
        while (!p->done_head) {
            int rc = timeout_ms < 0 ? pthread_cond_wait(&p->done_cv, &p->mu)
                                    : pthread_cond_timedwait(&p->done_cv, &p->mu, &until);
            if (rc == ETIMEDOUT)
                break;
        }
    }
    struct pool_job *j = p->done_head;
    if (j) {
        p->done_head = j->next;
        if (!p->done_head)
            p->done_tail = NULL;
        p->pending--;
        uint64_t v;
        ssize_t r = read(p->efd, &v, sizeof v);
        (void)r;
        j->next = NULL;
    }
    pthread_mutex_unlock(&p->mu);
    return j;
}

int pool_pending(const struct pool *p)
{
    pthread_mutex_lock((pthread_mutex_t *)&p->mu);
    int n = p->pending;
    pthread_mutex_unlock((pthread_mutex_t *)&p->mu);
    return n;
}

int pool_fd(const struct pool *p) { return p->efd; }
