// What the service does with the defects it accepts (DeformableOptions::accept_editable): the
// one place where each treatment is applied to a mesh and described for the user. Definitions
// of the defects are validate.h's; the weights' side of the treatment is cotan_laplacian.h's.
//
// Treatments (triangle meshes):
//  - duplicate faces (same vertex set as a lower face): dropped, the first of each set kept;
//  - faces repeating a vertex id: dropped (a segment or a point has no area and no angles);
//  - weightless faces (mesh/triangle_shape.h: zero area, needles, caps): kept, with no
//    cotangent weight; a vertex left with no weight gets uniform weights to its neighbours;
//  - non-manifold edges and vertices, inconsistent orientation: kept as they are (every method
//    here sums per-face terms, which need neither a manifold nor an orientation);
//  - unreferenced vertices: kept where they are (never moved).
// Tetrahedral meshes: only unreferenced vertices are accepted; their other defects stay errors.
#pragma once

#include <string>
#include <vector>

#include "mesh/mesh.h"
#include "mesh/validate.h"

namespace deform {

/// One kind of defect found, and what was done about it.
struct Repair {
  std::string kind;        ///< e.g. "duplicate_faces", "weightless_faces"
  int count = 0;           ///< offending elements found (faces, edges or vertices)
  std::vector<int> first;  ///< the first few ids (edges: their two vertex ids, flattened)
  std::string treatment;   ///< e.g. "dropped (the first of each set kept)"
  /// "4 duplicate faces (3, 9, ...): dropped (the first of each set kept)".
  std::string describe() const;
};

/// Applies the treatments above to `mesh` (which `report` validated) and lists them, in a
/// stable order, leaving out the defects not found. Faces keep their relative order. The kinds
/// after the drops (weightless faces, non-manifold and inconsistent elements) describe, and
/// their ids index, the mesh after the drops (it is validated again when a face was dropped).
std::vector<Repair> repair_for_editing(TriangleMesh& mesh, const ValidationReport& report);
/// Tetrahedral meshes: lists the unreferenced vertices (nothing is changed).
std::vector<Repair> repair_for_editing(TetMesh& mesh, const ValidationReport& report);

}  // namespace deform
