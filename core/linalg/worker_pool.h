// A small persistent pool of worker threads for the data-parallel steps (the ARAP local step
// and right-hand side, the two-way parallel triangular solves). The calling thread always takes
// part, so a pool of `threads` runs on exactly that many threads, and threads = 1 starts no
// thread at all.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <thread>
#include <type_traits>
#include <vector>

namespace deform {

class WorkerPool {
 public:
  /// @param threads  total threads including the caller; <= 0 means
  ///                 std::thread::hardware_concurrency().
  explicit WorkerPool(int threads);
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;
  ~WorkerPool();

  int threads() const { return static_cast<int>(workers_.size()) + 1; }

  /// Calls fn(task) for every task in [0, tasks), spread over the pool and the calling thread,
  /// and returns when all calls have returned. fn must not throw. Not reentrant: one run() at
  /// a time per pool. Allocates nothing.
  template <class Fn>
  void run(int tasks, Fn&& fn) {
    if (tasks <= 0) return;
    if (workers_.empty() || tasks == 1) {
      for (int t = 0; t < tasks; ++t) fn(t);
      return;
    }
    using F = std::remove_reference_t<Fn>;
    dispatch(tasks, const_cast<void*>(static_cast<const void*>(&fn)),
             [](void* f, int t) { (*static_cast<F*>(f))(t); });
  }

  /// Resolves a thread count as the constructor does.
  static int resolve(int threads);

 private:
  using Trampoline = void (*)(void*, int);
  void dispatch(int tasks, void* fn, Trampoline call);
  void work(std::uint64_t& seen);
  void drain();

  std::vector<std::thread> workers_;
  std::atomic<std::uint64_t> generation_{0};  // bumped per run(); workers wait on it
  std::atomic<int> next_{0};                  // next task to claim
  std::atomic<int> busy_{0};                  // workers still inside the current run
  int tasks_ = 0;
  void* fn_ = nullptr;
  Trampoline call_ = nullptr;
  bool stop_ = false;
};

/// Below this many blocks parallel_blocks() stays on the calling thread: waking a worker (a
/// futex wake-up, ~50 us on a loaded machine) costs more than such a loop (ARAP on knight, 502
/// vertices: 0.25 ms per iteration with two threads against 0.06 ms with one).
constexpr int kMinParallelBlocks = 4;

/// Whether loops over at most `count` items in blocks of `block` can use a pool at all.
inline bool parallel_worthwhile(int count, int block) {
  return (count + block - 1) / block >= kMinParallelBlocks;
}

/// A solve state's pool: made on first use, remade when the thread count changes, unless the
/// caller lends one (SolveOptions::pool). With `worthwhile` false (a mesh whose loops all stay
/// on the calling thread, parallel_blocks()) no pool is used and no thread started: a worker
/// per small session would cost its start (~50-100 us in the first solve) and its memory.
class StatePool {
 public:
  WorkerPool* get(int requested, bool worthwhile = true, WorkerPool* lent = nullptr) {
    if (lent) return worthwhile && lent->threads() > 1 ? lent : nullptr;
    const int t = WorkerPool::resolve(requested);
    if (t <= 1 || !worthwhile) return nullptr;
    if (!pool_ || pool_->threads() != t) pool_ = std::make_unique<WorkerPool>(t);
    return pool_.get();
  }

 private:
  std::unique_ptr<WorkerPool> pool_;
};

/// Calls fn(b, begin, end) for the blocks b of `block` consecutive items of [0, count), on the
/// pool (when there is one and at least kMinParallelBlocks blocks) or on the calling thread.
/// The blocks do not depend on the thread count, so per-block partial results combined in block
/// order give the same result with any pool.
template <class Fn>
void parallel_blocks(WorkerPool* pool, int count, int block, Fn&& fn) {
  const int blocks = (count + block - 1) / block;
  auto task = [&](int b) {
    fn(b, b * block, b * block + block < count ? b * block + block : count);
  };
  if (pool && blocks >= kMinParallelBlocks) {
    pool->run(blocks, task);
  } else {
    for (int b = 0; b < blocks; ++b) task(b);
  }
}

}  // namespace deform
