// validate_mesh / check_deformable: the generated assets, one small hand-made mesh per
// problem, and the real shared meshes (whose known defects are asserted, so that a change in
// the data or in the checks is noticed).
#include "mesh/validate.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <numeric>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "io/mesh_io.h"
#include "mesh/primitives.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

TriangleMesh make(std::initializer_list<std::array<double, 3>> v,
                  std::initializer_list<std::array<int, 3>> f) {
  TriangleMesh m;
  m.V.resize(static_cast<Eigen::Index>(v.size()), 3);
  m.F.resize(static_cast<Eigen::Index>(f.size()), 3);
  Eigen::Index i = 0;
  for (const auto& p : v) m.V.row(i++) << p[0], p[1], p[2];
  i = 0;
  for (const auto& t : f) m.F.row(i++) << t[0], t[1], t[2];
  return m;
}

::testing::AssertionResult rejected(const ValidationReport& r,
                                    std::initializer_list<std::string_view> needles) {
  const Status s = check_deformable(r);
  if (s.is_ok()) return ::testing::AssertionFailure() << "accepted: " << r.summary();
  if (s.code() != ErrorCode::InvalidArgument)
    return ::testing::AssertionFailure() << "wrong code: " << s.to_string();
  for (std::string_view n : needles)
    if (s.message().find(n) == std::string::npos)
      return ::testing::AssertionFailure() << "'" << n << "' not in: " << s.message();
  return ::testing::AssertionSuccess() << s.message();
}

TEST(Validate, GoodAssetsPassAndReportTheirShape) {
  for (const auto& a : testing::mesh_assets()) {
    SCOPED_TRACE(a.name);
    const ValidationReport r = validate_mesh(a.mesh);
    EXPECT_EQ(r.vertex_count, a.mesh.vertex_count());
    EXPECT_EQ(r.face_count, a.mesh.face_count());
    EXPECT_TRUE(r.consistently_oriented) << r.summary();
    EXPECT_EQ(r.boundary_edge_count == 0, a.closed) << r.summary();
    EXPECT_EQ(r.non_manifold_vertices.empty() && r.non_manifold_edges.empty(), a.manifold)
        << r.summary();
    EXPECT_EQ(!r.degenerate_faces.empty(), a.degenerate) << r.summary();
    EXPECT_EQ(r.ok(), a.manifold && !a.degenerate) << r.summary();
  }
}

TEST(Validate, ClosedAndOpenCounts) {
  const ValidationReport cube = validate_mesh(cube_surface());
  EXPECT_EQ(cube.component_count, 1);
  EXPECT_EQ(cube.boundary_loop_count, 0);
  EXPECT_NE(cube.summary().find("closed"), std::string::npos) << cube.summary();
  EXPECT_NE(cube.summary().find("no problems"), std::string::npos) << cube.summary();
  const ValidationReport g = validate_mesh(grid(4, 3));
  EXPECT_EQ(g.boundary_loop_count, 1);
  EXPECT_EQ(g.boundary_edge_count, 2 * (4 + 3));
  const ValidationReport torus_r = validate_mesh(torus(16, 8, 1.0, 0.3));
  EXPECT_EQ(torus_r.boundary_edge_count, 0);
  EXPECT_TRUE(torus_r.ok());
  // The cylinder's caps close it.
  const ValidationReport tube_r = validate_mesh(cylinder(12, 3, 1.0, 2.0));
  EXPECT_EQ(tube_r.boundary_loop_count, 0);
  EXPECT_TRUE(tube_r.ok()) << tube_r.summary();
}

TEST(Validate, BowtieVertexIsNonManifold) {
  const testing::NamedMesh* bowtie = testing::find_asset("bowtie");
  ASSERT_NE(bowtie, nullptr);
  const ValidationReport r = validate_mesh(bowtie->mesh);
  EXPECT_EQ(r.non_manifold_vertices.count, 1);
  EXPECT_EQ(r.non_manifold_vertices.first, std::vector<int>{0});
  EXPECT_TRUE(r.non_manifold_edges.empty());
  EXPECT_TRUE(rejected(r, {"vertex 0 is non-manifold", "1 non-manifold vertex in all: 0"}));
}

