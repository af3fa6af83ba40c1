#include "deform/free_components.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/deform/deform_test_util.h"
#include "deform/methods.h"
#include "mesh/primitives.h"

namespace deform::testing {
namespace {

// A unit sphere (vertices 0..41) and a small loose ball (42..83, radius 0.3) beside it, 0.2
// away: the ball has no constrained vertex in every test below.
TriangleMesh sphere_and_ball() {
  const TriangleMesh a = icosphere(1);
  TriangleMesh m;
  m.V.resize(2 * a.vertex_count(), 3);
  m.F.resize(2 * a.face_count(), 3);
  m.V << a.V, ((0.3 * a.V).rowwise() + Eigen::RowVector3d(1.5, 0, 0));
  m.F << a.F, (a.F.array() + a.vertex_count()).matrix();
  return m;
}

constexpr int kSphere = 42;

// Distance between the ball and the sphere (closest vertex pair).
double gap(const Eigen::MatrixX3d& X) {
  double best = INFINITY;
  for (int i = 0; i < kSphere; ++i)
    for (int j = kSphere; j < 2 * kSphere; ++j) best = std::min(best, (X.row(i) - X.row(j)).norm());
  return best;
}

// Every even vertex of the sphere, moved by x -> Q x + t; returns the solved positions.
Result<Eigen::MatrixX3d> move_sphere(const std::string& method, const std::string& mode,
                                     const Eigen::Matrix3d& Q, const Eigen::Vector3d& t) {
  const TriangleMesh m = sphere_and_ball();
  DEFORM_ASSIGN_OR_RETURN(auto model, prepare_model(method, Mesh{m}, {{"free_components", mode}}));
  std::vector<int> c;
  for (int v = 0; v < kSphere; v += 2) c.push_back(v);
  DEFORM_ASSIGN_OR_RETURN(auto deformer, model->factorize(c));
  Eigen::MatrixX3d X = m.V;
  auto state = deformer->make_state();
  SolveOptions options;
  options.max_iterations = 200;
  DEFORM_RETURN_IF_ERROR(
      deformer->solve(transform(rows(m.V, c), Q, t), X, options, *state).status());
  return X;
}

TEST(FreeComponents, FollowKeepsTheLoosePieceAtItsDistanceUnderALargeRigidMotion) {
  const TriangleMesh m = sphere_and_ball();
  const double rest_gap = gap(m.V);
  const Eigen::Matrix3d Q = rotation(120, {1, 2, 3});
  const Eigen::Vector3d t(4, -2, 1);
  auto X = move_sphere("arap", "follow", Q, t);
  ASSERT_TRUE(X.is_ok()) << X.status().message();
  EXPECT_NEAR(gap(*X), rest_gap, 0.01 * rest_gap);
  // The ball moved with the sphere (rigidly: its shape is kept).
  const Eigen::MatrixX3d expected = transform(m.V.bottomRows(kSphere), Q, t);
  EXPECT_LT(max_row_distance(X->bottomRows(kSphere), expected), 0.01 * rest_gap);
  // Translations are exact for every method (laplacian and lse reproduce them).
  for (const char* method : {"arap", "laplacian", "lse"}) {
    auto Y = move_sphere(method, "follow", Eigen::Matrix3d::Identity(), t);
    ASSERT_TRUE(Y.is_ok()) << method << ": " << Y.status().message();
    EXPECT_NEAR(gap(*Y), rest_gap, 1e-9) << method;
  }
}

TEST(FreeComponents, RestLeavesTheLoosePieceWhereItWas) {
  const TriangleMesh m = sphere_and_ball();
  for (const char* method : {"arap", "laplacian", "lse"}) {
    auto X = move_sphere(method, "rest", rotation(120, {1, 2, 3}), {4, -2, 1});
    ASSERT_TRUE(X.is_ok()) << method << ": " << X.status().message();
    EXPECT_EQ(max_row_distance(X->bottomRows(kSphere), m.V.bottomRows(kSphere)), 0.0) << method;
  }
}

TEST(FreeComponents, RefuseIsAFailedPreconditionNamingThePiece) {
  for (const char* method : {"arap", "laplacian", "lse"}) {
    auto X = move_sphere(method, "refuse", Eigen::Matrix3d::Identity(), {1, 0, 0});
    ASSERT_FALSE(X.is_ok()) << method;
    EXPECT_EQ(X.status().code(), ErrorCode::FailedPrecondition) << method;
    EXPECT_NE(X.status().message().find("42 vertices starting at vertex 42"), std::string::npos)
        << X.status().message();
  }
}

TEST(FreeComponents, ConstrainedPiecesAndTheCallersIdsAreUnchanged) {
  const TriangleMesh m = sphere_and_ball();
  auto model = prepare_model("arap", Mesh{m}, {});
  ASSERT_TRUE(model.is_ok());
  auto d = (*model)->factorize({0, 4});
  ASSERT_TRUE(d.is_ok()) << d.status().message();
  EXPECT_EQ((*d)->constrained(), (std::vector<int>{0, 4}));
  // Bad ids are the inner model's errors still.
  EXPECT_EQ((*model)->factorize({4, 0}).status().code(), ErrorCode::InvalidArgument);
  EXPECT_EQ((*model)->factorize({}).status().code(), ErrorCode::InvalidArgument);
  EXPECT_EQ((*model)->factorize({0, 200}).status().code(), ErrorCode::InvalidArgument);
}

}  // namespace
}  // namespace deform::testing
