/* bench/transport.c: what moving pixel bytes between processes costs in CPU.
 *
 *   transport [-n RUNS] [--mb MB] [ENDPOINT]   (default tcp://127.0.0.1:24999)
 *
 * A DEALER sends MB megabytes (default 26, the RESULTs of six 800x800 images
 * of hw2/spheres) to a ROUTER in messages of the sizes a farm's RESULTs have
 * (one raw 64x64 tile, a span of cheap tiles after run-length packing, a
 * span of 16 raw tiles), each side in a ZeroMQ context of its own, so each
 * has its own I/O thread as a worker and a coordinator do. The figure is the
 * CPU of the whole process (user + system, both I/O threads and both
 * application threads) per megabyte, median of RUNS (default 7), next to one
 * memcpy of the same bytes. This is the cost a farm pays over `tessera render`,
 * whose in-process worker hands the coordinator its RESULT frames over
 * inproc:// without a copy: on a machine whose cores all render it comes out
 * of the render threads' time (docs/BENCHMARKS.md). */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#include <zmq.h>

#include "base/xmalloc.h"

#define TRANSPORT_MAX_RUNS 99

struct s_send {
    void *ctx;
    const char *endpoint;
    size_t size;
    int count;
};

static double s_cpu_ms(void)
{
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return (ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) * 1e3 +
           (ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-3;
}

static double s_now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

static void *s_sender(void *arg)
{
    const struct s_send *o = arg;
    void *s = zmq_socket(o->ctx, ZMQ_DEALER);
    int hwm = 1000;
    zmq_setsockopt(s, ZMQ_SNDHWM, &hwm, sizeof hwm);
    if (zmq_connect(s, o->endpoint) != 0) {
        fprintf(stderr, "transport: connect %s: %s\n", o->endpoint, zmq_strerror(zmq_errno()));
        exit(1);
    }
    char *buf = xcalloc(o->size, 1);
    for (int i = 0; i < o->count; i++)
        zmq_send(s, buf, o->size, 0);
    zmq_send(s, "", 0, 0); /* the end */
    char ack;
    zmq_recv(s, &ack, 1, 0); /* everything arrived */
    zmq_close(s);
    free(buf);
    return NULL;
}

/* One transfer of count messages of size bytes; CPU ms of the process. */
static double s_transfer(void *sctx, void *router, const char *ep, size_t size, int count)
{
    struct s_send o = {sctx, ep, size, count};
    double c0 = s_cpu_ms();
    pthread_t t;
    pthread_create(&t, NULL, s_sender, &o);
    zmq_msg_t id, m;
    zmq_msg_init(&id);
    zmq_msg_init(&m);
    for (;;) {
        zmq_msg_recv(&id, router, 0);
        zmq_msg_recv(&m, router, 0);
        if (zmq_msg_size(&m) == 0)
            break;
    }
    zmq_send(router, zmq_msg_data(&id), zmq_msg_size(&id), ZMQ_SNDMORE);
    zmq_send(router, "k", 1, 0);
    pthread_join(t, NULL);
    zmq_msg_close(&id);
    zmq_msg_close(&m);
    return s_cpu_ms() - c0;
}

static int s_cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double s_median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, s_cmp);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int main(int argc, char **argv)
{
    int runs = 7;
    double mb = 26.0;
    const char *ep = "tcp://127.0.0.1:24999";
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "-n") && i + 1 < argc)
            runs = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--mb") && i + 1 < argc)
            mb = atof(argv[++i]);
        else if (argv[i][0] != '-')
            ep = argv[i];
        else
            runs = 0;
    }
    if (runs < 1 || runs > TRANSPORT_MAX_RUNS || !(mb > 0.0 && mb <= 4096.0)) {
        fprintf(stderr, "usage: transport [-n RUNS (1-%d)] [--mb MB] [ENDPOINT]\n",
                TRANSPORT_MAX_RUNS);
        return 2;
    }
    void *rctx = zmq_ctx_new(), *sctx = strncmp(ep, "inproc://", 9) ? zmq_ctx_new() : rctx;
    void *router = zmq_socket(rctx, ZMQ_ROUTER);
    int hwm = 1000;
    zmq_setsockopt(router, ZMQ_RCVHWM, &hwm, sizeof hwm);
    if (zmq_bind(router, ep) != 0) {
        fprintf(stderr, "transport: bind %s: %s\n", ep, zmq_strerror(zmq_errno()));
        return 1;
    }
    /* a raw 64x64 tile; a span of cheap tiles after run-length packing (the
     * mean RESULT of the six spheres images, docs/BENCHMARKS.md); 16 raw tiles */
    static const size_t sizes[] = {49196, 160000, 786476};
    size_t total = (size_t)(mb * 1e6);
    printf("%s, %.0f MB a run, medians of %d runs\n\n", ep, mb, runs);
    printf("| message (bytes) | messages | CPU (ms) | CPU per MB (ms) | wall (ms) |\n");
    printf("|---|---|---|---|---|\n");
    for (size_t k = 0; k < sizeof sizes / sizeof sizes[0]; k++) {
        int count = (int)(total / sizes[k]);
        double cpu[TRANSPORT_MAX_RUNS], wall[TRANSPORT_MAX_RUNS];
        s_transfer(sctx, router, ep, sizes[k], count / 4 + 1); /* warm-up */
        for (int r = 0; r < runs; r++) {
            double w0 = s_now_ms();
            cpu[r] = s_transfer(sctx, router, ep, sizes[k], count);
            wall[r] = s_now_ms() - w0;
        }
        double c = s_median(cpu, runs), w = s_median(wall, runs);
        printf("| %zu | %d | %.1f | %.2f | %.1f |\n", sizes[k], count, c,
               c / ((double)sizes[k] * count / 1e6), w);
    }
    /* the same bytes copied once in memory */
    char *a = xcalloc(sizes[2], 1), *b = xcalloc(sizes[2], 1);
    double cp[TRANSPORT_MAX_RUNS];
    for (int r = 0; r < runs; r++) {
        double t0 = s_now_ms();
        for (size_t done = 0; done < total; done += sizes[2]) {
            memcpy(b, a, sizes[2]);
            a[done % sizes[2]]++; /* not a copy the compiler may drop */
        }
        cp[r] = s_now_ms() - t0;
    }
    printf("\nmemcpy of the same %.0f MB: %.2f ms (%.3f ms per MB)\n", mb, s_median(cp, runs),
           s_median(cp, runs) / mb);
    int seen = b[1] == 7; /* keeps the copies observable */
    free(a);
    free(b);
    zmq_close(router);
    if (sctx != rctx)
        zmq_ctx_term(sctx);
    zmq_ctx_term(rctx);
    return seen ? 3 : 0;
}
