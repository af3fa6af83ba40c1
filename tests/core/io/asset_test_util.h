// Polygon meshes built in code for the asset tests (tests/core/io/asset_test.cpp and the
// end-to-end round trip in tests/integration/asset_round_trip_test.cpp): a bumpy quad grid, a
// closed pentagonal prism with triangles, quads and pentagons and a stray vertex, their files
// (OBJ with texture coordinates, normals, groups, materials and smoothing groups; OFF; ascii
// PLY), and an independent computation of the normals an OBJ's `vn` lines should get.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

#include "io/asset.h"

namespace deform::testing {

/// Positions and polygons as a file would list them.
struct PolygonMesh {
  Eigen::MatrixX3d V;
  PolygonList P;
};

inline void add_face(PolygonList& P, std::initializer_list<int> ids) {
  P.ids.insert(P.ids.end(), ids.begin(), ids.end());
  P.offsets.push_back(P.ids.size());
}

/// An nx x ny grid of quads over [0, nx] x [0, ny] with a smooth bump in z (so that no quad is
/// planar), counter-clockwise seen from +z; vertex i + (nx + 1) * j is at (i, j).
inline PolygonMesh quad_grid(int nx, int ny) {
  PolygonMesh m;
  m.V.resize((nx + 1) * (ny + 1), 3);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i)
      m.V.row(i + (nx + 1) * j) << i, j, 0.3 * std::sin(0.9 * i) * std::cos(0.7 * j);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int a = i + (nx + 1) * j;
      add_face(m.P, {a, a + 1, a + nx + 2, a + nx + 1});
    }
  return m;
}

/// A closed pentagonal prism, outward oriented: two pentagons, four quads and one side split
/// into two triangles. Vertex 5 is a stray point in no face (between the bottom ring 0-4 and
/// the top ring 6-10), so that file order, not face use, numbers the vertices.
inline PolygonMesh mixed_prism() {
  PolygonMesh m;
  m.V.resize(11, 3);
  for (int k = 0; k < 5; ++k) {
    const double a = 2 * M_PI * k / 5;
    m.V.row(k) << std::cos(a), std::sin(a), 0;
    m.V.row(6 + k) << 0.8 * std::cos(a + 0.2), 0.8 * std::sin(a + 0.2), 1.5;
  }
  m.V.row(5) << 3, 3, 3;
  add_face(m.P, {4, 3, 2, 1, 0});
  add_face(m.P, {6, 7, 8, 9, 10});
  for (int k = 0; k < 4; ++k) add_face(m.P, {k, k + 1, k + 7, k + 6});
  add_face(m.P, {4, 0, 6});
  add_face(m.P, {4, 6, 10});
  return m;
}

/// A game-asset-like OBJ of `m`: a comment, mtllib, o, one vt per vertex, one vn per vertex (all
/// (0 0 1): stale, to be recomputed), vertex colours after xyz, faces `v/vt/vn`, the first half
/// in group "front" with one material and `s 1`, the rest in "back" with another and `s off`.
/// `eol` ends every line ("\n" or "\r\n").
inline std::string obj_asset_text(const PolygonMesh& m, const std::string& eol = "\n") {
  std::string s;
  auto line = [&s, &eol](std::string_view text) {
    s.append(text);
    s.append(eol);
  };
  line("# exported by a test");
  line("mtllib shapes.mtl");
  line("o shape");
  char b[160];
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    std::snprintf(b, sizeof b, "v %.9g %.9g %.9g 0.5 0.25 1", m.V(i, 0), m.V(i, 1), m.V(i, 2));
    line(b);
  }
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    std::snprintf(b, sizeof b, "vt %.9g %.9g", 0.1 * static_cast<double>(i),
                  0.05 * static_cast<double>(i));
    line(b);
  }
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) line("vn 0 0 1");
  const std::size_t half = m.P.size() / 2;
  for (std::size_t p = 0; p < m.P.size(); ++p) {
    if (p == 0) {
      line("g front");
      line("usemtl red");
      line("s 1");
    }
    if (p == half) {
      line("g back");
      line("usemtl blue");
      line("s off");
    }
    std::string f = "f";
    for (std::size_t c = m.P.offsets[p]; c < m.P.offsets[p + 1]; ++c) {
      const int id = m.P.ids[c] + 1;
      std::snprintf(b, sizeof b, " %d/%d/%d", id, id, id);
      f.append(b);
    }
    line(f);
  }
  line("# end");
  return s;
}

