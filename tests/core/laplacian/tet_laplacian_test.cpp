#include "laplacian/tet_laplacian.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <random>

#include "core/laplacian/laplacian_test_util.h"
#include "laplacian/cotan_laplacian.h"
#include "laplacian/mass_matrix.h"
#include "mesh/primitives.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using testing::max_abs;

TEST(TetLaplacian, RowsSumToZeroSymmetricPsdAndExactOnLinearFunctions) {
  const TetMesh m = tet_box(3, 3, 3, 1.0, 2.0, 1.5);
  auto L = cotan_laplacian(m);
  ASSERT_TRUE(L.is_ok()) << L.status().to_string();
  const Eigen::MatrixXd D = Eigen::MatrixXd(*L);
  EXPECT_LT(max_abs(D - D.transpose()), 1e-14 * max_abs(D));
  EXPECT_LT(max_abs(D.rowwise().sum()), 1e-13 * max_abs(D));
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(D);
  EXPECT_GE(eig.eigenvalues().minCoeff(), -1e-12 * max_abs(D));
  // Jitter the interior vertices: obtuse dihedral angles, still exact.
  TetMesh j = m;
  std::mt19937 rng{7};
  std::uniform_real_distribution<double> u(-0.08, 0.08);
  auto inside = [&](int v) {
    const Eigen::RowVector3d p = m.V.row(v);
    return p.x() > 1e-9 && p.x() < 1 - 1e-9 && p.y() > 1e-9 && p.y() < 2 - 1e-9 && p.z() > 1e-9 &&
           p.z() < 1.5 - 1e-9;
  };
  for (int v = 0; v < j.vertex_count(); ++v)
    if (inside(v)) j.V.row(v) += Eigen::RowVector3d(u(rng), u(rng), u(rng));
  auto LJ = cotan_laplacian(j);
  ASSERT_TRUE(LJ.is_ok());
  const Eigen::MatrixX3d LV = *LJ * j.V;
  int checked = 0;
  for (int v = 0; v < j.vertex_count(); ++v) {
    if (!inside(v)) continue;
    EXPECT_LT(LV.row(v).cwiseAbs().maxCoeff(), 1e-13)
        << "tet_box(3,3,3) jittered, seed 7, vertex " << v;
    ++checked;
  }
  EXPECT_EQ(checked, 8);
}

TEST(TetLaplacian, WeightsMatchTheDihedralAngleFormula) {
  // w_ij = (1/6) l_kl cot(theta_kl) on random tets (including obtuse dihedral angles).
  std::mt19937 rng{11};
  for (int t = 0; t < 200; ++t) {
    const TetMesh tet = testing::random_tet(rng);
    const auto W = tet_cotan_weights(tet.V, tet.T);
    ASSERT_TRUE(W.is_ok());
    const Eigen::MatrixX3d& V = tet.V;
    for (int e = 0; e < 6; ++e) {
      const int i = kTetEdges[e][0], j = kTetEdges[e][1];
      int k = -1, l = -1;
      for (int a = 0; a < 4; ++a)
        if (a != i && a != j) (k < 0 ? k : l) = a;
      const Eigen::Vector3d pk = V.row(k), pl = V.row(l), pi = V.row(i), pj = V.row(j);
      const Eigen::Vector3d axis = (pl - pk).normalized();
      // Dihedral angle at edge kl between faces (k,l,i) and (k,l,j).
      Eigen::Vector3d a = pi - pk, b = pj - pk;
      a -= a.dot(axis) * axis;
      b -= b.dot(axis) * axis;
      const double theta = std::acos(a.normalized().dot(b.normalized()));
      const double expected = (pl - pk).norm() / std::tan(theta) / 6.0;
      // acos loses digits on slivers: compare relatively.
      EXPECT_NEAR((*W)(0, e), expected, 1e-9 * std::max(1.0, std::abs(expected)))
          << "seed 11, tet " << t << " edge " << e;
    }
  }
}

TEST(TetLaplacian, RefusesDegenerateTets) {
  TetMesh m = tet_box(1, 1, 1);
  m.V.row(m.T(2, 3)) = m.V.row(m.T(2, 0));  // collapses every tet using both vertices
  const auto L = cotan_laplacian(m);
  ASSERT_FALSE(L.is_ok());
  EXPECT_NE(L.status().message().find("tetrahedron"), std::string::npos) << L.status().message();
  const auto M = mass_matrix(tet_box(2, 1, 1, 2.0, 1.0, 1.0));
  ASSERT_TRUE(M.is_ok());
  EXPECT_NEAR(M->sum(), 2.0, 1e-13);
}

}  // namespace
}  // namespace deform
