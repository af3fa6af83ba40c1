#include "laplacian/cotan_laplacian.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "laplacian/mesh_checks.h"

namespace deform {

Result<Eigen::MatrixX3d> cotangent_half_weights(const Eigen::MatrixX3d& V,
                                                const Eigen::MatrixX3i& F) {
  DEFORM_RETURN_IF_ERROR(check_triangles(V, F));
  constexpr double kEps = std::numeric_limits<double>::epsilon();
  Eigen::MatrixX3d C(F.rows(), 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    const Eigen::Vector3d ab = b - a, bc = c - b, ca = a - c;
    const double twice_area = ab.cross(-ca).norm();
    const double longest2 = std::max({ab.squaredNorm(), bc.squaredNorm(), ca.squaredNorm()});
    if (!(twice_area > 16 * kEps * longest2)) {
      return invalid_argument("face " + std::to_string(f) + " (vertices " +
                              std::to_string(F(f, 0)) + ", " + std::to_string(F(f, 1)) + ", " +
                              std::to_string(F(f, 2)) +
                              ") is degenerate (zero area): its cotangent weights are infinite");
    }
    // cot of the angle at a = (ab . ac) / |ab x ac|, and similarly at b and c.
    const double inv = 0.5 / twice_area;
    C(f, 0) = -ab.dot(ca) * inv;
    C(f, 1) = -bc.dot(ab) * inv;
    C(f, 2) = -ca.dot(bc) * inv;
  }
  return C;
}

std::vector<double> edge_weights_from_corners(const VertexAdjacency& g, const Eigen::MatrixX3i& F,
                                              const Eigen::MatrixX3d& C) {
  std::vector<double> w(g.neighbors.size(), 0.0);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int i = F(f, (k + 1) % 3), j = F(f, (k + 2) % 3);
      w[g.find(i, j)] += C(f, k);
      w[g.find(j, i)] += C(f, k);
    }
  }
  return w;
}

Result<Eigen::SparseMatrix<double>> cotan_laplacian(const TriangleMesh& mesh) {
  DEFORM_ASSIGN_OR_RETURN(const Eigen::MatrixX3d C, cotangent_half_weights(mesh.V, mesh.F));
  const VertexAdjacency g = vertex_adjacency(mesh.vertex_count(), mesh.F);
  return laplacian_from_weights(g, edge_weights_from_corners(g, mesh.F, C));
}

}  // namespace deform
