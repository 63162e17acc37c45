/* tests/test.h: the unit-test harness (header only).
 *
 * Each tests/test_<stem>.c defines test functions with TEST(name) and lists them
 * in main() with TEST_MAIN(RUN(a); RUN(b); ...). Every test runs in its own
 * forked process with an alarm (TEST_TIMEOUT_S), so a crash or a hang in one
 * test is reported as that test's failure and cannot take the others with it.
 * A failed CHECK prints file:line and the expression, and fails the test.
 *
 *   ./test_foo            run all tests of the module
 *   ./test_foo NAME...    run only the named tests
 *
 * TEST_NO_LEAK(name) is a TEST followed by LeakSanitizer's check in the sanitizer build
 * (a forked test ends with _exit(), which skips the check at exit). struct rng and
 * rng_*() are a small reproducible generator for randomised tests.
 *
 * Exit status: 0 when every test run passed, 1 otherwise. */
#ifndef TESSERA_TESTS_TEST_H
#define TESSERA_TESTS_TEST_H

#include <ftw.h>
#include <math.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#ifndef TEST_TIMEOUT_S
#define TEST_TIMEOUT_S 120
#endif

static int test_failures_in_this_test;
static int test_total, test_failed;
static int test_argc;
static char **test_argv;

#define TEST(name) static void name(void)

/* ---- LeakSanitizer ------------------------------------------------------ */
#if defined(__SANITIZE_ADDRESS__)
#define TEST_LSAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define TEST_LSAN 1
#endif
#endif
#ifndef TEST_LSAN
#define TEST_LSAN 0
#endif
#if TEST_LSAN
#include <sanitizer/lsan_interface.h>
#endif

static inline void test_leak_check(void);

/* A TEST whose body is followed by the leak check, even when a REQUIRE returns early. */
#define TEST_NO_LEAK(name)         \
    static void name##_body(void); \
    TEST(name)                     \
    {                              \
        name##_body();             \
        test_leak_check();         \
    }                              \
    static void name##_body(void)

