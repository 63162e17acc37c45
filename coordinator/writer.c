/* coordinator/writer.c: see writer.h. One thread, two lists under one mutex:
 * writes to do (in order) and results done; an eventfd is readable exactly
 * while the done list is not empty, so the coordinator's zmq_poll wakes for
 * it. */
#include "coordinator/writer.h"

#include <errno.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include "base/xmalloc.h"

struct s_item {
    struct s_item *next;
    const struct film *film;
    char *path;
    uint32_t tag;
    int rc;
    struct diag d;
};

struct writer {
    pthread_t th;
    pthread_mutex_t mu;
    pthread_cond_t todo_cv; /* the thread waits for work or stop */
    pthread_cond_t done_cv; /* writer_done(wait) waits for a result */
    struct s_item *todo, **todo_tail;
    struct s_item *done, **done_tail;
    uint32_t pending; /* submitted, not yet collected */
    int stop;
    int efd;
};

static void *s_main(void *arg)
{
    struct writer *w = arg;
    pthread_setname_np(pthread_self(), "tessera-png");
    pthread_mutex_lock(&w->mu);
    for (;;) {
        while (!w->todo && !w->stop)
            pthread_cond_wait(&w->todo_cv, &w->mu);
        if (!w->todo)
            break; /* stop, and nothing left to write */
        struct s_item *it = w->todo;
        w->todo = it->next;
        if (!w->todo)
            w->todo_tail = &w->todo;
        pthread_mutex_unlock(&w->mu);
        diag_clear(&it->d);
        it->rc = film_write_png(it->film, it->path, &it->d);
        pthread_mutex_lock(&w->mu);
        it->next = NULL;
        int was_empty = w->done == NULL;
        *w->done_tail = it;
        w->done_tail = &it->next;
        if (was_empty) {
            uint64_t one = 1;
            /* cannot fail short of a counter overflow: the reader clears it */
            ssize_t n = write(w->efd, &one, sizeof one);
            (void)n;
        }
        pthread_cond_broadcast(&w->done_cv);
    }
    pthread_mutex_unlock(&w->mu);
    return NULL;
}

struct writer *writer_new(struct diag *d)
{
    struct writer *w = xcalloc(1, sizeof *w);
    w->todo_tail = &w->todo;
    w->done_tail = &w->done;
    w->efd = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    if (w->efd < 0) {
        diag_set(d, DIAG_EINTERNAL, NULL, 0, "cannot create an eventfd: %s", strerror(errno));
        free(w);
        return NULL;
    }
    pthread_mutex_init(&w->mu, NULL);
    pthread_cond_init(&w->todo_cv, NULL);
    pthread_cond_init(&w->done_cv, NULL);
    if (pthread_create(&w->th, NULL, s_main, w) != 0) {
        diag_set(d, DIAG_EINTERNAL, NULL, 0, "cannot start the image writer thread");
        pthread_cond_destroy(&w->done_cv);
        pthread_cond_destroy(&w->todo_cv);
        pthread_mutex_destroy(&w->mu);
        close(w->efd);
        free(w);
        return NULL;
    }
    return w;
}

void writer_destroy(struct writer **wp)
{
    struct writer *w = *wp;
    if (!w)
        return;
    pthread_mutex_lock(&w->mu);
    w->stop = 1;
    pthread_cond_signal(&w->todo_cv);
    pthread_mutex_unlock(&w->mu);
    pthread_join(w->th, NULL);
    while (w->done) {
        struct s_item *it = w->done;
        w->done = it->next;
        free(it->path);
        free(it);
    }
    pthread_cond_destroy(&w->done_cv);
    pthread_cond_destroy(&w->todo_cv);
    pthread_mutex_destroy(&w->mu);
    close(w->efd);
    free(w);
    *wp = NULL;
}

void writer_submit(struct writer *w, const struct film *f, const char *path, uint32_t tag)
{
    struct s_item *it = xcalloc(1, sizeof *it);
    it->film = f;
    it->path = xstrdup(path);
    it->tag = tag;
    pthread_mutex_lock(&w->mu);
    *w->todo_tail = it;
    w->todo_tail = &it->next;
    w->pending++;
    pthread_cond_signal(&w->todo_cv);
    pthread_mutex_unlock(&w->mu);
}

int writer_fd(const struct writer *w) { return w->efd; }

int writer_done(struct writer *w, int wait, uint32_t *tag, int *rc, struct diag *d)
{
    pthread_mutex_lock(&w->mu);
    while (wait && !w->done && w->pending)
        pthread_cond_wait(&w->done_cv, &w->mu);
    struct s_item *it = w->done;
    if (!it) {
        pthread_mutex_unlock(&w->mu);
        return 0;
    }
    w->done = it->next;
    if (!w->done) {
        w->done_tail = &w->done;
        uint64_t v;
        ssize_t n = read(w->efd, &v, sizeof v); /* readable no more */
        (void)n;
    }
    w->pending--;
    pthread_mutex_unlock(&w->mu);
    *tag = it->tag;
    *rc = it->rc;
    *d = it->d;
    free(it->path);
    free(it);
    return 1;
}

uint32_t writer_pending(const struct writer *w)
{
    /* read by the one thread that submits and collects: no lock needed for
     * a count only that thread changes */
    return w->pending;
}
