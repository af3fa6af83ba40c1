// Tests of mean_value_coordinates (core/ffd/mvc.cpp) against oracles: partition of unity and
// linear precision at random points inside and outside every kind of cage, interpolation at
// the cage's vertices, edges and faces, uniqueness on a tetrahedron, continuity across a face,
// negativity inside a concave polygon, and the independent reference of ../shared/reference.
#include "ffd/mvc.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cstring>
#include <numbers>
#include <random>
#include <tuple>

#include "client/scenario.h"
#include "core/ffd/cage_test_util.h"
#include "io/mesh_io.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using namespace deform::testing;

Eigen::MatrixXd mvc(const Cage& cage, const Eigen::MatrixX3d& points, int threads = 1) {
  auto c = mean_value_coordinates(cage, points, threads);
  if (!c.is_ok()) {
    ADD_FAILURE() << c.status().to_string();
    return Eigen::MatrixXd::Zero(points.rows(), cage.point_count());
  }
  return std::move(c).value().W;
}

// max_i |sum_j W(i, j) - 1| and max_i |W(i, :) C - p_i| / diagonal of the cage.
std::pair<double, double> errors(const Cage& cage, const Eigen::MatrixXd& W,
                                 const Eigen::MatrixX3d& P) {
  const double unity = (W.rowwise().sum().array() - 1).abs().maxCoeff();
  const double linear =
      (W * cage.V - P).rowwise().norm().maxCoeff() / bounding_box(cage.V).diagonal();
  return {unity, linear};
}

struct NamedCage {
  const char* name;
  Cage cage;
};

std::vector<NamedCage> solid_cages() {
  return {{"tetrahedron", cage_of(tetrahedron_surface())},
          {"cube", cage_of(cube_surface())},
          {"subdivided box", cage_of(subdivided_box(3, {1, 2, 0.5}))},
          {"icosphere", cage_of(icosphere(1))},
          {"L prism (not convex)", cage_of(l_prism())}};
}

std::vector<Eigen::Vector2d> regular_polygon(int n, double radius) {
  std::vector<Eigen::Vector2d> p;
  for (int k = 0; k < n; ++k)
    p.emplace_back(radius * std::cos(2 * std::numbers::pi * k / n),
                   radius * std::sin(2 * std::numbers::pi * k / n));
  return p;
}

std::vector<NamedCage> planar_cages() {
  return {{"hexagon", cage_of(polygon_mesh(regular_polygon(6, 2)))},
          {"concave pentagon", cage_of(polygon_mesh({{0, 0}, {4, 0}, {4, 3}, {2, 1}, {0, 3}}))},
          {"rectangle with points along its sides",
           cage_of(polygon_mesh(
               {{0, 0}, {1, 0}, {2, 0}, {3, 0}, {3, 1}, {3, 2}, {2, 2}, {0, 2}, {0, 1}}))}};
}

// Points of a larger box around the cage that lie outside it.
Eigen::MatrixX3d exterior_points(const Cage& cage, int count, unsigned seed) {
  std::mt19937 rng{seed};
  const BoundingBox box = bounding_box(cage.V);
  const Eigen::Vector3d lo = box.min - (box.max - box.min), hi = box.max + (box.max - box.min);
  std::uniform_real_distribution<double> u(0, 1);
  Eigen::MatrixX3d P(count, 3);
  for (Eigen::Index got = 0; got < count;) {
    Eigen::RowVector3d x;
    for (int k = 0; k < 3; ++k) x(k) = lo(k) + u(rng) * (hi(k) - lo(k));
    if (cage.planar()) x(2) = cage.V(0, 2);
    if (!inside_cage(cage, Eigen::MatrixX3d(x))[0]) P.row(got++) = x;
  }
  return P;
}

TEST(Mvc, PartitionOfUnityAndLinearPrecision3d) {
  // Outside (up to a cage size away), the far side's weights cancel the near side's and small
  // distant triangles' terms cancel among themselves: a few hundred ulps.
  for (const NamedCage& c : solid_cages()) {
    for (const auto& [where, P, tolerance] :
         {std::tuple{"inside", interior_points(c.cage, 300, 1), 1e-13},
          std::tuple{"outside", exterior_points(c.cage, 300, 2), 2e-12}}) {
      const auto [unity, linear] = errors(c.cage, mvc(c.cage, P), P);
      EXPECT_LT(unity, 1e-13) << c.name << ", " << where << " (seeds 1, 2)";
      EXPECT_LT(linear, tolerance) << c.name << ", " << where << " (seeds 1, 2)";
    }
  }
}

