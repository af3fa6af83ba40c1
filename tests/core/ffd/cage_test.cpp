// Tests of make_cage (core/ffd/cage.cpp): the cages it accepts (generated ones and the shared
// cages) and each refusal, whose message must name the problem.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

#include "core/ffd/cage_test_util.h"
#include "ffd/controls.h"
#include "io/mesh_io.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using namespace deform::testing;
using ::testing::HasSubstr;

// The message of make_cage's refusal ("" when it accepts).
std::string refusal(const TriangleMesh& m) {
  auto c = make_cage(m);
  if (c.is_ok()) return "";
  EXPECT_EQ(c.status().code(), ErrorCode::InvalidArgument) << c.status().to_string();
  return c.status().message();
}

TriangleMesh with_faces(TriangleMesh m, const std::vector<Eigen::Vector3i>& f) {
  m.F.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (std::size_t i = 0; i < f.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) = f[i];
  return m;
}

std::vector<Eigen::Vector3i> faces(const TriangleMesh& m) {
  std::vector<Eigen::Vector3i> f;
  for (Eigen::Index i = 0; i < m.F.rows(); ++i) f.push_back(m.F.row(i).transpose());
  return f;
}

// Two meshes as one (the second's ids shifted).
TriangleMesh combined(const TriangleMesh& a, const TriangleMesh& b) {
  TriangleMesh m;
  m.V.resize(a.V.rows() + b.V.rows(), 3);
  m.V << a.V, b.V;
  m.F.resize(a.F.rows() + b.F.rows(), 3);
  m.F << a.F, (b.F.array() + a.vertex_count()).matrix();
  return m;
}

TEST(MakeCage, AcceptsClosedOutwardCages) {
  for (const TriangleMesh& m : {tetrahedron_surface(), cube_surface(), icosphere(2), l_prism(),
                                subdivided_box(3, {1, 2, 3}), cylinder(12, 6, 0.3, 2.0)}) {
    auto c = make_cage(m);
    ASSERT_TRUE(c.is_ok()) << c.status().to_string();
    EXPECT_FALSE(c->planar());
    EXPECT_EQ(c->point_count(), m.vertex_count());
    EXPECT_EQ(c->V, m.V);
    EXPECT_EQ(c->F, m.F);
  }
}

TEST(MakeCage, PlanarCageIsItsBoundaryPolygon) {
  // A concave polygon (an arrow), fan-triangulated: some fan triangles are clockwise and
  // overlap, yet the triangles form a disk whose boundary is the polygon.
  const std::vector<Eigen::Vector2d> p = {{0, 0}, {4, 0}, {4, 3}, {2, 1}, {0, 3}};
  auto c = make_cage(polygon_mesh(p, 0.5));
  ASSERT_TRUE(c.is_ok()) << c.status().to_string();
  EXPECT_TRUE(c->planar());
  EXPECT_EQ(c->polygon, (std::vector<int>{0, 1, 2, 3, 4}));
}

TEST(MakeCage, PlanarCageFromAnyTriangulation) {
  // A square with an ear-clipped triangulation that does not start at vertex 0's fan.
  const TriangleMesh square =
      make_mesh({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}}, {{0, 1, 3}, {1, 2, 3}});
  auto c = make_cage(square);
  ASSERT_TRUE(c.is_ok()) << c.status().to_string();
  EXPECT_EQ(c->polygon, (std::vector<int>{0, 1, 2, 3}));
}

