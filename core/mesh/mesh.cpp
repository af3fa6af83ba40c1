#include "mesh/mesh.h"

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

}  // namespace deform
