/* tests/freeze_thread.c: stops one thread of a process, not the process, for a
 * while (tests/e2e_faults.sh: a coordinator whose loop thread stalls while its
 * ZeroMQ I/O thread goes on reading the network).
 *
 *   freeze_thread TID MS
 *
 * Attaches to the thread with ptrace (PTRACE_SEIZE, PTRACE_INTERRUPT: the
 * other threads keep running) and keeps it stopped only at an instruction of the
 * program's own code: a thread stopped inside the C library may hold one of its
 * locks (a malloc arena's), and then every thread that needs it stops too, which is
 * a different fault from the one a test means. A thread waiting in poll, a sleep or
 * a read holds none either. Stopped elsewhere, it is let run for a millisecond and
 * stopped again. Then it prints "frozen TID", waits MS milliseconds,
 * detaches (the thread runs on) and prints "thawed TID". Exit 0; 77 when this
 * machine does not let it trace the thread (no privilege, Yama), so the caller
 * can skip; 1 on other errors. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ptrace.h>
#include <sys/syscall.h>
#include <sys/types.h>
#include <sys/user.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

/* 1 for a system call that waits for input or time (a loop thread idle in poll):
 * the thread holds no lock of the C library there. */
static int s_waiting(long long nr)
{
    static const long waits[] = {SYS_poll,   SYS_ppoll,    SYS_epoll_wait, SYS_epoll_pwait,
                                 SYS_select, SYS_pselect6, SYS_nanosleep,  SYS_clock_nanosleep,
                                 SYS_read,   SYS_recvfrom, SYS_recvmsg};
    for (size_t i = 0; i < sizeof waits / sizeof waits[0]; i++)
        if (nr == waits[i])
            return 1;
    return 0;
}

/* The executable's code of the process of thread tid: [*lo, *hi). */
static int s_exe_text(long tid, unsigned long *lo, unsigned long *hi)
{
    char path[64], exe[4096], line[8192];
    snprintf(path, sizeof path, "/proc/%ld/exe", tid);
    ssize_t n = readlink(path, exe, sizeof exe - 1);
    if (n <= 0)
        return -1;
    exe[n] = '\0';
    snprintf(path, sizeof path, "/proc/%ld/maps", tid);
    FILE *f = fopen(path, "r");
    if (!f)
        return -1;
    int found = 0;
    while (!found && fgets(line, sizeof line, f)) {
        unsigned long a, b;
        char perms[8];
        int off = 0;
        if (sscanf(line, "%lx-%lx %7s %*s %*s %*s %n", &a, &b, perms, &off) < 3 || !off)
            continue;
        char *name = line + off;
        name[strcspn(name, "\n")] = '\0';
        if (perms[2] == 'x' && !strcmp(name, exe))
            *lo = a, *hi = b, found = 1;
    }
    fclose(f);
    return found ? 0 : -1;
}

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
    unsigned long lo = 0, hi = 0;
    if (s_exe_text(tid, &lo, &hi) != 0) {
        fprintf(stderr, "freeze_thread: cannot find the code of %ld\n", tid);
        return 1;
    }
    for (int tries = 0;; tries++) {
        struct user_regs_struct r;
        if (ptrace(PTRACE_GETREGS, (pid_t)tid, NULL, &r) != 0) {
            fprintf(stderr, "freeze_thread: cannot read the registers of %ld: %s\n", tid,
                    strerror(errno));
            return 1;
        }
        if ((r.rip >= lo && r.rip < hi) || s_waiting(r.orig_rax))
            break;
        if (tries == 5000) {
            fprintf(stderr, "freeze_thread: %ld never stopped in the program's own code\n", tid);
            return 1;
        }
        struct timespec run = {0, 1000000L};
        if (ptrace(PTRACE_CONT, (pid_t)tid, NULL, NULL) != 0 ||
            (nanosleep(&run, NULL), ptrace(PTRACE_INTERRUPT, (pid_t)tid, NULL, NULL)) != 0 ||
            waitpid((pid_t)tid, &st, __WALL) != (pid_t)tid) {
            fprintf(stderr, "freeze_thread: cannot stop %ld again: %s\n", tid, strerror(errno));
            return 1;
        }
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
