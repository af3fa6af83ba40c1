// Volumetric graph Laplacian deformation (Zhou, Huang, Snyder, Liu, Bao, Guo and Shum 2005,
// "Large mesh deformation using the volumetric graph Laplacian", SIGGRAPH). The surface is
// deformed together with a graph of points inside it (inner_graph.h: an inner shell and a
// lattice), so that the Laplacian energy of the inside resists the volume loss, the folding and
// the local self-intersections that surface-only Laplacian editing shows on large bends:
//   E(x, R) = sum_{i surface} |(L_s x)_i - R_i d_i|^2 + beta sum_{i graph} |(L_g x)_i - R_i g_i|^2
// with x the #N graph positions (#V surface vertices first), L_s the surface's cotangent
// Laplacian (cotan_laplacian.h, PSD convention) and d = L_s p, L_g the graph's row-normalized
// Laplacian ((L_g x)_i = x_i - sum_j w_ij x_j / sum_j w_ij, weights per `edge_weights`) and
// g = L_g p, R_i a rotation per graph point, and the constrained vertices eliminated
// (x_c = targets). beta = graph_weight * mean diag(L_s^T L_s) / mean diag(L_g^T L_g) (so that
// graph_weight is unitless and 1 weighs both terms alike per row; default 3).
//
// Rotations of the detail (the paper rotates the differential coordinates by local transforms
// propagated from the handles; this is a local/global variant that is exact for rigid motions
// and costs a fixed number of back-substitutions per frame): each solve
//   1. starts from the previous solve's rotations R_i (identity at first), except when the
//      targets are a rigid motion of their rest positions (the best rotation R0 of the
//      constrained vertices about their centroids, fit_rotation, and a translation reproduce
//      them to 1e-12 of the diagonal): then every R_i <- R0;
//   2. `iterations` times: the global step, the x minimizing E(., R) (one back-substitution of
//      the factorization of A = L_s^T L_s + beta L_g^T L_g restricted to the unconstrained
//      points), then the local step R_i <- the rotation best fitting point i's graph edges,
//      argmax_R tr(R^T sum_j w_ij (x_j - x_i)(p_j - p_i)^T).
// A rigid motion of every constrained vertex (x_c = Q p_c + t) thus gives every R_i = Q from any
// earlier pose, so the global step returns x = Q p + t exactly (its energy is 0 and A_uu is
// SPD), and the local step fits Q again: rigid motions are reproduced to rounding in one
// iteration. Across the frames of a drag the rotations are warm-started, like ARAP's. The
// iteration is not a descent method for E (the fits are ARAP's, not E's minimizers); it is a
// fixed-point iteration of the rotations.
//
// SolveOptions: max_iterations (0 = the `iterations` option), tolerance (< 0 = the option;
// stop when |E_(k-1) - E_k| <= tolerance * E_(k-1), 0 disables; both stop rules read it this
// way), defer_last_local_step (the last fit waits for finish_deferred or the next solve),
// pool / threads (the local step and the two-way triangular solves).
//
// Reported energy: E(x, R) / E_rest with the rotations R the last global step used, E_rest =
// |d|^2 + beta |g|^2 (0 for the rest pose and for rigid motions of it).
//
// Precompute figures: the graph's points (surface, shell, lattice), its inner edges, the spacing
// used, and the graph's build time.
#pragma once

#include <memory>

#include "common/status.h"
#include "deform/deformer.h"
#include "deform/methods.h"
#include "linalg/sparse_cholesky.h"
#include "mesh/mesh.h"
#include "vgl/inner_graph.h"

namespace deform {

struct VglOptions {
  /// Lattice spacing (and shell cluster size) as a fraction of the bounding-box diagonal, > 0.
  double spacing = 0.03;
  /// Inner shell offset, in spacings, (0, 2].
  double shell_offset = 0.5;
  GraphEdgeWeights edge_weights = GraphEdgeWeights::Uniform;
  /// beta's factor (above), > 0 (the inner points appear in the graph term only).
  double graph_weight = 3.0;
  int iterations = 1;       ///< local/global iterations per solve, >= 1
  double tolerance = 1e-4;  ///< relative energy change to stop at, >= 0; 0 disables
  CholeskyOptions solver;
};

/// Precomputes VGL on a closed triangle mesh: the graph, L_s, L_g, A and the rest coordinates.
/// Errors: InvalidArgument for a mesh with boundary loops (named, inner_graph.h), bad ids,
/// non-finite positions or repeated ids in a face, or options out of range. The Model's
/// factorize() refuses (InvalidArgument) a surface component without a constrained vertex.
Result<std::unique_ptr<Model>> make_vgl_model(const TriangleMesh& mesh, const VglOptions& options);

/// The registry's entry for method "vgl" (methods.h).
MethodSpec vgl_method_spec();

}  // namespace deform