/// One "n i0 ... i(n-1)<tail>" line per polygon (OFF's and PLY's face records), 0-based ids.
inline std::string face_lines(const PolygonList& P, std::string_view tail = "\n") {
  std::string s;
  for (std::size_t p = 0; p < P.size(); ++p) {
    s += std::to_string(P.corner_count(p));
    for (std::size_t c = P.offsets[p]; c < P.offsets[p + 1]; ++c)
      s.append(" ").append(std::to_string(P.ids[c]));
    s.append(tail);
  }
  return s;
}

/// OFF text of `m` (positions at full precision).
inline std::string off_text(const PolygonMesh& m) {
  std::string s = "OFF\n";
  s.append(std::to_string(m.V.rows())).append(" ").append(std::to_string(m.P.size()));
  s.append(" 0\n");
  char b[100];
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    std::snprintf(b, sizeof b, "%.17g %.17g %.17g\n", m.V(i, 0), m.V(i, 1), m.V(i, 2));
    s += b;
  }
  return s + face_lines(m.P);
}

/// Ascii PLY text of `m` with float64 positions.
inline std::string ply_text(const PolygonMesh& m) {
  std::string s = "ply\nformat ascii 1.0\nelement vertex ";
  s.append(std::to_string(m.V.rows()));
  s.append("\nproperty double x\nproperty double y\nproperty double z\nelement face ");
  s.append(std::to_string(m.P.size()));
  s.append("\nproperty list uchar int vertex_indices\nend_header\n");
  const std::string off = off_text(m);
  return s.append(off.substr(off.find('\n', 4) + 1));
}

/// The normal of each polygon by Newell's formula, sum_k p_k x p_(k+1) over the closed corner
/// loop (not the fan from the first corner that core/io uses), unnormalized.
inline Eigen::MatrixX3d newell_normals(const Eigen::MatrixX3d& V, const PolygonList& P) {
  Eigen::MatrixX3d N = Eigen::MatrixX3d::Zero(static_cast<Eigen::Index>(P.size()), 3);
  for (std::size_t p = 0; p < P.size(); ++p) {
    const int n = P.corner_count(p);
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector3d a = V.row(P.ids[P.offsets[p] + k]);
      const Eigen::Vector3d b = V.row(P.ids[P.offsets[p] + (k + 1) % n]);
      N.row(static_cast<Eigen::Index>(p)) += a.cross(b).transpose();
    }
  }
  return N;
}

/// Area-weighted unit vertex normals: the sum of the Newell normals of the polygons around
/// each vertex, normalized (zero rows for vertices in no polygon).
inline Eigen::MatrixX3d vertex_normals(const Eigen::MatrixX3d& V, const PolygonList& P) {
  const Eigen::MatrixX3d F = newell_normals(V, P);
  Eigen::MatrixX3d N = Eigen::MatrixX3d::Zero(V.rows(), 3);
  for (std::size_t p = 0; p < P.size(); ++p)
    for (std::size_t c = P.offsets[p]; c < P.offsets[p + 1]; ++c)
      N.row(P.ids[c]) += F.row(static_cast<Eigen::Index>(p));
  for (Eigen::Index i = 0; i < N.rows(); ++i)
    if (N.row(i).norm() > 0) N.row(i).normalize();
  return N;
}

/// The text split at '\n' (each piece keeps a '\r' before it); the last piece is what follows
/// the last '\n'.
inline std::vector<std::string_view> split_lines(std::string_view text) {
  std::vector<std::string_view> out;
  std::size_t at = 0;
  for (std::size_t nl = text.find('\n'); nl != std::string_view::npos; nl = text.find('\n', at)) {
    out.push_back(text.substr(at, nl - at));
    at = nl + 1;
  }
  out.push_back(text.substr(at));
  return out;
}

/// The first whitespace-separated token of a line.
inline std::string_view keyword(std::string_view line) {
  const std::size_t b = line.find_first_not_of(" \t");
  if (b == std::string_view::npos) return {};
  const std::size_t e = line.find_first_of(" \t\r", b);
  return line.substr(b, e == std::string_view::npos ? std::string_view::npos : e - b);
}

/// The numbers after a line's keyword.
inline std::vector<double> numbers(std::string_view line) {
  std::vector<double> out;
  std::string s(line);
  const char* p = s.c_str();
  while (*p == ' ' || *p == '\t') ++p;
  while (*p && *p != ' ' && *p != '\t') ++p;  // the keyword
  char* end = nullptr;
  for (double v = std::strtod(p, &end); end != p; v = std::strtod(p, &end)) {
    out.push_back(v);
    p = end;
  }
  return out;
}

}  // namespace deform::testing
