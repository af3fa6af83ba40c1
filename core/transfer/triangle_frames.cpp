#include "transfer/triangle_frames.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>

#include "mesh/triangle_shape.h"

namespace deform {

Eigen::Vector3d normal_vertex(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                              const Eigen::Vector3d& c) {
  const Eigen::Vector3d n = (b - a).cross(c - a);
  const double len = n.norm();
  return len > 0 ? Eigen::Vector3d(a + n / std::sqrt(len)) : a;
}

Eigen::Matrix3d triangle_frame(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                               const Eigen::Vector3d& c) {
  Eigen::Matrix3d V;
  V.col(0) = b - a;
  V.col(1) = c - a;
  V.col(2) = normal_vertex(a, b, c) - a;
  return V;
}

Eigen::Matrix<double, 4, 3> gradient_operator(const Eigen::Matrix3d& V) {
  const Eigen::Matrix3d Vi = V.inverse();
  Eigen::Matrix<double, 4, 3> G;
  G.row(0) = -Vi.colwise().sum();
  G.bottomRows<3>() = Vi;
  return G;
}

Eigen::MatrixXd deformation_gradients(const Eigen::MatrixX3d& rest, const Eigen::MatrixX3d& posed,
                                      const Eigen::MatrixX3i& F) {
  Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(F.rows(), 9);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = rest.row(F(f, 0)), b = rest.row(F(f, 1)), c = rest.row(F(f, 2));
    if (weightless_triangle(a, b, c)) continue;
    const Eigen::Matrix3d V = triangle_frame(a, b, c);
    const Eigen::Matrix3d W =
        triangle_frame(posed.row(F(f, 0)), posed.row(F(f, 1)), posed.row(F(f, 2)));
    const Eigen::Matrix3d q = W * V.inverse();
    Q.row(f) = Eigen::Map<const Eigen::Matrix<double, 1, 9>>(q.data());
  }
  return Q;
}

}  // namespace deform