TEST(MakeCage, AcceptsTheSharedCages) {
  const auto paths =
      present_shared({"meshes/cages/woody-2d-cage.obj", "meshes/cages/armadillo-box-cage.obj"});
  if (paths.empty()) GTEST_SKIP() << "shared cages not available";
  for (const std::string& path : paths) {
    auto mesh = read_mesh_file(shared_path(path));
    ASSERT_TRUE(mesh.is_ok()) << mesh.status().to_string();
    const auto& m = std::get<TriangleMesh>(*mesh);
    auto c = make_cage(m);
    ASSERT_TRUE(c.is_ok()) << path << ": " << c.status().to_string();
    if (path.find("woody") != std::string::npos) {
      // One 20-point OBJ polygon along a rectangle (collinear points), read as 18 triangles.
      EXPECT_TRUE(c->planar());
      EXPECT_EQ(m.face_count(), 18);
      ASSERT_EQ(c->polygon.size(), 20u);
      for (int i = 0; i < 20; ++i) EXPECT_EQ(c->polygon[static_cast<std::size_t>(i)], i);
    } else {
      EXPECT_FALSE(c->planar());
      EXPECT_EQ(c->point_count(), 98);
      EXPECT_EQ(m.face_count(), 192);
    }
  }
}

TEST(MakeCage, RefusesAnOpenCage) {
  auto f = faces(cube_surface());
  f.pop_back();  // (1, 7, 5)
  EXPECT_THAT(refusal(with_faces(cube_surface(), f)), HasSubstr("edge (1, 5) is open"));
}

TEST(MakeCage, RefusesAFlippedCage) {
  TriangleMesh m = cube_surface();
  m.F.col(1).swap(m.F.col(2));
  EXPECT_THAT(refusal(m), HasSubstr("inward-facing"));
  EXPECT_THAT(refusal(m), HasSubstr("flip its triangles"));
}

TEST(MakeCage, RefusesAnInconsistentlyOrientedCage) {
  TriangleMesh m = cube_surface();
  std::swap(m.F(3, 1), m.F(3, 2));  // (4, 7, 6) -> (4, 6, 7)
  const std::string why = refusal(m);
  EXPECT_THAT(why, HasSubstr("not consistently oriented"));
  EXPECT_THAT(why, HasSubstr("traverse edge"));
}

TEST(MakeCage, RefusesANonManifoldEdge) {
  // Two tetrahedra touching along the edge (0, 1) only: that edge is in four triangles.
  const TriangleMesh m = make_mesh(
      {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, -1, 0}, {0, 0, -1}},
      {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}, {0, 4, 5}, {0, 1, 4}, {0, 5, 1}, {1, 5, 4}});
  EXPECT_THAT(refusal(m), HasSubstr("edge (0, 1) is shared by 4 triangles"));
}

TEST(MakeCage, RefusesADegenerateTriangle) {
  TriangleMesh m = cube_surface();
  // Vertex 0 moved onto the midpoint of the opposite side of its triangle (0, 2, 3).
  m.V.row(0) = 0.5 * (m.V.row(2) + m.V.row(3));
  EXPECT_THAT(refusal(m), HasSubstr("degenerate"));
  EXPECT_THAT(refusal(m), HasSubstr("triangle 0 (0, 2, 3)"));
}

TEST(MakeCage, RefusesAnUnreferencedVertex) {
  TriangleMesh m = cube_surface();
  m.V.conservativeResize(9, 3);
  m.V.row(8) << 0.5, 0.5, 0.5;
  EXPECT_THAT(refusal(m), HasSubstr("vertex 8 is in no triangle"));
}

TEST(MakeCage, RefusesSelfIntersections) {
  // Two interpenetrating cubes.
  TriangleMesh b = cube_surface();
  b.V.array() += 0.5;
  EXPECT_THAT(refusal(combined(cube_surface(), b)), HasSubstr("intersects itself"));
  // Two cubes touching along a face (distinct vertices): touching is meeting.
  b = cube_surface();
  b.V.col(0).array() += 1;
  EXPECT_THAT(refusal(combined(cube_surface(), b)), HasSubstr("intersects itself"));
  // A box whose top centre vertex is pushed down through its bottom.
  TriangleMesh m = subdivided_box(2, {1, 1, 1});
  Eigen::Index top = -1;
  for (Eigen::Index i = 0; i < m.V.rows(); ++i)
    if ((m.V.row(i) - Eigen::RowVector3d(0.5, 0.5, 1)).norm() < 1e-12) top = i;
  ASSERT_GE(top, 0);
  m.V(top, 2) = -0.5;
  EXPECT_THAT(refusal(m), HasSubstr("intersects itself"));
}

