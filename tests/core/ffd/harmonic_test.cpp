// Harmonic coordinates on a grid (core/ffd/harmonic): partition of unity to rounding,
// non-negative, linear precision within the reported figure and converging with the resolution
// (exact away from the cage), interpolation at cage vertices, 2-D and 3-D cages, the grid's
// inside classification against inside_cage, and the errors (resolution range, grid size,
// points outside).
#include "ffd/harmonic.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <iostream>

#include "common/index.h"
#include "common/timing.h"
#include "core/ffd/cage_fixtures.h"

namespace deform {
namespace {

using testing::NamedCage;

std::vector<NamedCage> all_cages() {
  std::vector<NamedCage> cages = testing::cages_3d();
  for (NamedCage& c : testing::cages_2d()) cages.push_back(std::move(c));
  return cages;
}

Coordinates coordinates(const Cage& cage, const Eigen::MatrixX3d& points, int resolution,
                        int threads = 0) {
  HarmonicOptions o;
  o.resolution = resolution;
  o.threads = threads;
  auto c = harmonic_coordinates(cage, points, o);
  EXPECT_TRUE(c.is_ok()) << c.status().to_string();
  return c.is_ok() ? std::move(c).value() : Coordinates{};
}

TEST(Harmonic, PartitionOfUnityAndNonNegative) {
  for (const NamedCage& nc : all_cages()) {
    const Eigen::MatrixX3d points = testing::interior_points(nc.cage, 1000, 1, 0.0);
    const Coordinates c = coordinates(nc.cage, points, 16);
    ASSERT_EQ(c.W.rows(), points.rows()) << nc.name;
    ASSERT_EQ(c.W.cols(), nc.cage.V.rows()) << nc.name;
    const CoordinateErrors e =
        coordinate_errors(c.W, points, nc.cage.V, testing::cage_diagonal(nc.cage));
    EXPECT_LT(e.partition_of_unity, 1e-12) << nc.name;
    EXPECT_GE(c.W.minCoeff(), -1e-12) << nc.name;
    EXPECT_LE(c.W.maxCoeff(), 1 + 1e-12) << nc.name;
    EXPECT_EQ(c.figures.at("partition_of_unity_error"), e.partition_of_unity) << nc.name;
    EXPECT_EQ(c.figures.at("crossing_fallbacks"), 0) << nc.name;
  }
}

// Cages with faces slanted to the grid: first order in the cell size (the cells that the cage
// cuts), so each doubling of the resolution about halves the figure.
TEST(Harmonic, LinearPrecisionIsTheReportedFigureAndConverges) {
  const std::vector<NamedCage> slanted = {{"octahedron", testing::octahedron_cage()},
                                          {"tetrahedron", testing::tetrahedron_cage()},
                                          {"concave", testing::concave_polygon_cage()}};
  for (const NamedCage& nc : slanted) {
    const Eigen::MatrixX3d points = testing::interior_points(nc.cage, 1000, 2, 0.0);
    double previous = INFINITY;
    for (int resolution : {8, 16, 32}) {
      const Coordinates c = coordinates(nc.cage, points, resolution);
      const double figure = c.figures.at("linear_precision_error");
      const CoordinateErrors e =
          coordinate_errors(c.W, points, nc.cage.V, testing::cage_diagonal(nc.cage));
      EXPECT_EQ(e.linear_precision, figure) << nc.name << " at " << resolution;
      EXPECT_LT(figure, 0.75 * previous) << nc.name << " at " << resolution;
      EXPECT_LT(figure, 0.2 / resolution) << nc.name << " at " << resolution;
      EXPECT_EQ(c.figures.at("resolution"), resolution);
      previous = figure;
    }
  }
}

// The Shortley-Weller stencil is exact for linear functions, so the grid values reproduce
// positions wherever a point's cell has no corner outside the cage: everywhere for cages whose
// faces lie on grid planes, and deeper inside than a cell's diagonal for the others.
TEST(Harmonic, LinearPrecisionIsExactAwayFromTheCage) {
  for (const NamedCage& nc : {NamedCage{"cube", testing::cube_cage()},
                              {"l-prism", testing::l_prism_cage()},
                              {"square", testing::square_cage()},
                              {"collinear-square", testing::collinear_square_cage()}}) {
    const Eigen::MatrixX3d points = testing::interior_points(nc.cage, 1000, 3, 0.0);
    for (int resolution : {8, 16, 32}) {
      const Coordinates c = coordinates(nc.cage, points, resolution);
      EXPECT_LT(c.figures.at("linear_precision_error"), 1e-12) << nc.name << " at " << resolution;
    }
  }
  // The octahedron |x| + |y| + |z| <= 1 at resolution 16 (h = 1/8): points whose distance to
  // its faces, (1 - |x|_1) / sqrt(3), exceeds a cell's diagonal sqrt(3) h.
  const Cage octahedron = testing::octahedron_cage();
  const Eigen::MatrixX3d all = testing::interior_points(octahedron, 4000, 4, 0.0);
  std::vector<Eigen::Index> deep;
  for (Eigen::Index i = 0; i < all.rows(); ++i)
    if (all.row(i).cwiseAbs().sum() < 1 - 3.0 / 8 - 1e-9) deep.push_back(i);
  ASSERT_GT(deep.size(), 50u);
  Eigen::MatrixX3d points(to_index(deep.size()), 3);
  for (std::size_t k = 0; k < deep.size(); ++k) points.row(to_index(k)) = all.row(deep[k]);
  EXPECT_LT(coordinates(octahedron, points, 16).figures.at("linear_precision_error"), 1e-12);
}

Cage rotated(Cage cage) {
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized())).toRotationMatrix();
  cage.V = cage.V * R.transpose();
  return cage;
}

