#include "linalg/ordering.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <vector>

#include "laplacian/adjacency.h"
#include "mesh/primitives.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

bool is_permutation_of_n(const std::vector<int>& p) {
  std::vector<int> s = p;
  std::sort(s.begin(), s.end());
  for (std::size_t k = 0; k < s.size(); ++k)
    if (s[k] != static_cast<int>(k)) return false;
  return true;
}

TEST(Ordering, BreadthFirstAndFillReducingOrdersArePermutations) {
  for (const auto& a : testing::mesh_assets()) {
    const VertexAdjacency g = vertex_adjacency(a.mesh.vertex_count(), a.mesh.F);
    const std::vector<int> bfs = breadth_first_order(g);
    EXPECT_TRUE(is_permutation_of_n(bfs)) << a.name;
    const std::vector<int> rank = inverse_permutation(bfs);
    for (std::size_t k = 0; k < bfs.size(); ++k)
      EXPECT_EQ(rank[static_cast<std::size_t>(bfs[k])], static_cast<int>(k));
    for (CholeskyOrdering o : {CholeskyOrdering::Amd, CholeskyOrdering::Metis}) {
      auto order = fill_reducing_order(g, o);
      ASSERT_TRUE(order.is_ok()) << a.name << ": " << order.status().to_string();
      EXPECT_TRUE(is_permutation_of_n(*order)) << a.name;
    }
  }
}

TEST(Ordering, BreadthFirstOrderKeepsNeighboursClose) {
  // On a 60 x 60 grid the BFS fronts are diagonals: every edge spans < 2 * 61 positions.
  const TriangleMesh m = grid(60, 60);
  const VertexAdjacency g = vertex_adjacency(m.vertex_count(), m.F);
  const std::vector<int> rank = inverse_permutation(breadth_first_order(g));
  int worst = 0;
  for (int v = 0; v < g.vertex_count(); ++v)
    for (int p = g.offsets[v]; p < g.offsets[v + 1]; ++p)
      worst = std::max(worst, std::abs(rank[v] - rank[g.neighbors[p]]));
  EXPECT_LT(worst, 2 * 61);
}

}  // namespace
}  // namespace deform
