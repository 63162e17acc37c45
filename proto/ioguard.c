/* proto/ioguard.c: see ioguard.h.
 *
 * A table keyed by each registration's epoll_data (libzmq puts its poll entry's
 * address there; base/hashmap.h) holds the events its owner asked for. epoll_wait filters what
 * the kernel returns: EPOLLERR and EPOLLHUP of a registration without EPOLLIN
 * are taken out, and the registration is made edge-triggered so the kernel does
 * not report the same error at every wait (level-triggered errors would spin
 * the I/O thread); the owner's next epoll_ctl restores its own events, after
 * which the kernel reports the error again (EPOLL_CTL_MOD polls the descriptor
 * anew). The real calls are made as system calls, so nothing here depends on
 * how libc names its own wrappers. */
#include "proto/ioguard.h"

#include <errno.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <sys/epoll.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "base/hashmap.h"
#include "base/xmalloc.h"

struct s_reg {
    int fd;
    uint32_t events; /* what the owner registered */
    uint8_t edge;    /* made edge-triggered here while an error is held */
    uint8_t reader;  /* it has registered EPOLLIN: a reader (an engine, a listener) */
};

static pthread_mutex_t s_mu = PTHREAD_MUTEX_INITIALIZER;
static struct hashmap *s_regs; /* epoll_data as the owner gave it -> struct s_reg * */
static atomic_uint_fast64_t s_held;
static atomic_int s_active;

/* The registration of key, or NULL; with `add`, made if missing. Under s_mu. */
static struct s_reg *s_find(uint64_t key, int add)
{
    uint64_t v;
    if (s_regs && hashmap_get_u64(s_regs, key, &v))
        return (struct s_reg *)(uintptr_t)v;
    if (!add)
        return NULL;
    if (!s_regs)
        s_regs = hashmap_new();
    struct s_reg *r = xcalloc(1, sizeof *r);
    hashmap_put_u64(s_regs, key, (uint64_t)(uintptr_t)r);
    return r;
}

int epoll_ctl(int epfd, int op, int fd, struct epoll_event *ev);
int epoll_wait(int epfd, struct epoll_event *events, int maxevents, int timeout);

int epoll_ctl(int epfd, int op, int fd, struct epoll_event *ev)
{
    long rc = syscall(SYS_epoll_ctl, epfd, op, fd, ev);
    if (rc != 0 || !ev)
        return (int)rc;
    atomic_store_explicit(&s_active, 1, memory_order_relaxed);
    pthread_mutex_lock(&s_mu);
    if (op == EPOLL_CTL_DEL) {
        uint64_t v;
        if (s_regs && hashmap_remove_u64(s_regs, ev->data.u64, &v))
            free((struct s_reg *)(uintptr_t)v);
    } else {
        struct s_reg *r = s_find(ev->data.u64, 1);
        if (op == EPOLL_CTL_ADD)
            r->reader = 0;
        r->fd = fd;
        r->events = ev->events;
        r->edge = 0;
        r->reader |= (ev->events & EPOLLIN) != 0;
    }
    pthread_mutex_unlock(&s_mu);
    return 0;
}

int epoll_wait(int epfd, struct epoll_event *events, int maxevents, int timeout)
{
    int n = epoll_pwait(epfd, events, maxevents, timeout, NULL);
    if (n <= 0)
        return n;
    int k = 0, e = errno;
    for (int i = 0; i < n; i++) {
        struct epoll_event v = events[i];
        if (v.events & (EPOLLERR | EPOLLHUP)) {
            pthread_mutex_lock(&s_mu);
            struct s_reg *r = s_find(v.data.u64, 0);
            if (r && r->reader && (r->events & EPOLLIN)) {
                /* reading: one read, which meets the error (libzmq would call
                 * its reader twice for EPOLLIN with EPOLLERR, and the first
                 * call may fill the queue and stop it) */
                v.events = (v.events & ~(uint32_t)(EPOLLERR | EPOLLHUP)) | EPOLLIN;
            } else if (r && r->reader) {
                /* stopped: held until it registers EPOLLIN again */
                v.events &= ~(uint32_t)(EPOLLERR | EPOLLHUP);
                if (!r->edge) {
                    struct epoll_event m = {.events = r->events | EPOLLET, .data = v.data};
                    if (syscall(SYS_epoll_ctl, epfd, EPOLL_CTL_MOD, r->fd, &m) == 0)
                        r->edge = 1;
                    atomic_fetch_add_explicit(&s_held, 1, memory_order_relaxed);
                }
            }
            pthread_mutex_unlock(&s_mu);
        }
        if (v.events)
            events[k++] = v;
    }
    errno = e;
    return k;
}

uint64_t ioguard_held(void) { return atomic_load_explicit(&s_held, memory_order_relaxed); }

int ioguard_active(void) { return atomic_load_explicit(&s_active, memory_order_relaxed); }