#define CHECK(cond)                                                                    \
    do {                                                                               \
        if (!(cond)) {                                                                 \
            fprintf(stderr, "  %s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
            test_failures_in_this_test++;                                              \
        }                                                                              \
    } while (0)

/* Like CHECK but stops the test (for preconditions later checks depend on). */
#define REQUIRE(cond)                                                                    \
    do {                                                                                 \
        if (!(cond)) {                                                                   \
            fprintf(stderr, "  %s:%d: REQUIRE failed: %s\n", __FILE__, __LINE__, #cond); \
            test_failures_in_this_test++;                                                \
            return;                                                                      \
        }                                                                                \
    } while (0)

#define CHECK_INT(a, b)                                                                       \
    do {                                                                                      \
        long long va_ = (long long)(a), vb_ = (long long)(b);                                 \
        if (va_ != vb_) {                                                                     \
            fprintf(stderr, "  %s:%d: CHECK_INT failed: %s == %s (%lld vs %lld)\n", __FILE__, \
                    __LINE__, #a, #b, va_, vb_);                                              \
            test_failures_in_this_test++;                                                     \
        }                                                                                     \
    } while (0)

#define CHECK_NEAR(a, b, tol)                                                               \
    do {                                                                                    \
        double va_ = (double)(a), vb_ = (double)(b);                                        \
        if (!(fabs(va_ - vb_) <= (tol))) {                                                  \
            fprintf(stderr, "  %s:%d: CHECK_NEAR failed: %s ~ %s (%.9g vs %.9g, tol %g)\n", \
                    __FILE__, __LINE__, #a, #b, va_, vb_, (double)(tol));                   \
            test_failures_in_this_test++;                                                   \
        }                                                                                   \
    } while (0)

static inline void test_leak_check(void)
{
#if TEST_LSAN
    if (__lsan_do_recoverable_leak_check()) {
        fprintf(stderr, "  memory leaked (report above)\n");
        test_failures_in_this_test++;
    }
#endif
}

/* ---- random numbers ------------------------------------------------------ */

/* xorshift64* (Vigna, "An experimental exploration of Marsaglia's xorshift
 * generators", 2016): small, fast, and reproducible from one seed. */
struct rng {
    uint64_t s;
};

static inline struct rng rng_seed(uint64_t seed)
{
    struct rng r = {(seed + 1) * 0x9E3779B97F4A7C15ull | 1u};
    return r;
}

static inline uint64_t rng_u64(struct rng *r)
{
    uint64_t x = r->s;
    x ^= x >> 12;
    x ^= x << 25;
    x ^= x >> 27;
    r->s = x;
    return x * 0x2545F4914F6CDD1Dull;
}

static inline double rng_unit(struct rng *r) { return (double)(rng_u64(r) >> 11) * 0x1p-53; }

static inline float rng_range(struct rng *r, float lo, float hi)
{
    return lo + (hi - lo) * (float)rng_unit(r);
}

static inline uint32_t rng_below(struct rng *r, uint32_t n) { return (uint32_t)(rng_unit(r) * n); }

/* Checks that string `hay` contains `needle`. */
#define CHECK_CONTAINS(hay, needle)                                                             \
    do {                                                                                        \
        const char *h_ = (hay), *n_ = (needle);                                                 \
        if (!h_ || !strstr(h_, n_)) {                                                           \
            fprintf(stderr, "  %s:%d: CHECK_CONTAINS failed: \"%s\" does not contain \"%s\"\n", \
                    __FILE__, __LINE__, h_ ? h_ : "(null)", n_);                                \
            test_failures_in_this_test++;                                                       \
        }                                                                                       \
    } while (0)

static int test_selected(const char *name)
{
    if (test_argc <= 1)
        return 1;
    for (int i = 1; i < test_argc; i++)
        if (!strcmp(test_argv[i], name))
            return 1;
    return 0;
}

static void test_run_one(void (*fn)(void), const char *name)
{
    if (!test_selected(name))
        return;
    test_total++;
    fflush(stdout);
    fflush(stderr);
    pid_t pid = fork();
    if (pid == 0) {
        alarm(TEST_TIMEOUT_S);
        test_failures_in_this_test = 0;
        fn();
        fflush(stdout);
        fflush(stderr);
        _exit(test_failures_in_this_test ? 1 : 0);
    }
    int st = 0;
    if (pid < 0 || waitpid(pid, &st, 0) < 0) {
        fprintf(stderr, "FAIL %s (cannot fork)\n", name);
        test_failed++;
        return;
    }
    if (WIFEXITED(st) && WEXITSTATUS(st) == 0) {
        printf("ok   %s\n", name);
    } else {
        test_failed++;
        if (WIFSIGNALED(st))
            printf("FAIL %s (killed by signal %d%s)\n", name, WTERMSIG(st),
                   WTERMSIG(st) == SIGALRM ? ": timeout" : "");
        else
            printf("FAIL %s\n", name);
    }
}

/* A fresh directory /tmp/tessera_test_NAME_XXXXXX (a malloc'ed path), or NULL. */
static inline char *test_tmpdir(const char *name)
{
    char tmpl[256];
    snprintf(tmpl, sizeof tmpl, "/tmp/tessera_test_%s_XXXXXX", name);
    char *d = mkdtemp(tmpl);
    return d ? strdup(d) : NULL;
}

static inline int test_rm_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
    (void)st, (void)flag, (void)ftw;
    return remove(path);
}

/* Removes *dir and everything under it, frees the path and sets it NULL;
 * NULL-safe. */
static inline void test_rmtree(char **dir)
{
    if (*dir)
        nftw(*dir, test_rm_entry, 16, FTW_DEPTH | FTW_PHYS);
    free(*dir);
    *dir = NULL;
}

#define RUN(fn) test_run_one(fn, #fn)

#define TEST_MAIN(body)                                                                       \
    int main(int argc, char **argv)                                                           \
    {                                                                                         \
        test_argc = argc;                                                                     \
        test_argv = argv;                                                                     \
        body;                                                                                 \
        printf("%s: %d of %d tests passed\n", argv[0], test_total - test_failed, test_total); \
        return test_failed ? 1 : 0;                                                           \
    }

#endif
