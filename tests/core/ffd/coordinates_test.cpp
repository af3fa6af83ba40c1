// The coordinates model shared by the free-form methods (core/ffd/coordinates.h), on synthetic
// weights: its solves against the dense product written out, rest reproduced bit for bit, the
// incremental path against the full one, constraint sets and argument errors.
#include "ffd/coordinates.h"

#include <gtest/gtest.h>

#include <random>

#include "linalg/worker_pool.h"

namespace deform {
namespace {

struct Fixture {
  Eigen::MatrixX3d rest;      // #V x 3
  Eigen::MatrixX3d controls;  // #C x 3
  Eigen::MatrixXd W;          // #V x #C
};

// Random weights with rows summing to one; the mesh is their image of the control points plus
// a small offset (so that W C_rest differs from the rest mesh, as a discretized coordinate
// type's would).
Fixture fixture(int vertices, int controls, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Fixture f;
  f.controls.resize(controls, 3);
  for (Eigen::Index i = 0; i < f.controls.size(); ++i) f.controls.data()[i] = 4 * u(rng) - 2;
  f.W.resize(vertices, controls);
  for (Eigen::Index i = 0; i < f.W.size(); ++i) f.W.data()[i] = u(rng);
  for (Eigen::Index i = 0; i < vertices; ++i) f.W.row(i) /= f.W.row(i).sum();
  f.rest = f.W * f.controls;
  for (Eigen::Index i = 0; i < f.rest.size(); ++i) f.rest.data()[i] += 1e-3 * (u(rng) - 0.5);
  return f;
}

std::unique_ptr<Model> model_of(const Fixture& f) {
  Coordinates c;
  c.W = f.W;
  c.figures["linear_precision_error"] = 0.5;
  auto m = make_coordinates_model("test", ControlKind::Cage, f.rest, f.controls, std::move(c));
  EXPECT_TRUE(m.is_ok()) << m.status().to_string();
  return std::move(m).value();
}

// The oracle: P + W (C - C_rest), with C the rest controls and the constrained rows moved.
Eigen::MatrixX3d expected(const Fixture& f, const std::vector<int>& constrained,
                          const Eigen::MatrixX3d& targets) {
  Eigen::MatrixX3d C = f.controls;
  for (std::size_t k = 0; k < constrained.size(); ++k)
    C.row(constrained[k]) = targets.row(static_cast<Eigen::Index>(k));
  return f.rest + f.W * (C - f.controls);
}

Eigen::MatrixX3d rest_targets(const Fixture& f, const std::vector<int>& constrained) {
  Eigen::MatrixX3d t(static_cast<Eigen::Index>(constrained.size()), 3);
  for (std::size_t k = 0; k < constrained.size(); ++k)
    t.row(static_cast<Eigen::Index>(k)) = f.controls.row(constrained[k]);
  return t;
}

TEST(Coordinates, ModelReportsItsControlStructure) {
  const Fixture f = fixture(50, 7, 1);
  auto m = model_of(f);
  EXPECT_EQ(m->control_kind(), ControlKind::Cage);
  EXPECT_EQ(m->control_count(), 7);
  EXPECT_EQ(m->vertex_count(), 50);
  ASSERT_NE(m->control_rest(), nullptr);
  EXPECT_EQ(*m->control_rest(), f.controls);
  const auto figures = m->precompute_figures();
  EXPECT_EQ(figures.at("linear_precision_error"), 0.5);
  EXPECT_EQ(figures.at("weights_bytes"), 8.0 * 50 * 7);
  // Measured by the method (kept), or by the model: the fixture's 1e-3 offsets from W C_rest.
  Coordinates unmeasured;
  unmeasured.W = f.W;
  auto m2 = make_coordinates_model("t", ControlKind::Cage, f.rest, f.controls, unmeasured);
  ASSERT_TRUE(m2.is_ok());
  const double lp = (*m2)->precompute_figures().at("linear_precision_error");
  EXPECT_GT(lp, 1e-6);
  EXPECT_LT(lp, 1e-2);
  EXPECT_LT((*m2)->precompute_figures().at("partition_of_unity_error"), 1e-14);
  EXPECT_GE(m->memory_bytes(), std::size_t{8} * 50 * 7);
}

TEST(Coordinates, ControlsAtRestGiveTheMeshBackBitForBit) {
  const Fixture f = fixture(300, 9, 2);
  auto m = model_of(f);
  const std::vector<int> constrained{0, 3, 8};
  auto d = m->factorize(constrained);
  ASSERT_TRUE(d.is_ok());
  auto state = (*d)->make_state();
  Eigen::MatrixX3d X = Eigen::MatrixX3d::Zero(300, 3);
  auto r = (*d)->solve(rest_targets(f, constrained), X, {}, *state);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(X, f.rest);  // exact, although W C_rest is not the mesh
  EXPECT_EQ(r->stop_reason, StopReason::Direct);
  EXPECT_EQ(r->iterations, 1);
  EXPECT_TRUE(r->converged);
}

TEST(Coordinates, SolveIsTheProductWithTheMovedControls) {
  const Fixture f = fixture(5000, 12, 3);
  auto m = model_of(f);
  const std::vector<int> constrained{1, 2, 5, 11};
  auto d = m->factorize(constrained);
  ASSERT_TRUE(d.is_ok());
  auto state = (*d)->make_state();
  std::mt19937 rng(4);
  std::normal_distribution<double> n(0.0, 0.3);
  Eigen::MatrixX3d X = f.rest;
  for (int frame = 0; frame < 6; ++frame) {
    Eigen::MatrixX3d t = rest_targets(f, constrained);
    for (Eigen::Index i = 0; i < t.size(); ++i) t.data()[i] += n(rng);
    auto r = (*d)->solve(t, X, {}, *state);
    ASSERT_TRUE(r.is_ok());
    EXPECT_LT((X - expected(f, constrained, t)).cwiseAbs().maxCoeff(), 1e-12) << frame;
  }
}

TEST(Coordinates, ChangedColumnsAloneMatchTheFullProduct) {
  // Frame 1 moves four points; frame 2 moves one of them again: the state adds that column's
  // change to its previous result (fewer changed than moved), which must equal the product.
  const Fixture f = fixture(3000, 10, 5);
  auto m = model_of(f);
  const std::vector<int> constrained{0, 1, 2, 3, 4, 5};
  auto d = m->factorize(constrained);
  ASSERT_TRUE(d.is_ok());
  auto state = (*d)->make_state();
  Eigen::MatrixX3d t = rest_targets(f, constrained);
  for (int k = 0; k < 4; ++k) t.row(k) += Eigen::RowVector3d(0.1 * k, -0.2, 0.05);
  Eigen::MatrixX3d X = f.rest;
  ASSERT_TRUE((*d)->solve(t, X, {}, *state).is_ok());
  t.row(2) += Eigen::RowVector3d(0.3, 0.3, -0.1);
  ASSERT_TRUE((*d)->solve(t, X, {}, *state).is_ok());
  EXPECT_LT((X - expected(f, constrained, t)).cwiseAbs().maxCoeff(), 1e-12);
  // Back to rest: the full path again, exact.
  ASSERT_TRUE((*d)->solve(rest_targets(f, constrained), X, {}, *state).is_ok());
  EXPECT_EQ(X, f.rest);
}

TEST(Coordinates, UnconstrainedControlsStayAtRest) {
  const Fixture f = fixture(400, 6, 6);
  auto m = model_of(f);
  auto d = m->factorize({2});
  ASSERT_TRUE(d.is_ok());
  auto state = (*d)->make_state();
  Eigen::MatrixX3d t(1, 3);
  t << 5, 5, 5;
  Eigen::MatrixX3d X = f.rest;
  ASSERT_TRUE((*d)->solve(t, X, {}, *state).is_ok());
  // Only column 2 contributes.
  const Eigen::MatrixX3d want = f.rest + f.W.col(2) * (t.row(0) - f.controls.row(2));
  EXPECT_LT((X - want).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Coordinates, AnyConstraintSetIsValidEvenNone) {
  const Fixture f = fixture(20, 4, 7);
  auto m = model_of(f);
  auto none = m->factorize({});
  ASSERT_TRUE(none.is_ok());
  auto state = (*none)->make_state();
  Eigen::MatrixX3d X = Eigen::MatrixX3d::Zero(20, 3);
  ASSERT_TRUE((*none)->solve(Eigen::MatrixX3d(0, 3), X, {}, *state).is_ok());
  EXPECT_EQ(X, f.rest);
  EXPECT_TRUE(m->factorize({0, 1, 2, 3}).is_ok());
}

TEST(Coordinates, FactorizeRefusesBadIds) {
  const Fixture f = fixture(20, 4, 8);
  auto m = model_of(f);
  auto out = m->factorize({1, 4});
  ASSERT_FALSE(out.is_ok());
  EXPECT_NE(out.status().message().find("control point 4 is out of range"), std::string::npos);
  auto unsorted = m->factorize({2, 1});
  ASSERT_FALSE(unsorted.is_ok());
  EXPECT_NE(unsorted.status().message().find("sorted"), std::string::npos);
  EXPECT_FALSE(m->factorize({1, 1}).is_ok());
  EXPECT_FALSE(m->factorize({-1}).is_ok());
}

TEST(Coordinates, SolveRefusesBadArguments) {
  const Fixture f = fixture(20, 4, 9);
  auto m = model_of(f);
  auto d = m->factorize({0, 3});
  ASSERT_TRUE(d.is_ok());
  auto state = (*d)->make_state();
  Eigen::MatrixX3d X = f.rest;
  EXPECT_EQ((*d)->solve(Eigen::MatrixX3d::Zero(1, 3), X, {}, *state).status().code(),
            ErrorCode::InvalidArgument);
  Eigen::MatrixX3d t = rest_targets(f, {0, 3});
  t(1, 2) = std::numeric_limits<double>::quiet_NaN();
  auto nan = (*d)->solve(t, X, {}, *state);
  ASSERT_FALSE(nan.is_ok());
  EXPECT_NE(nan.status().message().find("control point 3"), std::string::npos);
  Eigen::MatrixX3d short_x = Eigen::MatrixX3d::Zero(3, 3);
  EXPECT_FALSE((*d)->solve(rest_targets(f, {0, 3}), short_x, {}, *state).is_ok());
  auto other = m->factorize({0});
  auto foreign = (*other)->make_state();
  EXPECT_FALSE((*d)->solve(rest_targets(f, {0, 3}), X, {}, *foreign).is_ok());
}

TEST(Coordinates, MakeModelChecksShapesAndFiniteness) {
  const Fixture f = fixture(10, 3, 10);
  Coordinates wrong;
  wrong.W = Eigen::MatrixXd::Zero(10, 4);
  EXPECT_EQ(
      make_coordinates_model("t", ControlKind::Cage, f.rest, f.controls, wrong).status().code(),
      ErrorCode::InvalidArgument);
  Coordinates nan;
  nan.W = f.W;
  nan.W(7, 1) = std::numeric_limits<double>::infinity();
  auto r = make_coordinates_model("t", ControlKind::Cage, f.rest, f.controls, nan);
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("vertex 7"), std::string::npos);
}

TEST(Coordinates, PooledAndSerialSolvesAgreeExactly) {
  const Fixture f = fixture(20000, 8, 11);
  auto m = model_of(f);
  const std::vector<int> constrained{0, 2, 4, 6};
  auto d = m->factorize(constrained);
  ASSERT_TRUE(d.is_ok());
  Eigen::MatrixX3d t = rest_targets(f, constrained);
  t.array() += 0.25;
  auto serial_state = (*d)->make_state();
  Eigen::MatrixX3d serial = f.rest;
  SolveOptions one;
  one.threads = 1;
  ASSERT_TRUE((*d)->solve(t, serial, one, *serial_state).is_ok());
  WorkerPool pool(2);
  SolveOptions lent;
  lent.pool = &pool;
  auto pooled_state = (*d)->make_state();
  Eigen::MatrixX3d pooled = f.rest;
  ASSERT_TRUE((*d)->solve(t, pooled, lent, *pooled_state).is_ok());
  EXPECT_EQ(serial, pooled);
}

TEST(Coordinates, ErrorsMeasureLinearPrecisionAndPartitionOfUnity) {
  const Fixture f = fixture(100, 5, 12);
  const CoordinateErrors exact = coordinate_errors(f.W, f.W * f.controls, f.controls, 2.0);
  EXPECT_LT(exact.linear_precision, 1e-15);
  EXPECT_LT(exact.partition_of_unity, 1e-14);
  Eigen::MatrixXd off = f.W;
  off(3, 0) += 0.1;
  const CoordinateErrors e = coordinate_errors(off, f.W * f.controls, f.controls, 2.0);
  EXPECT_NEAR(e.partition_of_unity, 0.1, 1e-12);
  EXPECT_NEAR(e.linear_precision, 0.1 * f.controls.row(0).norm() / 2.0, 1e-12);
}

}  // namespace
}  // namespace deform
