// Per-triangle deformation gradients as Sumner & Popović (2004, section 3) define them: a
// triangle (v1, v2, v3) gets a fourth vertex along its normal,
//   v4 = v1 + (v2 - v1) x (v3 - v1) / sqrt(|(v2 - v1) x (v3 - v1)|),
// so that its frame V = [v2 - v1, v3 - v1, v4 - v1] is invertible (the third column has the
// length of an edge, not of an area), and the affine map taking the rest triangle to a
// deformed one (v~1, v~2, v~3, v~4) has the linear part Q = V~ V^-1 (the deformation gradient).
//
// With the four corners of a triangle as the columns of X (3 x 4), Q = X G where
//   G = [-1 -1 -1; 1 0 0; 0 1 0; 0 0 1] V^-1   (4 x 3, rows = corners v1..v4);
// the rows of G sum to zero (a translation of X leaves Q unchanged). Both the transfer
// (transfer.h) and the correspondence phase (correspondence.h) build their least-squares
// systems from G.
//
// A proper rotation R and a uniform scale s > 0 of the triangle give Q = s R exactly; a general
// linear map A gives Q = A on the triangle's plane but Q n = (A e1 x A e2)/sqrt|A e1 x A e2| on
// its normal (the deformed normal, not A n), so Q = A only when A maps normals to normals
// (similarities).
#pragma once

#include <Eigen/Core>

#include "mesh/mesh.h"

namespace deform {

/// V = [b - a, c - a, v4 - a] of triangle (a, b, c), v4 as above. Singular (zero third column)
/// for a zero-area triangle: callers skip weightless triangles (mesh/triangle_shape.h).
Eigen::Matrix3d triangle_frame(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                               const Eigen::Vector3d& c);

/// The fourth vertex v4 of triangle (a, b, c).
Eigen::Vector3d normal_vertex(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                              const Eigen::Vector3d& c);

/// G = M V^-1 (4 x 3) of a frame V (see the file comment).
/// @pre V invertible
Eigen::Matrix<double, 4, 3> gradient_operator(const Eigen::Matrix3d& V);

/// The deformation gradient Q = V~ V^-1 of each triangle from `rest` to `posed`, both
/// #V x 3 with the triangles F; #F x 9, row f = Q of triangle f in column-major order
/// (Q(r, c) at 3 c + r). A triangle weightless in `rest` gets a zero row.
Eigen::MatrixXd deformation_gradients(const Eigen::MatrixX3d& rest, const Eigen::MatrixX3d& posed,
                                      const Eigen::MatrixX3i& F);

}  // namespace deform
