// Tests of wachspress_coordinates (core/ffd/wachspress.cpp) against oracles: partition of unity
// and linear precision inside convex polygons and polyhedra, bilinear on a rectangle and
// trilinear on a box (where mean value coordinates are not: the discriminating oracle),
// barycentric on a tetrahedron, non-negativity, interpolation at corners, along edges and on
// faces, weight 0 for the cage vertices that are not corners, and the refusals.
#include "ffd/wachspress.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <numbers>
#include <random>
#include <tuple>

#include "core/ffd/cage_test_util.h"
#include "ffd/mvc.h"
#include "io/mesh_io.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using namespace deform::testing;
using ::testing::HasSubstr;

Eigen::MatrixXd wachspress(const Cage& cage, const Eigen::MatrixX3d& points, int threads = 1) {
  auto c = wachspress_coordinates(cage, points, threads);
  if (!c.is_ok()) {
    ADD_FAILURE() << c.status().to_string();
    return Eigen::MatrixXd::Zero(points.rows(), cage.point_count());
  }
  return std::move(c).value().W;
}

std::string refusal(const Cage& cage, const Eigen::MatrixX3d& points) {
  auto c = wachspress_coordinates(cage, points);
  if (c.is_ok()) return "";
  EXPECT_EQ(c.status().code(), ErrorCode::InvalidArgument) << c.status().to_string();
  return c.status().message();
}

// max_i |sum_j W(i, j) - 1| and max_i |W(i, :) C - p_i| / diagonal of the cage.
std::pair<double, double> errors(const Cage& cage, const Eigen::MatrixXd& W,
                                 const Eigen::MatrixX3d& P) {
  const double unity = (W.rowwise().sum().array() - 1).abs().maxCoeff();
  Eigen::MatrixX3d reproduced = W * cage.V;
  Eigen::MatrixX3d expected = P;
  if (cage.planar()) expected.col(2).setConstant(cage.V(0, 2));
  const double linear =
      (reproduced - expected).rowwise().norm().maxCoeff() / bounding_box(cage.V).diagonal();
  return {unity, linear};
}

std::vector<Eigen::Vector2d> regular_polygon(int n, double radius) {
  std::vector<Eigen::Vector2d> p;
  for (int k = 0; k < n; ++k) {
    const double a = 2 * std::numbers::pi * k / n;
    p.emplace_back(radius * std::cos(a), radius * std::sin(a));
  }
  return p;
}

// The rectangle [0, 3] x [0, 2] with points along its sides (as the woody cage has).
TriangleMesh rectangle() {
  return polygon_mesh({{0, 0}, {1, 0}, {2, 0}, {3, 0}, {3, 1}, {3, 2}, {2, 2}, {0, 2}, {0, 1}});
}

// An ellipsoid-like convex polyhedron: the icosphere stretched and turned (every vertex a
// corner of five or six faces).
TriangleMesh stretched_icosphere() {
  TriangleMesh m = icosphere(1);
  const Eigen::Matrix3d A = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()) *
                            Eigen::Vector3d(2, 1, 0.5).asDiagonal();
  m.V = (m.V * A.transpose()).eval();
  return m;
}

struct NamedCage {
  const char* name;
  Cage cage;
};

std::vector<NamedCage> convex_polygons() {
  return {{"hexagon", cage_of(polygon_mesh(regular_polygon(6, 2)))},
          {"pentagon", cage_of(polygon_mesh({{0, 0}, {3, -0.5}, {4, 2}, {2, 3.5}, {-0.5, 2}}))},
          {"rectangle with points along its sides", cage_of(rectangle())}};
}

std::vector<NamedCage> convex_polyhedra() {
  return {
      {"tetrahedron", cage_of(tetrahedron_surface())},
      {"cube", cage_of(cube_surface())},
      {"subdivided box", cage_of(subdivided_box(3, {1, 2, 0.5}))},
      {"hexagonal prism", cage_of(extruded(regular_polygon(6, 1),
                                           {{0, 1, 2}, {0, 2, 3}, {0, 3, 4}, {0, 4, 5}}, -0.5, 1))},
      {"stretched icosphere", cage_of(stretched_icosphere())}};
}

TEST(Wachspress, PartitionOfUnityLinearPrecisionAndPositivity) {
  for (const auto& cages : {convex_polygons(), convex_polyhedra()}) {
    for (const NamedCage& c : cages) {
      const Eigen::MatrixX3d P = interior_points(c.cage, 500, 1);
      const Eigen::MatrixXd W = wachspress(c.cage, P);
      const auto [unity, linear] = errors(c.cage, W, P);
      EXPECT_LT(unity, 1e-13) << c.name << " (seed 1)";
      EXPECT_LT(linear, 1e-13) << c.name << " (seed 1)";
      EXPECT_GE(W.minCoeff(), 0) << c.name << " (seed 1)";
    }
  }
}

