#include "deform/laplacian_editing.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>

#include "core/deform/deform_test_util.h"
#include "laplacian/adjacency.h"
#include "laplacian/cotan_laplacian.h"
#include "laplacian/uniform_laplacian.h"
#include "mesh/primitives.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using namespace deform::testing;

const MethodOptions kVariants[] = {
    {{"weights", "cotan"}, {"constraints", "hard"}},
    {{"weights", "uniform"}, {"constraints", "hard"}},
    {{"weights", "cotan"}, {"constraints", "soft"}},
    {{"weights", "uniform"}, {"constraints", "soft"}},
};

std::string name(const MethodOptions& o) {
  return o.at("weights") + "/" + o.at("constraints");
}

Result<SolveReport> run(Rig& r, const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X) {
  return r.deformer->solve(targets, X, SolveOptions{}, *r.state);
}

TEST(LaplacianEditing, HandlesAtRestGiveTheRestMesh) {
  for (const MethodOptions& o : kVariants) {
    for (const auto* a : good_meshes()) {
      const std::vector<int> c = spread_constraints(a->mesh, 5, 0);
      Rig r = make_rig("laplacian", a->mesh, o, c);
      ASSERT_TRUE(r.deformer);
      Eigen::MatrixX3d X = Eigen::MatrixX3d::Zero(a->mesh.vertex_count(), 3);
      auto rep = run(r, rows(a->mesh.V, c), X);
      ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
      EXPECT_LT(max_row_distance(X, a->mesh.V), 1e-10) << a->name << " " << name(o);
      EXPECT_LT(rep->energy, 1e-20) << a->name;
      EXPECT_EQ(rep->stop_reason, StopReason::Direct);
      EXPECT_EQ(rep->iterations, 1);
      EXPECT_FALSE(r.deformer->iterative());
    }
  }
}

TEST(LaplacianEditing, TranslatingEveryHandleTranslatesTheMesh) {
  const Eigen::Vector3d t(-0.7, 0.25, 3.0);
  for (const MethodOptions& o : kVariants) {
    for (const auto* a : good_meshes()) {
      const std::vector<int> c = spread_constraints(a->mesh, 3, 1);
      Rig r = make_rig("laplacian", a->mesh, o, c);
      ASSERT_TRUE(r.deformer);
      const Eigen::MatrixX3d moved = transform(a->mesh.V, Eigen::Matrix3d::Identity(), t);
      Eigen::MatrixX3d X = a->mesh.V;
      ASSERT_TRUE(run(r, rows(moved, c), X).is_ok());
      EXPECT_LT(max_row_distance(X, moved), 1e-10) << a->name << " " << name(o);
    }
  }
}

TEST(LaplacianEditing, HardConstraintsMeetTargetsAndMatchTheKktSolution) {
  // Independent path: the dense KKT system [2 L^T L, C^T; C, 0] [x; mu] = [2 L^T delta; t].
  for (const char* weights : {"cotan", "uniform"}) {
    const TriangleMesh m = jittered_grid(6, 0.3, 2);
    const std::vector<int> c = spread_constraints(m, 4, 2);
    Rig r = make_rig("laplacian", m, {{"weights", weights}}, c);
    ASSERT_TRUE(r.deformer);
    Eigen::MatrixX3d targets = rows(m.V, c);
    targets.col(2) = targets.col(0).array().square();  // bend out of the plane
    Eigen::MatrixX3d X = m.V;
    auto rep = run(r, targets, X);
    ASSERT_TRUE(rep.is_ok());
    EXPECT_EQ(rows(X, c), targets);

    const Eigen::MatrixXd L =
        std::string(weights) == "cotan"
            ? Eigen::MatrixXd(*cotan_laplacian(m))
            : Eigen::MatrixXd(umbrella_operator(vertex_adjacency(m.vertex_count(), m.F)));
    const int n = m.vertex_count(), nc = static_cast<int>(c.size());
    Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n + nc, n + nc);
    K.topLeftCorner(n, n) = 2 * L.transpose() * L;
    for (int k = 0; k < nc; ++k) K(n + k, c[k]) = K(c[k], n + k) = 1;
    Eigen::MatrixXd rhs(n + nc, 3);
    rhs.topRows(n) = 2 * L.transpose() * (L * m.V);
    rhs.bottomRows(nc) = targets;
    const Eigen::MatrixXd sol = K.fullPivLu().solve(rhs);
    EXPECT_LT((sol.topRows(n) - X).norm(), 1e-10 * X.norm()) << weights;
    const Eigen::MatrixXd delta = L * m.V;
    EXPECT_NEAR(rep->energy, (L * X - delta).squaredNorm() / delta.squaredNorm(), 1e-12) << weights;
  }
}