TEST(Validate, DegenerateAssetHasZeroAreaFaces) {
  const testing::NamedMesh* deg = testing::find_asset("degenerate");
  ASSERT_NE(deg, nullptr);
  const ValidationReport r = validate_mesh(deg->mesh);
  EXPECT_EQ(r.degenerate_faces.count, 2) << r.summary();
  EXPECT_TRUE(rejected(r, {"is degenerate (zero area)", "2 degenerate faces in all"}));
}

TEST(Validate, DegenerateFacesListsTheFirstIds) {
  TriangleMesh m = grid(3, 3);
  // Collapse three faces by moving their vertices onto a neighbour.
  const int bad[] = {0, 4, 9};
  for (int f : bad) m.V.row(m.F(f, 2)) = m.V.row(m.F(f, 1));
  const ValidationReport r = validate_mesh(m);
  ASSERT_GE(r.degenerate_faces.count, 3) << r.summary();
  EXPECT_EQ(r.degenerate_faces.first[0], 0);
  EXPECT_TRUE(rejected(r, {"face 0 is degenerate (zero area)", "degenerate faces in all: 0, "}));
}

TEST(Validate, NearZeroAreaIsRelativeToTheBoundingBox) {
  // A sliver of relative area 1e-16 in a unit-size mesh is degenerate; the same shape scaled
  // by 1e-9 is still degenerate; a well-shaped triangle at 1e-9 scale is not.
  TriangleMesh sliver =
      make({{0, 0, 0}, {1, 0, 0}, {0.5, 1e-16, 0}, {0, 1, 0}}, {{0, 1, 2}, {0, 1, 3}});
  EXPECT_EQ(validate_mesh(sliver).degenerate_faces.first, std::vector<int>{0});
  sliver.V *= 1e-9;
  EXPECT_EQ(validate_mesh(sliver).degenerate_faces.first, std::vector<int>{0});
  TriangleMesh tiny = cube_surface();
  tiny.V *= 1e-9;
  EXPECT_TRUE(validate_mesh(tiny).ok());
}

TEST(Validate, RepeatedVertexId) {
  const TriangleMesh m = make({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}, {0, 1, 1}});
  const ValidationReport r = validate_mesh(m);
  EXPECT_EQ(r.degenerate_faces.first, std::vector<int>{1});
  EXPECT_EQ(r.repeated_vertex_faces.first, std::vector<int>{1});
  EXPECT_TRUE(rejected(r, {"face 1 is degenerate (repeated vertex id)"}));
}

TEST(Validate, DuplicateFacesWhateverTheirOrientation) {
  TriangleMesh m = cube_surface();
  m.F.conservativeResize(14, 3);
  m.F.row(12) = m.F.row(5);
  m.F.row(13) = m.F.row(7).reverse().eval();
  const ValidationReport r = validate_mesh(m);
  EXPECT_EQ(r.duplicate_faces.count, 2);
  EXPECT_EQ(r.duplicate_faces.first, (std::vector<int>{12, 13}));
  EXPECT_TRUE(rejected(r, {"face 12 duplicates", "2 duplicate faces in all: 12, 13"}));
}

TEST(Validate, NonManifoldEdge) {
  // Three triangles on edge (0, 1).
  const TriangleMesh m = make({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}},
                              {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}});
  const ValidationReport r = validate_mesh(m);
  EXPECT_EQ(r.non_manifold_edges.count, 1);
  EXPECT_EQ(r.non_manifold_edges.first, (std::vector<std::array<int, 2>>{{0, 1}}));
  EXPECT_TRUE(r.non_manifold_vertices.empty()) << r.summary();
  EXPECT_TRUE(rejected(r, {"edge (0, 1) is non-manifold", "1 non-manifold edge in all: (0, 1)"}));
}

