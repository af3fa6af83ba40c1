#include "server/solver_threads.h"

#include <algorithm>
#include <utility>

namespace deform::server {

SolverThreads::SolverThreads(int hardware_threads)
    : hardware_threads_(WorkerPool::resolve(hardware_threads)) {}

SolverThreads::Lease::Lease(SolverThreads* owner, std::unique_ptr<WorkerPool> pool, int threads)
    : owner_(owner), pool_(std::move(pool)), threads_(threads) {}

SolverThreads::Lease::Lease(Lease&& other) noexcept
    : owner_(std::exchange(other.owner_, nullptr)),
      pool_(std::move(other.pool_)),
      threads_(other.threads_) {}

SolverThreads::Lease::~Lease() {
  if (owner_) owner_->release(std::move(pool_));
}

SolverThreads::Lease SolverThreads::acquire(bool single_thread) {
  std::lock_guard lock(mu_);
  ++running_;
  const int share = single_thread ? 1 : std::max(1, hardware_threads_ / running_);
  if (share <= 1) return Lease(this, nullptr, 1);
  std::vector<std::unique_ptr<WorkerPool>>& idle = idle_[share];
  std::unique_ptr<WorkerPool> pool;
  if (!idle.empty()) {
    pool = std::move(idle.back());
    idle.pop_back();
  } else {
    pool = std::make_unique<WorkerPool>(share);
    ++pools_made_;
  }
  return Lease(this, std::move(pool), share);
}

void SolverThreads::release(std::unique_ptr<WorkerPool> pool) {
  std::lock_guard lock(mu_);
  --running_;
  if (pool) idle_[pool->threads()].push_back(std::move(pool));
}

int SolverThreads::running() const {
  std::lock_guard lock(mu_);
  return running_;
}

int SolverThreads::pools_made() const {
  std::lock_guard lock(mu_);
  return pools_made_;
}

}  // namespace deform::server
