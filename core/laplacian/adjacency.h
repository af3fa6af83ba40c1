// The vertex graph of a mesh in compressed-row form: the sparsity pattern every Laplacian and
// every per-edge table of the deformers shares, built without a triplet list (a 692k-vertex
// mesh would need ~200 MB of triplets).
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <span>
#include <vector>

namespace deform {

/// Unique neighbours of every vertex: those of vertex v are
/// neighbors[offsets[v] .. offsets[v+1]), sorted ascending, never v itself. The graph is
/// symmetric (j is a neighbour of i exactly when i is a neighbour of j). "Entry p" of a
/// per-edge table below means the position p in `neighbors` (one entry per directed edge).
struct VertexAdjacency {
  std::vector<int> offsets;    ///< #V+1
  std::vector<int> neighbors;  ///< 2 #E

  int vertex_count() const { return static_cast<int>(offsets.size()) - 1; }
  int degree(int v) const { return offsets[v + 1] - offsets[v]; }
  /// Position p of j among the neighbours of i, or -1 when ij is not an edge.
  int find(int i, int j) const;
};

/// Graph of the edges of triangles (3 per face) or tetrahedra (6 per tet).
/// @pre every id in [0, vertex_count)
VertexAdjacency vertex_adjacency(int vertex_count, const Eigen::MatrixX3i& F);
VertexAdjacency vertex_adjacency(int vertex_count, const Eigen::MatrixX4i& T);

/// For each entry p = (i -> j), the entry of (j -> i). #neighbors.
std::vector<int> reverse_entries(const VertexAdjacency& adjacency);

/// The symmetric matrix L = sum over edges w_ij (e_i - e_j)(e_i - e_j)^T from per-entry
/// weights: L_ij = -w[p(i,j)], L_ii = sum_j w[p(i,j)]. Every graph edge gets a stored entry
/// (also when its weight is 0), plus the diagonal.
/// @param[in] w  #neighbors, symmetric: w[p(i,j)] == w[p(j,i)].
Eigen::SparseMatrix<double> laplacian_from_weights(const VertexAdjacency& adjacency,
                                                   std::span<const double> w);

}  // namespace deform