TEST(Validate, TwoConesSharingAnApexAreNonManifoldAtTheApex) {
  // Two closed fans (cones without bases are open; make two pyramids sharing vertex 0).
  TriangleMesh m = make(
      {{0, 0, 0}, {1, 0, 1}, {0, 1, 1}, {-1, 0, 1}, {1, 0, -1}, {0, 1, -1}, {-1, 0, -1}},
      {{0, 1, 2}, {0, 2, 3}, {0, 3, 1}, {1, 3, 2}, {0, 5, 4}, {0, 6, 5}, {0, 4, 6}, {4, 5, 6}});
  const ValidationReport r = validate_mesh(m);
  EXPECT_EQ(r.non_manifold_vertices.first, std::vector<int>{0}) << r.summary();
  EXPECT_EQ(r.component_count, 1);
  EXPECT_EQ(r.boundary_edge_count, 0);
}

TEST(Validate, UnreferencedVertex) {
  TriangleMesh m = cube_surface();
  m.V.conservativeResize(10, 3);
  m.V.row(8) << 5, 5, 5;
  m.V.row(9) << 6, 6, 6;
  const ValidationReport r = validate_mesh(m);
  EXPECT_EQ(r.unreferenced_vertices.first, (std::vector<int>{8, 9}));
  EXPECT_EQ(r.component_count, 1);
  EXPECT_TRUE(rejected(r, {"vertex 8 is unreferenced", "2 unreferenced vertices in all: 8, 9"}));
}

TEST(Validate, NonFiniteCoordinates) {
  TriangleMesh m = cube_surface();
  m.V(3, 1) = std::numeric_limits<double>::quiet_NaN();
  m.V(6, 2) = -std::numeric_limits<double>::infinity();
  const ValidationReport r = validate_mesh(m);
  EXPECT_EQ(r.non_finite_vertices.first, (std::vector<int>{3, 6}));
  EXPECT_TRUE(r.degenerate_faces.empty()) << "NaN areas are not degenerate: " << r.summary();
  EXPECT_TRUE(
      rejected(r, {"vertex 3 has a non-finite coordinate", "2 non-finite vertices in all: 3, 6"}));
}

TEST(Validate, OutOfRangeIdsAreReportedNotRead) {
  TriangleMesh m = cube_surface();
  m.F(2, 1) = 8;
  m.F(4, 0) = -1;
  m.F(11, 2) = 1 << 30;
  const ValidationReport r = validate_mesh(m);
  EXPECT_EQ(r.invalid_faces.first, (std::vector<int>{2, 4, 11}));
  EXPECT_TRUE(rejected(r, {"face 2 references a vertex id outside", "3 invalid faces"}));
}

TEST(Validate, InconsistentOrientationIsReportedButAllowed) {
  TriangleMesh m = icosphere(1);
  std::swap(m.F(7, 1), m.F(7, 2));
  const ValidationReport r = validate_mesh(m);
  EXPECT_FALSE(r.consistently_oriented);
  EXPECT_EQ(r.inconsistent_edges.count, 3);
  EXPECT_EQ(r.inconsistently_oriented_components, 1);
  EXPECT_TRUE(check_deformable(r).is_ok());
  EXPECT_NE(r.summary().find("not consistently oriented"), std::string::npos);
}

TEST(Validate, SeveralComponentsAndBoundaryLoops) {
  TriangleMesh a = grid(2, 2);
  TriangleMesh b = grid(3, 1);
  TriangleMesh m;
  m.V.resize(a.V.rows() + b.V.rows(), 3);
  m.V << a.V, (b.V.array() + 5.0).matrix();
  m.F.resize(a.F.rows() + b.F.rows(), 3);
  m.F << a.F, (b.F.array() + a.vertex_count()).matrix();
  const ValidationReport r = validate_mesh(m);
  EXPECT_EQ(r.component_count, 2);
  EXPECT_EQ(r.boundary_loop_count, 2);
  EXPECT_TRUE(r.ok()) << r.summary();
}

TEST(Validate, MessageListsOtherProblemsToo) {
  TriangleMesh m = make({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {9, 9, 9}}, {{0, 1, 2}, {0, 1, 1}});
  const Status s = check_deformable(validate_mesh(m));
  EXPECT_NE(s.message().find("also: 1 unreferenced vertex"), std::string::npos) << s.message();
}