TEST(Mvc, PartitionOfUnityAndLinearPrecision2d) {
  for (const NamedCage& c : planar_cages()) {
    for (const auto& [where, P] : {std::pair{"inside", interior_points(c.cage, 300, 3)},
                                   std::pair{"outside", exterior_points(c.cage, 300, 4)}}) {
      const auto [unity, linear] = errors(c.cage, mvc(c.cage, P), P);
      EXPECT_LT(unity, 1e-13) << c.name << ", " << where << " (seed 3/4)";
      EXPECT_LT(linear, 1e-13) << c.name << ", " << where << " (seed 3/4)";
    }
  }
}

TEST(Mvc, InterpolatesAtTheCageVertices) {
  for (const auto& cages : {solid_cages(), planar_cages()}) {
    for (const NamedCage& c : cages) {
      const Eigen::MatrixXd W = mvc(c.cage, c.cage.V);
      EXPECT_EQ(W, Eigen::MatrixXd::Identity(c.cage.point_count(), c.cage.point_count())) << c.name;
    }
  }
}

TEST(Mvc, OnACageTriangleItIsThatTrianglesBarycentricCoordinates) {
  std::mt19937 rng{5};
  std::uniform_real_distribution<double> u(0, 1);
  for (const NamedCage& c : solid_cages()) {
    for (int trial = 0; trial < 50; ++trial) {
      const Eigen::Index f = static_cast<Eigen::Index>(u(rng) * c.cage.F.rows());
      double b0 = u(rng), b1 = u(rng);
      if (trial % 5 == 0) b1 = 1 - b0;            // on an edge
      if (b0 + b1 > 1) b0 = 1 - b0, b1 = 1 - b1;  // uniform on the triangle
      const Eigen::Vector3d b(b0, b1, 1 - b0 - b1);
      Eigen::MatrixX3d x(1, 3);
      x.row(0) = b(0) * c.cage.V.row(c.cage.F(f, 0)) + b(1) * c.cage.V.row(c.cage.F(f, 1)) +
                 b(2) * c.cage.V.row(c.cage.F(f, 2));
      const Eigen::MatrixXd W = mvc(c.cage, x);
      Eigen::RowVectorXd expected = Eigen::RowVectorXd::Zero(c.cage.point_count());
      for (int k = 0; k < 3; ++k) expected(c.cage.F(f, k)) += b(k);
      EXPECT_LT((W.row(0) - expected).cwiseAbs().maxCoeff(), 1e-12)
          << c.name << ", triangle " << f << ", trial " << trial << " (seed 5)";
    }
  }
}

TEST(Mvc, ContinuousAcrossACageFace) {
  // Points over a face of the cube (inside and outside) converge to its barycentric
  // coordinates as they approach it, at a rate of the distance (times a logarithm).
  const Cage cube = cage_of(cube_surface());
  const Eigen::Vector3d on(0.3, 0.6, 1.0);  // on the top face z = 1
  Eigen::MatrixX3d at(1, 3);
  at.row(0) = on.transpose();
  const Eigen::RowVectorXd w0 = mvc(cube, at).row(0);
  for (double delta : {1e-3, 1e-5, 1e-7, 1e-9}) {
    Eigen::MatrixX3d P(2, 3);
    P.row(0) = (on - delta * Eigen::Vector3d::UnitZ()).transpose();
    P.row(1) = (on + delta * Eigen::Vector3d::UnitZ()).transpose();
    const Eigen::MatrixXd W = mvc(cube, P);
    const double bound = 5 * delta * (1 - std::log(delta));
    EXPECT_LT((W.row(0) - W.row(1)).cwiseAbs().maxCoeff(), bound) << "delta " << delta;
    EXPECT_LT((W.row(0) - w0).cwiseAbs().maxCoeff(), bound) << "delta " << delta;
  }
}

