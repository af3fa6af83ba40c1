// Vertex orderings of mesh graphs, computed once per mesh (a Model) and reused by every
// factorization of that mesh (one per constraint set):
//  - a locality order (the deformers' internal vertex order: graph neighbours close in memory,
//    which is what the per-vertex loops of the local step and right-hand side want);
//  - a fill-reducing elimination order (AMD or METIS on the vertex graph), restricted to the
//    unconstrained vertices at each factorization.
#pragma once

#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "common/status.h"
#include "laplacian/adjacency.h"
#include "linalg/sparse_cholesky.h"

namespace deform {

/// Breadth-first (Cuthill-McKee) order of every connected component, each started from a
/// pseudo-peripheral vertex (the far end of a BFS from the component's first vertex), so that the
/// order sweeps the component in narrow fronts. order[k] is the k-th vertex. O(#V + #E).
std::vector<int> breadth_first_order(const VertexAdjacency& adjacency);

/// A fill-reducing elimination order of the graph's Laplacian pattern: order[k] is the vertex
/// eliminated k-th. `ordering`: Amd (also for Auto) or Metis (via CHOLMOD's interfaces).
/// Errors: NumericalFailure / ResourceExhausted when CHOLMOD fails.
Result<std::vector<int>> fill_reducing_order(const VertexAdjacency& adjacency,
                                             CholeskyOrdering ordering);

/// The inverse permutation: rank[order[k]] = k.
std::vector<int> inverse_permutation(const std::vector<int>& order);

/// A fill-reducing order computed on a thread of its own, so that a model's precompute (and a
/// first factorization's assembly) proceed meanwhile. get() and take() are thread-safe and wait;
/// the destructor waits too. Until start() it holds an empty order.
class PendingOrder {
 public:
  PendingOrder() = default;
  PendingOrder(const PendingOrder&) = delete;
  PendingOrder& operator=(const PendingOrder&) = delete;
  ~PendingOrder() {
    if (thread_.joinable()) thread_.join();
  }

  /// fill_reducing_order(*graph, ordering) on a new thread, or here when `here`; running out of
  /// memory becomes ResourceExhausted. The thread shares the graph's ownership.
  void start(std::shared_ptr<const VertexAdjacency> graph, CholeskyOrdering ordering, bool here) {
    auto compute = [graph = std::move(graph), ordering]() -> Result<std::vector<int>> {
      try {
        return fill_reducing_order(*graph, ordering);
      } catch (const std::bad_alloc&) {
        return resource_exhausted("out of memory computing a fill-reducing order");
      }
    };
    if (here) {
      value_ = compute();
    } else {
      thread_ = std::thread([this, compute = std::move(compute)]() mutable { value_ = compute(); });
    }
  }
  /// The order (or the error), once computed.
  const Result<std::vector<int>>& get() const {
    std::lock_guard<std::mutex> lock(mutex_);
    if (thread_.joinable()) thread_.join();
    return value_;
  }
  /// The order (or the error), moved out once computed; get() sees an unspecified value after.
  Result<std::vector<int>> take() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (thread_.joinable()) thread_.join();
    return std::move(value_);
  }

 private:
  mutable std::mutex mutex_;
  mutable std::thread thread_;
  Result<std::vector<int>> value_ = std::vector<int>{};
};

}  // namespace deform
