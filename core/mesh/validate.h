// Mesh validation: what is wrong with a mesh (or unusual about it), measured in one O(n) pass
// plus linear-time bucket sorts, and the check a mesh must pass before it can be deformed.
// Validation stays on in release builds (STYLE.md section 6): every mesh that enters the
// service goes through check_deformable(validate_mesh(mesh)).
//
// Definitions used below (#V vertices, #F faces, #T tetrahedra):
//  - diag: the diagonal of the bounding box of the finite vertex positions.
//  - A face is *invalid* when one of its ids is outside [0, #V); invalid faces are left out
//    of every other check.
//  - A face is *degenerate* when it repeats a vertex id, or when its area is at most
//    kDegenerateRelativeArea * diag^2 (zero or near-zero area). Faces that repeat an id are
//    left out of the edge and vertex checks below; zero-area faces with three distinct ids are
//    not.
//  - Two faces with three distinct ids are *duplicates* when they have the same vertex set
//    (whatever their order or orientation); the later one (higher id) is reported.
//  - An edge is *non-manifold* when more than 2 faces use it; a *boundary* edge has 1 face.
//  - A vertex is *non-manifold* when the faces around it form more than one fan (groups of
//    faces connected through edges incident to the vertex), e.g. the tip of a bowtie.
//  - A vertex is *unreferenced* when no valid face (no valid tet, for a TetMesh) uses it.
//  - Boundary loops are the connected components of the graph of boundary edges.
//  - A component is *consistently oriented* when every edge shared by exactly two of its faces
//    is traversed in opposite directions by them.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "common/status.h"
#include "mesh/mesh.h"

namespace deform {

/// Faces whose area is at most this times diag^2 are degenerate; tets whose |volume| is at
/// most this times diag^3 are degenerate.
inline constexpr double kDegenerateRelativeArea = 1e-14;
inline constexpr double kDegenerateRelativeVolume = 1e-14;

/// How many offending ids (or edges, or triangles) a report keeps per problem.
inline constexpr int kMaxListedOffenders = 10;

/// A count of offending elements and the first (lowest) few of their ids.
struct IdOffenders {
  int count = 0;
  std::vector<int> first;  ///< ascending, at most kMaxListedOffenders ids
  bool empty() const { return count == 0; }
  /// Counts `id`; keeps it when fewer than kMaxListedOffenders are kept. Call in ascending id
  /// order.
  void add(int id);
};

/// A count of offending edges and the first few of them, each as (smaller id, larger id).
struct EdgeOffenders {
  int count = 0;
  std::vector<std::array<int, 2>> first;  ///< lexicographically ascending
  bool empty() const { return count == 0; }
  void add(int a, int b);
};

/// A count of offending triangles (of a tet mesh) and the first few, as sorted vertex triples.
struct TriangleOffenders {
  int count = 0;
  std::vector<std::array<int, 3>> first;
  bool empty() const { return count == 0; }
  void add(const std::array<int, 3>& t);
};

/// What validate_mesh found. Counts are exact; id lists keep the first kMaxListedOffenders.
struct ValidationReport {
  bool is_volume = false;  ///< made from a TetMesh
  /// Memory ran out before the checks ran: nothing below is meaningful, and check_deformable
  /// fails with ResourceExhausted.
  bool incomplete = false;
  int vertex_count = 0;
  int face_count = 0;  ///< #F (for a TetMesh: its surface triangles F, possibly 0)
  int tet_count = 0;

  // Problems: check_deformable fails on any of these.
  IdOffenders non_finite_vertices;    ///< a coordinate is NaN or infinite
  IdOffenders invalid_faces;          ///< an id outside [0, #V)
  IdOffenders degenerate_faces;       ///< repeated id or (near-)zero area
  IdOffenders repeated_vertex_faces;  ///< the subset of degenerate_faces that repeat an id
  IdOffenders duplicate_faces;        ///< same vertex set as a face with a lower id
  EdgeOffenders non_manifold_edges;   ///< used by more than 2 faces
  IdOffenders non_manifold_vertices;  ///< more than one fan of faces around it
  IdOffenders unreferenced_vertices;  ///< in no valid face (TetMesh: in no valid tet)
  // TetMesh only.
  IdOffenders invalid_tets;     ///< an id outside [0, #V)
  IdOffenders degenerate_tets;  ///< repeated id, or |volume| <= kDegenerateRelativeVolume diag^3
  IdOffenders inverted_tets;    ///< signed volume below -kDegenerateRelativeVolume diag^3
  IdOffenders duplicate_tets;   ///< same vertex set as a tet with a lower id
  TriangleOffenders non_manifold_tet_faces;  ///< triangles shared by more than 2 tets

  // Properties: reported, never an error.
  int component_count = 0;            ///< connected components of the referenced vertices
  int boundary_edge_count = 0;        ///< surface: edges with one face
  int boundary_loop_count = 0;        ///< surface: components of the boundary-edge graph
  int boundary_face_count = 0;        ///< TetMesh: triangles used by exactly one tet
  bool consistently_oriented = true;  ///< surface: every component consistently oriented
  int inconsistently_oriented_components = 0;
  EdgeOffenders inconsistent_edges;  ///< interior edges both faces traverse the same way

  /// True when check_deformable passes.
  bool ok() const;
  /// One line: sizes, then each problem with its count and first ids, then the properties,
  /// e.g. "502 vertices, 1000 faces; closed; 1 component; consistently oriented; no problems".
  std::string summary() const;
};

/// Validates a triangle mesh. Never throws and never reads out of bounds: ids outside
/// [0, #V) are reported as invalid faces. O(#V + #F) time and memory (plus sorting within
/// each vertex's edges); about 40 bytes per face of scratch memory.
/// @pre #F < 2^30 (corner ids 3 f + k fit an int)
/// @param[in] mesh  V #V x 3, F #F x 3 (any values)
ValidationReport validate_mesh(const TriangleMesh& mesh);

/// Validates a tetrahedral mesh: vertices and tets (orientation per mesh.h: positive volume),
/// and the surface triangles F for invalid ids only. component_count and
/// unreferenced_vertices follow the tets.
/// @param[in] mesh  V #V x 3, T #T x 4, F #F x 3 (any values)
ValidationReport validate_mesh(const TetMesh& mesh);

/// What check_deformable tolerates beyond the properties.
struct DeformableOptions {
  /// Unreferenced vertices are not an error (a deformer then keeps them where they are; see
  /// GroupSet's implicit fixed vertices). Scans often carry stray points.
  bool allow_unreferenced = false;
  /// Degenerate and duplicate faces and non-manifold edges and vertices are not an error: the
  /// caller applies repair_for_editing (mesh/repair.h), whose treatments make every method's
  /// mathematics well defined on them. Tetrahedral meshes' defects stay errors.
  bool accept_editable = false;
};

/// Ok when the report has none of the problems above (boundaries, several components and
/// inconsistent orientation are fine). ResourceExhausted for an incomplete report. Otherwise
/// InvalidArgument naming the first problem in
/// the order the report lists them, with its first offending element and the count and first
/// ids, e.g. "face 17 is degenerate (zero area); 3 degenerate faces in all: 17, 40, 41", then
/// "; also: ..." with a short count of every other problem.
Status check_deformable(const ValidationReport& report, const DeformableOptions& options = {});

}  // namespace deform
