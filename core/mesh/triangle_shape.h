// Which triangles are too thin to carry cotangent weights: the one shape test shared by the
// validation report (what was found) and the Laplacian builders (what is done about it).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>

namespace deform {

/// A triangle is *weightless* when twice its area is at most this times its longest edge
/// squared: its smallest angle is then below about 1e-8 radians (a cotangent above 1e8), which
/// covers zero-area triangles (collinear or coincident corners), needles (one tiny edge) and
/// caps (one angle near 180 degrees).
inline constexpr double kWeightlessShapeRatio = 1e-8;

/// True when the triangle (a, b, c) is weightless (see kWeightlessShapeRatio); also for
/// non-finite corners.
inline bool weightless_triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, bc = c - b, ca = a - c;
  const double twice_area = ab.cross(-ca).norm();
  const double longest2 = std::max({ab.squaredNorm(), bc.squaredNorm(), ca.squaredNorm()});
  return !(twice_area > kWeightlessShapeRatio * longest2);
}

}  // namespace deform
