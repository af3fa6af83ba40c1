// As-rigid-as-possible shape manipulation of planar triangle meshes (Igarashi, Moscovich &
// Hughes 2005, "As-rigid-as-possible shape manipulation"): the paper's closed-form two-step
// solve, with both linear systems factorized once per constraint set, so that a frame is two
// back-substitutions and two per-triangle passes.
//
// Planar: every vertex has the same z (within 1e-12 of the bounding-box diagonal, the rule of
// planar cages in core/ffd); the deformation happens in that plane, so each target must lie in
// it too (within 1e-9 of the diagonal) and every result has the rest z. A mesh on another plane
// is refused: rotate it into z = const first.
//
// With p the rest positions (x, y), v the deformed ones, and for every triangle t and corner a
// with opposite edge (b, c) the rest coordinates (x_a, y_a) of p_a in the edge's frame,
//   p_a = p_b + x_a (p_c - p_b) + y_a R90 (p_c - p_b),  R90 = [0 -1; 1 0]:
//   step 1 (similarity):  v' = argmin E1(v),
//       E1 = sum_t sum_a |v_a - v_b - x_a (v_c - v_b) - y_a R90 (v_c - v_b)|^2,
//       zero exactly for similarities of the rest shape (rotation, uniform scale, translation);
//   step 2a (fitting): per triangle, the rotation R_t of the least-squares similarity taking
//       the rest triangle to v' (the paper's fitted triangle scaled back to its rest size);
//   step 2b (scale adjustment):  v = argmin E2(v),
//       E2 = sum_t sum_{edges (i, j) of t} |(v_j - v_i) - R_t (p_j - p_i)|^2,
//       a graph Laplacian with one unit per triangle on each edge, x and y solved together.
// Constraints are hard (the paper's are weighted; here constrained vertices are eliminated,
// as every vertex-handle method of core/deform does): they meet their targets exactly.
// Step 1 is invariant under similarities, so every connected component needs at least 2
// constrained vertices (at distinct rest positions); step 2 needs 1.
//
// Exactness: targets that are one in-plane rigid motion of the rest positions give that motion
// (both energies 0); a uniform scaling of them makes step 1 exact (E1 = 0) while step 2 keeps
// the triangles at their rest sizes (E2 > 0). Both steps are direct: the result does not
// depend on the warm start.
//
// SolveReport: iterations = 1 + refits (Arap2dOptions), StopReason::Direct; energies = {E1 of
// v', E2 of v after step 2, E2 after each refit (non-increasing)}, each divided by the sum over
// triangles of their squared rest edge lengths (so 0 for the rest pose, and independent of the
// mesh's scale); energy = the last E2; local_ms = the per-triangle passes (step 1's energy, the
// rotation fits, the E2 values), global_ms = the back-substitutions with their right-hand
// sides.
//
// Weightless triangles (mesh/triangle_shape.h: zero area, needles, caps) have no frame to keep
// and contribute no term to either step; a vertex in such triangles only is then a component of
// its own, which needs to be constrained.
#pragma once

#include <memory>

#include "common/status.h"
#include "deform/deformer.h"
#include "deform/methods.h"
#include "linalg/sparse_cholesky.h"
#include "mesh/mesh.h"

namespace deform {

struct Arap2dOptions {
  CholeskyOptions solver;  ///< for both systems
  /// Rotation refits after step 2 (0 = the paper's two steps): each fits the triangles'
  /// rotations to the step 2 result again (2a) and solves step 2 again (2b), one
  /// back-substitution more. That is ARAP's local/global iteration (Sorkine & Alexa 2007; per
  /// triangle as in Liu et al. 2008, here with E2's unit edge weights). A triangle's term of E2,
  /// summed over its edges, is three times the same sum over its corners about the centroid, so
  /// the corner fit minimizes it and E2 never increases; the result still does not depend on the
  /// warm start.
  int refits = 0;
};

/// Precomputes the rest frames and both (unconstrained) systems.
/// Errors: InvalidArgument for a mesh whose vertices do not all have the same z (naming the
/// vertex farthest from vertex 0's plane), bad face ids or non-finite positions (named).
Result<std::unique_ptr<Model>> make_arap2d_model(const TriangleMesh& mesh,
                                                 const Arap2dOptions& options);

/// The registry entry of method `arap2d` (methods.cpp, build_specs()).
MethodSpec arap2d_spec();

}  // namespace deform
