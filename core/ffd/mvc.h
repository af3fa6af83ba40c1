// Mean value coordinates of points with respect to a cage: 3-D for a closed triangle cage (Ju,
// Schaefer & Warren 2005, "Mean value coordinates for closed triangular meshes", with the
// paper's robust evaluation: a point on a cage vertex takes that vertex's weight, a point on a
// cage triangle the triangle's barycentric coordinates, and triangles whose plane holds the
// point outside them are skipped; "on" means within 1e-12 of the cage's diagonal), 2-D for a
// planar polygon cage (Floater 2003, "Mean value coordinates"; a point on an edge interpolates
// linearly along it; z is ignored). Defined everywhere, outside the cage too (where they stay
// smooth, partition unity and linear precision hold, and some are negative); negative also
// inside a cage that is not convex. The 3-D formula is evaluated without the cancellation of
// its literal form near the planes of the cage's triangles (mvc.cpp): linear precision to
// ~1e-14 of the diagonal inside the cage and near it, ~1e-12 a cage size away.
#pragma once

#include <Eigen/Core>

#include "common/status.h"
#include "ffd/controls.h"
#include "ffd/coordinates.h"

namespace deform {

/// W: #points x #cage vertices. Parallel over points on `threads` (0 = all hardware threads).
/// Errors: InvalidArgument for non-finite points.
Result<Coordinates> mean_value_coordinates(const Cage& cage, const Eigen::MatrixX3d& points,
                                           int threads = 0);

}  // namespace deform
