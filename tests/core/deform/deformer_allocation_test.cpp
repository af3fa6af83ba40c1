// "Nothing is allocated per iteration": counts operator new calls (tests/support/counting_new.cpp
// replaces this executable's global allocation functions) across solves of different lengths.
#include <gtest/gtest.h>

#include "core/deform/deform_test_util.h"
#include "mesh/primitives.h"
#include "support/counting_new.h"

namespace deform {
namespace {

using namespace deform::testing;

long allocations_of(Rig& r, const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X, int iterations,
                    int threads) {
  SolveOptions o;
  o.max_iterations = iterations;
  o.tolerance = 0;
  o.threads = threads;
  const long before = deform::testing::allocation_count();
  const auto rep = r.deformer->solve(targets, X, o, *r.state);
  const long after = deform::testing::allocation_count();
  EXPECT_TRUE(rep.is_ok());
  return after - before;
}

TEST(Allocation, ArapIterationsAllocateNothing) {
  const TriangleMesh m = icosphere(4);
  const std::vector<int> c = spread_constraints(m, 9, 1);
  Eigen::MatrixX3d targets = rows(m.V, c);
  targets.col(0) *= 1.3;
  for (const char* energy : {"spokes_and_rims", "spokes"}) {
    for (int threads : {1, 2}) {
      Rig r = make_rig("arap", m, {{"energy", energy}}, c);
      Eigen::MatrixX3d X = m.V;
      allocations_of(r, targets, X, 2, threads);  // first solve: state buffers, thread pool
      const long a5 = allocations_of(r, targets, X, 5, threads);
      const long a50 = allocations_of(r, targets, X, 50, threads);
      EXPECT_EQ(a50, a5) << energy << ", " << threads
                         << " threads: allocations grow with iterations";
      EXPECT_LE(a5, 2) << energy << ": per-solve allocations (the report's energy list)";
    }
  }
}

TEST(Allocation, LaplacianSolvesAllocateOnlyTheirReport) {
  const TriangleMesh m = icosphere(3);
  const std::vector<int> c = spread_constraints(m, 9, 2);
  for (const char* mode : {"hard", "soft"}) {
    Rig r = make_rig("laplacian", m, {{"constraints", mode}}, c);
    Eigen::MatrixX3d X = m.V;
    allocations_of(r, rows(m.V, c), X, 1, 1);
    EXPECT_LE(allocations_of(r, rows(m.V, c), X, 1, 1), 1) << mode;
  }
}

TEST(Allocation, Arap2dFramesAllocateOnlyTheirReport) {
  const TriangleMesh m = grid(20, 20);
  const std::vector<int> c = spread_constraints(m, 9, 3);
  Eigen::MatrixX3d targets = rows(m.V, c);
  targets.col(0) *= 1.3;
  for (const char* refits : {"0", "3"}) {
    Rig r = make_rig("arap2d", m, {{"refits", refits}}, c);
    Eigen::MatrixX3d X = m.V;
    allocations_of(r, targets, X, 1, 1);
    EXPECT_LE(allocations_of(r, targets, X, 1, 1), 1) << "the report's energies, refits " << refits;
  }
}

TEST(Allocation, FreeFormFramesAllocateOnlyTheirReport) {
  // A lattice (the free-form model every cage method shares too): frames that move every
  // point from rest, and frames that change one point (the incremental path).
  const TriangleMesh m = icosphere(5);  // 10242 vertices: several row blocks per thread
  std::vector<int> all(64);
  for (int i = 0; i < 64; ++i) all[static_cast<std::size_t>(i)] = i;
  for (int threads : {1, 2}) {
    Rig r = make_rig("lattice", m, {}, all);
    Eigen::MatrixX3d targets = *r.model->control_rest();
    Eigen::MatrixX3d X = m.V;
    targets.col(0) *= 1.2;
    allocations_of(r, targets, X, 1, threads);  // first solve: the pool
    targets.col(1) *= 0.9;
    EXPECT_LE(allocations_of(r, targets, X, 1, threads), 1) << threads << " threads, full";
    targets(5, 2) += 0.1;
    EXPECT_LE(allocations_of(r, targets, X, 1, threads), 1) << threads << " threads, one point";
  }
}

}  // namespace
}  // namespace deform