TEST(Mvc, ContinuousAcrossAPolygonEdge) {
  const Cage c = cage_of(polygon_mesh({{0, 0}, {4, 0}, {4, 3}, {2, 1}, {0, 3}}));
  const Eigen::Vector3d on(3, 2, 0);  // on the edge from (4, 3) to (2, 1)
  const Eigen::Vector3d normal = Eigen::Vector3d(1, -1, 0).normalized();
  for (double delta : {1e-4, 1e-7, 1e-9}) {
    Eigen::MatrixX3d P(2, 3);
    P.row(0) = (on - delta * normal).transpose();
    P.row(1) = (on + delta * normal).transpose();
    const Eigen::MatrixXd W = mvc(c, P);
    EXPECT_LT((W.row(0) - W.row(1)).cwiseAbs().maxCoeff(), 10 * delta * (1 - std::log(delta)))
        << "delta " << delta;
  }
}

TEST(Mvc, OnAPolygonEdgeItIsLinear) {
  for (const NamedCage& c : planar_cages()) {
    const std::size_t n = c.cage.polygon.size();
    for (std::size_t k = 0; k < n; ++k) {
      const int a = c.cage.polygon[k], b = c.cage.polygon[(k + 1) % n];
      const double t = 0.1 + 0.8 * static_cast<double>(k) / static_cast<double>(n);
      Eigen::MatrixX3d x(1, 3);
      x.row(0) = (1 - t) * c.cage.V.row(a) + t * c.cage.V.row(b);
      const Eigen::MatrixXd W = mvc(c.cage, x);
      Eigen::RowVectorXd expected = Eigen::RowVectorXd::Zero(c.cage.point_count());
      expected(a) = 1 - t;
      expected(b) = t;
      EXPECT_LT((W.row(0) - expected).cwiseAbs().maxCoeff(), 1e-13) << c.name << ", edge " << k;
    }
  }
}

TEST(Mvc, OnATetrahedronItIsBarycentric) {
  // Four points have one set of coordinates with partition of unity and linear precision: any
  // generalized barycentric coordinates reduce to them, inside the cage and outside.
  const Cage tet = cage_of(tetrahedron_surface());
  for (const auto& P : {interior_points(tet, 300, 6), exterior_points(tet, 300, 7)}) {
    const Eigen::MatrixXd W = mvc(tet, P);
    EXPECT_LT((W - tetrahedron_coordinates(tet.V, P)).cwiseAbs().maxCoeff(), 1e-12)
        << "(seeds 6, 7)";
  }
}

TEST(Mvc, NegativeInsideAConcavePolygon) {
  const Cage c = cage_of(polygon_mesh({{0, 0}, {4, 0}, {4, 3}, {2, 1}, {0, 3}}));
  const Eigen::MatrixXd W = mvc(c, interior_points(c, 2000, 8));
  EXPECT_LT(W.minCoeff(), -1e-3) << "(seed 8)";
  // ... and non-negative inside a convex one.
  const Cage hexagon = cage_of(polygon_mesh(regular_polygon(6, 2)));
  EXPECT_GE(mvc(hexagon, interior_points(hexagon, 2000, 9)).minCoeff(), 0) << "(seed 9)";
}

TEST(Mvc, KeepsPrecisionNearTheExtendedPlaneOfATriangle) {
  // Inside the L prism, the plane x = 1 of the inner wall's triangles runs through the
  // interior, and beside the cube the planes of its faces run outside: points at tiny
  // distances from such a plane, outside its triangles, are where the paper's formula cancels
  // most (1e-10 of the diagonal at 1e-5 from the plane).
  for (const auto& [name, mesh] : {std::pair{"L prism", l_prism()}, {"cube", cube_surface()}}) {
    const Cage c = cage_of(mesh);
    std::vector<Eigen::RowVector3d> points;
    for (double delta : {0.0, 1e-15, 1e-12, 1e-10, 1e-9, 1e-8, 3e-8, 1e-7, 1e-6, 1e-4, 1e-2}) {
      for (double side : {-1.0, 1.0}) {
        points.emplace_back(1 + side * delta, 0.5, 0.5);   // the L's inner wall / the cube's face
        points.emplace_back(1.5, 1 + side * delta, 0.3);   // the L's inner wall, its other side
        points.emplace_back(1.7, 0.4, 1 + side * delta);   // the cube's top plane, beside it
        points.emplace_back(-0.3, 0.8 + side * delta, 0);  // the bottom plane
      }
    }
    Eigen::MatrixX3d P(static_cast<Eigen::Index>(points.size()), 3);
    for (std::size_t i = 0; i < points.size(); ++i) P.row(static_cast<Eigen::Index>(i)) = points[i];
    const auto [unity, linear] = errors(c, mvc(c, P), P);
    EXPECT_LT(unity, 1e-13) << name;
    EXPECT_LT(linear, 1e-13) << name;
  }
}

