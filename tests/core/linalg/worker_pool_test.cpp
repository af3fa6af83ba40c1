#include "linalg/worker_pool.h"

#include <gtest/gtest.h>

#include <atomic>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

namespace deform {
namespace {

TEST(WorkerPool, RunsEveryTaskOnceOnTheRequestedThreads) {
  for (int threads : {1, 2, 3}) {
    WorkerPool pool(threads);
    EXPECT_EQ(pool.threads(), threads);
    for (int rep = 0; rep < 20; ++rep) {
      std::vector<std::atomic<int>> hits(1000);
      std::mutex m;
      std::set<std::thread::id> ids;
      pool.run(1000, [&](int t) {
        hits[static_cast<std::size_t>(t)].fetch_add(1);
        std::lock_guard<std::mutex> lock(m);
        ids.insert(std::this_thread::get_id());
      });
      for (const auto& h : hits) ASSERT_EQ(h.load(), 1);
      EXPECT_LE(static_cast<int>(ids.size()), threads);
      if (threads == 1) {
        EXPECT_EQ(*ids.begin(), std::this_thread::get_id());
      }
    }
  }
  EXPECT_GE(WorkerPool::resolve(0), 1);
  EXPECT_EQ(WorkerPool::resolve(3), 3);
}

}  // namespace
}  // namespace deform