// At a cage vertex the weights are the Kronecker delta: exactly where the vertex is a grid node
// (fixed to its own hat functions), to first order in h at a convex vertex off the grid, and
// more slowly at a reflex vertex, where the exact coordinate has a singular gradient
// (1 - h_j ~ r^(pi / angle), exponent ~0.6 for the concave polygon's notches).
TEST(Harmonic, InterpolatesAtTheCageVertices) {
  std::vector<NamedCage> cages = all_cages();
  cages.push_back({"rotated-octahedron", rotated(testing::octahedron_cage())});
  cages.push_back({"rotated-cube", rotated(testing::cube_cage())});
  for (const NamedCage& nc : cages) {
    const int n = static_cast<int>(nc.cage.V.rows());
    for (int resolution : {8, 16, 32}) {
      const Coordinates c = coordinates(nc.cage, nc.cage.V, resolution);
      const double error = (c.W - Eigen::MatrixXd::Identity(n, n)).cwiseAbs().maxCoeff();
      if (nc.name.rfind("rotated", 0) == 0) {
        EXPECT_LT(error, 1.0 / resolution) << nc.name << " at " << resolution;
      } else if (nc.name == "concave") {
        EXPECT_LT(error, 2.0 / std::sqrt(resolution)) << nc.name << " at " << resolution;
      } else {  // every vertex on a grid node
        EXPECT_LT(error, 1e-12) << nc.name << " at " << resolution;
      }
    }
  }
}

// The grid as harmonic.h lays it out, classified point by point with inside_cage: the flood
// fill from the nodes near the cage must agree on every node.
TEST(Harmonic, InteriorNodesAreThoseInsideTheCage) {
  const std::vector<NamedCage> cages = {{"l-prism", testing::l_prism_cage()},
                                        {"octahedron", testing::octahedron_cage()},
                                        {"tetrahedron", testing::tetrahedron_cage()},
                                        {"concave", testing::concave_polygon_cage()}};
  for (const NamedCage& nc : cages) {
    for (int resolution : {9, 12}) {
      const BoundingBox box = bounding_box(nc.cage.V);
      const int dims = nc.cage.planar() ? 2 : 3;
      const Eigen::Vector3d extent = box.max - box.min;
      const double h = extent.head(dims).maxCoeff() / resolution;
      std::array<int, 3> n{1, 1, 1};
      Eigen::Vector3d origin = box.min;
      for (int a = 0; a < dims; ++a) {
        const int cells = std::max(1, static_cast<int>(std::ceil(extent[a] / h - 1e-9)));
        n[a] = cells + 3;
        origin[a] = 0.5 * (box.min[a] + box.max[a]) - 0.5 * (cells + 2) * h;
      }
      Eigen::MatrixX3d nodes(n[0] * n[1] * n[2], 3);
      for (int k = 0; k < n[2]; ++k)
        for (int j = 0; j < n[1]; ++j)
          for (int i = 0; i < n[0]; ++i)
            nodes.row(i + n[0] * (j + n[1] * k)) =
                (origin + h * Eigen::Vector3d(i, j, k)).transpose();
      const std::vector<char> inside = inside_cage(nc.cage, nodes);
      const Eigen::MatrixX3d points = testing::interior_points(nc.cage, 10, 5, 0.0);
      const Coordinates c = coordinates(nc.cage, points, resolution);
      EXPECT_EQ(c.figures.at("grid_nodes"), nodes.rows()) << nc.name << " at " << resolution;
      EXPECT_EQ(c.figures.at("interior_nodes"), std::count(inside.begin(), inside.end(), 1))
          << nc.name << " at " << resolution;
    }
  }
}

