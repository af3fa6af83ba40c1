// Control structures of free-form deformation: the cage (a closed triangle mesh around the mesh
// in 3-D, a simple polygon around a planar mesh in 2-D) and the Bernstein lattice, and the
// auxiliary inputs a method may take beside its mesh (ModelInputs).
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <utility>
#include <vector>

#include "common/status.h"
#include "mesh/mesh.h"

namespace deform {

/// A validated cage. Its vertices are the control points, in the uploaded file's order.
///   3-D: F holds closed, consistently oriented triangles, counter-clockwise seen from outside.
///   2-D (every z equal): `polygon` lists the vertex ids of the boundary counter-clockwise seen
///        from +z (the order in which they were given, rotated to start anywhere); F holds the
///        triangles it was uploaded as.
struct Cage {
  Eigen::MatrixX3d V;
  Eigen::MatrixX3i F;
  std::vector<int> polygon;  ///< 2-D only: boundary vertex ids, counter-clockwise

  bool planar() const { return !polygon.empty(); }
  int point_count() const { return static_cast<int>(V.rows()); }
};

/// Builds a cage from an uploaded triangle mesh. A mesh whose vertices all have the same z is a
/// planar cage: its triangles must form one disk whose boundary (a simple polygon, listed
/// counter-clockwise) uses every vertex. Any other mesh is a 3-D cage: closed (every edge in two
/// triangles), consistently oriented, outward (positive volume), edge-manifold, without
/// degenerate triangles and without self-intersections. Errors: InvalidArgument naming what is
/// wrong (the edge, vertex or pair of triangles).
Result<Cage> make_cage(const TriangleMesh& mesh);

/// Whether each of `points` lies inside the cage: the generalized winding number (3-D: solid
/// angles of the triangles / 4 pi; 2-D: the polygon's angle sum / 2 pi) is above one half.
/// Points on the cage count as inside.
std::vector<char> inside_cage(const Cage& cage, const Eigen::MatrixX3d& points);

/// InvalidArgument naming the first point outside the cage and how many are ("vertex 17 of the
/// mesh (and 40 more) lies outside the cage"), for methods whose coordinates are defined inside
/// only; `what` names the method in the message.
Status check_encloses(const Cage& cage, const Eigen::MatrixX3d& points, const char* what);

/// A trivariate Bernstein lattice (Sederberg & Parry 1986) of degree (l, m, n) over an
/// axis-aligned box: (l+1)(m+1)(n+1) control points, point (i, j, k) at
/// box_min + (box_max - box_min) * (i/l, j/m, k/n), indexed i + (l+1) * (j + (m+1) * k).
struct LatticeSpec {
  std::array<int, 3> degree{3, 3, 3};  ///< 1 to kMaxLatticeDegree per axis
  /// The box; when absent, the mesh's bounding box grown on every side by `padding` times its
  /// diagonal (a flat side is grown to at least that much too, so the box is never degenerate).
  std::optional<std::array<Eigen::Vector3d, 2>> box;
  double padding = 0.05;
};
constexpr int kMaxLatticeDegree = 16;

/// (l+1)(m+1)(n+1): the points of a lattice of this degree.
inline Eigen::Index lattice_point_count(const std::array<int, 3>& degree) {
  return static_cast<Eigen::Index>(degree[0] + 1) * (degree[1] + 1) * (degree[2] + 1);
}

/// Inputs a method may take beside its mesh, by role (MethodSpec::inputs names those it needs).
/// Pointers are borrowed for the duration of prepare_model().
struct ModelInputs {
  const TriangleMesh* cage = nullptr;  ///< role "cage"
  /// Shape-to-shape methods' inputs (proto AuxInput roles): "target" (a shape to fit),
  /// "source_rest" (the reference pose of a source to transfer from), "pose" (a second pose),
  /// "markers" (pairs: session-mesh vertex, aux-mesh vertex; transfer: target, source vertex).
  const TriangleMesh* target = nullptr;
  const TriangleMesh* source_rest = nullptr;
  const TriangleMesh* pose = nullptr;
  const std::vector<std::pair<int, int>>* markers = nullptr;
  std::optional<LatticeSpec> lattice;  ///< the lattice of method `lattice` (else its default)
};

}  // namespace deform
