// Cages for the tests of core/ffd: polygons (fan-triangulated as the OBJ reader does), extruded
// polygons, boxes with subdivided faces, and seeded random points inside a cage.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "ffd/controls.h"
#include "mesh/mesh.h"
#include "mesh/primitives.h"

namespace deform::testing {

inline TriangleMesh make_mesh(const std::vector<Eigen::Vector3d>& v,
                              const std::vector<Eigen::Vector3i>& f) {
  TriangleMesh m;
  m.V.resize(static_cast<Eigen::Index>(v.size()), 3);
  m.F.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (std::size_t i = 0; i < v.size(); ++i) m.V.row(static_cast<Eigen::Index>(i)) = v[i];
  for (std::size_t i = 0; i < f.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) = f[i];
  return m;
}

/// A planar cage (z = `z`) from a polygon, fan-triangulated from its first vertex as the OBJ
/// reader does with an `f` line listing the polygon.
inline TriangleMesh polygon_mesh(const std::vector<Eigen::Vector2d>& p, double z = 0) {
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> f;
  for (const auto& q : p) v.emplace_back(q.x(), q.y(), z);
  for (int i = 1; i + 1 < static_cast<int>(p.size()); ++i) f.emplace_back(0, i, i + 1);
  return make_mesh(v, f);
}

/// The prism over a counter-clockwise polygon from z0 to z1, its caps triangulated by `caps`
/// (counter-clockwise triangles of polygon ids, seen from +z).
inline TriangleMesh extruded(const std::vector<Eigen::Vector2d>& p,
                             const std::vector<Eigen::Vector3i>& caps, double z0, double z1) {
  const int n = static_cast<int>(p.size());
  std::vector<Eigen::Vector3d> v;
  for (const auto& q : p) v.emplace_back(q.x(), q.y(), z0);
  for (const auto& q : p) v.emplace_back(q.x(), q.y(), z1);
  std::vector<Eigen::Vector3i> f;
  for (const auto& t : caps) {
    f.emplace_back(t(0), t(2), t(1));              // bottom, seen from -z
    f.emplace_back(t(0) + n, t(1) + n, t(2) + n);  // top
  }
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    f.emplace_back(i, j, j + n);
    f.emplace_back(i, j + n, i + n);
  }
  return make_mesh(v, f);
}

/// An L-shaped prism: a non-convex 3-D cage (12 vertices, 20 triangles).
inline TriangleMesh l_prism() {
  return extruded({{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}},
                  {{3, 4, 5}, {3, 5, 0}, {3, 0, 1}, {3, 1, 2}}, 0, 1);
}

/// The box [0, size] split into n^3 cells, as a closed surface: each face an n x n grid of
/// coplanar squares cut in two (vertices inside the faces and along the box's edges).
inline TriangleMesh subdivided_box(int n, const Eigen::Vector3d& size) {
  const TetMesh box = tet_box(n, n, n, size.x(), size.y(), size.z());
  std::vector<int> id(static_cast<std::size_t>(box.V.rows()), -1);
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> f;
  for (Eigen::Index t = 0; t < box.F.rows(); ++t) {
    Eigen::Vector3i tri;
    for (int k = 0; k < 3; ++k) {
      int& i = id[static_cast<std::size_t>(box.F(t, k))];
      if (i < 0) {
        i = static_cast<int>(v.size());
        v.push_back(box.V.row(box.F(t, k)).transpose());
      }
      tri(k) = i;
    }
    f.push_back(tri);
  }
  return make_mesh(v, f);
}

/// make_cage, throwing its message when it refuses (a test helper: the test then fails).
inline Cage cage_of(const TriangleMesh& m) {
  auto c = make_cage(m);
  if (!c.is_ok()) throw std::runtime_error(c.status().to_string());
  return std::move(c).value();
}

/// `count` points drawn uniformly from the cage's bounding box (shrunk by `margin` of its size
/// on every side) that lie inside the cage; seeded. A planar cage gives points in its plane.
inline Eigen::MatrixX3d interior_points(const Cage& cage, int count, unsigned seed,
                                        double margin = 0.01) {
  std::mt19937 rng{seed};
  const BoundingBox box = bounding_box(cage.V);
  const Eigen::Vector3d lo = box.min + margin * (box.max - box.min);
  const Eigen::Vector3d hi = box.max - margin * (box.max - box.min);
  std::uniform_real_distribution<double> u(0, 1);
  Eigen::MatrixX3d P(count, 3);
  Eigen::Index got = 0;
  while (got < count) {
    Eigen::MatrixX3d batch(64, 3);
    for (Eigen::Index i = 0; i < batch.rows(); ++i)
      for (int k = 0; k < 3; ++k) batch(i, k) = lo(k) + u(rng) * (hi(k) - lo(k));
    const std::vector<char> inside = inside_cage(cage, batch);
    for (Eigen::Index i = 0; i < batch.rows() && got < count; ++i)
      if (inside[static_cast<std::size_t>(i)]) P.row(got++) = batch.row(i);
  }
  return P;
}

/// Barycentric coordinates of the rows of P in the tetrahedron of the first four rows of V.
inline Eigen::MatrixXd tetrahedron_coordinates(const Eigen::MatrixX3d& V,
                                               const Eigen::MatrixX3d& P) {
  Eigen::Matrix4d A;
  A.topRows<3>() = V.topRows<4>().transpose();
  A.row(3).setOnes();
  Eigen::MatrixXd rhs(4, P.rows());
  rhs.topRows<3>() = P.transpose();
  rhs.row(3).setOnes();
  return A.fullPivLu().solve(rhs).transpose();
}

/// The diagonal of the cage's bounding box.
inline double cage_diagonal(const Cage& cage) {
  return bounding_box(cage.V).diagonal();
}

}  // namespace deform::testing
