// Our 2-D mean value and Wachspress coordinates against CGAL 5.5's (Barycentric_coordinates_2,
// an independent implementation; policy PRECISE_WITH_EDGE_CASES) on the shared woody cage and on
// generated polygons, at seeded random points. Built only where CGAL is installed
// (tests/core/ffd/tests.cmake).
//
// CGAL's Wachspress coordinates ask for a strictly convex polygon; the woody cage is a rectangle
// with points along its sides, where CGAL's formula gives those points weight 0 (their corner
// area is 0) as ours does (they are not corners), so the two agree inside. CGAL_NO_PRECONDITIONS
// (the target's definition) keeps CGAL from refusing it in a debug build.
//
// Outside the polygon the two mean value coordinates differ by up to ~4e-12: CGAL's loses
// digits there (against the same formula in quad precision, on star seed 10: CGAL's 6.9e-13,
// ours 1.6e-15), hence kOutside.
#include <CGAL/Barycentric_coordinates_2/Mean_value_coordinates_2.h>
#include <CGAL/Barycentric_coordinates_2/Wachspress_coordinates_2.h>
#include <CGAL/Simple_cartesian.h>
#include <gtest/gtest.h>

#include <cmath>
#include <iterator>
#include <numbers>
#include <random>
#include <vector>

#include "core/ffd/cage_test_util.h"
#include "ffd/mvc.h"
#include "ffd/wachspress.h"
#include "io/mesh_io.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using namespace deform::testing;
using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_2;
namespace bc = CGAL::Barycentric_coordinates;

enum class Kind { MeanValue, Wachspress };

constexpr double kInside = 1e-13;
constexpr double kOutside = 2e-11;

// CGAL's coordinates of each point, as a #points x #cage vertices matrix (the polygon's order
// mapped back to cage vertex ids).
Eigen::MatrixXd cgal_coordinates(const Cage& cage, const Eigen::MatrixX3d& P, Kind kind) {
  std::vector<Point> polygon;
  for (int v : cage.polygon) polygon.emplace_back(cage.V(v, 0), cage.V(v, 1));
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(P.rows(), cage.point_count());
  std::vector<double> c;
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    c.clear();
    const Point q(P(i, 0), P(i, 1));
    if (kind == Kind::MeanValue)
      bc::mean_value_coordinates_2(polygon, q, std::back_inserter(c));
    else
      bc::wachspress_coordinates_2(polygon, q, std::back_inserter(c));
    for (std::size_t k = 0; k < c.size(); ++k) W(i, cage.polygon[k]) = c[k];
  }
  return W;
}

Eigen::MatrixXd ours(const Cage& cage, const Eigen::MatrixX3d& P, Kind kind) {
  auto r =
      kind == Kind::MeanValue ? mean_value_coordinates(cage, P) : wachspress_coordinates(cage, P);
  if (!r.is_ok()) {
    ADD_FAILURE() << r.status().to_string();
    return Eigen::MatrixXd::Zero(P.rows(), cage.point_count());
  }
  return std::move(r).value().W;
}

// Points of the cage's bounding box grown by half its size on every side, inside the cage or
// not as asked, in the cage's plane; seeded.
Eigen::MatrixX3d random_points(const Cage& cage, int count, unsigned seed, bool inside) {
  if (inside) return interior_points(cage, count, seed);
  std::mt19937 rng{seed};
  const BoundingBox box = bounding_box(cage.V);
  const Eigen::Vector3d lo = box.min - 0.5 * (box.max - box.min);
  const Eigen::Vector3d hi = box.max + 0.5 * (box.max - box.min);
  std::uniform_real_distribution<double> u(0, 1);
  Eigen::MatrixX3d P(count, 3);
  for (Eigen::Index got = 0; got < count;) {
    Eigen::MatrixX3d x(1, 3);
    x << lo.x() + u(rng) * (hi.x() - lo.x()), lo.y() + u(rng) * (hi.y() - lo.y()), cage.V(0, 2);
    if (!inside_cage(cage, x)[0]) P.row(got++) = x.row(0);
  }
  return P;
}