TEST(Harmonic, TheSameWeightsWithAnyThreadCount) {
  const Cage cage = testing::l_prism_cage();
  const Eigen::MatrixX3d points = testing::interior_points(cage, 2000, 6, 0.0);
  EXPECT_EQ(coordinates(cage, points, 16, 1).W, coordinates(cage, points, 16, 3).W);
}

TEST(Harmonic, RefusesResolutionsOutOfRange) {
  const Cage cage = testing::cube_cage();
  const Eigen::MatrixX3d points = testing::interior_points(cage, 10, 7, 0.0);
  for (int resolution : {3, 257, -1}) {
    HarmonicOptions o;
    o.resolution = resolution;
    auto c = harmonic_coordinates(cage, points, o);
    ASSERT_FALSE(c.is_ok()) << resolution;
    EXPECT_EQ(c.status().code(), ErrorCode::InvalidArgument);
    EXPECT_NE(c.status().message().find("resolution"), std::string::npos) << c.status().message();
  }
  EXPECT_TRUE(harmonic_coordinates(cage, points, HarmonicOptions{4, 0}).is_ok());
}

TEST(Harmonic, RefusesAGridOverTwoToTheTwentyFourNodes) {
  // A cube at 256 cells a side: 259^3 = 17.4M nodes.
  const Cage cage = testing::cube_cage();
  const Eigen::MatrixX3d points = testing::interior_points(cage, 10, 8, 0.0);
  auto c = harmonic_coordinates(cage, points, HarmonicOptions{256, 0});
  ASSERT_FALSE(c.is_ok());
  EXPECT_EQ(c.status().code(), ErrorCode::ResourceExhausted);
  EXPECT_NE(c.status().message().find("17373979 nodes"), std::string::npos) << c.status().message();
}

TEST(Harmonic, RefusesPointsOutsideTheCage) {
  for (const NamedCage& nc : all_cages()) {
    Eigen::MatrixX3d points = testing::interior_points(nc.cage, 5, 9, 0.0);
    points.row(2) = bounding_box(nc.cage.V).min.transpose() - Eigen::RowVector3d(1, 1, 0);
    HarmonicOptions o;
    o.resolution = 8;
    auto c = harmonic_coordinates(nc.cage, points, o);
    ASSERT_FALSE(c.is_ok()) << nc.name;
    EXPECT_EQ(c.status().code(), ErrorCode::InvalidArgument) << nc.name;
    EXPECT_NE(c.status().message().find("vertex 2 of the mesh"), std::string::npos)
        << c.status().message();
  }
}

TEST(Harmonic, ArmadilloInItsBoxCage) {
  DEFORM_REQUIRE_SHARED("meshes/armadillo.obj");
  const Cage cage = testing::armadillo_box_cage();
  const Eigen::MatrixX3d points = testing::armadillo_vertices();
  ASSERT_EQ(cage.V.rows(), 98);
  ASSERT_EQ(points.rows(), 43243);
  const Coordinates c = coordinates(cage, points, 16);
  EXPECT_LT(c.figures.at("linear_precision_error"), 1e-12);
  EXPECT_LT(c.figures.at("partition_of_unity_error"), 1e-12);
  EXPECT_GE(c.W.minCoeff(), -1e-12);
  EXPECT_GT(c.figures.at("factor_bytes"), 0);
  EXPECT_GT(c.figures.at("interior_nodes"), 0);
}

}  // namespace
}  // namespace deform

namespace deform {
namespace {

// Not a unit test: the precompute's time and memory on the armadillo (43k vertices) in its box
// cage at resolutions 16 to 64, recorded as test properties. Run with
//   build/bin/deform_core_ffd_tests --gtest_also_run_disabled_tests
//     --gtest_filter='Harmonic.DISABLED_ArmadilloFigures'
TEST(Harmonic, DISABLED_ArmadilloFigures) {
  DEFORM_REQUIRE_SHARED("meshes/armadillo.obj");
  const Cage cage = testing::armadillo_box_cage();
  const Eigen::MatrixX3d points = testing::armadillo_vertices();
  for (int resolution : {16, 32, 48, 64}) {
    const auto start = Clock::now();
    const Coordinates c = coordinates(cage, points, resolution);
    const double ms = ms_since(start);
    std::cout << "resolution " << resolution << ": " << ms << " ms";
    for (const auto& [name, value] : c.figures) std::cout << ", " << name << " " << value;
    std::cout << std::endl;
  }
}

}  // namespace
}  // namespace deform