// Bilinear coordinates in the rectangle [0, 3] x [0, 2] of its corners (ids 0, 3, 5, 7).
Eigen::MatrixXd bilinear(const Eigen::MatrixX3d& P) {
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(P.rows(), 9);
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const double s = P(i, 0) / 3, t = P(i, 1) / 2;
    B(i, 0) = (1 - s) * (1 - t);
    B(i, 3) = s * (1 - t);
    B(i, 5) = s * t;
    B(i, 7) = (1 - s) * t;
  }
  return B;
}

TEST(Wachspress, BilinearOnARectangleUnlikeMeanValue) {
  const Cage c = cage_of(rectangle());
  const Eigen::MatrixX3d P = interior_points(c, 500, 2);
  EXPECT_LT((wachspress(c, P) - bilinear(P)).cwiseAbs().maxCoeff(), 1e-14) << "(seed 2)";
  auto m = mean_value_coordinates(c, P);
  ASSERT_TRUE(m.is_ok());
  EXPECT_GT((m->W - bilinear(P)).cwiseAbs().maxCoeff(), 1e-3) << "(seed 2)";
}

// Trilinear coordinates in the box [0, size] of its eight corners (cage vertex ids found by
// position).
Eigen::MatrixXd trilinear(const Cage& cage, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                          const Eigen::MatrixX3d& P) {
  Eigen::MatrixXd T = Eigen::MatrixXd::Zero(P.rows(), cage.point_count());
  for (Eigen::Index v = 0; v < cage.V.rows(); ++v) {
    Eigen::Vector3i corner;
    bool is_corner = true;
    for (int k = 0; k < 3; ++k) {
      if (std::abs(cage.V(v, k) - lo(k)) < 1e-12)
        corner(k) = 0;
      else if (std::abs(cage.V(v, k) - hi(k)) < 1e-12)
        corner(k) = 1;
      else
        is_corner = false;
    }
    if (!is_corner) continue;
    for (Eigen::Index i = 0; i < P.rows(); ++i) {
      double w = 1;
      for (int k = 0; k < 3; ++k) {
        const double s = (P(i, k) - lo(k)) / (hi(k) - lo(k));
        w *= corner(k) ? s : 1 - s;
      }
      T(i, v) = w;
    }
  }
  return T;
}

TEST(Wachspress, TrilinearOnABoxWithSubdividedFacesUnlikeMeanValue) {
  // Vertices inside the box's faces and along its edges are not corners: weight 0.
  const Eigen::Vector3d size(1, 2, 0.5);
  const Cage c = cage_of(subdivided_box(3, size));
  const Eigen::MatrixX3d P = interior_points(c, 500, 3);
  const Eigen::MatrixXd T = trilinear(c, Eigen::Vector3d::Zero(), size, P);
  EXPECT_LT((wachspress(c, P) - T).cwiseAbs().maxCoeff(), 1e-14) << "(seed 3)";
  auto m = mean_value_coordinates(c, P);
  ASSERT_TRUE(m.is_ok());
  EXPECT_GT((m->W - T).cwiseAbs().maxCoeff(), 1e-3) << "(seed 3)";
}

TEST(Wachspress, OnTheCageVerticesEdgesAndFaces) {
  // At the box's cage vertices: corners take their own weight, vertices along the box's edges
  // interpolate linearly between its corners, vertices inside its faces bilinearly: in all
  // cases the trilinear coordinates. Likewise at random points on the faces.
  const Eigen::Vector3d size(1, 2, 0.5);
  const Cage c = cage_of(subdivided_box(3, size));
  EXPECT_LT(
      (wachspress(c, c.V) - trilinear(c, Eigen::Vector3d::Zero(), size, c.V)).cwiseAbs().maxCoeff(),
      1e-14);
  std::mt19937 rng{4};
  std::uniform_real_distribution<double> u(0, 1);
  Eigen::MatrixX3d P(300, 3);
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    for (int k = 0; k < 3; ++k) P(i, k) = u(rng) * size(k);
    P(i, i % 3) = (i / 3) % 2 ? size(i % 3) : 0;  // onto one of the six faces
  }
  EXPECT_LT(
      (wachspress(c, P) - trilinear(c, Eigen::Vector3d::Zero(), size, P)).cwiseAbs().maxCoeff(),
      1e-14)
      << "(seed 4)";
}