// A star-shaped polygon (not convex) of n vertices with radii in [0.4, 1], seeded.
TriangleMesh star(int n, unsigned seed) {
  std::mt19937 rng{seed};
  std::uniform_real_distribution<double> radius(0.4, 1.0);
  std::vector<Eigen::Vector2d> p;
  for (int k = 0; k < n; ++k) {
    const double a = 2 * std::numbers::pi * k / n, r = radius(rng);
    p.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  return polygon_mesh(p);
}

// A strictly convex polygon: n points on an ellipse at sorted random angles, seeded.
TriangleMesh convex(int n, unsigned seed) {
  std::mt19937 rng{seed};
  std::uniform_real_distribution<double> u(0, 2 * std::numbers::pi);
  std::vector<double> a(static_cast<std::size_t>(n));
  for (double& x : a) x = u(rng);
  std::sort(a.begin(), a.end());
  std::vector<Eigen::Vector2d> p;
  for (double x : a) p.emplace_back(3 * std::cos(x), 1.5 * std::sin(x));
  return polygon_mesh(p);
}

double max_difference(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B) {
  return (A - B).cwiseAbs().maxCoeff();
}

TEST(CgalOracle, WoodyCage) {
  DEFORM_REQUIRE_SHARED("meshes/cages/woody-2d-cage.obj");
  auto mesh = read_mesh_file(shared_path("meshes/cages/woody-2d-cage.obj"));
  ASSERT_TRUE(mesh.is_ok()) << mesh.status().to_string();
  const Cage cage = cage_of(std::get<TriangleMesh>(*mesh));
  const Eigen::MatrixX3d inside = random_points(cage, 2000, 1, true);
  const Eigen::MatrixX3d outside = random_points(cage, 2000, 2, false);
  EXPECT_LT(max_difference(ours(cage, inside, Kind::MeanValue),
                           cgal_coordinates(cage, inside, Kind::MeanValue)),
            kInside)
      << "inside (seed 1)";
  EXPECT_LT(max_difference(ours(cage, outside, Kind::MeanValue),
                           cgal_coordinates(cage, outside, Kind::MeanValue)),
            kOutside)
      << "outside (seed 2)";
  EXPECT_LT(max_difference(ours(cage, inside, Kind::Wachspress),
                           cgal_coordinates(cage, inside, Kind::Wachspress)),
            kInside)
      << "inside (seed 1)";
  // And at the woody mesh's own vertices.
  DEFORM_REQUIRE_SHARED("meshes/woody-2d.obj");
  auto woody = read_mesh_file(shared_path("meshes/woody-2d.obj"));
  ASSERT_TRUE(woody.is_ok()) << woody.status().to_string();
  const Eigen::MatrixX3d& P = positions(*woody);
  EXPECT_LT(
      max_difference(ours(cage, P, Kind::MeanValue), cgal_coordinates(cage, P, Kind::MeanValue)),
      kInside);
  EXPECT_LT(
      max_difference(ours(cage, P, Kind::Wachspress), cgal_coordinates(cage, P, Kind::Wachspress)),
      kInside);
}

TEST(CgalOracle, MeanValueOnStarShapedPolygons) {
  for (unsigned seed = 10; seed < 15; ++seed) {
    const Cage cage = cage_of(star(7 + static_cast<int>(seed), seed));
    for (bool inside : {true, false}) {
      const Eigen::MatrixX3d P = random_points(cage, 500, seed + 100, inside);
      EXPECT_LT(max_difference(ours(cage, P, Kind::MeanValue),
                               cgal_coordinates(cage, P, Kind::MeanValue)),
                inside ? kInside : kOutside)
          << "star seed " << seed << (inside ? ", inside" : ", outside");
    }
  }
}

TEST(CgalOracle, WachspressOnConvexPolygons) {
  for (unsigned seed = 20; seed < 25; ++seed) {
    const Cage cage = cage_of(convex(5 + static_cast<int>(seed) % 5, seed));
    const Eigen::MatrixX3d P = random_points(cage, 500, seed + 100, true);
    EXPECT_LT(max_difference(ours(cage, P, Kind::Wachspress),
                             cgal_coordinates(cage, P, Kind::Wachspress)),
              kInside)
        << "convex seed " << seed;
  }
}

}  // namespace
}  // namespace deform
