#include "laplacian/uniform_laplacian.h"

#include <gtest/gtest.h>

#include "core/laplacian/laplacian_test_util.h"
#include "laplacian/adjacency.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using testing::good_meshes;
using testing::max_abs;

TEST(UniformLaplacian, GraphLaplacianAndUmbrella) {
  for (const auto* a : good_meshes()) {
    const VertexAdjacency g = vertex_adjacency(a->mesh.vertex_count(), a->mesh.F);
    const Eigen::MatrixXd L = Eigen::MatrixXd(uniform_laplacian(g));
    const Eigen::MatrixXd U = Eigen::MatrixXd(umbrella_operator(g));
    EXPECT_LT(max_abs(L - L.transpose()), 1e-15) << a->name;
    EXPECT_LT(max_abs(L.rowwise().sum()), 1e-13) << a->name;
    EXPECT_LT(max_abs(U.rowwise().sum()), 1e-13) << a->name;
    for (int i = 0; i < L.rows(); ++i) {
      EXPECT_EQ(L(i, i), g.degree(i)) << a->name;
      EXPECT_DOUBLE_EQ(U(i, i), 1.0) << a->name;
    }
    // Umbrella: x_i minus the mean of the neighbours.
    const Eigen::MatrixX3d UV = U * a->mesh.V;
    for (int i = 0; i < g.vertex_count(); i += 7) {
      Eigen::RowVector3d mean = Eigen::RowVector3d::Zero();
      for (int p = g.offsets[i]; p < g.offsets[i + 1]; ++p) mean += a->mesh.V.row(g.neighbors[p]);
      mean /= g.degree(i);
      EXPECT_LT((UV.row(i) - (a->mesh.V.row(i) - mean)).norm(), 1e-14) << a->name;
    }
  }
}

}  // namespace
}  // namespace deform
