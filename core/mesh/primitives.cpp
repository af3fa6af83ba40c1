#include "mesh/primitives.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numbers>
#include <vector>

namespace deform {
namespace {

TriangleMesh from_lists(const std::vector<Eigen::Vector3d>& v,
                        const std::vector<Eigen::Vector3i>& f) {
  TriangleMesh m;
  m.V.resize(static_cast<Eigen::Index>(v.size()), 3);
  m.F.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (std::size_t i = 0; i < v.size(); ++i)
    m.V.row(static_cast<Eigen::Index>(i)) = v[i].transpose();
  for (std::size_t i = 0; i < f.size(); ++i)
    m.F.row(static_cast<Eigen::Index>(i)) = f[i].transpose();
  return m;
}

}  // namespace

TriangleMesh tetrahedron_surface() {
  std::vector<Eigen::Vector3d> v = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
  for (auto& p : v) p *= 0.5;
  // Outward orientation: each face seen from outside is counter-clockwise.
  std::vector<Eigen::Vector3i> f = {{0, 2, 3}, {0, 3, 1}, {0, 1, 2}, {1, 3, 2}};
  TriangleMesh m = from_lists(v, f);
  // Fix orientation generically: normal must point away from the centroid.
  const Eigen::Vector3d c = m.V.colwise().mean().transpose();
  for (Eigen::Index i = 0; i < m.F.rows(); ++i) {
    const Eigen::Vector3d a = m.V.row(m.F(i, 0)), b = m.V.row(m.F(i, 1)), d = m.V.row(m.F(i, 2));
    if ((b - a).cross(d - a).dot(a - c) < 0) std::swap(m.F(i, 1), m.F(i, 2));
  }
  return m;
}

TriangleMesh cube_surface() {
  std::vector<Eigen::Vector3d> v;
  for (int i = 0; i < 8; ++i) v.emplace_back(i & 1, (i >> 1) & 1, (i >> 2) & 1);
  // Two triangles per face, outward.
  std::vector<Eigen::Vector3i> f = {
      {0, 2, 3}, {0, 3, 1},  // z = 0 (normal -z)
      {4, 5, 7}, {4, 7, 6},  // z = 1
      {0, 1, 5}, {0, 5, 4},  // y = 0
      {2, 6, 7}, {2, 7, 3},  // y = 1
      {0, 4, 6}, {0, 6, 2},  // x = 0
      {1, 3, 7}, {1, 7, 5},  // x = 1
  };
  return from_lists(v, f);
}

TriangleMesh grid(int nx, int ny, double width, double height) {
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> f;
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) v.emplace_back(width * i / nx, height * j / ny, 0.0);
  }
  auto id = [nx](int i, int j) { return j * (nx + 1) + i; };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      f.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      f.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  }
  return from_lists(v, f);
}

TriangleMesh icosphere(int level) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p.normalize();
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int l = 0; l < level; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      const int id = static_cast<int>(v.size()) - 1;
      mid.emplace(key, id);
      return id;
    };
    std::vector<Eigen::Vector3i> g;
    g.reserve(f.size() * 4);
    for (const auto& tri : f) {
      const int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]),
                c = midpoint(tri[2], tri[0]);
      g.emplace_back(tri[0], a, c);
      g.emplace_back(tri[1], b, a);
      g.emplace_back(tri[2], c, b);
      g.emplace_back(a, b, c);
    }
    f = std::move(g);
  }
  return from_lists(v, f);
}

