#include "laplacian/tet_laplacian.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "laplacian/adjacency.h"
#include "laplacian/mesh_checks.h"

namespace deform {
namespace {

struct TetFrame {
  Eigen::Vector3d c[4];  // grad(phi_a) = c[a] / det
  double det = 0;
};

// Errors when the tet is degenerate.
Result<TetFrame> tet_frame(const Eigen::MatrixX3d& V, const Eigen::MatrixX4i& T, Eigen::Index t) {
  constexpr double kEps = std::numeric_limits<double>::epsilon();
  const Eigen::Vector3d p0 = V.row(T(t, 0));
  const Eigen::Vector3d e1 = V.row(T(t, 1)).transpose() - p0;
  const Eigen::Vector3d e2 = V.row(T(t, 2)).transpose() - p0;
  const Eigen::Vector3d e3 = V.row(T(t, 3)).transpose() - p0;
  TetFrame fr;
  fr.c[1] = e2.cross(e3);
  fr.c[2] = e3.cross(e1);
  fr.c[3] = e1.cross(e2);
  fr.c[0] = -(fr.c[1] + fr.c[2] + fr.c[3]);
  fr.det = e1.dot(fr.c[1]);
  double longest = std::max(
      {e1.norm(), e2.norm(), e3.norm(), (e2 - e1).norm(), (e3 - e1).norm(), (e3 - e2).norm()});
  if (!(std::abs(fr.det) > 16 * kEps * longest * longest * longest)) {
    return invalid_argument("tetrahedron " + std::to_string(t) + " (vertices " +
                            std::to_string(T(t, 0)) + ", " + std::to_string(T(t, 1)) + ", " +
                            std::to_string(T(t, 2)) + ", " + std::to_string(T(t, 3)) +
                            ") is degenerate (zero volume): its cotangent weights are infinite");
  }
  return fr;
}

}  // namespace

Result<Eigen::VectorXd> tet_volumes(const Eigen::MatrixX3d& V, const Eigen::MatrixX4i& T) {
  DEFORM_RETURN_IF_ERROR(check_tets(V, T));
  Eigen::VectorXd vol(T.rows());
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    DEFORM_ASSIGN_OR_RETURN(const TetFrame fr, tet_frame(V, T, t));
    vol[t] = fr.det / 6.0;
  }
  return vol;
}

Result<Eigen::Matrix<double, Eigen::Dynamic, 6>> tet_cotan_weights(const Eigen::MatrixX3d& V,
                                                                   const Eigen::MatrixX4i& T) {
  DEFORM_RETURN_IF_ERROR(check_tets(V, T));
  Eigen::Matrix<double, Eigen::Dynamic, 6> W(T.rows(), 6);
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    DEFORM_ASSIGN_OR_RETURN(const TetFrame fr, tet_frame(V, T, t));
    const double s = -1.0 / (6.0 * std::abs(fr.det));
    for (int e = 0; e < 6; ++e) W(t, e) = s * fr.c[kTetEdges[e][0]].dot(fr.c[kTetEdges[e][1]]);
  }
  return W;
}

Result<Eigen::SparseMatrix<double>> cotan_laplacian(const TetMesh& mesh) {
  DEFORM_ASSIGN_OR_RETURN(const auto W, tet_cotan_weights(mesh.V, mesh.T));
  const VertexAdjacency g = vertex_adjacency(mesh.vertex_count(), mesh.T);
  std::vector<double> w(g.neighbors.size(), 0.0);
  for (Eigen::Index t = 0; t < mesh.T.rows(); ++t) {
    for (int e = 0; e < 6; ++e) {
      const int a = mesh.T(t, kTetEdges[e][0]), b = mesh.T(t, kTetEdges[e][1]);
      w[g.find(a, b)] += W(t, e);
      w[g.find(b, a)] += W(t, e);
    }
  }
  return laplacian_from_weights(g, w);
}

}  // namespace deform
