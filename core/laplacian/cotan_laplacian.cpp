#include "laplacian/cotan_laplacian.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>

#include "laplacian/mesh_checks.h"
#include "mesh/triangle_shape.h"

namespace deform {

namespace {

// Vertices none of whose faces carries a weight get the uniform fallback: each of their faces
// gives each of its two edges at the vertex the half weight 1/2 (an interior edge then has
// weight 1, the umbrella operator's), so the vertex still follows its neighbours.
void uniform_fallback(const Eigen::MatrixX3i& F, const std::vector<char>& weightless, int nv,
                      Eigen::MatrixX3d& C) {
  std::vector<char> weighted(static_cast<std::size_t>(nv), 0);
  bool any_weightless = false;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    any_weightless = any_weightless || weightless[f];
    if (!weightless[f])
      for (int k = 0; k < 3; ++k) weighted[F(f, k)] = 1;
  }
  if (!any_weightless) return;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    if (!weightless[f]) continue;
    for (int k = 0; k < 3; ++k) {
      if (weighted[F(f, k)]) continue;
      C(f, (k + 1) % 3) = 0.5;  // the edges at corner k are opposite corners k+1 and k+2
      C(f, (k + 2) % 3) = 0.5;
    }
  }
}

}  // namespace

Result<Eigen::MatrixX3d> cotangent_half_weights(const Eigen::MatrixX3d& V,
                                                const Eigen::MatrixX3i& F) {
  DEFORM_RETURN_IF_ERROR(check_triangles(V, F));
  Eigen::MatrixX3d C(F.rows(), 3);
  std::vector<char> weightless(static_cast<std::size_t>(F.rows()), 0);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    if (weightless_triangle(a, b, c)) {
      weightless[f] = 1;
      C.row(f).setZero();
      continue;
    }
    const Eigen::Vector3d ab = b - a, bc = c - b, ca = a - c;
    // cot of the angle at a = (ab . ac) / |ab x ac|, and similarly at b and c.
    const double inv = 0.5 / ab.cross(-ca).norm();
    C(f, 0) = -ab.dot(ca) * inv;
    C(f, 1) = -bc.dot(ab) * inv;
    C(f, 2) = -ca.dot(bc) * inv;
  }
  uniform_fallback(F, weightless, static_cast<int>(V.rows()), C);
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
