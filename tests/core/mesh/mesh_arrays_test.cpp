// mesh_from_arrays (core/mesh/mesh_arrays.h): flat wire arrays to a mesh, with the reader checks.
#include "mesh/mesh_arrays.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <set>
#include <vector>

#include "mesh/primitives.h"

namespace deform {
namespace {

std::vector<double> flat_positions(const Eigen::MatrixX3d& V) {
  std::vector<double> out;
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    for (int c = 0; c < 3; ++c) out.push_back(V(v, c));
  return out;
}

template <class Elements>
std::vector<std::uint32_t> flat_ids(const Elements& E) {
  std::vector<std::uint32_t> out;
  for (Eigen::Index e = 0; e < E.rows(); ++e)
    for (Eigen::Index k = 0; k < E.cols(); ++k) out.push_back(static_cast<std::uint32_t>(E(e, k)));
  return out;
}

// The faces of the tets used by exactly one tet, as sorted triples (counted with a map).
std::set<std::array<int, 3>> faces_used_once(const Eigen::MatrixX4i& T) {
  std::map<std::array<int, 3>, int> uses;
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    for (int skip = 0; skip < 4; ++skip) {
      std::array<int, 3> f{};
      int k = 0;
      for (int c = 0; c < 4; ++c)
        if (c != skip) f[static_cast<std::size_t>(k++)] = T(t, c);
      std::sort(f.begin(), f.end());
      ++uses[f];
    }
  }
  std::set<std::array<int, 3>> out;
  for (const auto& [f, n] : uses)
    if (n == 1) out.insert(f);
  return out;
}

std::set<std::array<int, 3>> sorted_triples(const Eigen::MatrixX3i& F) {
  std::set<std::array<int, 3>> out;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    std::array<int, 3> t{F(f, 0), F(f, 1), F(f, 2)};
    std::sort(t.begin(), t.end());
    out.insert(t);
  }
  return out;
}

std::string message_of(const Result<Mesh>& r) {
  return r.is_ok() ? "" : r.status().message();
}

TEST(MeshArrays, TrianglesRoundTripToTheSameTriangleMesh) {
  const TriangleMesh m = icosphere(2);
  const std::vector<double> p = flat_positions(m.V);
  const std::vector<std::uint32_t> f = flat_ids(m.F);
  auto r = mesh_from_arrays(p, f, {});
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  ASSERT_TRUE(std::holds_alternative<TriangleMesh>(*r));
  const auto& out = std::get<TriangleMesh>(*r);
  EXPECT_EQ(out.V, m.V);
  EXPECT_EQ(out.F, m.F);
  // Vertex k is (p[3k], p[3k+1], p[3k+2]): the wire order is kept.
  EXPECT_EQ(out.V(5, 1), p[16]);
}

