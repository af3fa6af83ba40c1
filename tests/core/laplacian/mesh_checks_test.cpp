// check_triangles / check_tets (core/laplacian/mesh_checks.h): ids in range and distinct,
// positions finite; the first offending element is named.
#include "laplacian/mesh_checks.h"

#include <gtest/gtest.h>

#include <limits>
#include <string>

#include "mesh/primitives.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

void expect_invalid(const Status& s, const std::string& needle) {
  EXPECT_EQ(s.code(), ErrorCode::InvalidArgument) << s.to_string();
  EXPECT_NE(s.message().find(needle), std::string::npos) << s.message();
}

TEST(MeshChecks, WellFormedMeshesPass) {
  // Every generated asset, the degenerate and non-manifold ones too: those are not id errors.
  for (const auto& a : testing::mesh_assets())
    EXPECT_TRUE(check_triangles(a.mesh.V, a.mesh.F).is_ok()) << a.name;
  const TetMesh t = tet_box(2, 2, 3);
  EXPECT_TRUE(check_tets(t.V, t.T).is_ok());
  EXPECT_TRUE(check_triangles(t.V, t.F).is_ok());
  // No elements at all is not an id error either.
  EXPECT_TRUE(check_triangles(t.V, Eigen::MatrixX3i(0, 3)).is_ok());
}

TEST(MeshChecks, NonFinitePositionsNameTheFirstVertex) {
  for (double bad : {kNaN, kInf, -kInf}) {
    TriangleMesh m = grid(3, 3);
    m.V(6, 1) = bad;
    m.V(9, 0) = bad;
    expect_invalid(check_triangles(m.V, m.F), "vertex 6 has a non-finite position");
    TetMesh t = tet_box(1, 1, 1);
    t.V(2, 2) = bad;
    expect_invalid(check_tets(t.V, t.T), "vertex 2 has a non-finite position");
  }
}

TEST(MeshChecks, IdsOutOfRangeNameTheFaceAndTheVertexCount) {
  TriangleMesh m = grid(2, 2);  // 9 vertices, 8 faces
  const Eigen::MatrixX3i good = m.F;
  m.F(3, 2) = 9;
  m.F(5, 0) = -1;
  expect_invalid(check_triangles(m.V, m.F),
                 "face 3 references vertex 9 but the mesh has 9 vertices");
  m.F = good;
  m.F(4, 1) = -1;
  expect_invalid(check_triangles(m.V, m.F), "face 4 references vertex -1");

  TetMesh t = tet_box(1, 1, 1);  // 8 vertices, 6 tets
  t.T(5, 3) = 8;
  expect_invalid(check_tets(t.V, t.T), "tetrahedron 5 references vertex 8 but the mesh has 8");
}

TEST(MeshChecks, RepeatedIdsNameTheElement) {
  TriangleMesh m = grid(2, 2);
  m.F(2, 2) = m.F(2, 0);
  const int v = m.F(2, 0);
  expect_invalid(check_triangles(m.V, m.F), "face 2 uses vertex " + std::to_string(v) + " twice");
  TetMesh t = tet_box(1, 1, 1);
  t.T(1, 3) = t.T(1, 1);
  expect_invalid(check_tets(t.V, t.T),
                 "tetrahedron 1 uses vertex " + std::to_string(t.T(1, 1)) + " twice");
  // Every pair of corners is compared, not only neighbours.
  t = tet_box(1, 1, 1);
  t.T(0, 2) = t.T(0, 0);
  expect_invalid(check_tets(t.V, t.T), "tetrahedron 0 uses vertex");
}

TEST(MeshChecks, PositionsAreCheckedBeforeIds) {
  TriangleMesh m = grid(2, 2);
  m.F(0, 0) = 100;
  m.V(8, 2) = kNaN;
  expect_invalid(check_triangles(m.V, m.F), "vertex 8 has a non-finite position");
}

}  // namespace
}  // namespace deform
