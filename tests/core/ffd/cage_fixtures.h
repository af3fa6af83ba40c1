// Cages built directly as Cage structs for the coordinate tests (make_cage is tested on its
// own): 3-D closed outward triangle cages (cube, octahedron, tetrahedron, prisms over polygons:
// an L and a U) and 2-D polygon cages (a square, a concave polygon, a square with collinear
// vertices), plus seeded random points inside a cage.
#pragma once

#include <Eigen/Core>
#include <random>
#include <string>
#include <vector>

#include "core/ffd/cage_test_util.h"
#include "ffd/controls.h"
#include "io/mesh_io.h"
#include "mesh/primitives.h"
#include "support/test_meshes.h"

namespace deform::testing {

struct NamedCage {
  std::string name;
  Cage cage;
};

inline Cage cage_from(const TriangleMesh& m) {
  return Cage{m.V, m.F, {}};
}

/// [0,1]^3, 12 triangles.
inline Cage cube_cage() {
  return cage_from(cube_surface());
}

/// Vertices +-x, +-y, +-z (unit distance), 8 triangles.
inline Cage octahedron_cage() {
  Cage c;
  c.V.resize(6, 3);
  c.V << 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1;
  c.F.resize(8, 3);
  int f = 0;
  for (int sx = 0; sx < 2; ++sx) {
    for (int sy = 0; sy < 2; ++sy) {
      for (int sz = 0; sz < 2; ++sz, ++f) {
        const int x = sx, y = 2 + sy, z = 4 + sz;
        // (x, y, z) is outward in the (+,+,+) octant; each mirror flips the orientation.
        if ((sx + sy + sz) % 2 == 0) {
          c.F.row(f) << x, y, z;
        } else {
          c.F.row(f) << x, z, y;
        }
      }
    }
  }
  return c;
}

inline Cage tetrahedron_cage() {
  return cage_from(tetrahedron_surface());
}

/// The prism of height `height` over a counter-clockwise polygon (x, y pairs) and its
/// triangulation (counter-clockwise triples of polygon ids): bottom ids 0..n-1 at z = 0, top
/// ids n..2n-1 (extruded(), unchecked).
inline Cage prism_cage(const std::vector<Eigen::Vector2d>& polygon,
                       const std::vector<Eigen::Vector3i>& triangles, double height) {
  return cage_from(extruded(polygon, triangles, 0, height));
}

/// The L [0,2]^2 minus [1,2]^2, listed from (2,0) (a vertex that does not see the whole L),
/// height 1: star-shaped from the re-entrant corner's vertices and from (0,0,z).
inline Cage l_prism_cage() {
  return prism_cage({{2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}, {0, 0}},
                    {{5, 0, 1}, {5, 1, 2}, {5, 2, 3}, {5, 3, 4}}, 1.0);
}

/// The U [0,3]^2 minus the slot [1,2] x [1,3], height 1: no vertex sees the whole U.
inline Cage u_prism_cage() {
  return prism_cage({{0, 0}, {3, 0}, {3, 3}, {2, 3}, {2, 1}, {1, 1}, {1, 3}, {0, 3}},
                    {{0, 1, 4}, {0, 4, 5}, {0, 5, 6}, {0, 6, 7}, {4, 1, 2}, {4, 2, 3}}, 1.0);
}

/// A planar cage from a counter-clockwise polygon (z = 0); F is left empty (the coordinates
/// use the polygon only).
inline Cage polygon_cage(const std::vector<Eigen::Vector2d>& polygon) {
  Cage c;
  c.V.resize(static_cast<Eigen::Index>(polygon.size()), 3);
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    c.V.row(static_cast<Eigen::Index>(i)) << polygon[i].x(), polygon[i].y(), 0;
    c.polygon.push_back(static_cast<int>(i));
  }
  return c;
}

inline Cage square_cage() {
  return polygon_cage({{0, 0}, {1, 0}, {1, 1}, {0, 1}});
}

/// A concave arrow-like polygon with two reflex vertices.
inline Cage concave_polygon_cage() {
  return polygon_cage({{0, 0}, {4, 0}, {4, 3}, {2.5, 1.2}, {2, 3.5}, {1.2, 1.0}, {0, 3}});
}

/// The unit square with a vertex in the middle of each side (collinear triples) and one more
/// on the bottom side.
inline Cage collinear_square_cage() {
  return polygon_cage(
      {{0, 0}, {0.25, 0}, {0.5, 0}, {1, 0}, {1, 0.5}, {1, 1}, {0.5, 1}, {0, 1}, {0, 0.5}});
}

inline std::vector<NamedCage> cages_3d() {
  return {{"cube", cube_cage()},
          {"octahedron", octahedron_cage()},
          {"tetrahedron", tetrahedron_cage()},
          {"l-prism", l_prism_cage()}};
}

inline std::vector<NamedCage> cages_2d() {
  return {{"square", square_cage()},
          {"concave", concave_polygon_cage()},
          {"collinear-square", collinear_square_cage()}};
}

/// The armadillo's box cage of ../shared (closed, outward) as a Cage, or an empty cage when the
/// shared folder is absent.
inline Cage armadillo_box_cage() {
  const std::string path = shared_path("meshes/cages/armadillo-box-cage.obj");
  if (path.empty()) return {};
  auto mesh = read_mesh_file(path);
  if (!mesh.is_ok()) return {};
  const auto& m = std::get<TriangleMesh>(mesh.value());
  return cage_from(m);
}

/// The vertices of ../shared/meshes/armadillo.obj (43243), or none when absent.
inline Eigen::MatrixX3d armadillo_vertices() {
  const std::string path = shared_path("meshes/armadillo.obj");
  if (path.empty()) return {};
  auto mesh = read_mesh_file(path);
  return mesh.is_ok() ? positions(mesh.value()) : Eigen::MatrixX3d();
}

}  // namespace deform::testing
