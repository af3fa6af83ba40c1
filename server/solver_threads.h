// The cores of the server, shared by the solves of all sessions.
//
// Each running solve gets an equal share of the cores (hardware threads / solves running when
// it starts) and, when its share is more than one thread, a worker pool of that size that no
// other solve uses meanwhile. Pools are kept and lent again: a server on N cores keeps at most
// one pool per share size in use at once per concurrent solve, so on two cores there is one
// pool of two threads, shared by every session, never rebuilt when the share changes.
#pragma once

#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "linalg/worker_pool.h"

namespace deform::server {

class SolverThreads {
 public:
  /// @param hardware_threads  the cores to share (<= 0: std::thread::hardware_concurrency()).
  explicit SolverThreads(int hardware_threads = 0);
  SolverThreads(const SolverThreads&) = delete;
  SolverThreads& operator=(const SolverThreads&) = delete;

  /// A running solve's share of the cores, for as long as it lives.
  class Lease {
   public:
    Lease(Lease&& other) noexcept;
    Lease(const Lease&) = delete;
    Lease& operator=(const Lease&) = delete;
    Lease& operator=(Lease&&) = delete;
    ~Lease();
    /// The lent pool (null when the share is one thread: solve on the calling thread).
    WorkerPool* pool() const { return pool_.get(); }
    int threads() const { return threads_; }

   private:
    friend class SolverThreads;
    Lease(SolverThreads* owner, std::unique_ptr<WorkerPool> pool, int threads);
    SolverThreads* owner_;
    std::unique_ptr<WorkerPool> pool_;
    int threads_;
  };

  /// Counts a running solve until the lease ends and lends it its share of the cores; with
  /// `single_thread` it runs on the calling thread only (counted all the same).
  Lease acquire(bool single_thread = false);
  /// Solves running right now.
  int running() const;
  /// From now on every solve's should_stop() answers true (the server is shutting down and its
  /// grace period ran out): running solves end after their current iteration.
  void stop_all() { stopped_.store(true); }
  bool stopped() const { return stopped_.load(); }
  /// Worker pools made so far (in use or idle).
  int pools_made() const;

 private:
  void release(std::unique_ptr<WorkerPool> pool);

  const int hardware_threads_;
  std::atomic<bool> stopped_{false};
  mutable std::mutex mu_;
  int running_ = 0;
  int pools_made_ = 0;
  std::map<int, std::vector<std::unique_ptr<WorkerPool>>> idle_;  // by thread count
};

}  // namespace deform::server
