// The cotangent Laplacian of a triangle mesh (Pinkall & Polthier 1993; Meyer et al. 2003):
// the P1 finite-element stiffness matrix of the Dirichlet energy.
//
// Sign convention (one for the whole project): L is POSITIVE semi-definite,
//   L = sum over edges ij of w_ij (e_i - e_j)(e_i - e_j)^T,
// so L_ii = sum_j w_ij > 0 (for a non-degenerate mesh) and L_ij = -w_ij, rows and columns sum to
// zero and x^T L x = sum_ij w_ij |x_i - x_j|^2. (libigl's cotmatrix is -L; geometry-central's
// is L.)
//
// Weights: w_ij = (cot a_ij + cot b_ij) / 2, a_ij and b_ij being the angles opposite edge ij in
// its (one or two, or more on non-manifold edges) faces. Each cotangent is computed from edge
// vectors as cot = (u . v) / |u x v| (no acos, exact for any scale). Obtuse angles give
// negative cotangents and possibly negative w_ij; they are kept unclamped because L stays PSD
// (each face's contribution is the PSD stiffness matrix of a linear element), which is what
// makes L reproduce linear functions exactly at interior vertices of planar meshes. Negative
// weights do break the maximum principle (an M-matrix property), which no deformer here needs.
//
// Weightless faces (mesh/triangle_shape.h: zero area, needles and caps, whose cotangents are
// infinite or huge) stay in the mesh but contribute no weight; their vertices keep the weights
// of their other faces, and a vertex all of whose faces are weightless gets uniform weights to
// the neighbours in those faces (each such face gives each of its two edges at the vertex the
// half weight 1/2, so an interior edge weighs 1). L then stays PSD and every row of a vertex in
// a face is non-empty.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <vector>

#include "common/status.h"
#include "laplacian/adjacency.h"
#include "mesh/mesh.h"

namespace deform {

/// Half cotangents of the corner angles: C(f,k) = cot(angle of face f at corner k) / 2, the
/// weight face f gives to its edge opposite corner k, i.e. (F(f,k+1), F(f,k+2)) mod 3.
/// @param[in] V  #V x 3 positions
/// @param[in] F  #F x 3 triangles
/// @return #F x 3
/// Weightless faces get zeros, or the uniform fallback above.
/// Errors: InvalidArgument for an id out of range, a repeated id in a face or a non-finite
/// position (named).
Result<Eigen::MatrixX3d> cotangent_half_weights(const Eigen::MatrixX3d& V,
                                                const Eigen::MatrixX3i& F);

/// Per-entry edge weights w_ij = sum over faces containing ij of C(f, corner opposite ij).
/// @param[in] adjacency  vertex_adjacency(#V, F)
/// @param[in] C          #F x 3 from cotangent_half_weights
/// @return #adjacency.neighbors, symmetric.
std::vector<double> edge_weights_from_corners(const VertexAdjacency& adjacency,
                                              const Eigen::MatrixX3i& F, const Eigen::MatrixX3d& C);

/// The cotangent Laplacian, #V x #V, PSD, with the sign convention above. A vertex in no face
/// has an empty row.
/// Errors: as cotangent_half_weights.
Result<Eigen::SparseMatrix<double>> cotan_laplacian(const TriangleMesh& mesh);

}  // namespace deform