TEST(MakeCage, AdjacentCoplanarTrianglesAreNotIntersections) {
  // Every face of the box is a grid of coplanar triangles sharing edges and vertices; rotated
  // so that coplanarity is no longer exact in floating point.
  TriangleMesh m = subdivided_box(4, {1, 2, 3});
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()))
                                .toRotationMatrix();
  m.V = (m.V * R.transpose()).eval();
  EXPECT_EQ(refusal(m), "");
}

TEST(MakeCage, RefusesAFoldedPair) {
  // A triangle folded back onto its neighbour on a flat face: the tetrahedron-like fin
  // (vertex 0 of the cube moved into the plane z = 0 over the triangle (0, 3, 1)'s neighbour).
  TriangleMesh m = cube_surface();
  m.V.row(1) << 0.2, 0.8, 0;  // (0, 3, 1) now folds onto (0, 2, 3)
  EXPECT_THAT(refusal(m), HasSubstr("intersects itself"));
}

TEST(MakeCage, RefusesAClockwisePolygon) {
  std::vector<Eigen::Vector2d> p = {{0, 0}, {0, 1}, {1, 1}, {1, 0}};
  EXPECT_THAT(refusal(polygon_mesh(p)), HasSubstr("clockwise"));
}

TEST(MakeCage, RefusesANonSimplePolygon) {
  // A pentagram: counter-clockwise (winding number 2) but its edges cross.
  std::vector<Eigen::Vector2d> p;
  for (int k = 0; k < 5; ++k) {
    const double a = std::numbers::pi / 2 + 2 * (2 * std::numbers::pi / 5) * k;
    p.emplace_back(std::cos(a), std::sin(a));
  }
  const std::string why = refusal(polygon_mesh(p));
  EXPECT_THAT(why, HasSubstr("intersect"));
  EXPECT_THAT(why, HasSubstr("not simple"));
  // A polygon that runs straight back along itself.
  EXPECT_THAT(refusal(polygon_mesh({{0, 0}, {2, 0}, {2, 1}, {1, 1}, {3, 1}, {0, 1}})),
              HasSubstr("not simple"));
}

TEST(MakeCage, RefusesPlanarCagesThatAreNotOneDisk) {
  // An interior vertex: the square fanned around its centre.
  const TriangleMesh centre = make_mesh({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {.5, .5, 0}},
                                        {{0, 1, 4}, {1, 2, 4}, {2, 3, 4}, {3, 0, 4}});
  EXPECT_THAT(refusal(centre), HasSubstr("vertex 4 is not on the boundary"));
  // Two separate triangles.
  const TriangleMesh two = make_mesh(
      {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 0, 0}, {3, 0, 0}, {2, 1, 0}}, {{0, 1, 2}, {3, 4, 5}});
  EXPECT_THAT(refusal(two), HasSubstr("more than one loop"));
  // Two triangles sharing only a vertex (a bowtie).
  const TriangleMesh bowtie =
      make_mesh({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {-1, 0, 0}, {0, -1, 0}}, {{0, 1, 2}, {0, 3, 4}});
  EXPECT_THAT(refusal(bowtie), HasSubstr("passes through vertex 0 twice"));
}

TEST(MakeCage, RefusesBadElements) {
  TriangleMesh m = cube_surface();
  m.F(2, 1) = 8;
  EXPECT_THAT(refusal(m), HasSubstr("references vertex 8"));
  m = cube_surface();
  m.F(2, 1) = m.F(2, 0);
  EXPECT_THAT(refusal(m), HasSubstr("repeats a vertex"));
  m = cube_surface();
  m.V(3, 1) = std::nan("");
  EXPECT_THAT(refusal(m), HasSubstr("vertex 3 is not finite"));
}

}  // namespace
}  // namespace deform