TEST(Wachspress, PolygonVerticesAndEdges) {
  for (const NamedCage& c : convex_polygons()) {
    const Eigen::MatrixX3d P = c.cage.V;
    const auto [unity, linear] = errors(c.cage, wachspress(c.cage, P), P);
    EXPECT_LT(unity, 1e-14) << c.name;
    EXPECT_LT(linear, 1e-14) << c.name;
  }
  // The rectangle: its corners take their own weight, the points along its sides interpolate
  // between the corners (bilinear on the boundary).
  const Cage c = cage_of(rectangle());
  EXPECT_LT((wachspress(c, c.V) - bilinear(c.V)).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(Wachspress, OnATetrahedronItIsBarycentric) {
  const Cage tet = cage_of(tetrahedron_surface());
  const Eigen::MatrixX3d P = interior_points(tet, 300, 5);
  EXPECT_LT((wachspress(tet, P) - tetrahedron_coordinates(tet.V, P)).cwiseAbs().maxCoeff(), 1e-13)
      << "(seed 5)";
}

TEST(Wachspress, ContinuousUpToTheBoundary) {
  // Points approaching a face of the stretched icosphere from inside tend to the face's
  // coordinates (on the face).
  const Cage c = cage_of(stretched_icosphere());
  const Eigen::Vector3d a = c.V.row(c.F(7, 0)), b = c.V.row(c.F(7, 1)), d = c.V.row(c.F(7, 2));
  const Eigen::Vector3d on = 0.2 * a + 0.3 * b + 0.5 * d;
  const Eigen::Vector3d inward = -(b - a).cross(d - a).normalized();
  Eigen::MatrixX3d at(1, 3);
  at.row(0) = on.transpose();
  const Eigen::RowVectorXd w0 = wachspress(c, at).row(0);
  EXPECT_NEAR(w0(c.F(7, 0)), 0.2, 1e-14);
  EXPECT_NEAR(w0(c.F(7, 1)), 0.3, 1e-14);
  EXPECT_NEAR(w0(c.F(7, 2)), 0.5, 1e-14);
  for (double delta : {1e-4, 1e-7, 1e-9, 1e-11}) {
    at.row(0) = (on + delta * inward).transpose();
    EXPECT_LT((wachspress(c, at).row(0) - w0).cwiseAbs().maxCoeff(), 100 * delta)
        << "delta " << delta;
  }
}

TEST(Wachspress, RefusesACageThatIsNotConvex) {
  const Cage concave = cage_of(polygon_mesh({{0, 0}, {4, 0}, {4, 3}, {2, 1}, {0, 3}}));
  const std::string why = refusal(concave, interior_points(concave, 5, 6));
  EXPECT_THAT(why, HasSubstr("not convex"));
  EXPECT_THAT(why, HasSubstr("vertex 3 is reflex"));
  const Cage l = cage_of(l_prism());
  const std::string why3 = refusal(l, interior_points(l, 5, 7));
  EXPECT_THAT(why3, HasSubstr("not convex"));
  EXPECT_THAT(why3, HasSubstr("edge (3, 9) is reflex"));
}

TEST(Wachspress, RefusesPointsOutsideTheCage) {
  for (const auto& mesh : {cube_surface(), rectangle()}) {
    const Cage c = cage_of(mesh);
    Eigen::MatrixX3d P = interior_points(c, 10, 8);
    P.row(4) << 4, 0.5, c.planar() ? 0 : 0.5;
    P.row(7) << 0.5, -1, 0;
    const std::string why = refusal(c, P);
    EXPECT_THAT(why, HasSubstr("vertex 4 of the mesh (and 1 more) lies outside"));
    EXPECT_THAT(why, HasSubstr("wachspress"));
  }
}

TEST(Wachspress, SameWeightsOnAnyNumberOfThreads) {
  const Cage c = cage_of(stretched_icosphere());
  const Eigen::MatrixX3d P = interior_points(c, 1000, 9);
  EXPECT_EQ(wachspress(c, P, 1), wachspress(c, P, 2));
}

// The shared cages are a rectangle and a box with subdivided faces: bilinear and trilinear.
TEST(Wachspress, TheSharedCages) {
  DEFORM_REQUIRE_SHARED("meshes/cages/armadillo-box-cage.obj");
  DEFORM_REQUIRE_SHARED("meshes/armadillo.obj");
  auto mesh = read_mesh_file(shared_path("meshes/armadillo.obj"));
  auto cage_mesh = read_mesh_file(shared_path("meshes/cages/armadillo-box-cage.obj"));
  ASSERT_TRUE(mesh.is_ok() && cage_mesh.is_ok());
  const Cage c = cage_of(std::get<TriangleMesh>(*cage_mesh));
  const Eigen::MatrixX3d& P = positions(*mesh);
  const BoundingBox box = bounding_box(c.V);
  auto r = wachspress_coordinates(c, P, 0);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_LT((r->W - trilinear(c, box.min, box.max, P)).cwiseAbs().maxCoeff(), 1e-13);
  EXPECT_LT(r->figures.at("linear_precision_error"), 1e-13);

  DEFORM_REQUIRE_SHARED("meshes/cages/woody-2d-cage.obj");
  auto woody = read_mesh_file(shared_path("meshes/woody-2d.obj"));
  auto woody_cage = read_mesh_file(shared_path("meshes/cages/woody-2d-cage.obj"));
  ASSERT_TRUE(woody.is_ok() && woody_cage.is_ok());
  const Cage w = cage_of(std::get<TriangleMesh>(*woody_cage));
  auto rw = wachspress_coordinates(w, positions(*woody));
  ASSERT_TRUE(rw.is_ok()) << rw.status().to_string();
  EXPECT_LT(rw->figures.at("linear_precision_error"), 1e-14);
  EXPECT_GE(rw->W.minCoeff(), 0);
  for (int v : {1, 2, 3, 4, 6, 7, 8, 9, 11, 12, 13, 14, 16, 17, 18, 19})  // along the sides
    EXPECT_EQ(rw->W.col(v).cwiseAbs().maxCoeff(), 0) << "woody cage vertex " << v;
}

}  // namespace
}  // namespace deform
