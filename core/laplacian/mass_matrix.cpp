#include "laplacian/mass_matrix.h"

#include <Eigen/Geometry>
#include <cmath>
#include <string>

#include "laplacian/cotan_laplacian.h"
#include "laplacian/tet_laplacian.h"
#include "mesh/triangle_shape.h"

namespace deform {

Result<Eigen::VectorXd> mass_matrix(const TriangleMesh& mesh, MassMatrixType type) {
  // cotangent_half_weights validates the mesh; a weightless face (mesh/triangle_shape.h) has
  // no meaningful angles, so it takes the barycentric split of its (near-zero) area.
  DEFORM_ASSIGN_OR_RETURN(const Eigen::MatrixX3d C, cotangent_half_weights(mesh.V, mesh.F));
  Eigen::VectorXd M = Eigen::VectorXd::Zero(mesh.vertex_count());
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    int v[3];
    Eigen::Vector3d p[3];
    for (int k = 0; k < 3; ++k) {
      v[k] = mesh.F(f, k);
      p[k] = mesh.V.row(v[k]);
    }
    const double area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).norm();
    if (type == MassMatrixType::Barycentric || weightless_triangle(p[0], p[1], p[2])) {
      for (int k = 0; k < 3; ++k) M[v[k]] += area / 3.0;
      continue;
    }
    // Corner k is obtuse when its cotangent is negative.
    int obtuse = -1;
    for (int k = 0; k < 3; ++k)
      if (C(f, k) < 0) obtuse = k;
    if (obtuse >= 0) {
      for (int k = 0; k < 3; ++k) M[v[k]] += (k == obtuse ? 0.5 : 0.25) * area;
      continue;
    }
    for (int k = 0; k < 3; ++k) {
      const int j = (k + 1) % 3, l = (k + 2) % 3;
      // Edge k-j is opposite corner l, edge k-l opposite corner j; C holds cot/2.
      M[v[k]] +=
          ((p[j] - p[k]).squaredNorm() * C(f, l) + (p[l] - p[k]).squaredNorm() * C(f, j)) / 4.0;
    }
  }
  return M;
}

Result<Eigen::VectorXd> mass_matrix(const TetMesh& mesh) {
  DEFORM_ASSIGN_OR_RETURN(const Eigen::VectorXd volume, tet_volumes(mesh.V, mesh.T));
  Eigen::VectorXd M = Eigen::VectorXd::Zero(mesh.vertex_count());
  for (Eigen::Index t = 0; t < mesh.T.rows(); ++t)
    for (int k = 0; k < 4; ++k) M[mesh.T(t, k)] += std::abs(volume[t]) / 4.0;
  return M;
}

}  // namespace deform