TEST(Validate, EveryFaceRepeatsAnId) {
  // No face has three distinct ids, so there is no edge at all (found by fuzzing).
  const TriangleMesh m = make({{0, 0, 0}, {1, 0, 0}}, {{0, 0, 1}, {1, 1, 1}});
  const ValidationReport r = validate_mesh(m);
  EXPECT_EQ(r.degenerate_faces.count, 2);
  EXPECT_EQ(r.boundary_edge_count, 0);
  EXPECT_EQ(r.component_count, 1);
}

TEST(Validate, EmptyMesh) {
  const ValidationReport r = validate_mesh(TriangleMesh{});
  EXPECT_EQ(r.vertex_count, 0);
  EXPECT_TRUE(check_deformable(r).is_ok());
}

TEST(ValidateTets, TetBoxIsValid) {
  const TetMesh m = tet_box(3, 2, 2);
  const ValidationReport r = validate_mesh(m);
  EXPECT_TRUE(r.is_volume);
  EXPECT_EQ(r.tet_count, m.tet_count());
  EXPECT_EQ(r.component_count, 1);
  EXPECT_EQ(r.boundary_face_count, m.F.rows());
  EXPECT_TRUE(r.ok()) << r.summary();
}

TEST(ValidateTets, InvertedAndDegenerateTets) {
  TetMesh m = tet_box(1, 1, 1);
  std::swap(m.T(2, 0), m.T(2, 1));  // inverted
  m.T(4, 3) = m.T(4, 0);            // repeated id
  const ValidationReport r = validate_mesh(m);
  EXPECT_EQ(r.inverted_tets.first, std::vector<int>{2});
  EXPECT_EQ(r.degenerate_tets.first, std::vector<int>{4});
  EXPECT_TRUE(rejected(r, {"tetrahedron 4 is degenerate", "also: 1 inverted tetrahedron"}));
  TetMesh flat = tet_box(1, 1, 1);
  flat.V.col(2).setZero();  // every tet flat
  const ValidationReport rf = validate_mesh(flat);
  EXPECT_EQ(rf.degenerate_tets.count, 6);
  TetMesh inv = tet_box(1, 1, 1);
  std::swap(inv.T(0, 2), inv.T(0, 3));
  EXPECT_TRUE(rejected(validate_mesh(inv), {"tetrahedron 0 is inverted (negative volume)"}));
}

TEST(ValidateTets, OutOfRangeDuplicateAndUnreferenced) {
  TetMesh m = tet_box(1, 1, 1);
  m.V.conservativeResize(m.V.rows() + 1, 3);
  m.V.row(m.V.rows() - 1) << 3, 3, 3;
  m.T.conservativeResize(m.T.rows() + 2, 4);
  m.T.row(6) = m.T.row(1);
  m.T.row(7) << 0, 1, 2, 99;
  m.F(0, 0) = -4;
  const ValidationReport r = validate_mesh(m);
  EXPECT_EQ(r.invalid_tets.first, std::vector<int>{7});
  EXPECT_EQ(r.duplicate_tets.first, std::vector<int>{6});
  EXPECT_EQ(r.unreferenced_vertices.first, std::vector<int>{8});
  EXPECT_EQ(r.invalid_faces.first, std::vector<int>{0});
  EXPECT_TRUE(rejected(
      r, {"invalid face", "invalid tetrahedron", "duplicate tetrahedron", "unreferenced vert"}));
}

TEST(ValidateTets, ThreeTetsOnOneTriangle) {
  TetMesh m;
  m.V.resize(6, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0.3, 0.3, 1;
  m.T.resize(3, 4);
  m.T << 0, 1, 2, 3, 0, 2, 1, 4, 0, 1, 2, 5;
  const ValidationReport r = validate_mesh(m);
  EXPECT_EQ(r.non_manifold_tet_faces.count, 1);
  EXPECT_TRUE(rejected(r, {"triangle (0, 1, 2) is shared by more than 2 tetrahedra"}));
}

// --- the shared meshes -----------------------------------------------------------------------

// Independent counts for the golden values below, with plain std containers (the validator uses
// bucket sorts and one pass over the faces). Faces with an id out of range or a repeated id are
// left out, as the validator's definitions in validate.h say.
bool distinct_valid(const Eigen::MatrixX3i& F, Eigen::Index f, int n) {
  for (int k = 0; k < 3; ++k)
    if (F(f, k) < 0 || F(f, k) >= n) return false;
  return F(f, 0) != F(f, 1) && F(f, 1) != F(f, 2) && F(f, 0) != F(f, 2);
}

std::array<int, 3> sorted_triple(int a, int b, int c) {
  std::array<int, 3> t{a, b, c};
  std::sort(t.begin(), t.end());
  return t;
}

// Faces whose vertex set an earlier face already has, in ascending order.
std::vector<int> duplicate_faces_by_map(const TriangleMesh& m) {
  std::map<std::array<int, 3>, int> seen;
  std::vector<int> out;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    if (!distinct_valid(m.F, f, m.vertex_count())) continue;
    if (seen[sorted_triple(m.F(f, 0), m.F(f, 1), m.F(f, 2))]++ > 0)
      out.push_back(static_cast<int>(f));
  }
  return out;
}

