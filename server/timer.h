// A single thread that runs callbacks after a delay (refinement after handles stop, stalled
// stream checks, session expiry). Callbacks must be short: post heavy work to a pool.
#pragma once

#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <queue>
#include <thread>
#include <vector>

namespace deform::server {

class Timer {
 public:
  using Clock = std::chrono::steady_clock;
  Timer();
  Timer(const Timer&) = delete;
  Timer& operator=(const Timer&) = delete;
  /// Drops pending callbacks and joins the thread.
  ~Timer();

  /// Runs `fn` on the timer thread once `delay` has passed (never, after stop()).
  void after(Clock::duration delay, std::function<void()> fn);
  /// Drops pending callbacks, waits for a running one and joins the thread. Idempotent.
  void stop();

 private:
  struct Entry {
    Clock::time_point when;
    std::uint64_t order;
    std::function<void()> fn;
    bool operator>(const Entry& o) const {
      return when != o.when ? when > o.when : order > o.order;
    }
  };
  void run();

  std::mutex mu_;
  std::condition_variable cv_;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue_;
  std::uint64_t next_order_ = 0;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace deform::server