TriangleMesh cylinder(int radial, int axial, double radius, double height) {
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> f;
  for (int j = 0; j <= axial; ++j) {
    for (int i = 0; i < radial; ++i) {
      const double a = 2.0 * std::numbers::pi * i / radial;
      v.emplace_back(radius * std::cos(a), radius * std::sin(a), height * j / axial);
    }
  }
  auto id = [radial](int i, int j) { return j * radial + (i % radial); };
  for (int j = 0; j < axial; ++j) {
    for (int i = 0; i < radial; ++i) {
      f.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      f.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  }
  const int bottom = static_cast<int>(v.size());
  v.emplace_back(0, 0, 0);
  const int top = static_cast<int>(v.size());
  v.emplace_back(0, 0, height);
  for (int i = 0; i < radial; ++i) {
    f.emplace_back(bottom, id(i + 1, 0), id(i, 0));
    f.emplace_back(top, id(i, axial), id(i + 1, axial));
  }
  return from_lists(v, f);
}

TriangleMesh torus(int major, int minor, double major_radius, double minor_radius) {
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> f;
  for (int i = 0; i < major; ++i) {
    const double u = 2.0 * std::numbers::pi * i / major;
    for (int j = 0; j < minor; ++j) {
      const double w = 2.0 * std::numbers::pi * j / minor;
      const double r = major_radius + minor_radius * std::cos(w);
      v.emplace_back(r * std::cos(u), r * std::sin(u), minor_radius * std::sin(w));
    }
  }
  auto id = [major, minor](int i, int j) { return (i % major) * minor + (j % minor); };
  for (int i = 0; i < major; ++i) {
    for (int j = 0; j < minor; ++j) {
      f.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      f.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  }
  return from_lists(v, f);
}

Eigen::MatrixX3i boundary_faces(const Eigen::MatrixX4i& T) {
  // Faces of tet (a,b,c,d) with outward orientation when the tet is positively oriented.
  static constexpr int kFaces[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
  std::map<std::array<int, 3>, std::pair<int, std::array<int, 3>>> count;
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    for (const auto& face : kFaces) {
      std::array<int, 3> tri = {T(t, face[0]), T(t, face[1]), T(t, face[2])};
      std::array<int, 3> key = tri;
      std::sort(key.begin(), key.end());
      auto [it, inserted] = count.try_emplace(key, 0, tri);
      ++it->second.first;
    }
  }
  std::vector<std::array<int, 3>> out;
  for (const auto& [key, value] : count) {
    if (value.first == 1) out.push_back(value.second);
  }
  Eigen::MatrixX3i F(static_cast<Eigen::Index>(out.size()), 3);
  for (std::size_t i = 0; i < out.size(); ++i) {
    F.row(static_cast<Eigen::Index>(i)) << out[i][0], out[i][1], out[i][2];
  }
  return F;
}

TetMesh tet_box(int nx, int ny, int nz, double sx, double sy, double sz) {
  TetMesh m;
  const int n = (nx + 1) * (ny + 1) * (nz + 1);
  m.V.resize(n, 3);
  auto id = [nx, ny](int i, int j, int k) { return (k * (ny + 1) + j) * (nx + 1) + i; };
  for (int k = 0; k <= nz; ++k)
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) m.V.row(id(i, j, k)) << sx * i / nx, sy * j / ny, sz * k / nz;
  // Kuhn subdivision: 6 tets around the main diagonal (corner 0 to corner 7).
  static constexpr int kPaths[6][3] = {{1, 3, 7}, {1, 5, 7}, {2, 3, 7},
                                       {2, 6, 7}, {4, 5, 7}, {4, 6, 7}};
  std::vector<Eigen::Vector4i> tets;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        int c[8];
        for (int b = 0; b < 8; ++b) c[b] = id(i + (b & 1), j + ((b >> 1) & 1), k + ((b >> 2) & 1));
        for (const auto& p : kPaths) {
          Eigen::Vector4i t(c[0], c[p[0]], c[p[1]], c[p[2]]);
          const Eigen::Vector3d a = m.V.row(t[0]), b = m.V.row(t[1]), cc = m.V.row(t[2]),
                                d = m.V.row(t[3]);
          if ((b - a).dot((cc - a).cross(d - a)) < 0) std::swap(t[2], t[3]);
          tets.push_back(t);
        }
      }
  m.T.resize(static_cast<Eigen::Index>(tets.size()), 4);
  for (std::size_t t = 0; t < tets.size(); ++t)
    m.T.row(static_cast<Eigen::Index>(t)) = tets[t].transpose();
  m.F = boundary_faces(m.T);
  return m;
}

}  // namespace deform
