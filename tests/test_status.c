/* tests/test_status.c: coordinator/status.h's ETA: the rate is this run's
 * own, so tiles a resume restored (done before the clock started) shorten the
 * remaining work but do not speed up the rate. */
#include "coordinator/status.h"
#include "tests/test.h"

TEST(eta_is_the_remaining_work_at_this_runs_rate)
{
    CHECK(status_eta_s(10.0, 0, 25, 100) == 30.0); /* 25 in 10 s: 75 more take 30 s */
    CHECK(status_eta_s(3.0, 0, 100, 100) == 0.0);
    CHECK(status_eta_s(3.0, 0, 120, 100) == 0.0);
    CHECK(status_eta_s(0.0, 0, 0, 100) == -1.0); /* no rate yet */
    CHECK(status_eta_s(5.0, 0, 0, 0) == 0.0);    /* nothing to do */
}

TEST(eta_leaves_restored_tiles_out_of_the_rate)
{
    /* 80 restored, 10 rendered in 10 s: 10 left take 10 s, not 10 * 10/90 s */
    CHECK(status_eta_s(10.0, 80, 90, 100) == 10.0);
    CHECK(status_eta_s(4.0, 80, 80, 100) == -1.0);  /* none rendered yet */
    CHECK(status_eta_s(4.0, 100, 100, 100) == 0.0); /* all restored */
}

TEST_MAIN(RUN(eta_is_the_remaining_work_at_this_runs_rate);
          RUN(eta_leaves_restored_tiles_out_of_the_rate))
