#include "linalg/worker_pool.h"

#include "common/index.h"

namespace deform {

int WorkerPool::resolve(int threads) {
  if (threads > 0) return threads;
  const unsigned h = std::thread::hardware_concurrency();
  return h == 0 ? 1 : static_cast<int>(h);
}

WorkerPool::WorkerPool(int threads) {
  const int n = resolve(threads);
  workers_.reserve(to_size(n - 1));
  for (int i = 1; i < n; ++i) {
    workers_.emplace_back([this] {
      std::uint64_t seen = 0;
      work(seen);
    });
  }
}

WorkerPool::~WorkerPool() {
  stop_ = true;
  generation_.fetch_add(1);
  generation_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void WorkerPool::drain() {
  for (int t = next_.fetch_add(1); t < tasks_; t = next_.fetch_add(1)) call_(fn_, t);
}

void WorkerPool::work(std::uint64_t& seen) {
  for (;;) {
    // Spin briefly (runs come in quick succession inside one solve), then sleep on the futex.
    std::uint64_t g = generation_.load();
    for (int spin = 0; g == seen && spin < 4000; ++spin) {
#if defined(__x86_64__) || defined(__i386__)
      __builtin_ia32_pause();
#endif
      g = generation_.load();
    }
    while (g == seen) {
      generation_.wait(seen);
      g = generation_.load();
    }
    seen = g;
    if (stop_) return;
    drain();
    if (busy_.fetch_sub(1) == 1) busy_.notify_one();
  }
}

void WorkerPool::dispatch(int tasks, void* fn, Trampoline call) {
  tasks_ = tasks;
  fn_ = fn;
  call_ = call;
  next_.store(0);
  busy_.store(static_cast<int>(workers_.size()));
  generation_.fetch_add(1);  // publishes the fields above (seq_cst)
  generation_.notify_all();
  drain();
  for (int b = busy_.load(); b != 0; b = busy_.load()) busy_.wait(b);
}

}  // namespace deform
