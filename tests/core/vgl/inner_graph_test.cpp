#include "vgl/inner_graph.h"

#include <gtest/gtest.h>

#include <random>
#include <set>

#include "common/index.h"
#include "mesh/primitives.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using namespace deform::testing;

TEST(InnerGraph, ClosedMeshesHaveNoBoundaryLoops) {
  for (const auto* a : closed_meshes()) EXPECT_TRUE(boundary_loops(a->mesh).empty()) << a->name;
}

TEST(InnerGraph, BoundaryLoopsOfAGridAndOfTwoSeparateHoles) {
  // A grid has one loop through all 4 n boundary vertices, the smallest of which is vertex 0.
  const TriangleMesh g = grid(4, 4);
  const auto loops = boundary_loops(g);
  ASSERT_EQ(loops.size(), 1u);
  EXPECT_EQ(loops[0].vertices, 16);
  EXPECT_EQ(loops[0].first, 0);
  // A cube without two opposite faces (4 triangles): two loops of 4 vertices.
  TriangleMesh c = cube_surface();
  ASSERT_EQ(c.F.rows(), 12);
  // Find the faces of the planes z = min and z = max and drop them.
  const double zmin = c.V.col(2).minCoeff(), zmax = c.V.col(2).maxCoeff();
  Eigen::MatrixX3i F(0, 3);
  for (Eigen::Index f = 0; f < c.F.rows(); ++f) {
    bool bottom = true, top = true;
    for (int k = 0; k < 3; ++k) {
      bottom = bottom && c.V(c.F(f, k), 2) == zmin;
      top = top && c.V(c.F(f, k), 2) == zmax;
    }
    if (bottom || top) continue;
    F.conservativeResize(F.rows() + 1, 3);
    F.row(F.rows() - 1) = c.F.row(f);
  }
  c.F = F;
  const auto two = boundary_loops(c);
  ASSERT_EQ(two.size(), 2u);
  EXPECT_EQ(two[0].vertices, 4);
  EXPECT_EQ(two[1].vertices, 4);
}

