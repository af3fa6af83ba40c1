// The speed figure: an outer iteration at 43k vertices (armadillo.obj) with the ARAP
// regularizer and closest points, on a warped copy of the mesh, with two threads. Label "slow"
// (seconds of precompute and factorizations); run with `ctest -L slow` or the binary itself.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "io/mesh_io.h"
#include "linalg/worker_pool.h"
#include "register/registration.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

TEST(RegistrationSlow, ArmadilloOuterIterationTime) {
  DEFORM_REQUIRE_SHARED("meshes/armadillo.obj");
  auto read = read_mesh_file(testing::shared_path("meshes/armadillo.obj"));
  ASSERT_TRUE(read.is_ok()) << read.status().to_string();
  const TriangleMesh& m = std::get<TriangleMesh>(*read);
  const BoundingBox box = bounding_box(m.V);
  const double diag = box.diagonal();
  // A gentle twist about the vertical axis and a bulge: a non-rigid target near the mesh.
  TriangleMesh target = m;
  const Eigen::Vector3d c = (box.min + box.max) / 2;
  for (Eigen::Index v = 0; v < m.V.rows(); ++v) {
    const Eigen::Vector3d p = m.V.row(v).transpose() - c;
    const double a = 0.15 * p.y() / diag;
    const Eigen::Vector3d q = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()) * p;
    target.V.row(v) = (c + q * (1 + 0.03 * std::sin(6 * p.x() / diag))).transpose();
  }
  RegistrationOptions o;
  o.stages = 2;
  o.stage_iterations = 4;
  auto reg = Registration::precompute(m, target, nullptr, o);
  ASSERT_TRUE(reg.is_ok()) << reg.status().to_string();
  RegistrationState st = reg->make_state();
  Eigen::MatrixX3d X = m.V;
  WorkerPool pool(2);
  std::vector<double> reused, refactorized;
  double local = 0, global = 0;
  for (int k = 0; k < 8; ++k) {
    auto s = reg->step(X, st, &pool);
    ASSERT_TRUE(s.is_ok()) << s.status().to_string();
    (s->refactorized ? refactorized : reused).push_back(s->ms);
    local += s->local_ms, global += s->global_ms;
    std::printf(
        "iteration %d: %.1f ms (local %.1f, global %.1f%s), total %.3e, mean distance "
        "%.2e x diag, %d rejected\n",
        k, s->ms, s->local_ms, s->global_ms, s->refactorized ? ", refactorized" : "", s->total,
        s->mean_distance, s->rejected);
  }
  ASSERT_FALSE(refactorized.empty());
  std::sort(refactorized.begin(), refactorized.end());
  std::printf(
      "armadillo %d vertices: median outer iteration %.1f ms with a factorization, "
      "%.1f ms without (%zu of 8); mean local %.1f ms, global %.1f ms\n",
      m.vertex_count(), refactorized[refactorized.size() / 2],
      reused.empty() ? 0.0 : reused[reused.size() / 2], reused.size(), local / 8, global / 8);
  EXPECT_LT(st.history.back().total, st.history.front().total);
}

}  // namespace
}  // namespace deform
