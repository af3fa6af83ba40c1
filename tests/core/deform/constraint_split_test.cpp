// split_constraints / split_matrix / Coupling (core/deform/constraint_split.h) against dense
// blocks of the same matrix picked out by index lists.
#include "deform/constraint_split.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <random>
#include <vector>

#include "laplacian/cotan_laplacian.h"
#include "mesh/primitives.h"

namespace deform {
namespace {

// A symmetric positive definite matrix with mesh sparsity: cotan Laplacian + identity.
Eigen::SparseMatrix<double> mesh_matrix(const TriangleMesh& m) {
  auto L = cotan_laplacian(m);
  EXPECT_TRUE(L.is_ok()) << L.status().to_string();
  Eigen::SparseMatrix<double> I(m.vertex_count(), m.vertex_count());
  I.setIdentity();
  Eigen::SparseMatrix<double> A = L.is_ok() ? Eigen::SparseMatrix<double>(*L + I) : I;
  A.makeCompressed();
  return A;
}

std::vector<int> every_kth(int n, int k, int offset) {
  std::vector<int> out;
  for (int v = offset; v < n; v += k) out.push_back(v);
  return out;
}

Eigen::MatrixXd block(const Eigen::MatrixXd& A, const std::vector<int>& rows,
                      const std::vector<int>& cols) {
  Eigen::MatrixXd B(rows.size(), cols.size());
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (std::size_t j = 0; j < cols.size(); ++j) B(i, j) = A(rows[i], cols[j]);
  return B;
}

Eigen::MatrixXd dense_coupling(const Coupling& c, int rows, int cols) {
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(rows, cols);
  EXPECT_EQ(static_cast<int>(c.ptr.size()), rows + 1);
  for (int r = 0; r < rows; ++r)
    for (int k = c.ptr[r]; k < c.ptr[r + 1]; ++k) D(r, c.col[k]) += c.val[k];
  return D;
}

TEST(ConstraintSplit, SlotsIndexTheTwoSortedVertexLists) {
  const int n = 23;
  const std::vector<int> c{0, 4, 5, 11, 22};
  const ConstraintSplit s = split_constraints(n, c);
  EXPECT_EQ(s.vertex_count(), n);
  EXPECT_EQ(s.constrained, c);
  std::vector<int> expected_u;
  for (int v = 0; v < n; ++v)
    if (!std::binary_search(c.begin(), c.end(), v)) expected_u.push_back(v);
  EXPECT_EQ(s.unconstrained, expected_u);
  for (std::size_t r = 0; r < s.unconstrained.size(); ++r)
    EXPECT_EQ(s.slot[s.unconstrained[r]], static_cast<int>(r));
  for (std::size_t k = 0; k < c.size(); ++k) EXPECT_EQ(s.slot[c[k]], -1 - static_cast<int>(k));
  EXPECT_GE(s.memory_bytes(), (2 * static_cast<std::size_t>(n)) * sizeof(int));
}

TEST(ConstraintSplit, BlocksEqualTheDenseSubmatrices) {
  const TriangleMesh m = icosphere(2);
  const int n = m.vertex_count();
  const Eigen::SparseMatrix<double> A = mesh_matrix(m);
  const Eigen::MatrixXd D(A);
  for (int k : {3, 7, 40}) {
    const ConstraintSplit s = split_constraints(n, every_kth(n, k, 1));
    Eigen::SparseMatrix<double> Auu;
    Coupling Auc;
    split_matrix(A, s, Auu, Auc);
    const int nu = static_cast<int>(s.unconstrained.size());
    const int nc = static_cast<int>(s.constrained.size());
    ASSERT_EQ(Auu.rows(), nu);
    ASSERT_EQ(Auu.cols(), nu);
    const Eigen::MatrixXd uu = block(D, s.unconstrained, s.unconstrained);
    const Eigen::MatrixXd lower = uu.triangularView<Eigen::Lower>();
    EXPECT_EQ(Eigen::MatrixXd(Auu), lower) << "every " << k << "th constrained";
    // Compressed, rows sorted within each column (what the factorization expects).
    for (int col = 0; col < nu; ++col)
      for (int p = Auu.outerIndexPtr()[col] + 1; p < Auu.outerIndexPtr()[col + 1]; ++p)
        EXPECT_LT(Auu.innerIndexPtr()[p - 1], Auu.innerIndexPtr()[p]);
    EXPECT_EQ(dense_coupling(Auc, nu, nc), block(D, s.unconstrained, s.constrained));
    // Only couplings are stored: as many entries as non-zeros of the dense block.
    EXPECT_EQ(static_cast<Eigen::Index>(Auc.col.size()),
              (block(D, s.unconstrained, s.constrained).array() != 0).count());
    EXPECT_GT(Auc.memory_bytes(), 0u);
  }
}

TEST(ConstraintSplit, UnsortedColumnsGiveTheSameSortedBlocks) {
  const TriangleMesh m = grid(5, 4);
  const int n = m.vertex_count();
  const Eigen::SparseMatrix<double> A = mesh_matrix(m);
  // The same matrix with the entries of every column reversed.
  Eigen::SparseMatrix<double> R = A;
  for (int col = 0; col < n; ++col) {
    std::reverse(R.innerIndexPtr() + R.outerIndexPtr()[col],
                 R.innerIndexPtr() + R.outerIndexPtr()[col + 1]);
    std::reverse(R.valuePtr() + R.outerIndexPtr()[col], R.valuePtr() + R.outerIndexPtr()[col + 1]);
  }
  const ConstraintSplit s = split_constraints(n, every_kth(n, 4, 2));
  Eigen::SparseMatrix<double> Auu1, Auu2;
  Coupling c1, c2;
  split_matrix(A, s, Auu1, c1);
  split_matrix(R, s, Auu2, c2);
  const int nu = static_cast<int>(s.unconstrained.size());
  EXPECT_EQ(Eigen::MatrixXd(Auu2), Eigen::MatrixXd(Auu1));
  for (int col = 0; col < nu; ++col)
    for (int p = Auu2.outerIndexPtr()[col] + 1; p < Auu2.outerIndexPtr()[col + 1]; ++p)
      EXPECT_LT(Auu2.innerIndexPtr()[p - 1], Auu2.innerIndexPtr()[p]);
  const int nc = static_cast<int>(s.constrained.size());
  EXPECT_EQ(dense_coupling(c2, nu, nc), dense_coupling(c1, nu, nc));
}

TEST(ConstraintSplit, EliminatedSystemSolvesTheFullOneWithFixedValues) {
  const TriangleMesh m = cylinder(10, 6, 0.4, 1.5);
  const int n = m.vertex_count();
  const Eigen::SparseMatrix<double> A = mesh_matrix(m);
  const Eigen::MatrixXd D(A);
  const ConstraintSplit s = split_constraints(n, every_kth(n, 5, 0));
  Eigen::SparseMatrix<double> Auu;
  Coupling Auc;
  split_matrix(A, s, Auu, Auc);
  const int nu = static_cast<int>(s.unconstrained.size());
  const int nc = static_cast<int>(s.constrained.size());

  std::mt19937 rng{7};
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::MatrixX3d b(n, 3), T(nc, 3);
  for (Eigen::Index i = 0; i < b.size(); ++i) b.data()[i] = u(rng);
  for (Eigen::Index i = 0; i < T.size(); ++i) T.data()[i] = u(rng);

  // Right-hand side b_u - A_uc x_c through subtract_from, against the dense product.
  Eigen::MatrixX3d B(nu, 3);
  for (int r = 0; r < nu; ++r) B.row(r) = b.row(s.unconstrained[r]);
  const Eigen::MatrixX3d expected = B - block(D, s.unconstrained, s.constrained) * T;
  Auc.subtract_from(T, B);
  EXPECT_LT((B - expected).cwiseAbs().maxCoeff(), 1e-12);

  // Solving A_uu x_u = B and scattering x_u, x_c back: the unconstrained rows of A x = b hold.
  const Eigen::MatrixXd uu = Eigen::MatrixXd(Auu).selfadjointView<Eigen::Lower>();
  const Eigen::MatrixX3d xu = uu.ldlt().solve(Eigen::MatrixXd(B));
  Eigen::MatrixX3d x(n, 3);
  for (int v = 0; v < n; ++v) {
    const int slot = s.slot[v];
    if (slot >= 0) {
      x.row(v) = xu.row(slot);
    } else {
      x.row(v) = T.row(-1 - slot);
    }
  }
  const Eigen::MatrixX3d residual = D * x - b;
  for (int r = 0; r < nu; ++r)
    EXPECT_LT(residual.row(s.unconstrained[r]).cwiseAbs().maxCoeff(), 1e-10) << "row " << r;
}

}  // namespace
}  // namespace deform