TEST(LaplacianEditing, SoftConstraintsApproachHardOnesLikeOneOverTheWeight) {
  const TriangleMesh m = icosphere(3);
  const std::vector<int> c = spread_constraints(m, 11, 3);
  Eigen::MatrixX3d targets = rows(m.V, c);
  for (Eigen::Index k = 0; k < targets.rows(); ++k)
    if (targets(k, 2) > 0) targets.row(k) += Eigen::RowVector3d(0.2, 0.0, 0.3);
  for (const char* weights : {"cotan", "uniform"}) {
    Rig hard = make_rig("laplacian", m, {{"weights", weights}}, c);
    Eigen::MatrixX3d Xh = m.V;
    ASSERT_TRUE(run(hard, targets, Xh).is_ok());
    double err[3];
    const double w[3] = {1e2, 1e3, 1e4};
    for (int k = 0; k < 3; ++k) {
      Rig soft = make_rig(
          "laplacian", m,
          {{"weights", weights}, {"constraints", "soft"}, {"soft_weight", std::to_string(w[k])}},
          c);
      Eigen::MatrixX3d Xs = m.V;
      ASSERT_TRUE(run(soft, targets, Xs).is_ok());
      err[k] = (Xs - Xh).norm();
    }
    for (int k = 0; k < 2; ++k) {
      const double slope = std::log10(err[k] / err[k + 1]);
      EXPECT_NEAR(slope, 1.0, 0.1) << weights << ": error " << err[k] << " at w=" << w[k] << ", "
                                   << err[k + 1] << " at w=" << w[k + 1];
    }
    EXPECT_GT(err[0], 0);
  }
}

TEST(LaplacianEditing, RotatedHandlesDoNotRotateTheDetails) {
  // The documented limitation (negative oracle): rotating every handle by 60 degrees gives a
  // surface far from the rotated rest mesh, because delta stays in the global frame. ARAP, by
  // contrast, reproduces the rotation (arap_test.cpp).
  const TriangleMesh m = torus(24, 12, 1.0, 0.3);
  std::vector<int> c;
  for (int v = 0; v < m.vertex_count(); ++v)
    if (m.V(v, 0) > 0.9) c.push_back(v);
  const Eigen::Matrix3d Q = rotation(60, Eigen::Vector3d(0, 0, 1));
  const Eigen::MatrixX3d rotated = transform(m.V, Q, Eigen::Vector3d::Zero());
  Rig r = make_rig("laplacian", m, {}, c);
  Eigen::MatrixX3d X = m.V;
  ASSERT_TRUE(run(r, rows(rotated, c), X).is_ok());
  EXPECT_GT(max_row_distance(X, rotated), 0.1)
      << "Laplacian editing unexpectedly rotated the details";
  EXPECT_LT(max_row_distance(rows(X, c), rows(rotated, c)), 1e-12);
}

TEST(LaplacianEditing, DeformsMeshesWithDegenerateFaces) {
  expect_finite_on_degenerate_faces("laplacian");
  expect_finite_on_degenerate_faces("laplacian", {{"weights", "uniform"}});
  expect_finite_on_degenerate_faces("laplacian", {{"constraints", "soft"}}, 1e-3);
}

TEST(LaplacianEditing, SoftConstraintsNeedAConstrainedVertexPerComponentToo) {
  const TriangleMesh m = icosphere(1);
  auto model = prepare_model("laplacian", Mesh{m}, {{"constraints", "soft"}});
  ASSERT_TRUE(model.is_ok());
  EXPECT_EQ((*model)->factorize({}).status().code(), ErrorCode::InvalidArgument);
  EXPECT_TRUE((*model)->factorize({3}).is_ok());
}

}  // namespace
}  // namespace deform
