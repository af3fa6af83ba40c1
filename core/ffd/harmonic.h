// Harmonic coordinates (Joshi, Meyer, DeRose, Green & Sanocki 2007, "Harmonic coordinates for
// character articulation"): for each cage vertex j, the solution h_j of Laplace's equation in the
// cage's interior whose boundary values are the piecewise-linear hat function of j on the cage
// (barycentric on each cage triangle; linear on each polygon edge in 2-D). Discretized on a
// regular grid over the cage's bounding box (`resolution` cells along its longest side): the
// 7-point (2-D: 5-point) Laplacian on the grid nodes inside the cage, Dirichlet values at the
// nodes just outside from the hat functions at their closest points on the cage, one sparse
// Cholesky factorization shared by every cage vertex's right-hand side; a point's coordinates
// are the trilinear (bilinear) interpolation of the node values of its cell. Non-negative and a
// partition of unity exactly (discrete maximum principle); linear precision only to the
// discretization's accuracy, measured at the points and reported (figure
// `linear_precision_error`, a fraction of the cage's bounding-box diagonal).
#pragma once

#include <Eigen/Core>

#include "common/status.h"
#include "ffd/controls.h"
#include "ffd/coordinates.h"

namespace deform {

struct HarmonicOptions {
  int resolution = 32;  ///< grid cells along the longest side of the cage's box, 4 to 256
  int threads = 0;      ///< 0 = all hardware threads
};

/// W: #points x #cage vertices. Figures: linear_precision_error, partition_of_unity_error,
/// grid_nodes, interior_nodes, factor_bytes, resolution. Errors: InvalidArgument when a point
/// lies outside the cage (check_encloses) or the resolution is out of range; ResourceExhausted
/// when the grid would exceed 2^24 nodes.
Result<Coordinates> harmonic_coordinates(const Cage& cage, const Eigen::MatrixX3d& points,
                                         const HarmonicOptions& options);

}  // namespace deform
