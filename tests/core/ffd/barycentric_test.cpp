// Piecewise-linear (barycentric) cage coordinates (core/ffd/barycentric): exact linear precision
// and partition of unity, non-negative, at most 3 (2-D) or 4 (3-D) weights per point,
// interpolation at the cage's vertices, continuity across elements, concave and collinear
// polygons, and the errors (points outside, a cage star-shaped from none of its vertices).
#include "ffd/barycentric.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "core/ffd/cage_fixtures.h"

namespace deform {
namespace {

using testing::NamedCage;

std::vector<NamedCage> all_cages() {
  std::vector<NamedCage> cages = testing::cages_3d();
  for (NamedCage& c : testing::cages_2d()) cages.push_back(std::move(c));
  return cages;
}

Coordinates coordinates(const Cage& cage, const Eigen::MatrixX3d& points, int threads = 0) {
  auto c = barycentric_coordinates(cage, points, threads);
  EXPECT_TRUE(c.is_ok()) << c.status().to_string();
  return c.is_ok() ? std::move(c).value() : Coordinates{};
}

TEST(Barycentric, LinearPrecisionAndPartitionOfUnityAreExact) {
  for (const NamedCage& nc : all_cages()) {
    const Eigen::MatrixX3d points = testing::interior_points(nc.cage, 2000, 1, 0.0);
    const Coordinates c = coordinates(nc.cage, points);
    ASSERT_EQ(c.W.rows(), points.rows()) << nc.name;
    ASSERT_EQ(c.W.cols(), nc.cage.V.rows()) << nc.name;
    const CoordinateErrors e =
        coordinate_errors(c.W, points, nc.cage.V, testing::cage_diagonal(nc.cage));
    EXPECT_LT(e.linear_precision, 1e-14) << nc.name;
    EXPECT_LT(e.partition_of_unity, 1e-14) << nc.name;
  }
}

TEST(Barycentric, NonNegativeWithAtMostOneElementsCornersPerPoint) {
  for (const NamedCage& nc : all_cages()) {
    const Eigen::MatrixX3d points = testing::interior_points(nc.cage, 2000, 2, 0.0);
    const Coordinates c = coordinates(nc.cage, points);
    EXPECT_GE(c.W.minCoeff(), 0.0) << nc.name;
    const int corners = nc.cage.planar() ? 3 : 4;
    for (Eigen::Index i = 0; i < c.W.rows(); ++i) {
      ASSERT_LE((c.W.row(i).array() != 0).count(), corners) << nc.name << " point " << i;
    }
  }
}

TEST(Barycentric, InterpolatesAtTheCageVertices) {
  for (const NamedCage& nc : all_cages()) {
    const Coordinates c = coordinates(nc.cage, nc.cage.V);
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(nc.cage.V.rows(), nc.cage.V.rows());
    EXPECT_LT((c.W - I).cwiseAbs().maxCoeff(), 1e-12) << nc.name;
  }
}

// Along straight walks through the cage in small steps the weights change by at most their
// largest gradient times the step: a jump across an element face (a non-conforming
// decomposition, or a point located in the wrong element) would show as a far larger change.
TEST(Barycentric, ContinuousAcrossElementFaces) {
  constexpr int kSteps = 4000;
  for (const NamedCage& nc : all_cages()) {
    const Eigen::MatrixX3d ends = testing::interior_points(nc.cage, 40, 3, 0.0);
    double worst = 0;
    int walks = 0;
    for (int w = 0; w + 1 < ends.rows(); w += 2) {
      Eigen::MatrixX3d path(kSteps + 1, 3);
      for (int s = 0; s <= kSteps; ++s)
        path.row(s) = ends.row(w) + (ends.row(w + 1) - ends.row(w)) * (double(s) / kSteps);
      const std::vector<char> inside = inside_cage(nc.cage, path);
      if (std::find(inside.begin(), inside.end(), 0) != inside.end()) continue;  // leaves it
      ++walks;
      const Coordinates c = coordinates(nc.cage, path);
      const double step = (ends.row(w + 1) - ends.row(w)).norm() / kSteps;
      for (int s = 0; s < kSteps; ++s) {
        const double change = (c.W.row(s + 1) - c.W.row(s)).cwiseAbs().maxCoeff();
        worst = std::max(worst, change / step * testing::cage_diagonal(nc.cage));
      }
    }
    EXPECT_GT(walks, 3) << nc.name;
    // Gradients of these elements' coordinates are at most ~10 / diagonal; a jump of 1e-2 in
    // one step would be 1e-2 / step ~ 1e4 here.
    EXPECT_LT(worst, 100) << nc.name;
  }
}

TEST(Barycentric, ConcavePolygonIsTriangulatedInside) {
  const Cage cage = testing::concave_polygon_cage();
  // Points in the notches' reach: a triangle outside the polygon (a wrong ear) would hold some
  // of them and so leave others in no triangle or with a negative weight.
  Eigen::MatrixX3d points(4, 3);
  points << 2.0, 2.8, 0,  // the middle spike
      3.8, 2.6, 0,        // the right spike
      0.1, 2.7, 0,        // the left spike
      1.6, 1.05, 0;       // below the notch between the left and middle spikes
  const Coordinates c = coordinates(cage, points);
  EXPECT_GE(c.W.minCoeff(), 0.0);
  EXPECT_LT(coordinate_errors(c.W, points, cage.V, 5).linear_precision, 1e-15);
}

// The reflex vertex (1, 1) lies on the segment between the neighbours of the convex vertex
// (0, 0): clipping that "ear" would leave it on a triangle's side (a T-junction, and then a
// degenerate remainder); the ear test treats it as blocking.
TEST(Barycentric, VertexOnACandidateDiagonalBlocksTheEar) {
  const Cage cage = testing::polygon_cage({{0, 0}, {2, 0}, {2, 3}, {1, 1}, {0, 2}});
  const Eigen::MatrixX3d points = testing::interior_points(cage, 500, 8, 0.0);
  const Coordinates c = coordinates(cage, points);
  EXPECT_EQ(c.figures.at("elements"), 3);
  EXPECT_GE(c.W.minCoeff(), 0.0);
  EXPECT_LT(coordinate_errors(c.W, points, cage.V, testing::cage_diagonal(cage)).linear_precision,
            1e-14);
  const Coordinates at_vertices = coordinates(cage, cage.V);
  EXPECT_LT((at_vertices.W - Eigen::MatrixXd::Identity(5, 5)).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Barycentric, StarShapedFromALaterVertex) {
  // Vertex 0 of the L prism does not see the whole L; another vertex does.
  const Cage cage = testing::l_prism_cage();
  const Eigen::MatrixX3d points = testing::interior_points(cage, 500, 4, 0.0);
  const Coordinates c = coordinates(cage, points);
  EXPECT_LT(coordinate_errors(c.W, points, cage.V, testing::cage_diagonal(cage)).linear_precision,
            1e-14);
  EXPECT_GT(c.figures.at("elements"), 0);
}

TEST(Barycentric, RefusesACageStarShapedFromNoVertex) {
  const Cage cage = testing::u_prism_cage();
  const Eigen::MatrixX3d points = testing::interior_points(cage, 10, 5, 0.0);
  auto c = barycentric_coordinates(cage, points);
  ASSERT_FALSE(c.is_ok());
  EXPECT_EQ(c.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(c.status().message().find("not star-shaped from any of its vertices"),
            std::string::npos)
      << c.status().message();
}

TEST(Barycentric, RefusesPointsOutsideTheCage) {
  for (const NamedCage& nc : all_cages()) {
    Eigen::MatrixX3d points = testing::interior_points(nc.cage, 5, 6, 0.0);
    points.row(3) = bounding_box(nc.cage.V).max.transpose() + Eigen::RowVector3d(1, 1, 0);
    auto c = barycentric_coordinates(nc.cage, points);
    ASSERT_FALSE(c.is_ok()) << nc.name;
    EXPECT_EQ(c.status().code(), ErrorCode::InvalidArgument) << nc.name;
    EXPECT_NE(c.status().message().find("vertex 3 of the mesh"), std::string::npos)
        << c.status().message();
  }
}

TEST(Barycentric, TheSameWeightsWithAnyThreadCount) {
  const Cage cage = testing::octahedron_cage();
  const Eigen::MatrixX3d points = testing::interior_points(cage, 3000, 7, 0.0);
  EXPECT_EQ(coordinates(cage, points, 1).W, coordinates(cage, points, 3).W);
}

TEST(Barycentric, ArmadilloInItsBoxCage) {
  DEFORM_REQUIRE_SHARED("meshes/armadillo.obj");
  const Cage cage = testing::armadillo_box_cage();
  const Eigen::MatrixX3d points = testing::armadillo_vertices();
  ASSERT_EQ(cage.V.rows(), 98);
  ASSERT_EQ(points.rows(), 43243);
  const Coordinates c = coordinates(cage, points);
  const CoordinateErrors e = coordinate_errors(c.W, points, cage.V, testing::cage_diagonal(cage));
  EXPECT_LT(e.linear_precision, 1e-14);
  EXPECT_LT(e.partition_of_unity, 1e-14);
  EXPECT_GE(c.W.minCoeff(), 0.0);
}

}  // namespace
}  // namespace deform
