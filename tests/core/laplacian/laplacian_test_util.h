// Helpers shared by the tests of core/laplacian: the cotan Laplacian or a test failure, the
// largest entry of a dense matrix, the interior vertices of a unit-square grid.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/SparseCore>
#include <vector>

#include "laplacian/cotan_laplacian.h"
#include "mesh/mesh.h"

namespace deform::testing {

inline Eigen::SparseMatrix<double> cot(const TriangleMesh& m) {
  auto L = cotan_laplacian(m);
  EXPECT_TRUE(L.is_ok()) << L.status().to_string();
  return L.is_ok() ? *L : Eigen::SparseMatrix<double>();
}

inline double max_abs(const Eigen::MatrixXd& M) {
  return M.size() ? M.cwiseAbs().maxCoeff() : 0.0;
}

// Interior vertices of a planar grid: those not on the boundary of [0,1]^2.
inline std::vector<int> interior(const TriangleMesh& m) {
  std::vector<int> v;
  for (int i = 0; i < m.vertex_count(); ++i) {
    const double x = m.V(i, 0), y = m.V(i, 1);
    if (x > 1e-12 && x < 1 - 1e-12 && y > 1e-12 && y < 1 - 1e-12) v.push_back(i);
  }
  return v;
}

}  // namespace deform::testing
