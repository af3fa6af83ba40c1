// Plain mesh value types. Vertex order is the file's order, always: every id a client sends
// (groups, handles) and every position the service returns refers to it.
#pragma once

#include <Eigen/Core>
#include <variant>

namespace deform {

/// A triangle mesh.
/// V  #V x 3 vertex positions (any unit; the service never rescales).
/// F  #F x 3 vertex ids per triangle, 0-based, counter-clockwise seen from outside.
struct TriangleMesh {
  Eigen::MatrixX3d V;
  Eigen::MatrixX3i F;

  int vertex_count() const { return static_cast<int>(V.rows()); }
  int face_count() const { return static_cast<int>(F.rows()); }
};

/// A tetrahedral mesh.
/// V  #V x 3 vertex positions.
/// T  #T x 4 vertex ids per tetrahedron, 0-based; positive orientation means
///    (v1-v0) . ((v2-v0) x (v3-v0)) > 0 (MEDIT convention).
/// F  #F x 3 surface triangles (as read from the file, or the boundary of T); may be empty.
struct TetMesh {
  Eigen::MatrixX3d V;
  Eigen::MatrixX4i T;
  Eigen::MatrixX3i F;

  int vertex_count() const { return static_cast<int>(V.rows()); }
  int tet_count() const { return static_cast<int>(T.rows()); }
};

/// What a mesh file holds: a surface or a volume.
using Mesh = std::variant<TriangleMesh, TetMesh>;

inline const Eigen::MatrixX3d& positions(const Mesh& m) {
  return std::visit([](const auto& x) -> const Eigen::MatrixX3d& { return x.V; }, m);
}
inline int vertex_count(const Mesh& m) {
  return static_cast<int>(positions(m).rows());
}
inline bool is_volume(const Mesh& m) {
  return std::holds_alternative<TetMesh>(m);
}

/// Axis-aligned bounding box of a point set; min = max = 0 for an empty set.
struct BoundingBox {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
  double diagonal() const { return (max - min).norm(); }
};
BoundingBox bounding_box(const Eigen::MatrixX3d& V);
/// The smallest box holding both.
BoundingBox bounding_box_union(const BoundingBox& a, const BoundingBox& b);

/// Unit area-weighted vertex normals of positions X over triangles F (each vertex: the sum of
/// its triangles' (b - a) x (c - a), normalized); zero for a vertex in no triangle with area.
Eigen::MatrixX3d vertex_normals(const Eigen::MatrixX3d& X, const Eigen::MatrixX3i& F);

}  // namespace deform
