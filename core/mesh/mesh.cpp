#include "mesh/mesh.h"

#include <Eigen/Geometry>

namespace deform {

BoundingBox bounding_box(const Eigen::MatrixX3d& V) {
  BoundingBox b;
  if (V.rows() == 0) return b;
  b.min = V.colwise().minCoeff().transpose();
  b.max = V.colwise().maxCoeff().transpose();
  return b;
}

BoundingBox bounding_box_union(const BoundingBox& a, const BoundingBox& b) {
  BoundingBox u;
  u.min = a.min.cwiseMin(b.min);
  u.max = a.max.cwiseMax(b.max);
  return u;
}

Eigen::MatrixX3d vertex_normals(const Eigen::MatrixX3d& X, const Eigen::MatrixX3i& F) {
  Eigen::MatrixX3d N = Eigen::MatrixX3d::Zero(X.rows(), 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = X.row(F(f, 0)), b = X.row(F(f, 1)), c = X.row(F(f, 2));
    const Eigen::RowVector3d n = (b - a).cross(c - a).transpose();
    for (int k = 0; k < 3; ++k) N.row(F(f, k)) += n;
  }
  for (Eigen::Index v = 0; v < N.rows(); ++v) {
    const double length = N.row(v).norm();
    if (length > 0) N.row(v) /= length;
  }
  return N;
}

}  // namespace deform
