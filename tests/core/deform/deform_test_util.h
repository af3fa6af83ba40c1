// Helpers for the deformer tests: building a Deformer from a method name, constraint sets that
// cover every component, rigid motions, and an independent (brute-force) ARAP energy.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "deform/deformer.h"
#include "deform/methods.h"
#include "deform/rotation_fit.h"
#include "laplacian/cotan_laplacian.h"
#include "mesh/components.h"
#include "mesh/mesh.h"
#include "support/test_meshes.h"

namespace deform::testing {

struct Rig {
  std::unique_ptr<Model> model;
  std::unique_ptr<Deformer> deformer;
  std::unique_ptr<SolveState> state;
};

/// `model` (a built Model, or the error building it) factorized for `constrained`, and a state
/// (empty members after a failure, which is reported as a test failure).
inline Rig rig_of(Result<std::unique_ptr<Model>> model, const std::vector<int>& constrained = {}) {
  Rig r;
  EXPECT_TRUE(model.is_ok()) << model.status().to_string();
  if (!model.is_ok()) return r;
  r.model = std::move(model).value();
  auto d = r.model->factorize(constrained);
  EXPECT_TRUE(d.is_ok()) << d.status().to_string();
  if (!d.is_ok()) return r;
  r.deformer = std::move(d).value();
  r.state = r.deformer->make_state();
  return r;
}

/// A model of `mesh` (a TriangleMesh or a TetMesh) factorized for `constrained`, and a state.
inline Rig make_rig(const std::string& method, const Mesh& mesh, const MethodOptions& options,
                    const std::vector<int>& constrained) {
  return rig_of(prepare_model(method, mesh, options), constrained);
}

inline std::vector<int> spread_constraints(const TriangleMesh& mesh, int stride, unsigned seed) {
  const int n = mesh.vertex_count();
  std::mt19937 rng{seed};
  const int offset = static_cast<int>(rng() % static_cast<unsigned>(stride));
  std::vector<char> c(static_cast<std::size_t>(n), 0);
  for (int v = offset; v < n; v += stride) c[static_cast<std::size_t>(v)] = 1;
  for (int v : {0, n / 3, 2 * n / 3}) c[static_cast<std::size_t>(v)] = 1;
  const Components comp = connected_components(n, mesh.F);
  std::vector<char> has(static_cast<std::size_t>(comp.count), 0);
  for (int v = 0; v < n; ++v)
    if (c[static_cast<std::size_t>(v)])
      has[static_cast<std::size_t>(comp.label[static_cast<std::size_t>(v)])] = 1;
  for (int v = 0; v < n; ++v) {
    const int l = comp.label[static_cast<std::size_t>(v)];
    if (!has[static_cast<std::size_t>(l)])
      c[static_cast<std::size_t>(v)] = 1, has[static_cast<std::size_t>(l)] = 1;
  }
  std::vector<int> out;
  for (int v = 0; v < n; ++v)
    if (c[static_cast<std::size_t>(v)]) out.push_back(v);
  if (static_cast<int>(out.size()) == n) out.pop_back();
  return out;
}

/// `method` with `options` deforms the degenerate assets (zero-area faces get no cotangent
/// weight, cotan_laplacian.h): a corner handle moved, the result finite and the handle met.
inline void expect_finite_on_degenerate_faces(const std::string& method,
                                              const MethodOptions& options = {},
                                              double handle_tolerance = 1e-6) {
  std::string label = method;
  for (const auto& [k, v] : options) label += " " + k + "=" + v;
  for (const auto& a : mesh_assets()) {
    if (!a.degenerate) continue;
    auto model = prepare_model(method, Mesh{a.mesh}, options);
    ASSERT_TRUE(model.is_ok()) << label << ": " << model.status().message();
    const int n = a.mesh.vertex_count();
    const std::vector<int> constrained{0, 1, 2, n - 1};  // 3 non-collinear for lse
    auto deformer = (*model)->factorize(constrained);
    ASSERT_TRUE(deformer.is_ok()) << label << ": " << deformer.status().message();
    Eigen::MatrixX3d targets(4, 3);
    for (int k = 0; k < 4; ++k) targets.row(k) = a.mesh.V.row(constrained[k]);
    targets(3, 2) += 0.5;
    Eigen::MatrixX3d X = a.mesh.V;
    auto state = (*deformer)->make_state();
    const auto report = (*deformer)->solve(targets, X, {}, *state);
    ASSERT_TRUE(report.is_ok()) << label << ": " << report.status().message();
    EXPECT_TRUE(X.allFinite()) << label;
    EXPECT_NEAR(X(n - 1, 2), a.mesh.V(n - 1, 2) + 0.5, handle_tolerance) << label;
  }
}

inline Eigen::MatrixX3d rows(const Eigen::MatrixX3d& V, const std::vector<int>& ids) {
  Eigen::MatrixX3d T(static_cast<Eigen::Index>(ids.size()), 3);
  for (std::size_t k = 0; k < ids.size(); ++k) T.row(static_cast<Eigen::Index>(k)) = V.row(ids[k]);
  return T;
}

/// x -> Q x + t applied to every row.
inline Eigen::MatrixX3d transform(const Eigen::MatrixX3d& V, const Eigen::Matrix3d& Q,
                                  const Eigen::Vector3d& t) {
  return (V * Q.transpose()).rowwise() + t.transpose();
}

inline Eigen::Matrix3d rotation(double degrees, Eigen::Vector3d axis) {
  return Eigen::AngleAxisd(degrees * 3.14159265358979323846 / 180.0, axis.normalized())
      .toRotationMatrix();
}

inline double max_row_distance(const Eigen::MatrixX3d& A, const Eigen::MatrixX3d& B) {
  return (A - B).rowwise().norm().maxCoeff();
}

// The normalized ARAP energy of X by brute force from the definitions in arap.h, with the
// rotations fitted by SVD: an oracle independent of the solver's per-face identities.
inline double brute_force_energy(const TriangleMesh& m, const Eigen::MatrixX3d& X,
                                 bool spokes_and_rims) {
  const Eigen::MatrixX3d C = *cotangent_half_weights(m.V, m.F);
  const int n = m.vertex_count();
  // Terms of vertex i: (weight, j, k) meaning w |(x_j - x_k) - R_i (p_j - p_k)|^2.
  struct Term {
    double w;
    int j, k;
  };
  std::vector<std::vector<Term>> terms(static_cast<std::size_t>(n));
  if (spokes_and_rims) {
    for (int f = 0; f < m.face_count(); ++f)
      for (int c = 0; c < 3; ++c)
        for (int e = 0; e < 3; ++e)
          terms[m.F(f, c)].push_back({C(f, e), m.F(f, (e + 1) % 3), m.F(f, (e + 2) % 3)});
  } else {
    std::map<std::pair<int, int>, double> w;
    for (int f = 0; f < m.face_count(); ++f)
      for (int e = 0; e < 3; ++e) {
        const int a = m.F(f, (e + 1) % 3), b = m.F(f, (e + 2) % 3);
        w[{std::min(a, b), std::max(a, b)}] += C(f, e);
      }
    for (const auto& [key, value] : w) {
      terms[key.first].push_back({std::max(value, 0.0), key.second, key.first});
      terms[key.second].push_back({std::max(value, 0.0), key.first, key.second});
    }
  }
  double e = 0, norm = 0;
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
    for (const Term& t : terms[i])
      S += t.w * (X.row(t.j) - X.row(t.k)).transpose() * (m.V.row(t.j) - m.V.row(t.k));
    const Eigen::Matrix3d R = fit_rotation_svd(S);
    for (const Term& t : terms[i]) {
      const Eigen::Vector3d d = (X.row(t.j) - X.row(t.k)).transpose(),
                            p = (m.V.row(t.j) - m.V.row(t.k)).transpose();
      e += t.w * (d - R * p).squaredNorm();
      norm += t.w * p.squaredNorm();
    }
  }
  return e / norm;
}

}  // namespace deform::testing
