// Wachspress coordinates of points inside a convex cage: 2-D for a convex polygon (Wachspress
// 1975; w_i = A(c_{i-1}, c_i, c_{i+1}) / (A(x, c_{i-1}, c_i) A(x, c_i, c_{i+1})), normalized), 3-D
// for a convex polyhedron with triangulated faces (Warren 1996; Ju, Liepa & Warren 2007 for
// simplicial polytopes: per vertex, the sum over the fan of its incident faces' normals of
// det(n_a, n_b, n_c) / (h_a h_b h_c), h the point's distance to each face's plane). Rational,
// non-negative inside, exact on the boundary (linear along edges; on a face, that face's own
// coordinates). A cage vertex in the middle of a flat face (all its faces coplanar) or along a
// straight edge of the polytope, and a polygon vertex collinear with its neighbours, is not a
// vertex of the polytope and gets weight 0 (triangles merge into faces, and vertices count as
// collinear, within 1e-10 of the cage's diagonal; a point within 1e-12 of it from a face is on
// the face).
#pragma once

#include <Eigen/Core>

#include "common/status.h"
#include "ffd/controls.h"
#include "ffd/coordinates.h"

namespace deform {

/// W: #points x #cage vertices. Errors: InvalidArgument when the cage is not convex (naming the
/// reflex vertex, or in 3-D the edge whose dihedral angle is reflex), or when a point lies
/// outside the cage (check_encloses).
Result<Coordinates> wachspress_coordinates(const Cage& cage, const Eigen::MatrixX3d& points,
                                           int threads = 0);

}  // namespace deform
