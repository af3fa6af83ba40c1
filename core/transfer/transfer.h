// Deformation transfer (Sumner & Popović 2004, "Deformation Transfer for Triangle Meshes"):
// a source mesh's poses carried onto a target mesh, triangle by triangle.
//
// Roles: the session's mesh is the *target* in its reference pose; the auxiliary input
// "source_rest" is the source in its reference pose; each solve is driven by a whole source
// pose (SolveOptions::drive, Drive::Kind::Pose: #source V x 3, the source's vertex order).
//
// Variant implemented: the paper's deformation gradients with a fourth vertex along each
// triangle's normal (triangle_frames.h), Q = X G per triangle. For the triangle
// correspondence (pairs (s, t), correspondence.h) and a source pose with gradients S_s, the
// target's deformed vertices x minimize
//   E(x) = sum over pairs ||Q_t(x) - S_s||_F^2       (the paper's section 4; no area weights),
// the target's fourth vertices included. Each fourth vertex appears in its own triangle's terms
// only, so it is eliminated per triangle exactly (the Schur complement of the triangle's 4 x 4
// block leaves k E_t E_t^T on its three corners and E_t Sigma_t^T in b, with E_t =
// G_top - c g4^T (3 x 3; G_top the first three rows of G, g4 its fourth, c_j = g_j . g4 /
// |g4|^2) and Sigma_t the sum of its sources' S): the normal equations K x = b are #target V x
// #target V, with the sparsity of the mesh's edges, and give the paper's solution exactly. A
// target triangle with k pairs weighs k times (the paper's sum over pairs is
// k ||Q_t - mean S||^2 plus a constant). K is factorized once per constraint set
// (Model::factorize); a pose then costs the source gradients, the right-hand side and one
// 3-column back-substitution.
//
// Correspondence: with the same triangles in both meshes (equal F), triangle f follows triangle
// f (option correspondence=auto; markers, if given, are then not used); otherwise, or with
// correspondence=markers, the paper's correspondence phase from the marker pairs (optional
// input "markers": target vertex, source vertex, the order of ModelInputs::markers), computed
// once when the model is built. precompute_figures(): correspondence_ms (with its parts
// correspondence_deformation_ms and correspondence_matching_ms; 0 for one to one), pairs,
// target_triangles_covered, source_triangles_paired, normal_fallbacks and, after the
// correspondence phase, closest_distance (the deformed source's mean distance to its closest
// target vertices, in the meshes' units).
//
// Translation: E is invariant under translating a connected component of the target. The
// constrained vertices (handles, optional; any set, also none) meet their targets exactly; in
// a component with none, its smallest vertex is pinned internally and the component is then
// translated so that its vertex centroid moves by the source pose's mean vertex displacement
// (mean(pose) - mean(source_rest)). Hence: the source's rest pose gives the target's rest pose;
// a rigid motion of the source gives that rotation of the target (translated by the centroid
// rule); transferring a mesh onto itself reproduces the pose exactly.
//
// Anti-inversion: the least-squares fit can fold a target triangle over (its normal against
// those of the triangles around it) where the sources' gradients disagree with its
// neighbours'. After the solve, while some target triangle is folded, the folded triangles and
// those within two rings of them have their gradients in the right-hand side replaced by the
// rotation closest to their surroundings' current gradients, and the same factorization solves
// again (at most 4 times; K never changes). A fold that copies the source's own (the triangle
// reproduces its sources' mean gradient to rounding) is kept, and when nothing folds nothing
// changes, so the exactness below holds as stated and the result is then the minimizer of E.
// Folded: the triangle's unit normal has a negative dot product with the sum of the unit
// normals of the triangles sharing a vertex with it, where at rest it had a positive one.
//
// Exactness (up to the solver's rounding): gradients that some target pose reproduces exactly
// (energy 0) give that pose: the identity, rigid motions and uniform scalings of the source,
// any pose when the target is the source itself (same geometry and triangles), and then also
// every linear map of the source. A general linear map of the source is *not* carried exactly
// onto a different target: its gradients take normals to the deformed normals, not to A n
// (triangle_frames.h).
//
// Model::factorize(constrained): any sorted, unique set of target vertices in range except all
// of them (InvalidArgument otherwise), the empty set included; NumericalFailure when the
// factorization fails. Deformer::solve(targets, X, options, state): `targets` has one row per
// constrained vertex (none for the empty set); options.drive must be Drive::Kind::Pose with a
// pose of #source V rows. Errors: InvalidArgument for another drive, a pose of the wrong size
// or with a non-finite vertex (named), wrong target or X shapes (check_solve_inputs);
// NumericalFailure when the result is not finite.
//
// SolveReport: iterations = the back-substitutions (1, plus one per corrective solve),
// StopReason::Direct; energy = E / #pairs at the solution (the mean
// squared Frobenius residual per pair, dimensionless); local_ms = source gradients, right-hand
// side, energy and the anti-inversion's passes; global_ms = the back-substitutions.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "common/status.h"
#include "deform/deformer.h"
#include "deform/methods.h"
#include "linalg/sparse_cholesky.h"
#include "mesh/mesh.h"
#include "transfer/correspondence.h"

namespace deform {

struct TransferOptions {
  CholeskyOptions solver;  ///< for the target's system (and the correspondence phase)
};

/// Builds the transfer model from a triangle correspondence computed beforehand.
/// @param[in] target       the target's reference mesh (the session's mesh)
/// @param[in] source_rest  the source's reference mesh
/// @param[in] correspondence  pairs (source triangle, target triangle) in range, as
///            identical_correspondence or marker_correspondence give them; its timings and
///            figures go into precompute_figures()
/// Errors: InvalidArgument for bad meshes (check_triangles), no pairs, a pair out of range or
/// naming a triangle weightless in its rest pose (named).
Result<std::unique_ptr<Model>> make_transfer_model(const TriangleMesh& target,
                                                   const TriangleMesh& source_rest,
                                                   TriangleCorrespondence correspondence,
                                                   const TransferOptions& options = {});

/// The registry entry of method `transfer` (inputs "source_rest" and optional "markers";
/// drive "pose"). Options: correspondence (auto, markers), smoothness_weight, identity_weight,
/// closest_weight, closest_steps (CorrespondenceOptions), solver, ordering, threads.
MethodSpec transfer_spec();

}  // namespace deform
