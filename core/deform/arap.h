// As-rigid-as-possible surface deformation (Sorkine & Alexa 2007, "As-rigid-as-possible surface
// modeling"), alternating a local step (one best-fit rotation per vertex) and a global step (a
// Poisson-type linear solve for the positions with the rotations fixed), both exact block
// minimizations of the same energy, so the energy never increases.
//
// Energies (option `energy`):
//   spokes_and_rims (default; Chao et al. 2010, "A simple geometric model for elastic
//       deformations", the default of CGAL and libigl for surfaces):
//         E = sum_i sum_{faces f around i} sum_{edges jk of f} w^f_jk |(x_j - x_k) - R_i (p_j -
//         p_k)|^2
//       with w^f_jk = cot(angle of f opposite jk) / 2, unclamped: every face's weighted edge
//       covariance is PSD (sum_k cot_k e_k e_k^T = 2 area P_f), so negative weights are safe.
//   spokes (the original one-ring energy of Sorkine & Alexa 2007):
//         E = sum_i sum_{j in N(i)} w_ij |(x_j - x_i) - R_i (p_j - p_i)|^2
//       with the cotangent weights w_ij of cotan_laplacian.h CLAMPED to >= 0: with negative
//       weights the one-ring covariance is indefinite, the energy can be negative and a rigid
//       motion is not a fixed point (research notes, section 4). Edges whose weight clamps to 0
//       drop out of the graph, so the constraint check runs on the graph of positive-weight
//       edges.
// Reported energy: E with the optimal rotations of the returned positions, divided by the same
// sum over the rest pose without rotations (sum ... w |p_j - p_k|^2), as in
// ../shared/reference/README.md, so the rest pose has energy 0 and values are comparable with
// CGAL's. The global system matrix is the (clamped, for spokes) cotangent Laplacian restricted to
// the unconstrained vertices; constrained vertices are eliminated (hard constraints).
//
// Solve loop: if the state holds no rotations yet, a local step on the incoming X; then per
// iteration a global step (one back-substitution with the 3 coordinates as 3 right-hand sides,
// constrained rows = targets) and a local step on the new positions, which yields their energy
// E_k. Stops after `iterations`, or when |E_{k-1} - E_k| <= tolerance * E_{k-1} (k >= 2, or
// k >= 1 when E_0 was measured on the incoming X; a change below 1e-14 of the normalization,
// the rounding level of the energy, also counts, so that a rigid pose converges), or when
// should_stop() says so. The rotations
// stay in the SolveState and warm-start the next solve (a new Deformer starts from a local step
// on whatever X it is given, e.g. the previous frame). Rotations are fitted with refit_rotation
// (rotation_fit.h): proper, double precision, never worse than the previous one.
// SolveOptions::accelerate (spokes and rims, spokes): after each global step, the Anderson
// extrapolation of the iterates (anderson.h) replaces its result when its local step gives an
// energy no higher than the previous iterate's (else the plain result is kept, at the cost of
// one more local step), so the energy still never increases; ~13x fewer iterations to converge
// on knight-dance's last frame (arap_test.cpp). Costs ~(2 m + 5) x 3 doubles per vertex.
//
// Threads: the local step and the right-hand side run on SolveOptions::threads threads (the
// caller's plus a pool kept in the SolveState), in blocks of a fixed size whose partial energies
// are added in a fixed order; the back-substitution splits the elimination tree in two halves
// solved concurrently with >= 2 threads. Results do not depend on the thread count (bit for
// bit). The precompute (one ordering thread) and the factorization (two halves of the tree) use
// ArapOptions::solver.threads (the method option `threads`). report.global_ms covers the
// right-hand side and the back-substitution; arap_timings() splits them.
//
// Layout: internally the vertices are renumbered in breadth-first order (neighbours close in
// memory; the public order is kept at the interface) and faces sorted by their smallest vertex; the
// per-face tables (spokes and rims: corner vectors, 1/area, half cotangents, the vertex-face
// incidence) or per-edge tables (spokes: clamped weights) are contiguous arrays on huge pages.
// The fill-reducing order (AMD of the mesh graph) is computed once per Model and restricted to
// the unconstrained vertices at each factorize(). Memory: ~200 B/vertex of tables (spokes and
// rims), the factor (~260-510 B/vertex for 43k-692k vertices), ~310 B/vertex per SolveState
// (spokes and rims: 150 + the per-face scratch below).
//
// Kernels (spokes and rims, arap_kernels.h): each step first computes what a face contributes
// (its covariance and rest-normalized energy; its rotated corner vectors), once per face into a
// per-state scratch, then sums that per vertex, instead of recomputing it for each of the face's
// three corners; rotations are fitted four vertices at a time, two groups of four together
// (rotation_detail::fit4_*); the faces' covariances and the rotations are stored transposed
// (C_f^T, R^T), so that the face passes run on rows of three as 4-double vectors
// (arap_kernels.h). Each face pass and the vertex pass that reads it run block by block (faces
// are sorted by their smallest vertex, so a block of vertices needs only the faces up to its
// own), on each thread's contiguous part of the blocks. These loops and the triangular solves
// are compiled for the baseline and for AVX2 + FMA and picked at run time (common/kernel_isa.h).
// Together these make an iteration on a 43k-vertex mesh about 2.4x faster than plain scalar
// loops over each face's corners (figures in bench/README.md).
#pragma once

#include <memory>

#include "common/status.h"
#include "deform/deformer.h"
#include "linalg/sparse_cholesky.h"
#include "mesh/mesh.h"

namespace deform {

enum class ArapEnergy {
  SpokesAndRims,  ///< arap.h (triangle meshes)
  Spokes,         ///< arap.h (triangle meshes)
  Elements,       ///< arap_elements.h (triangle and tetrahedral meshes)
};

struct ArapOptions {
  ArapEnergy energy = ArapEnergy::SpokesAndRims;
  int iterations = 10;      ///< per solve, >= 1 (SolveOptions::max_iterations overrides)
  double tolerance = 1e-4;  ///< relative energy decrease that stops; 0 disables; >= 0
  CholeskyOptions solver;   ///< backend and ordering of the global system
};

/// Precomputes ARAP on a triangle mesh (weights, per-face or per-edge rest tables); for
/// ArapEnergy::Elements see make_arap_elements_model.
/// Errors: InvalidArgument for bad ids, non-finite positions, repeated ids in a face (named), or
/// options out of range.
Result<std::unique_ptr<Model>> make_arap_model(const TriangleMesh& mesh,
                                               const ArapOptions& options);

/// Time split of the last solve of an ARAP state, finer than SolveReport's (benchmarks).
struct ArapTimings {
  double local_ms = 0;  ///< covariances + rotation fits + energy
  double rhs_ms = 0;    ///< right-hand side assembly (part of SolveReport::global_ms)
  double solve_ms = 0;  ///< back-substitutions (part of SolveReport::global_ms)
};
/// The timings of the last solve run with `state` (zeros when it is not an ARAP state).
ArapTimings arap_timings(const SolveState& state);

namespace detail {
/// Base of the ARAP solve states (surface and element variants), for arap_timings().
class ArapTimedState : public SolveState {
 public:
  ArapTimings timings;
};
}  // namespace detail

}  // namespace deform
