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

/// What a query point that moves between queries (a vertex between outer iterations of a
/// registration) carries from one query to the next: its last answer, and a certificate made
/// at `origin` that lets the next queries test a few triangles instead of searching the
/// hierarchy: no triangle without a corner of triangle `ring` is nearer to origin than
/// `clearance`. A point p at distance d from origin with a triangle sharing a corner with ring
/// at most clearance - d away has its answer among those triangles (every other one is at least
/// clearance - d from p), so such a query is exact.
struct ClosestTrack {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double clearance = 0;
  int ring = -1;  ///< -1: no certificate (the next query searches the hierarchy)
  int last = -1;  ///< the last answer (-1 before the first query): the next query's first guess
};

/// A bounding-box hierarchy over the triangles of a mesh (binned surface-area-heuristic splits
/// of the centroids, at most 4 triangles a leaf), its nodes in depth-first order (a node's first
/// child follows it) with float boxes rounded outward, so that they contain their triangles
/// exactly. Immutable after build; queries are const and thread-safe. Memory: ~200 bytes per
/// triangle. Each triangle's bounding sphere skips the exact test of triangles that cannot be
/// nearer than the best found so far.
class TriangleBvh {
 public:
  /// Errors: InvalidArgument for a mesh without triangles, bad face ids or non-finite
  /// positions (named).
  static Result<TriangleBvh> build(const TriangleMesh& mesh);

  /// The point of the surface closest to p (ties: the triangle met first).
  SurfacePoint closest(const Eigen::Vector3d& p) const;
  /// The same, testing first triangle `hint` and the triangles that share a corner with it
  /// (e.g. the previous answer for a point that moved a little: the bound they give prunes most
  /// boxes); any hint (even -1) gives the same distance.
  SurfacePoint closest(const Eigen::Vector3d& p, int hint) const;
  /// The same for a point that moves between queries: with a certificate in `track`
  /// (ClosestTrack) that still holds at p, only the triangles sharing a corner with track.ring
  /// are tested; otherwise the hierarchy is searched from track.last as a hint, and a new
  /// certificate is made at p. Updates `track`. The same distance as closest(p).
  SurfacePoint closest(const Eigen::Vector3d& p, ClosestTrack& track) const;

  /// Unit normal of triangle f (right-handed with its corner order; zero for a degenerate one).
  Eigen::Vector3d face_normal(int f) const { return normals_[static_cast<std::size_t>(f)]; }
  int face_count() const { return static_cast<int>(faces_); }
  /// The position of triangle f in the hierarchy's memory (its leaf order): queries made in
  /// the order of their answers' ranks read the triangles nearly in sequence, from cache.
  int memory_rank(int f) const { return slot_[static_cast<std::size_t>(f)]; }
  std::size_t memory_bytes() const;

 private:
  // 32 bytes, two to a cache line. Inner node: count == 0, its first child at the next index,
  // its second at `offset`. Leaf: triangles (slots) offset .. offset + count.
  struct Node {
    float lo[3];
    int offset;
    float hi[3];
    int count;
  };
  // A triangle by slot (leaf order, so that a leaf's triangles are contiguous): corner a, the
  // edges ab and ac, and the radius of its bounding sphere about a + (ab + ac) / 3 (the
  // largest corner distance, rounded up). Compact (80 bytes): the queries are bound by memory
  // traffic more than by arithmetic, so the edges' products are recomputed.
  struct Tri {
    Eigen::Vector3d a, ab, ac;
    double radius;
  };
  // The best triangle so far: squared distance, slot and the closest point's coordinates
  // a + v ab + w ac.
  struct Best {
    double d2 = std::numeric_limits<double>::infinity();
    double dist = std::numeric_limits<double>::infinity();  // sqrt(d2)
    int slot = -1;
    double v = 0, w = 0;
  };
  // For a certificate: the nearest triangle without a corner of triangle (slot) `ring` found
  // so far (its squared distance in d2).
  struct Clear {
    int ring = -1;
    double d2 = std::numeric_limits<double>::infinity();
    double dist = std::numeric_limits<double>::infinity();  // sqrt(d2)
  };
  TriangleBvh() = default;
  // Squared distance from p to triangle `slot` and the coordinates of its closest point.
  double face_distance2(const Eigen::Vector3d& p, int slot, double& v, double& w) const;
  void test_face(const Eigen::Vector3d& p, int slot, Best& best) const;
  void test_face(const Eigen::Vector3d& p, int slot, Best& best, Clear& clear) const;
  // Tests the triangles sharing a corner with `slot` (itself first) once each.
  void test_ring(const Eigen::Vector3d& p, int slot, Best& best) const;
  bool shares_corner(int slot, int other) const;
  // Every triangle that could be nearer than the best so far; with kClear, every triangle
  // outside clear.ring's ring (whose triangles were tested before) that could be nearer than
  // the best or than clear.d2.
  template <bool kClear>
  void search(const Eigen::Vector3d& p, Best& best, Clear& clear) const;
  SurfacePoint answer(const Best& best) const;

  Eigen::Index faces_ = 0;
  std::vector<Eigen::Vector3d> normals_;     // by face id
  std::vector<int> order_;                   // face id of each slot
  std::vector<int> slot_;                    // slot of each face id
  std::vector<Tri> tris_;                    // by slot
  std::vector<Eigen::Vector3i> corner_ids_;  // by slot: the mesh's vertex ids of its corners
  std::vector<int> ring_offsets_;            // the triangles sharing a corner with slot s
  std::vector<int> ring_slots_;              // (s first): ring_slots_[ring_offsets_[s] ..]
  std::vector<Node> nodes_;
};

}  // namespace deform
