// inside_cage and check_encloses of controls.h: generalized winding numbers.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>

#include "common/index.h"
#include "ffd/controls.h"

namespace deform {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Winding number of a closed oriented triangle cage around x: the sum of the triangles' signed
// solid angles (Van Oosterom & Strackee 1983) over 4 pi.
double winding_3d(const Cage& cage, const Eigen::Vector3d& x) {
  double sum = 0;
  for (Eigen::Index f = 0; f < cage.F.rows(); ++f) {
    const Eigen::Vector3d a = cage.V.row(cage.F(f, 0)).transpose() - x;
    const Eigen::Vector3d b = cage.V.row(cage.F(f, 1)).transpose() - x;
    const Eigen::Vector3d c = cage.V.row(cage.F(f, 2)).transpose() - x;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double det = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    sum += 2 * std::atan2(det, den);
  }
  return sum / (4 * kPi);
}

// Winding number of a counter-clockwise polygon around (x, y): its angle sum over 2 pi.
double winding_2d(const Cage& cage, const Eigen::Vector3d& x) {
  double sum = 0;
  const std::size_t n = cage.polygon.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d a = cage.V.row(cage.polygon[i]).head<2>().transpose() - x.head<2>();
    const Eigen::Vector2d b =
        cage.V.row(cage.polygon[(i + 1) % n]).head<2>().transpose() - x.head<2>();
    sum += std::atan2(a.x() * b.y() - a.y() * b.x(), a.dot(b));
  }
  return sum / (2 * kPi);
}

// On the cage: within this fraction of the cage's diagonal of a vertex, edge or face counts as
// inside (a point exactly on the boundary has winding number one half).
bool on_boundary(const Cage& cage, const Eigen::Vector3d& x, double tol) {
  auto segment = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    const Eigen::Vector3d ab = b - a;
    const double t = std::clamp((x - a).dot(ab) / std::max(ab.squaredNorm(), 1e-300), 0.0, 1.0);
    return (a + t * ab - x).norm() <= tol;
  };
  if (cage.planar()) {
    const std::size_t n = cage.polygon.size();
    for (std::size_t i = 0; i < n; ++i)
      if (segment(cage.V.row(cage.polygon[i]).transpose(),
                  cage.V.row(cage.polygon[(i + 1) % n]).transpose()))
        return true;
    return false;
  }
  for (Eigen::Index f = 0; f < cage.F.rows(); ++f) {
    const Eigen::Vector3d a = cage.V.row(cage.F(f, 0)).transpose();
    const Eigen::Vector3d b = cage.V.row(cage.F(f, 1)).transpose();
    const Eigen::Vector3d c = cage.V.row(cage.F(f, 2)).transpose();
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double area2 = n.norm();
    if (area2 == 0) continue;
    const Eigen::Vector3d u = n / area2;
    const double h = (x - a).dot(u);
    if (std::abs(h) > tol) continue;
    const Eigen::Vector3d p = x - h * u;  // projection onto the plane
    const double wa = (b - p).cross(c - p).dot(u), wb = (c - p).cross(a - p).dot(u),
                 wc = (a - p).cross(b - p).dot(u);
    if (wa >= 0 && wb >= 0 && wc >= 0) return true;
    if (segment(a, b) || segment(b, c) || segment(c, a)) return true;
  }
  return false;
}

}  // namespace

std::vector<char> inside_cage(const Cage& cage, const Eigen::MatrixX3d& points) {
  std::vector<char> inside(to_size(points.rows()));
  const double tol = 1e-12 * bounding_box(cage.V).diagonal();
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const Eigen::Vector3d x = points.row(i).transpose();
    const double w = cage.planar() ? winding_2d(cage, x) : winding_3d(cage, x);
    inside[to_size(i)] = w > 0.5 || (w > 0.25 && on_boundary(cage, x, tol));
  }
  return inside;
}

Status check_encloses(const Cage& cage, const Eigen::MatrixX3d& points, const char* what) {
  const std::vector<char> inside = inside_cage(cage, points);
  Eigen::Index first = -1, outside = 0;
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    if (inside[to_size(i)]) continue;
    if (first < 0) first = i;
    ++outside;
  }
  if (outside == 0) return Status::ok();
  return invalid_argument(
      "the cage does not enclose the mesh: vertex " + std::to_string(first) + " of the mesh" +
      (outside > 1 ? " (and " + std::to_string(outside - 1) + " more)" : std::string()) +
      " lies outside it; " + what + " coordinates are defined inside the cage only");
}

}  // namespace deform
