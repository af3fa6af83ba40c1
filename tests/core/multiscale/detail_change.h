// How much of a surface's detail survives an edit, measured independently of any deformer: the
// signed mean curvature per vertex, H_i = (L x)_i . n_i / (2 A_i) (cotan_laplacian.h, PSD sign:
// (L x)_i is the area-weighted mean-curvature normal, pointing outwards on convex parts; n_i
// the area-weighted vertex normal; A_i the barycentric vertex area), each computed on the mesh
// it describes. Details left in global orientation while the surface turns (plain Laplacian
// editing) show up as a loss of |H| (their bumps turn tangential), sheared details as changed H.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/deform/scenario_replay.h"
#include "laplacian/cotan_laplacian.h"
#include "laplacian/mass_matrix.h"
#include "mesh/mesh.h"

namespace deform::testing {

/// H_i of the mesh with connectivity m.F and positions X; 0 where a vertex has no area or normal.
inline std::vector<double> signed_mean_curvature(const TriangleMesh& m, const Eigen::MatrixX3d& X) {
  const TriangleMesh deformed{X, m.F};
  const Eigen::SparseMatrix<double> L = *cotan_laplacian(deformed);
  const Eigen::VectorXd area = *mass_matrix(deformed, MassMatrixType::Barycentric);
  const Eigen::MatrixX3d LX = L * X;
  Eigen::MatrixX3d normal = Eigen::MatrixX3d::Zero(X.rows(), 3);
  for (int f = 0; f < m.face_count(); ++f) {
    const Eigen::RowVector3d a = X.row(m.F(f, 0)), b = X.row(m.F(f, 1)), c = X.row(m.F(f, 2));
    const Eigen::RowVector3d n = (b - a).cross(c - a);
    for (int k = 0; k < 3; ++k) normal.row(m.F(f, k)) += n;
  }
  std::vector<double> H(static_cast<std::size_t>(X.rows()), 0.0);
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    const double length = normal.row(i).norm();
    if (area(i) > 0 && length > 0)
      H[static_cast<std::size_t>(i)] = LX.row(i).dot(normal.row(i)) / length / (2 * area(i));
  }
  return H;
}

/// The area-weighted RMS change of H from the rest pose m.V to X, relative to the RMS of H at
/// rest: sqrt(sum A_i (H_i(X) - H_i(P))^2 / sum A_i H_i(P)^2), A_i the rest areas. 0 for a rigid
/// motion (H is invariant), ~1 when the details are gone.
inline double mean_curvature_change(const TriangleMesh& m, const Eigen::MatrixX3d& X) {
  const std::vector<double> h0 = signed_mean_curvature(m, m.V), h = signed_mean_curvature(m, X);
  const Eigen::VectorXd area = *mass_matrix(m, MassMatrixType::Barycentric);
  double change = 0, norm = 0;
  for (std::size_t i = 0; i < h.size(); ++i) {
    change += area(static_cast<Eigen::Index>(i)) * (h[i] - h0[i]) * (h[i] - h0[i]);
    norm += area(static_cast<Eigen::Index>(i)) * h0[i] * h0[i];
  }
  return norm > 0 ? std::sqrt(change / norm) : 0;
}

/// The detail figure of multiscale with `options` on a scenario's last frame, printed and
/// returned (no comparison: for the scales the defaults are chosen against).
inline double print_detail_change(const std::string& scenario, const MethodOptions& options) {
  if (shared_path(scenario).empty()) return 0;
  const Replay ms = replay_scenario(scenario, "multiscale", options, 0, -1);
  EXPECT_TRUE(ms.error.empty()) << ms.error;
  if (!ms.error.empty()) return 0;
  const double e = mean_curvature_change(ms.mesh, ms.X);
  std::string label;
  for (const auto& [k, v] : options) label += " " + k + "=" + v;
  std::printf("%s: mean curvature change multiscale%s %.4f\n", scenario.c_str(), label.c_str(), e);
  return e;
}

// The detail figure of issue 15: on a large edit replayed to its last frame, the change of the
// signed mean curvature from the rest pose, multiscale against plain Laplacian editing of the
// full mesh (printed, and recorded as the test's properties "laplacian" and "multiscale").
inline void expect_keeps_detail_better(const std::string& scenario, const MethodOptions& options) {
  DEFORM_REQUIRE_SHARED(scenario);
  const Replay laplacian = replay_scenario(scenario, "laplacian", {}, 0, -1);
  ASSERT_TRUE(laplacian.error.empty()) << laplacian.error;
  const Replay ms = replay_scenario(scenario, "multiscale", options, 0, -1);
  ASSERT_TRUE(ms.error.empty()) << ms.error;
  const double e_laplacian = mean_curvature_change(laplacian.mesh, laplacian.X);
  const double e_ms = mean_curvature_change(ms.mesh, ms.X);
  std::string label;
  for (const auto& [k, v] : options) label += " " + k + "=" + v;
  std::printf("%s: mean curvature change laplacian %.4f, multiscale%s %.4f (%.1f s)\n",
              scenario.c_str(), e_laplacian, label.c_str(), e_ms, ms.seconds);
  ::testing::Test::RecordProperty("laplacian", std::to_string(e_laplacian));
  ::testing::Test::RecordProperty("multiscale", std::to_string(e_ms));
  EXPECT_LT(e_ms, e_laplacian) << scenario << label;
}

}  // namespace deform::testing
