// Piecewise-linear coordinates over a simplicial decomposition of the cage's interior that uses
// only the cage's vertices: an ear-clipping triangulation of a planar polygon cage; in 3-D a
// cone of tetrahedra from a cage vertex that sees the whole cage (the cage is star-shaped with
// respect to it: true of convex cages and many others). A point's coordinates are the
// barycentric coordinates of the triangle or tetrahedron that holds it: linear precision and
// partition of unity exact, non-negative, but only C0 across elements (the lectures' first,
// baseline choice).
#pragma once

#include <Eigen/Core>

#include "common/status.h"
#include "ffd/controls.h"
#include "ffd/coordinates.h"

namespace deform {

/// W: #points x #cage vertices, at most 3 (2-D) or 4 (3-D) non-zero per row. Errors:
/// InvalidArgument when a point lies outside the cage (check_encloses), or when a 3-D cage has
/// no vertex from which it is star-shaped (the message says so).
Result<Coordinates> barycentric_coordinates(const Cage& cage, const Eigen::MatrixX3d& points,
                                            int threads = 0);

}  // namespace deform
