#include "deform/rotation_fit.h"

#include <Eigen/LU>
#include <Eigen/SVD>

#include "deform/rotation_fit_inline.h"

namespace deform {
namespace {
using RowMatrix3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
}  // namespace

void rotation_detail::svd_rotation(const double S[9], double R[9]) {
  const Eigen::Matrix3d M = Eigen::Map<const RowMatrix3>{S};
  const Eigen::Matrix3d Q = fit_rotation_svd(M);
  Eigen::Map<RowMatrix3>{R} = Q;
}

Eigen::Matrix3d fit_rotation_svd(const Eigen::Matrix3d& S) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(S, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d U = svd.matrixU();
  const Eigen::Matrix3d& V = svd.matrixV();
  // Singular values are sorted in decreasing order: column 2 is the smallest.
  if ((U * V.transpose()).determinant() < 0) U.col(2) = -U.col(2);
  return U * V.transpose();
}

RotationFitPath fit_rotation(const double S[9], double R[9]) {
  return rotation_detail::fit(S, R, 0.0);
}

double refit_rotation(const double S[9], double R[9]) {
  return rotation_detail::refit(S, R);
}

Eigen::Matrix3d fit_rotation(const Eigen::Matrix3d& S) {
  double s[9], r[9];
  Eigen::Map<RowMatrix3>{s} = S;
  fit_rotation(s, r);
  return Eigen::Map<const RowMatrix3>{r};
}

}  // namespace deform
