// SolverThreads: each running solve's share of the cores, on pools lent and kept, never made
// per session.
#include "server/solver_threads.h"

#include <gtest/gtest.h>

#include <atomic>
#include <optional>

namespace deform::server {
namespace {

TEST(SolverThreads, OneSolveGetsEveryCoreOnOnePool) {
  SolverThreads threads(2);
  {
    SolverThreads::Lease a = threads.acquire();
    EXPECT_EQ(a.threads(), 2);
    ASSERT_NE(a.pool(), nullptr);
    EXPECT_EQ(a.pool()->threads(), 2);
    EXPECT_EQ(threads.running(), 1);
    // A second solve while the first runs: half of two cores, on the calling thread.
    SolverThreads::Lease b = threads.acquire();
    EXPECT_EQ(b.threads(), 1);
    EXPECT_EQ(b.pool(), nullptr);
    EXPECT_EQ(threads.running(), 2);
  }
  EXPECT_EQ(threads.running(), 0);
  // The pool is kept and lent again: a changing share does not rebuild it.
  for (int i = 0; i < 5; ++i) {
    SolverThreads::Lease a = threads.acquire();
    std::optional<SolverThreads::Lease> b;
    if (i % 2) b.emplace(threads.acquire());
    EXPECT_EQ(a.threads(), 2);
  }
  EXPECT_EQ(threads.pools_made(), 1);
}

TEST(SolverThreads, SharesShrinkWithTheSolvesRunning) {
  SolverThreads threads(4);
  SolverThreads::Lease a = threads.acquire();
  SolverThreads::Lease b = threads.acquire();
  SolverThreads::Lease c = threads.acquire();
  EXPECT_EQ(a.threads(), 4);
  EXPECT_EQ(b.threads(), 2);
  EXPECT_EQ(c.threads(), 1);
  EXPECT_NE(a.pool(), b.pool());
  EXPECT_EQ(threads.pools_made(), 2);
}

TEST(SolverThreads, ASingleThreadLeaseCountsButLendsNoPool) {
  SolverThreads threads(2);
  SolverThreads::Lease fit = threads.acquire(/*single_thread=*/true);
  EXPECT_EQ(fit.pool(), nullptr);
  EXPECT_EQ(fit.threads(), 1);
  EXPECT_EQ(threads.running(), 1);
  SolverThreads::Lease solve = threads.acquire();
  EXPECT_EQ(solve.threads(), 1);  // two running on two cores
  EXPECT_EQ(threads.pools_made(), 0);
}

TEST(SolverThreads, ALeasedPoolRunsWork) {
  SolverThreads threads(2);
  SolverThreads::Lease a = threads.acquire();
  ASSERT_NE(a.pool(), nullptr);
  std::atomic<int> sum{0};
  a.pool()->run(100, [&](int t) { sum += t; });
  EXPECT_EQ(sum.load(), 99 * 100 / 2);
}

TEST(SolverThreads, AMovedLeaseReleasesOnce) {
  SolverThreads threads(2);
  {
    SolverThreads::Lease a = threads.acquire();
    SolverThreads::Lease b(std::move(a));
    EXPECT_EQ(threads.running(), 1);
    EXPECT_NE(b.pool(), nullptr);
  }
  EXPECT_EQ(threads.running(), 0);
}

}  // namespace
}  // namespace deform::server
