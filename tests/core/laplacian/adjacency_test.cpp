#include "laplacian/adjacency.h"

#include <gtest/gtest.h>

#include <vector>

#include "support/test_meshes.h"

namespace deform {
namespace {

using testing::mesh_assets;

TEST(Adjacency, SymmetricSortedAndReverseEntries) {
  for (const auto& a : mesh_assets()) {
    const VertexAdjacency g = vertex_adjacency(a.mesh.vertex_count(), a.mesh.F);
    const std::vector<int> rev = reverse_entries(g);
    for (int i = 0; i < g.vertex_count(); ++i) {
      for (int p = g.offsets[i]; p < g.offsets[i + 1]; ++p) {
        const int j = g.neighbors[p];
        if (p > g.offsets[i]) {
          EXPECT_LT(g.neighbors[p - 1], j) << a.name;
        }
        EXPECT_NE(i, j);
        ASSERT_GE(g.find(j, i), 0) << a.name;
        EXPECT_EQ(rev[p], g.find(j, i)) << a.name;
      }
    }
  }
}

}  // namespace
}  // namespace deform
