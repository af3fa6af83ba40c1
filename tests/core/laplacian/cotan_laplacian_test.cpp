#include "laplacian/cotan_laplacian.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cmath>

#include "core/laplacian/laplacian_test_util.h"
#include "laplacian/adjacency.h"
#include "laplacian/uniform_laplacian.h"
#include "mesh/primitives.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using testing::cot;
using testing::good_meshes;
using testing::interior;
using testing::jittered_grid;
using testing::max_abs;
using testing::mesh_assets;

TEST(CotanLaplacian, SymmetricRowsSumToZeroPsdOnEveryAsset) {
  for (const auto* a : good_meshes()) {
    const Eigen::SparseMatrix<double> L = cot(a->mesh);
    const Eigen::MatrixXd D = Eigen::MatrixXd(L);
    EXPECT_LT(max_abs(D - D.transpose()), 1e-14 * max_abs(D)) << a->name;
    EXPECT_LT(max_abs(D.rowwise().sum()), 1e-13 * max_abs(D)) << a->name;
    if (D.rows() <= 400) {
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(D);
      EXPECT_GE(eig.eigenvalues().minCoeff(), -1e-12 * max_abs(D)) << a->name;
    }
    for (int i = 0; i < L.rows(); ++i) EXPECT_GT(L.coeff(i, i), 0) << a->name << " vertex " << i;
  }
}

TEST(CotanLaplacian, ExactOnLinearFunctionsAtInteriorVerticesOfJitteredGrids) {
  for (unsigned seed = 0; seed < 5; ++seed) {
    // 0.3 of a cell: obtuse, non-Delaunay triangles but no flipped ones (checked).
    const TriangleMesh m = jittered_grid(12, 0.3, seed);
    for (int f = 0; f < m.face_count(); ++f) {
      const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
      ASSERT_GT((b - a).cross(c - a).z(), 0) << "seed " << seed << " flipped face " << f;
    }
    const Eigen::SparseMatrix<double> L = cot(m);
    const Eigen::SparseMatrix<double> U =
        uniform_laplacian(vertex_adjacency(m.vertex_count(), m.F));
    int negative = 0;
    for (int k = 0; k < L.outerSize(); ++k)
      for (Eigen::SparseMatrix<double>::InnerIterator it(L, k); it; ++it)
        negative += it.row() != it.col() && it.value() > 0;
    EXPECT_GT(negative, 0) << "seed " << seed << ": the jitter should produce negative cot weights";
    const Eigen::MatrixX3d LV = L * m.V, UV = U * m.V;
    double cot_err = 0, uni_err = 0;
    for (int v : interior(m)) {
      cot_err = std::max(cot_err, LV.row(v).head<2>().cwiseAbs().maxCoeff());
      uni_err = std::max(uni_err, UV.row(v).head<2>().cwiseAbs().maxCoeff());
    }
    EXPECT_LT(cot_err, 1e-13) << "jittered_grid(12, 0.3, " << seed << ")";
    EXPECT_GT(uni_err, 1e-3) << "the uniform Laplacian is not exact on linear functions, seed "
                             << seed;
  }
}

TEST(CotanLaplacian, InvariantUnderUniformRescale) {
  for (const auto* a : good_meshes()) {
    const Eigen::MatrixXd L = Eigen::MatrixXd(cot(a->mesh));
    for (double s : {1e8, 1e-8}) {
      TriangleMesh m = a->mesh;
      m.V *= s;
      EXPECT_LT(max_abs(Eigen::MatrixXd(cot(m)) - L), 1e-12 * max_abs(L)) << a->name << " x " << s;
    }
  }
}

TEST(CotanLaplacian, MatchesLibiglPublishedConstants) {
  // libigl tests/include/igl/cotmatrix.cpp, in our (positive) sign: unit cube diagonal 3,
  // regular tetrahedron of edge sqrt(2) diagonal 3 / tan(60 deg) = sqrt(3).
  const Eigen::SparseMatrix<double> C = cot(cube_surface());
  for (int i = 0; i < 8; ++i) EXPECT_NEAR(C.coeff(i, i), 3.0, 1e-14) << "cube vertex " << i;
  const Eigen::SparseMatrix<double> T = cot(tetrahedron_surface());
  for (int i = 0; i < 4; ++i)
    EXPECT_NEAR(T.coeff(i, i), std::sqrt(3.0), 1e-14) << "tetrahedron vertex " << i;
  // Off-diagonal of the tetrahedron: two 60-degree angles opposite each edge: -(cot 60) =
  // -1/sqrt(3).
  EXPECT_NEAR(T.coeff(0, 1), -1.0 / std::sqrt(3.0), 1e-14);
}

