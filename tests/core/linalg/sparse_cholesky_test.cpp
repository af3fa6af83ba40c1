#include "linalg/sparse_cholesky.h"

#include <gtest/gtest.h>

#include <random>
#include <thread>

#include "common/kernel_isa.h"
#include "laplacian/cotan_laplacian.h"
#include "linalg/worker_pool.h"
#include "mesh/primitives.h"

namespace deform {
namespace {

// A Dirichlet-eliminated cotan Laplacian plus a small shift: SPD, mesh-like sparsity.
Eigen::SparseMatrix<double> spd_matrix(int level = 3) {
  const TriangleMesh m = icosphere(level);
  Eigen::SparseMatrix<double> L = *cotan_laplacian(m);
  for (int i = 0; i < L.rows(); ++i) L.coeffRef(i, i) += 1e-3;
  L.makeCompressed();
  return L;
}

const CholeskyBackend kBackends[] = {CholeskyBackend::Supernodal, CholeskyBackend::Cholmod,
                                     CholeskyBackend::Eigen};

TEST(SparseCholesky, SolvesThreeRightHandSidesWithEveryBackendAndOrdering) {
  const Eigen::SparseMatrix<double> A = spd_matrix();
  const Eigen::SparseMatrix<double> lower = A.triangularView<Eigen::Lower>();
  std::mt19937 rng{0};
  std::normal_distribution<double> g;
  Eigen::MatrixX3d B(A.rows(), 3);
  for (Eigen::Index k = 0; k < B.size(); ++k) B.data()[k] = g(rng);
  for (CholeskyBackend backend : kBackends) {
    for (CholeskyOrdering ordering :
         {CholeskyOrdering::Auto, CholeskyOrdering::Amd, CholeskyOrdering::Metis}) {
      if (backend == CholeskyBackend::Eigen && ordering == CholeskyOrdering::Metis) continue;
      for (const Eigen::SparseMatrix<double>* input : {&A, &lower}) {
        auto f = SparseCholesky::factorize(*input, {backend, ordering});
        ASSERT_TRUE(f.is_ok()) << f.status().to_string();
        EXPECT_EQ(f->stats().backend, backend);
        EXPECT_NE(f->stats().ordering, CholeskyOrdering::Auto);
        if (backend != CholeskyBackend::Eigen) {
          EXPECT_EQ(f->stats().ordering, ordering == CholeskyOrdering::Metis
                                             ? CholeskyOrdering::Metis
                                             : CholeskyOrdering::Amd);
        }
        EXPECT_GT(f->memory_bytes(), f->stats().factor_nonzeros * sizeof(double));
        CholeskyWorkspace ws = f->make_workspace();
        Eigen::MatrixX3d X;
        for (int rep = 0; rep < 3; ++rep) {  // the workspace is reused
          ASSERT_TRUE(f->solve(B, X, ws).is_ok());
          const double residual = (A * X - B).norm() / B.norm();
          EXPECT_LT(residual, 1e-13)
              << cholesky_backend_name(backend) << "/" << cholesky_ordering_name(ordering);
        }
        // X may alias B.
        Eigen::MatrixX3d Y = B;
        ASSERT_TRUE(f->solve(Y, Y, ws).is_ok());
        EXPECT_LT((Y - X).norm(), 1e-14 * X.norm());
      }
    }
  }
}

TEST(SparseCholesky, KernelInstructionSetsAgree) {
  const KernelIsa detected = kernel_isa();
  if (detected != KernelIsa::Avx2Fma) GTEST_SKIP() << "this CPU runs the baseline kernels only";
  // Level 3 (642 rows): the flat solve of small factors; level 5 (10242 rows): the supernodal
  // sweeps.
  for (int level : {3, 5}) {
    const Eigen::SparseMatrix<double> A = spd_matrix(level);
    std::mt19937 rng{3};
    std::normal_distribution<double> g;
    Eigen::MatrixX3d B(A.rows(), 3);
    for (Eigen::Index k = 0; k < B.size(); ++k) B.data()[k] = g(rng);
    for (CholeskyBackend backend : {CholeskyBackend::Supernodal, CholeskyBackend::Cholmod}) {
      auto f = SparseCholesky::factorize(A, {backend});
      ASSERT_TRUE(f.is_ok()) << f.status().to_string();
      CholeskyWorkspace ws = f->make_workspace();
      Eigen::MatrixX3d X[2];
      for (int k = 0; k < 2; ++k) {
        const KernelIsa isa = k == 0 ? KernelIsa::Generic : KernelIsa::Avx2Fma;
        set_kernel_isa(isa);
        ASSERT_EQ(kernel_isa(), isa);
        ASSERT_TRUE(f->solve(B, X[k], ws).is_ok());
        EXPECT_LT((A * X[k] - B).norm() / B.norm(), 1e-13) << cholesky_backend_name(backend);
      }
      set_kernel_isa(detected);
      EXPECT_LT((X[0] - X[1]).norm(), 1e-12 * X[0].norm()) << cholesky_backend_name(backend);
    }
  }
}

TEST(SparseCholesky, LargeSupernodesUseTheBlasPathsAndAgreeWithEigen) {
  // A 100 x 100 grid Laplacian: its top separators make supernodes large enough for dgemm,
  // dpotrf and dtrsm; a given order (reversed AMD would be poor; the identity is valid) is
  // honoured too.
  Eigen::SparseMatrix<double> A = *cotan_laplacian(grid(100, 100));
  for (int i = 0; i < A.rows(); ++i) A.coeffRef(i, i) += 1e-2;
  A.makeCompressed();
  const Eigen::MatrixX3d B = Eigen::MatrixX3d::Random(A.rows(), 3);
  auto eigen = SparseCholesky::factorize(A, {CholeskyBackend::Eigen, CholeskyOrdering::Auto});
  ASSERT_TRUE(eigen.is_ok());
  CholeskyWorkspace we = eigen->make_workspace();
  Eigen::MatrixX3d Xe;
  ASSERT_TRUE(eigen->solve(B, Xe, we).is_ok());
  std::vector<int> identity(static_cast<std::size_t>(A.rows()));
  for (int k = 0; k < A.rows(); ++k) identity[static_cast<std::size_t>(k)] = k;
  const std::vector<int>* orders[] = {nullptr, &identity};
  for (const std::vector<int>* order : orders) {
    for (CholeskyOrdering o : {CholeskyOrdering::Amd, CholeskyOrdering::Metis}) {
      auto f = SparseCholesky::factorize(A, {CholeskyBackend::Supernodal, o}, order);
      ASSERT_TRUE(f.is_ok()) << f.status().to_string();
      if (order) {
        EXPECT_EQ(f->stats().ordering, CholeskyOrdering::Given);
      }
      CholeskyWorkspace ws = f->make_workspace();
      Eigen::MatrixX3d X;
      ASSERT_TRUE(f->solve(B, X, ws).is_ok());
      EXPECT_LT((X - Xe).norm(), 1e-11 * Xe.norm())
          << cholesky_ordering_name(o) << (order ? " given" : "");
      EXPECT_LT((A * X - B).norm(), 1e-12 * B.norm());
    }
  }
  std::vector<int> short_order(3, 0);
  EXPECT_EQ(SparseCholesky::factorize(A, {}, &short_order).status().code(),
            ErrorCode::InvalidArgument);
}

TEST(SparseCholesky, TwoThreadSolvesMatchTheSerialOneBitForBit) {
  Eigen::SparseMatrix<double> A = *cotan_laplacian(grid(120, 90));
  for (int i = 0; i < A.rows(); ++i) A.coeffRef(i, i) += 1e-3;
  A.makeCompressed();
  const Eigen::MatrixX3d B = Eigen::MatrixX3d::Random(A.rows(), 3);
  WorkerPool pool(2);
  for (CholeskyBackend backend : {CholeskyBackend::Supernodal, CholeskyBackend::Cholmod}) {
    auto f = SparseCholesky::factorize(A, {backend, CholeskyOrdering::Amd});
    ASSERT_TRUE(f.is_ok());
    CholeskyWorkspace ws = f->make_workspace();
    Eigen::MatrixX3d serial, parallel;
    ASSERT_TRUE(f->solve(B, serial, ws).is_ok());
    for (int rep = 0; rep < 5; ++rep) {
      ASSERT_TRUE(f->solve(B, parallel, ws, &pool).is_ok());
      EXPECT_EQ(parallel, serial) << cholesky_backend_name(backend);
    }
    EXPECT_LT((A * serial - B).norm(), 1e-12 * B.norm());
  }
  // The numeric factorization on one or two threads: the same factor, bit for bit.
  CholeskyOptions one{CholeskyBackend::Supernodal, CholeskyOrdering::Amd, 1}, two = one;
  two.threads = 2;
  auto f1 = SparseCholesky::factorize(A, one), f2 = SparseCholesky::factorize(A, two);
  ASSERT_TRUE(f1.is_ok() && f2.is_ok());
  CholeskyWorkspace w1 = f1->make_workspace(), w2 = f2->make_workspace();
  Eigen::MatrixX3d X1, X2;
  ASSERT_TRUE(f1->solve(B, X1, w1).is_ok());
  ASSERT_TRUE(f2->solve(B, X2, w2).is_ok());
  EXPECT_EQ(X1, X2);
}

TEST(SparseCholesky, ConcurrentSolvesWithSeparateWorkspacesAgree) {
  const Eigen::SparseMatrix<double> A = spd_matrix(4);
  for (CholeskyBackend backend : kBackends) {
    auto f = SparseCholesky::factorize(A, {backend, CholeskyOrdering::Auto});
    ASSERT_TRUE(f.is_ok());
    const Eigen::MatrixX3d B = Eigen::MatrixX3d::Ones(A.rows(), 3);
    Eigen::MatrixX3d X[4];
    std::vector<std::thread> threads;
    for (int t = 0; t < 4; ++t) {
      threads.emplace_back([&, t] {
        CholeskyWorkspace ws = f->make_workspace();
        for (int rep = 0; rep < 20; ++rep) EXPECT_TRUE(f->solve(B, X[t], ws).is_ok());
      });
    }
    for (auto& t : threads) t.join();
    for (int t = 1; t < 4; ++t) EXPECT_EQ(X[t], X[0]) << cholesky_backend_name(backend);
  }
}

TEST(SparseCholesky, RefusesIndefiniteAndMalformedMatrices) {
  Eigen::SparseMatrix<double> A = spd_matrix(1);
  A.coeffRef(5, 5) = -1.0;  // indefinite
  for (CholeskyBackend backend : kBackends) {
    auto f = SparseCholesky::factorize(A, {backend, CholeskyOrdering::Auto});
    ASSERT_FALSE(f.is_ok()) << cholesky_backend_name(backend);
    EXPECT_EQ(f.status().code(), ErrorCode::NumericalFailure);
    EXPECT_NE(f.status().message().find("not positive definite"), std::string::npos)
        << f.status().message();
  }
  Eigen::SparseMatrix<double> R(3, 4);
  EXPECT_EQ(SparseCholesky::factorize(R).status().code(), ErrorCode::InvalidArgument);
  Eigen::SparseMatrix<double> N = spd_matrix(1);
  N.coeffRef(2, 2) = std::nan("");
  EXPECT_EQ(SparseCholesky::factorize(N).status().code(), ErrorCode::InvalidArgument);
  EXPECT_EQ(
      SparseCholesky::factorize(spd_matrix(1), {CholeskyBackend::Eigen, CholeskyOrdering::Metis})
          .status()
          .code(),
      ErrorCode::InvalidArgument);
  auto f = SparseCholesky::factorize(spd_matrix(1));
  ASSERT_TRUE(f.is_ok());
  CholeskyWorkspace ws = f->make_workspace();
  Eigen::MatrixX3d X;
  EXPECT_EQ(f->solve(Eigen::MatrixX3d::Zero(3, 3), X, ws).code(), ErrorCode::InvalidArgument);
}

TEST(SparseCholesky, EveryFactorPassesItsResidualCheckAndAWrongOneFails) {
  const Eigen::SparseMatrix<double> A = spd_matrix();
  Eigen::SparseMatrix<double> other = A;  // a different SPD matrix of the same pattern
  for (int i = 0; i < other.rows(); ++i) other.coeffRef(i, i) *= 1.0 + 0.5 * (i % 3);
  other.makeCompressed();
  const CscView wrong{static_cast<int>(other.rows()), other.outerIndexPtr(), other.innerIndexPtr(),
                      other.valuePtr()};
  const CscView right{static_cast<int>(A.rows()), A.outerIndexPtr(), A.innerIndexPtr(),
                      A.valuePtr()};
  for (CholeskyBackend backend : kBackends) {
    auto f = SparseCholesky::factorize(A, {backend, CholeskyOrdering::Auto});
    ASSERT_TRUE(f.is_ok()) << f.status().to_string();
    EXPECT_TRUE(f->check_residual(right).is_ok());
    // The factor of A is not a factor of `other`: the check must see it.
    const Status s = f->check_residual(wrong);
    EXPECT_EQ(s.code(), ErrorCode::NumericalFailure) << s.to_string();
    EXPECT_NE(s.message().find("residual"), std::string::npos) << s.message();
  }
}

TEST(SparseCholesky, BackendNamesRoundTrip) {
  for (CholeskyBackend b : {CholeskyBackend::Auto, CholeskyBackend::Supernodal,
                            CholeskyBackend::Cholmod, CholeskyBackend::Eigen}) {
    EXPECT_EQ(*parse_cholesky_backend(cholesky_backend_name(b)), b);
  }
  for (CholeskyOrdering o :
       {CholeskyOrdering::Auto, CholeskyOrdering::Amd, CholeskyOrdering::Metis}) {
    EXPECT_EQ(*parse_cholesky_ordering(cholesky_ordering_name(o)), o);
  }
  EXPECT_NE(parse_cholesky_backend("lu").status().message().find("cholmod"), std::string::npos);
}

}  // namespace
}  // namespace deform
