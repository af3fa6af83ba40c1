// Closest points on a triangle mesh: the point of one triangle nearest to a query (Ericson,
// "Real-Time Collision Detection" 5.1.5), and a bounding-volume hierarchy over a mesh's
// triangles that finds the nearest point of the whole surface (exact: the boxes only prune).
#pragma once

#include <Eigen/Core>
#include <limits>
#include <vector>

#include "common/status.h"
#include "mesh/mesh.h"

namespace deform {

/// Barycentric coordinates (of a, b, c; non-negative, summing to 1) of the point of triangle
/// (a, b, c) closest to p, by the Voronoi regions of its vertices, edges and face. A degenerate
/// triangle gives a point of one of its edges or vertices.
Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                    const Eigen::Vector3d& b, const Eigen::Vector3d& c);

/// The result of a closest-point query.
struct SurfacePoint {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  int face = -1;  ///< -1 when the mesh has no triangles
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();
  double distance2 = std::numeric_limits<double>::infinity();  ///< squared distance to the query
};

/// A bounding-box hierarchy over the triangles of a mesh (median splits along the longest axis
/// of the centroids, at most 4 triangles a leaf). Immutable after build; queries are const and
/// thread-safe. Memory: ~200 bytes per triangle. Each triangle's bounding sphere skips the exact
/// test of triangles that cannot be nearer than the best found so far.
class TriangleBvh {
 public:
  /// Errors: InvalidArgument for a mesh without triangles, bad face ids or non-finite
  /// positions (named).
  static Result<TriangleBvh> build(const TriangleMesh& mesh);

  /// The point of the surface closest to p (ties: the triangle met first).
  SurfacePoint closest(const Eigen::Vector3d& p) const;
  /// The same, searching first near triangle `hint` (e.g. the previous answer for a point that
  /// moved a little, which prunes most boxes); any hint (even -1) gives the same distance.
  SurfacePoint closest(const Eigen::Vector3d& p, int hint) const;

  /// Unit normal of triangle f (right-handed with its corner order; zero for a degenerate one).
  Eigen::Vector3d face_normal(int f) const { return normals_[static_cast<std::size_t>(f)]; }
  int face_count() const { return static_cast<int>(faces_); }
  std::size_t memory_bytes() const;

 private:
  struct Node {
    Eigen::Vector3d lo, hi;
    int first = 0, count = 0;   // leaf: triangles order_[first .. first + count)
    int left = -1, right = -1;  // inner node: children
  };
  // A triangle's corners and bounding sphere (centroid, largest corner distance), stored in
  // leaf order so that a leaf's triangles are contiguous.
  struct Corners {
    Eigen::Vector3d a, b, c, centre;
    double radius;
  };
  TriangleBvh() = default;
  void search(const Eigen::Vector3d& p, SurfacePoint& best) const;
  void test_face(const Eigen::Vector3d& p, int slot, SurfacePoint& best) const;

  Eigen::Index faces_ = 0;
  std::vector<Eigen::Vector3d> normals_;  // by face id
  std::vector<int> order_;                // face id of each slot
  std::vector<int> slot_;                 // slot of each face id
  std::vector<Corners> corners_;          // by slot
  std::vector<Node> nodes_;
};

}  // namespace deform