TEST(InnerGraph, OpenSurfaceIsRefusedNamingItsLoops) {
  InnerGraphOptions o;
  o.spacing = 0.2;
  const auto g = volumetric_graph(grid(4, 4), o);
  ASSERT_FALSE(g.is_ok());
  EXPECT_EQ(g.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(g.status().message().find("1 boundary loop (16 vertices from vertex 0)"),
            std::string::npos)
      << g.status().message();
}

// Oracle: a point is inside a sphere of radius r when |q| < r; the icosphere's faces lie within
// r (1 - cos of half an edge's angle) of the sphere, so points farther than that from it are
// classified by their radius.
TEST(InnerGraph, InsideMatchesTheSphereAwayFromItsSurface) {
  const TriangleMesh s = icosphere(3);
  const double r = s.V.row(0).norm();
  std::mt19937 rng{7};
  std::uniform_real_distribution<double> u(-1.3 * r, 1.3 * r);
  Eigen::MatrixX3d Q(4000, 3);
  for (Eigen::Index i = 0; i < Q.rows(); ++i) Q.row(i) << u(rng), u(rng), u(rng);
  const std::vector<char> in = inside_closed_surface(s, Q);
  int checked = 0;
  for (Eigen::Index i = 0; i < Q.rows(); ++i) {
    const double d = Q.row(i).norm();
    if (std::abs(d - r) < 0.02 * r) continue;
    ++checked;
    EXPECT_EQ(in[to_size(i)] != 0, d < r) << "point " << i << " at radius " << d / r;
  }
  EXPECT_GT(checked, 3000);
  // Reversed orientation: the same answer (nonzero winding number).
  TriangleMesh flipped = s;
  flipped.F.col(1).swap(flipped.F.col(2));
  EXPECT_EQ(inside_closed_surface(flipped, Q), in);
}

TEST(InnerGraph, GraphOfASphereIsInsideSymmetricAndConnected) {
  const TriangleMesh s = icosphere(3);
  const double r = s.V.row(0).norm();
  InnerGraphOptions o;
  o.spacing = 0.15 * r;
  const auto g = volumetric_graph(s, o);
  ASSERT_TRUE(g.is_ok()) << g.status().to_string();
  EXPECT_EQ(g->surface, s.vertex_count());
  EXPECT_GT(g->shell, 50);
  EXPECT_GT(g->lattice, 500);
  const int N = static_cast<int>(g->P.rows());
  EXPECT_EQ(N, g->surface + g->shell + g->lattice);
  EXPECT_EQ(g->adjacency.vertex_count(), N);
  // Surface points are the mesh's vertices; inner points are strictly inside.
  EXPECT_EQ(g->P.topRows(g->surface), s.V);
  for (int i = g->surface; i < N; ++i) EXPECT_LT(g->P.row(i).norm(), r) << i;
  // Shell points lie near the surface, about offset * spacing deep.
  for (int i = g->surface; i < g->surface + g->shell; ++i)
    EXPECT_GT(g->P.row(i).norm(), r - 2 * o.spacing) << i;
  // Symmetric adjacency with symmetric weights; every inner point reaches the surface.
  for (int i = 0; i < N; ++i) {
    for (int p = g->adjacency.offsets[i]; p < g->adjacency.offsets[i + 1]; ++p) {
      const int j = g->adjacency.neighbors[to_size(p)];
      const int q = g->adjacency.find(j, i);
      ASSERT_GE(q, 0) << i << " " << j;
      EXPECT_EQ(g->w[to_size(p)], g->w[to_size(q)]);
    }
  }
  std::vector<char> seen(to_size(N), 0);
  std::vector<int> queue{0};
  seen[0] = 1;
  for (std::size_t k = 0; k < queue.size(); ++k)
    for (int p = g->adjacency.offsets[queue[k]]; p < g->adjacency.offsets[queue[k] + 1]; ++p) {
      const int j = g->adjacency.neighbors[to_size(p)];
      if (!seen[to_size(j)]) seen[to_size(j)] = 1, queue.push_back(j);
    }
  EXPECT_EQ(static_cast<int>(queue.size()), N);
}

TEST(InnerGraph, LatticeEdgesDoNotBridgeAGapOutside) {
  // Two unit cubes 0.3 apart along x: with spacing 0.5 no inner edge joins them (midpoints in
  // the gap are outside).
  TriangleMesh a = cube_surface();
  TriangleMesh two;
  two.V.resize(2 * a.V.rows(), 3);
  two.F.resize(2 * a.F.rows(), 3);
  const double width = a.V.col(0).maxCoeff() - a.V.col(0).minCoeff();
  two.V.topRows(a.V.rows()) = a.V;
  two.V.bottomRows(a.V.rows()) = a.V;
  two.V.bottomRows(a.V.rows()).col(0).array() += width * 1.3;
  two.F.topRows(a.F.rows()) = a.F;
  two.F.bottomRows(a.F.rows()) = a.F.array() + static_cast<int>(a.V.rows());
  InnerGraphOptions o;
  o.spacing = 0.25 * width;
  const auto g = volumetric_graph(two, o);
  ASSERT_TRUE(g.is_ok()) << g.status().to_string();
  const double split = a.V.col(0).maxCoeff() + 0.15 * width;
  int crossing = 0;
  for (int i = 0; i < g->adjacency.vertex_count(); ++i)
    for (int p = g->adjacency.offsets[i]; p < g->adjacency.offsets[i + 1]; ++p) {
      const int j = g->adjacency.neighbors[to_size(p)];
      crossing += (g->P(i, 0) < split) != (g->P(j, 0) < split);
    }
  EXPECT_EQ(crossing, 0);
  EXPECT_GT(g->lattice, 0);
}

}  // namespace
}  // namespace deform
