/* tests/freeze_thread.c: stops one thread of a process, not the process, for a
 * while (tests/e2e_faults.sh: a coordinator whose loop thread stalls while its
 * ZeroMQ I/O thread goes on reading the network).
 *
 *   freeze_thread TID MS
 *
 * Attaches to the thread with ptrace (PTRACE_SEIZE, PTRACE_INTERRUPT: the
 * other threads keep running), prints "frozen TID", waits MS milliseconds,
 * detaches (the thread runs on) and prints "thawed TID". Exit 0; 77 when this
 * machine does not let it trace the thread (no privilege, Yama), so the caller
 * can skip; 1 on other errors. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ptrace.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>

int main(int argc, char **argv)
{
    char *end1 = NULL, *end2 = NULL;
    long tid = argc == 3 ? strtol(argv[1], &end1, 10) : 0;
    long ms = argc == 3 ? strtol(argv[2], &end2, 10) : 0;
    if (argc != 3 || *end1 || *end2 || tid <= 0 || ms < 0) {
        fprintf(stderr, "usage: freeze_thread TID MS\n");
        return 1;
    }
    if (ptrace(PTRACE_SEIZE, (pid_t)tid, NULL, NULL) != 0) {
        int e = errno;
        fprintf(stderr, "freeze_thread: cannot trace %ld: %s\n", tid, strerror(e));
        return e == EPERM ? 77 : 1;
    }
    int st;
    if (ptrace(PTRACE_INTERRUPT, (pid_t)tid, NULL, NULL) != 0 ||
        waitpid((pid_t)tid, &st, __WALL) != (pid_t)tid) {
        fprintf(stderr, "freeze_thread: cannot stop %ld: %s\n", tid, strerror(errno));
        return 1;
    }
    printf("frozen %ld\n", tid);
    fflush(stdout);
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
    }
    /* the process may have died meanwhile: then there is nothing to detach */
    (void)ptrace(PTRACE_DETACH, (pid_t)tid, NULL, NULL);
    printf("thawed %ld\n", tid);
    return 0;
}