TEST(CotanLaplacian, WeightlessFacesGiveNoWeightAndTheRestStaysFinite) {
  for (const auto& a : mesh_assets()) {
    if (!a.degenerate) continue;
    const auto L = cotan_laplacian(a.mesh);
    ASSERT_TRUE(L.is_ok()) << a.name << ": " << L.status().message();
    EXPECT_TRUE(Eigen::MatrixXd(*L).allFinite()) << a.name;
  }
  // Oracle: a square split in two, plus a zero-area triangle (0, 1, 4) with vertex 4 the
  // midpoint of edge 01. The two good triangles' weights are unchanged by the sliver.
  TriangleMesh square;
  square.V.resize(4, 3);
  square.V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  square.F.resize(2, 3);
  square.F << 0, 1, 2, 0, 2, 3;
  TriangleMesh sliver = square;
  sliver.V.conservativeResize(5, 3);
  sliver.V.row(4) << 0.5, 0, 0;
  sliver.F.conservativeResize(3, 3);
  sliver.F.row(2) << 0, 4, 1;
  const Eigen::MatrixXd Ls = Eigen::MatrixXd(*cotan_laplacian(square));
  const Eigen::MatrixXd Lv = Eigen::MatrixXd(*cotan_laplacian(sliver));
  // Vertex 4 is in the sliver only: the uniform fallback ties it to 0 and 1 with weight 1/2,
  // which also adds 1/2 to 0 and 1's diagonals; the rest of the square's block is unchanged.
  EXPECT_NEAR(Lv(4, 4), 1.0, 1e-15);
  EXPECT_NEAR(Lv(4, 0), -0.5, 1e-15);
  EXPECT_NEAR(Lv(4, 1), -0.5, 1e-15);
  EXPECT_NEAR(Lv(0, 1), Ls(0, 1), 1e-15);  // the sliver's edge 01 weight is dropped
  EXPECT_NEAR(Lv(2, 3), Ls(2, 3), 1e-15);
  EXPECT_NEAR(Lv(0, 0), Ls(0, 0) + 0.5, 1e-15);
  // A needle (apex 1e-10 off the long edge) is weightless too: its half cotangents would be
  // about 1e10.
  TriangleMesh needle = square;
  needle.V.conservativeResize(5, 3);
  needle.V.row(4) << 0.5, -1e-10, 0;
  needle.F.conservativeResize(3, 3);
  needle.F.row(2) << 0, 4, 1;
  const auto Cn = cotangent_half_weights(needle.V, needle.F);
  ASSERT_TRUE(Cn.is_ok());
  EXPECT_EQ(Cn->row(2).cwiseAbs().maxCoeff(), 0.5);  // the fallback at vertex 4 only
  EXPECT_EQ((*Cn)(2, 1), 0.0);                       // edge (1, 0), opposite vertex 4: no weight
}

TEST(CotanLaplacian, RefusesBadIdsAndNonFinitePositions) {
  TriangleMesh bad = cube_surface();
  bad.F(3, 1) = 42;
  EXPECT_EQ(cotan_laplacian(bad).status().code(), ErrorCode::InvalidArgument);
  bad = cube_surface();
  bad.V(2, 1) = std::nan("");
  EXPECT_NE(cotan_laplacian(bad).status().message().find("vertex 2"), std::string::npos);
}

TEST(CotanLaplacian, HalfWeightsAreHalfCotangentsOfCornerAngles) {
  const TriangleMesh m = jittered_grid(5, 0.4, 3);
  const auto C = cotangent_half_weights(m.V, m.F);
  ASSERT_TRUE(C.is_ok());
  for (int f = 0; f < m.face_count(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d a = m.V.row(m.F(f, k)), b = m.V.row(m.F(f, (k + 1) % 3)),
                            c = m.V.row(m.F(f, (k + 2) % 3));
      const double angle = std::acos((b - a).normalized().dot((c - a).normalized()));
      EXPECT_NEAR((*C)(f, k), 0.5 / std::tan(angle), 1e-12) << "face " << f << " corner " << k;
    }
  }
}

}  // namespace
}  // namespace deform