TEST(MeshArrays, TetrahedraWithoutTrianglesGetTheirOutwardBoundary) {
  const TetMesh m = tet_box(2, 3, 2, 1.0, 1.5, 1.0);
  auto r = mesh_from_arrays(flat_positions(m.V), {}, flat_ids(m.T));
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  ASSERT_TRUE(std::holds_alternative<TetMesh>(*r));
  const auto& out = std::get<TetMesh>(*r);
  EXPECT_EQ(out.V, m.V);
  EXPECT_EQ(out.T, m.T);
  const auto expected = faces_used_once(m.T);
  // 2 * (2*3 + 3*2 + 2*2) squares of two triangles each.
  EXPECT_EQ(expected.size(), 2u * 2u * (6 + 6 + 4));
  EXPECT_EQ(out.F.rows(), static_cast<Eigen::Index>(expected.size()));
  EXPECT_EQ(sorted_triples(out.F), expected);
  // The box is convex: every outward normal points away from its centre.
  const Eigen::RowVector3d centre(0.5, 0.75, 0.5);
  for (Eigen::Index f = 0; f < out.F.rows(); ++f) {
    const Eigen::RowVector3d a = out.V.row(out.F(f, 0)), b = out.V.row(out.F(f, 1)),
                             c = out.V.row(out.F(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a).transpose();
    EXPECT_GT(n.dot(((a + b + c) / 3 - centre).transpose()), 0) << "face " << f;
  }
}

TEST(MeshArrays, TetrahedraWithTrianglesKeepTheGivenTriangles) {
  const TetMesh m = tet_box(1, 1, 1);
  Eigen::MatrixX3i F(2, 3);
  F << 0, 1, 2, 2, 1, 3;
  auto r = mesh_from_arrays(flat_positions(m.V), flat_ids(F), flat_ids(m.T));
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  ASSERT_TRUE(std::holds_alternative<TetMesh>(*r));
  EXPECT_EQ(std::get<TetMesh>(*r).F, F);
}

TEST(MeshArrays, LengthsThatAreNotAMultipleAreRefused) {
  const TriangleMesh m = grid(1, 1);
  std::vector<double> p = flat_positions(m.V);
  std::vector<std::uint32_t> f = flat_ids(m.F);
  p.push_back(0.5);
  auto r = mesh_from_arrays(p, f, {});
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(message_of(r).find("positions array has 13 numbers, not a multiple of 3"),
            std::string::npos)
      << message_of(r);
  p.pop_back();
  f.push_back(0);
  r = mesh_from_arrays(p, f, {});
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(message_of(r).find("triangle array has 7 ids, not a multiple of 3"), std::string::npos)
      << message_of(r);
  const std::vector<std::uint32_t> tets{0, 1, 2, 3, 0};
  r = mesh_from_arrays(p, {}, tets);
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(message_of(r).find("tetrahedron array has 5 ids, not a multiple of 4"),
            std::string::npos)
      << message_of(r);
}

TEST(MeshArrays, EmptyMeshesAreRefusedAndPositionsAloneAreAPointCloud) {
  const std::vector<std::uint32_t> f{0, 1, 2};
  auto r = mesh_from_arrays({}, f, {});
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(message_of(r).find("no vertices"), std::string::npos) << message_of(r);
  const std::vector<double> p(9, 0.0);
  r = mesh_from_arrays(p, {}, {});
  ASSERT_TRUE(r.is_ok()) << message_of(r);
  const auto* cloud = std::get_if<TriangleMesh>(&*r);
  ASSERT_NE(cloud, nullptr);
  EXPECT_EQ(cloud->V.rows(), 3);
  EXPECT_EQ(cloud->F.rows(), 0);
}

TEST(MeshArrays, NonFiniteCoordinatesAreRefusedNamingTheVertex) {
  const TriangleMesh m = grid(2, 2);
  const std::vector<std::uint32_t> f = flat_ids(m.F);
  for (double bad :
       {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
        -std::numeric_limits<double>::infinity()}) {
    std::vector<double> p = flat_positions(m.V);
    p[3 * 4 + 2] = bad;  // vertex 4, z
    p[3 * 7 + 0] = bad;  // vertex 7: only the first is named
    auto r = mesh_from_arrays(p, f, {});
    EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument) << bad;
    EXPECT_NE(message_of(r).find("vertex 4 has a non-finite coordinate"), std::string::npos)
        << message_of(r);
  }
}

TEST(MeshArrays, IdsOutOfRangeAreRefusedNamingTheElement) {
  const TetMesh m = tet_box(1, 1, 1);  // 8 vertices
  const std::vector<double> p = flat_positions(m.V);
  std::vector<std::uint32_t> f{0, 1, 2, 1, 2, 8};
  auto r = mesh_from_arrays(p, f, {});
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(message_of(r).find("triangle 1 references vertex 8 but there are 8 vertices"),
            std::string::npos)
      << message_of(r);
  f = {0, 1, 2, 0xffffffffu, 1, 2};  // a negative int on the wire reads as a huge id
  r = mesh_from_arrays(p, f, {});
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(message_of(r).find("triangle 1 references vertex 4294967295"), std::string::npos)
      << message_of(r);
  std::vector<std::uint32_t> t = flat_ids(m.T);
  t[4 * 3 + 1] = 20;
  r = mesh_from_arrays(p, {}, t);
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(message_of(r).find("tetrahedron 3 references vertex 20"), std::string::npos)
      << message_of(r);
  // The triangles are checked even when tetrahedra are given.
  f = {0, 1, 9};
  r = mesh_from_arrays(p, f, flat_ids(m.T));
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(message_of(r).find("triangle 0 references vertex 9"), std::string::npos)
      << message_of(r);
}

// vertex_normals (mesh.h): on a unit sphere they approach the positions; a rotation turns them
// with it; a vertex in no triangle gets zero.
TEST(VertexNormals, FollowTheSurfaceAndItsRotation) {
  const TriangleMesh m = icosphere(3);
  const Eigen::MatrixX3d N = vertex_normals(m.V, m.F);
  double worst = 0;
  for (Eigen::Index v = 0; v < m.V.rows(); ++v)
    worst = std::max(worst, (N.row(v) - m.V.row(v).normalized()).norm());
  EXPECT_LT(worst, 0.02);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.9, Eigen::Vector3d(1, 2, 3).normalized()).matrix();
  const Eigen::MatrixX3d NR = vertex_normals(m.V * R.transpose(), m.F);
  EXPECT_LT((NR - N * R.transpose()).cwiseAbs().maxCoeff(), 1e-12);
  Eigen::MatrixX3d V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 5, 5;
  Eigen::MatrixX3i F(1, 3);
  F << 0, 1, 2;
  const Eigen::MatrixX3d L = vertex_normals(V, F);
  EXPECT_EQ(L.row(0), Eigen::RowVector3d(0, 0, 1));
  EXPECT_EQ(L.row(3), Eigen::RowVector3d(0, 0, 0));
}

}  // namespace
}  // namespace deform