TEST(Mvc, SameWeightsOnAnyNumberOfThreads) {
  const Cage c = cage_of(subdivided_box(2, {1, 1, 1}));
  const Eigen::MatrixX3d P = interior_points(c, 1000, 10);
  EXPECT_EQ(mvc(c, P, 1), mvc(c, P, 2));
  EXPECT_EQ(mvc(c, P, 1), mvc(c, P, 0));
}

TEST(Mvc, FiguresAndErrors) {
  const Cage c = cage_of(cube_surface());
  Eigen::MatrixX3d P = interior_points(c, 10, 11);
  auto r = mean_value_coordinates(c, P);
  ASSERT_TRUE(r.is_ok());
  EXPECT_LT(r->figures.at("linear_precision_error"), 1e-13);
  EXPECT_LT(r->figures.at("partition_of_unity_error"), 1e-13);
  P(3, 1) = std::numeric_limits<double>::infinity();
  auto bad = mean_value_coordinates(c, P);
  EXPECT_EQ(bad.status().code(), ErrorCode::InvalidArgument);
  EXPECT_THAT(bad.status().message(), ::testing::HasSubstr("point 3"));
}

// The reference of ../shared/reference/README.md: the armadillo in its 98-point box cage, the
// last frame of armadillo-cage-bend (frames applied in order) deformed through X = W C.
TEST(Mvc, MatchesTheArmadilloCageReference) {
  DEFORM_REQUIRE_SHARED("scenarios/armadillo-cage-bend.json");
  DEFORM_REQUIRE_SHARED("reference/armadillo-cage-bend.mvc.f64");
  auto scenario = load_scenario(shared_path("scenarios/armadillo-cage-bend.json"));
  ASSERT_TRUE(scenario.is_ok()) << scenario.status().to_string();
  auto mesh = load_scenario_mesh(*scenario);
  ASSERT_TRUE(mesh.is_ok()) << mesh.status().to_string();
  auto cage_mesh = read_mesh_file(shared_path("meshes/cages/armadillo-box-cage.obj"));
  ASSERT_TRUE(cage_mesh.is_ok()) << cage_mesh.status().to_string();
  const Cage cage = cage_of(std::get<TriangleMesh>(*cage_mesh));
  const Eigen::MatrixX3d& P = positions(*mesh);

  auto groups = GroupSet::create(scenario->groups, cage.point_count());
  ASSERT_TRUE(groups.is_ok()) << groups.status().to_string();
  Eigen::MatrixX3d targets = groups->rest_targets(cage.V);
  for (int k = 0; k < static_cast<int>(scenario->frames.size()); ++k)
    ASSERT_TRUE(apply_frame(*scenario, k, *groups, cage.V, targets).is_ok());
  Eigen::MatrixX3d C = cage.V;
  for (std::size_t k = 0; k < groups->constrained().size(); ++k)
    C.row(groups->constrained()[k]) = targets.row(static_cast<Eigen::Index>(k));

  const Eigen::MatrixXd W = mvc(cage, P, 0);
  const Eigen::MatrixX3d X = W * C;
  const std::string bytes = read_file(shared_path("reference/armadillo-cage-bend.mvc.f64"));
  ASSERT_EQ(bytes.size(), static_cast<std::size_t>(P.size()) * sizeof(double));
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> R(P.rows(), 3);
  std::memcpy(R.data(), bytes.data(), bytes.size());
  const double diagonal = bounding_box(P).diagonal();
  const double difference = (X - R).rowwise().norm().maxCoeff() / diagonal;
  std::cout << "[ oracle   ] armadillo-cage-bend: max |X - reference| / diagonal = " << difference
            << "\n";
  EXPECT_LT(difference, 1e-9);
  EXPECT_GT(W.minCoeff(), 0);  // the box cage is convex
  EXPECT_LT(errors(cage, W, P).second, 1e-13);
}

}  // namespace
}  // namespace deform