int non_manifold_edges_by_map(const TriangleMesh& m) {
  std::map<std::pair<int, int>, int> uses;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    if (!distinct_valid(m.F, f, m.vertex_count())) continue;
    for (int k = 0; k < 3; ++k) {
      const int a = m.F(f, k), b = m.F(f, (k + 1) % 3);
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
  }
  return static_cast<int>(
      std::count_if(uses.begin(), uses.end(), [](const auto& u) { return u.second > 2; }));
}

// Vertices whose faces fall into more than one fan: faces around v are joined when they share
// another vertex (an edge through v); counted with a small union-find per vertex.
int non_manifold_vertices_by_fans(const TriangleMesh& m) {
  std::vector<std::vector<int>> around(static_cast<std::size_t>(m.vertex_count()));
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    if (!distinct_valid(m.F, f, m.vertex_count())) continue;
    for (int k = 0; k < 3; ++k) around[m.F(f, k)].push_back(static_cast<int>(f));
  }
  int count = 0;
  for (int v = 0; v < m.vertex_count(); ++v) {
    const std::vector<int>& faces = around[static_cast<std::size_t>(v)];
    std::vector<int> parent(faces.size());
    std::iota(parent.begin(), parent.end(), 0);
    std::function<int(int)> root = [&](int i) {
      return parent[i] == i ? i : parent[i] = root(parent[i]);
    };
    std::map<int, int> first_face_with;  // other vertex -> a face around v that has it
    for (int i = 0; i < static_cast<int>(faces.size()); ++i) {
      for (int k = 0; k < 3; ++k) {
        const int w = m.F(faces[i], k);
        if (w == v) continue;
        const auto [it, fresh] = first_face_with.emplace(w, i);
        if (!fresh) parent[root(i)] = root(it->second);
      }
    }
    int fans = 0;
    for (int i = 0; i < static_cast<int>(faces.size()); ++i) fans += root(i) == i;
    count += fans > 1;
  }
  return count;
}

// Whether every id of element e is in [0, n).
bool in_range(const Eigen::MatrixXi& elements, Eigen::Index e, int n) {
  return (elements.row(e).array() >= 0).all() && (elements.row(e).array() < n).all();
}

int unreferenced_by_marks(int vertex_count, const Eigen::MatrixXi& elements) {
  std::vector<bool> used(static_cast<std::size_t>(vertex_count), false);
  for (Eigen::Index e = 0; e < elements.rows(); ++e) {
    if (!in_range(elements, e, vertex_count)) continue;
    for (Eigen::Index k = 0; k < elements.cols(); ++k) used[elements(e, k)] = true;
  }
  return static_cast<int>(std::count(used.begin(), used.end(), false));
}

int tet_faces_used_once_by_map(const TetMesh& m) {
  std::map<std::array<int, 3>, int> uses;
  for (Eigen::Index t = 0; t < m.T.rows(); ++t)
    for (int skip = 0; skip < 4; ++skip) {
      int c[3], k = 0;
      for (int i = 0; i < 4; ++i)
        if (i != skip) c[k++] = m.T(t, i);
      ++uses[sorted_triple(c[0], c[1], c[2])];
    }
  return static_cast<int>(
      std::count_if(uses.begin(), uses.end(), [](const auto& u) { return u.second == 1; }));
}

