// Lumped (diagonal) mass matrices: the area (or volume) each vertex stands for.
#pragma once

#include <Eigen/Core>

#include "common/status.h"
#include "mesh/mesh.h"

namespace deform {

enum class MassMatrixType {
  Barycentric,  ///< each corner gets a third of its triangle's area (a quarter of a tet's volume)
  Voronoi,      ///< mixed Voronoi areas (Meyer et al. 2003, "Discrete differential-geometry
                ///< operators", Fig. 4): a non-obtuse triangle gives corner i
                ///< (|e_ij|^2 cot k + |e_ik|^2 cot j) / 8; an obtuse triangle gives area/2 to the
                ///< obtuse corner and area/4 to the others. Triangles only.
};

/// Diagonal of the lumped mass matrix M of a triangle mesh: #V, entries >= 0 (0 for a vertex in
/// no face), summing to the total area.
/// Weightless faces (mesh/triangle_shape.h) split their area barycentrically.
/// Errors: InvalidArgument as cotangent_half_weights (bad ids, repeated ids, non-finite).
Result<Eigen::VectorXd> mass_matrix(const TriangleMesh& mesh, MassMatrixType type);

/// Diagonal of the barycentric mass matrix of a tet mesh: |volume| / 4 per corner; sums to the
/// total volume. Errors: InvalidArgument for bad ids, non-finite positions, degenerate tets.
Result<Eigen::VectorXd> mass_matrix(const TetMesh& mesh);

}  // namespace deform
