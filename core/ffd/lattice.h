// Trivariate Bernstein free-form deformation (Sederberg & Parry 1986): a point with local
// coordinates (s, t, u) in the lattice's box (0 to 1 along each side) has the weight
// B_i^l(s) B_j^m(t) B_k^n(u) on control point (i, j, k), B the Bernstein polynomials, so
// x = sum_ijk B_i^l(s) B_j^m(t) B_k^n(u) P_ijk. Partition of unity and linear precision are exact
// (sum_i B_i^l(s) i/l = s) for every point, inside the box or not; outside it the polynomials
// extrapolate (and grow fast with the degree), which the precompute counts (figure
// `points_outside_box`).
#pragma once

#include <Eigen/Core>
#include <array>

#include "common/status.h"
#include "ffd/controls.h"
#include "ffd/coordinates.h"

namespace deform {

/// The box of `spec`, or the padded bounding box of `points` when it has none. Errors:
/// InvalidArgument for a degree out of 1..kMaxLatticeDegree, a box with max <= min on an axis,
/// non-finite corners or a negative padding.
Result<std::array<Eigen::Vector3d, 2>> lattice_box(const LatticeSpec& spec,
                                                   const Eigen::MatrixX3d& points);

/// Rest positions of the lattice's points, in its index order (controls.h).
Eigen::MatrixX3d lattice_points(const std::array<int, 3>& degree,
                                const std::array<Eigen::Vector3d, 2>& box);

/// W: #points x #lattice points. Figures: points_outside_box.
Result<Coordinates> lattice_coordinates(const std::array<int, 3>& degree,
                                        const std::array<Eigen::Vector3d, 2>& box,
                                        const Eigen::MatrixX3d& points, int threads = 0);

}  // namespace deform