// Connected components of the referenced vertices through the elements (union-find).
int components_by_union_find(int vertex_count, const Eigen::MatrixXi& elements) {
  std::vector<int> parent(static_cast<std::size_t>(vertex_count));
  std::iota(parent.begin(), parent.end(), 0);
  auto root = [&](int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  std::vector<bool> used(static_cast<std::size_t>(vertex_count), false);
  for (Eigen::Index e = 0; e < elements.rows(); ++e) {
    if (!in_range(elements, e, vertex_count)) continue;
    for (Eigen::Index k = 0; k < elements.cols(); ++k) {
      used[elements(e, k)] = true;
      parent[root(elements(e, k))] = root(elements(e, 0));
    }
  }
  int count = 0;
  for (int v = 0; v < vertex_count; ++v) count += used[v] && root(v) == v;
  return count;
}

struct Expected {
  const char* path;
  bool deformable;
  const char* problem;  ///< substring of check_deformable's message when not deformable
};

const Expected kExpected[] = {
    {"meshes/knight.off", true, ""},
    {"meshes/max.obj", true, ""},
    {"meshes/armadillo.obj", true, ""},
    {"meshes/armadillo-173k.ply", true, ""},
    {"meshes/armadillo-692k.ply", true, ""},
    // The Stanford bunny scan lists 1113 vertices that no face uses.
    {"meshes/bunny.obj", false, "1113 unreferenced vertices"},
    {"meshes/spot.obj", true, ""},
    {"meshes/camelhead.off", true, ""},
    {"meshes/cheburashka.off", true, ""},
    {"meshes/fertility.off", true, ""},
    {"meshes/3holes.off", true, ""},
    {"meshes/fandisk.off", true, ""},
    {"meshes/cow.off", true, ""},
    {"meshes/homer.obj", true, ""},
    {"meshes/woody-2d.obj", true, ""},
    {"meshes/alligator-2d.obj", true, ""},
    {"meshes/bunny-tet.mesh", true, ""},
    {"meshes/hand-tet.mesh", true, ""},
    {"meshes/octopus-tet.mesh", true, ""},
    {"meshes/planexy.off", true, ""},
    {"meshes/grid.off", true, ""},
    {"meshes/transfer/horse_ref.obj", true, ""},
    {"meshes/transfer/horse-01.obj", true, ""},
    {"meshes/transfer/horse-04.obj", true, ""},
    {"meshes/transfer/horse-07.obj", true, ""},
    // The camel has 14 faces doubled with the opposite orientation (two-sided fins), hence
    // 26 non-manifold edges and 3 non-manifold vertices.
    {"meshes/transfer/camel_ref.obj", false, "14 duplicate faces in all"},
};

TEST(ValidateShared, KnownResults) {
  std::vector<std::string> paths;
  for (const Expected& e : kExpected) paths.push_back(e.path);
  const std::vector<std::string> present = testing::present_shared(paths);
  if (present.empty()) GTEST_SKIP() << "none of the shared meshes is available";
  for (const Expected& e : kExpected) {
    if (std::find(present.begin(), present.end(), e.path) == present.end()) continue;  // recorded
    SCOPED_TRACE(e.path);
    const auto r = read_mesh_file(testing::shared_path(e.path));
    ASSERT_TRUE(r.is_ok()) << r.status().to_string();
    const ValidationReport rep = std::visit([](const auto& m) { return validate_mesh(m); }, *r);
    const Status s = check_deformable(rep);
    EXPECT_EQ(s.is_ok(), e.deformable) << rep.summary();
    if (!e.deformable) {
      EXPECT_NE(s.message().find(e.problem), std::string::npos) << s.message();
    }
    // One component each, counted again by union-find over the faces (tets for a TetMesh).
    const int components = std::visit(
        [](const auto& m) {
          if constexpr (std::is_same_v<std::decay_t<decltype(m)>, TetMesh>) {
            return components_by_union_find(m.vertex_count(), m.T);
          } else {
            return components_by_union_find(m.vertex_count(), m.F);
          }
        },
        *r);
    EXPECT_EQ(rep.component_count, components) << rep.summary();
    EXPECT_EQ(rep.component_count, 1) << rep.summary();
  }
}

TEST(ValidateShared, CamelDefectsInDetail) {
  DEFORM_REQUIRE_SHARED("meshes/transfer/camel_ref.obj");
  const auto r = read_mesh_file(testing::shared_path("meshes/transfer/camel_ref.obj"));
  ASSERT_TRUE(r.is_ok());
  const TriangleMesh& m = std::get<TriangleMesh>(*r);
  const ValidationReport rep = validate_mesh(m);
  // The counts again, by a map of sorted vertex triples, a map of edges and a union-find of the
  // fans around each vertex; the constants are what both gave when this test was written (the
  // camel's two-sided fins, see kExpected).
  const std::vector<int> duplicates = duplicate_faces_by_map(m);
  EXPECT_EQ(rep.duplicate_faces.count, static_cast<int>(duplicates.size()));
  ASSERT_FALSE(duplicates.empty());
  ASSERT_FALSE(rep.duplicate_faces.first.empty());
  EXPECT_EQ(rep.duplicate_faces.first[0], duplicates[0]);
  EXPECT_EQ(rep.non_manifold_edges.count, non_manifold_edges_by_map(m));
  EXPECT_EQ(rep.non_manifold_vertices.count, non_manifold_vertices_by_fans(m));
  EXPECT_EQ(rep.duplicate_faces.count, 14);
  EXPECT_EQ(rep.duplicate_faces.first[0], 12585);
  EXPECT_EQ(rep.non_manifold_edges.count, 26);
  EXPECT_EQ(rep.non_manifold_vertices.count, 3);
}

TEST(ValidateShared, BunnyUnreferencedVertices) {
  DEFORM_REQUIRE_SHARED("meshes/bunny.obj");
  const auto r = read_mesh_file(testing::shared_path("meshes/bunny.obj"));
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  const TriangleMesh& m = std::get<TriangleMesh>(*r);
  const ValidationReport rep = validate_mesh(m);
  // Marked with a std::vector<bool> over the faces; 1113 is the count of the Stanford scan
  // (kExpected's message), found by both when this test was written.
  const int unreferenced = unreferenced_by_marks(m.vertex_count(), m.F);
  EXPECT_EQ(rep.unreferenced_vertices.count, unreferenced);
  EXPECT_EQ(rep.unreferenced_vertices.count, 1113);
}

TEST(ValidateShared, BunnyTetFillsItsConvexHull) {
  // Its tets' boundary has 670 triangles; its Triangles block (the bunny's surface, 6966
  // triangles) lies mostly inside the volume.
  DEFORM_REQUIRE_SHARED("meshes/bunny-tet.mesh");
  const auto r = read_mesh_file(testing::shared_path("meshes/bunny-tet.mesh"));
  ASSERT_TRUE(r.is_ok());
  const TetMesh& m = std::get<TetMesh>(*r);
  const ValidationReport rep = validate_mesh(m);
  // Tet faces used once, counted with a map of sorted triples; the file's Triangles block.
  // 670 and 6966 are what these gave when this test was written.
  EXPECT_EQ(rep.boundary_face_count, tet_faces_used_once_by_map(m));
  EXPECT_EQ(rep.face_count, static_cast<int>(m.F.rows()));
  EXPECT_EQ(rep.unreferenced_vertices.count, unreferenced_by_marks(m.vertex_count(), m.T));
  EXPECT_EQ(rep.boundary_face_count, 670);
  EXPECT_EQ(rep.face_count, 6966);
  EXPECT_TRUE(rep.ok()) << rep.summary();
}

TEST(ValidateShared, Armadillo692kValidates) {
  DEFORM_REQUIRE_SHARED("meshes/armadillo-692k.ply");
  const auto r = read_mesh_file(testing::shared_path("meshes/armadillo-692k.ply"));
  ASSERT_TRUE(r.is_ok());
  const auto t0 = std::chrono::steady_clock::now();
  const ValidationReport rep = validate_mesh(std::get<TriangleMesh>(*r));
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  RecordProperty("validate_ms", std::to_string(ms));
  EXPECT_TRUE(rep.ok()) << rep.summary();
}

}  // namespace
}  // namespace deform
