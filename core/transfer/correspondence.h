// The triangle correspondence of deformation transfer (Sumner & Popović 2004, section 5):
// which source triangles' deformations each target triangle follows, for meshes of different
// connectivity, from a few marker vertex pairs.
//
// Deformation phase: the source is deformed toward the target by minimizing, over its deformed
// vertices and one fourth (normal) vertex per triangle (triangle_frames.h, Q_i = X_i G_i),
//   E = w_S sum_{i ~ j} ||Q_i - Q_j||^2      (smoothness: i, j share an edge)
//     + w_I sum_i ||Q_i - I||^2              (identity: stay close to the rest shape)
//     + w_C sum_v ||x_v - c_v||^2            (closest points c_v on the target)
// with every marker's source vertex fixed at its target vertex's position (hard constraints,
// eliminated from the system). The paper's schedule: one solve with w_C = 0, then
// `closest_steps` solves with w_C rising geometrically from 1 to `closest_weight`, c_v
// recomputed before each from the latest result. The three coordinates share one matrix; it
// changes with w_C, so each step factorizes anew (the same pattern).
// Units: E_S and E_I are dimensionless (gradients), E_C is a squared length in the meshes'
// units, so the weights' balance depends on the scale: the defaults are the paper's, for its
// horse and camel (../shared/meshes/transfer, camel diagonal 1.4). Scale the meshes to about
// that size, or w_C by 1 / scale^2, for other data.
// c_v is the nearest target *vertex* whose normal makes less than 90 degrees with the deformed
// source vertex's normal (area-weighted vertex normals); a vertex with no such target vertex
// gets no closest-point term in that step. (The paper takes the closest valid point on the
// target surface; with target triangles of about the source's size, the nearest vertex is
// within half an edge of it.)
//
// Matching phase: with the deformed source, each source triangle is paired with the target
// triangle whose centroid is nearest among those whose normal makes less than 90 degrees with
// its own, and each target triangle with the nearest such source triangle (both directions, as
// the paper does, so that every target triangle gets at least one source; no distance
// threshold). When that nearest one's normal is more than 45 degrees off, the nearest one
// within 45 degrees is taken instead if its centroid is at most two mean edge lengths (of the
// deformed source) farther: a gradient carries over faithfully only between triangles of
// similar orientation (a squashed source gradient applied to a triangle at 80 degrees to it
// turns that triangle in ways its neighbours do not), and the deformed source does not fit
// the target everywhere (a horse's mouth and a camel's differ). A target triangle with no
// compatible source triangle at all takes the nearest source triangle regardless of normals
// (counted in normal_fallbacks). Nearest points come from uniform grids (point_grid.h).
//
// Weightless triangles (mesh/triangle_shape.h) of either mesh, in its rest pose, take part in
// no term and no pair; a source vertex in no other triangle keeps its rest position.
#pragma once

#include <Eigen/Core>
#include <utility>
#include <vector>

#include "common/status.h"
#include "linalg/sparse_cholesky.h"
#include "mesh/mesh.h"

namespace deform {

struct CorrespondenceOptions {
  double smoothness_weight = 1.0;  ///< w_S, > 0
  double identity_weight = 0.001;  ///< w_I, >= 0
  double closest_weight = 5000.0;  ///< w_C of the last step, > 0 (the paper's 5000)
  int closest_steps = 4;           ///< solves with closest points after the w_C = 0 one, 0 to 100
  CholeskyOptions solver;          ///< for each step's factorization
};

/// The result: pairs and what the phase did.
struct TriangleCorrespondence {
  /// (source triangle, target triangle) pairs, sorted by target triangle then source
  /// triangle, each pair once.
  std::vector<std::pair<int, int>> pairs;
  /// #source V x 3: the source after the deformation phase (empty for the one-to-one rule).
  Eigen::MatrixX3d deformed_source;
  /// Mean distance from the deformed source vertices to their closest points, measured before
  /// each closest-point step and after the last one (closest_steps + 1 entries).
  std::vector<double> closest_distance;
  int normal_fallbacks = 0;   ///< target triangles paired without a compatible normal
  double deformation_ms = 0;  ///< the deformation phase (assembly, factorizations, solves)
  double matching_ms = 0;     ///< the matching phase
};

/// One to one: source triangle f with target triangle f, for meshes of the same connectivity.
/// Triangles weightless in either rest pose are left out.
/// @pre source.F == target.F (checked: InvalidArgument otherwise)
Result<TriangleCorrespondence> identical_correspondence(const TriangleMesh& source,
                                                        const TriangleMesh& target);

/// The paper's correspondence phase (see the file comment).
/// @param[in] source   the source's reference mesh
/// @param[in] target   the target's reference mesh
/// @param[in] markers  (target vertex, source vertex) pairs, at least one; each source vertex
///                     at most once
/// Errors: InvalidArgument for bad meshes (check_triangles), options out of range, no markers,
/// a marker id out of range or a source vertex marked twice (named), a connected component of
/// the source without a marker (its position would be undetermined; named by its smallest
/// vertex); NumericalFailure when a factorization fails or a result is not finite.
Result<TriangleCorrespondence> marker_correspondence(
    const TriangleMesh& source, const TriangleMesh& target,
    const std::vector<std::pair<int, int>>& markers, const CorrespondenceOptions& options = {});

}  // namespace deform
