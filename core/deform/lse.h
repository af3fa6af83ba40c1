// Laplacian surface editing with implicit transformations (Sorkine, Cohen-Or, Lipman, Alexa,
// Rössl and Seidel 2004, "Laplacian surface editing", SGP; sections 3 and 4): the positions x
// that best keep the rest differential coordinates delta = L p, each one transformed by the
// linearized similarity T_i(x) that best maps vertex i's rest 1-ring onto its deformed 1-ring,
//   min_x  E(x) = sum_i |(L x)_i - T_i(x) delta_i|^2   subject to x_c = t (x_c eliminated).
// Unlike plain Laplacian editing (laplacian_editing.h) the details rotate and scale with the
// handles; unlike ARAP (arap.h) it is one linear solve, because T_i is restricted to the
// linearized similarities
//   T_i = [ s  -h3  h2 ]                       (s I + [h]_x, plus a translation t_i that
//         [ h3  s  -h1 ]  = s I + [h]_x         drops out of T_i delta_i),
//         [-h2  h1  s  ]
// whose parameters are linear in x (the paper's equations (5)-(6)): (s_i, h_i, t_i) minimizes
// sum_{j in N[i]} |T_i p_j + t_i - x_j|^2 over the CLOSED 1-ring N[i] = {i} + neighbours,
// unweighted, as in the paper. Centring the rest ring at its centroid c_i (q_j = p_j - c_i)
// decouples the 7x7 normal equations into closed form:
//   s_i = sum_j q_j . x_j / sum_j |q_j|^2,   h_i = K_i^{-1} sum_j q_j x x_j,
//   K_i = sum_j (|q_j|^2 I - q_j q_j^T)      (the ring's inertia tensor; SPD unless the ring is
//                                             collinear, where its pseudo-inverse is used).
// Substituting gives E(x) = ||M x||^2 for a 3n x 3n sparse M (x stacked as x_0, y_0, z_0, x_1,
// ...) with the 3x3 block, for j in N[i],
//   M_ij = L_ij I - delta_i q_j^T / sum_k |q_k|^2 + [delta_i]_x K_i^{-1} [q_j]_x,
// so x, y and z are coupled. The normal equations A = M^T M (3x3 blocks on the 2-ring pattern)
// restricted to the unconstrained vertices, A_uu x_u = -A_uc t, are SPD when every connected
// component has at least 3 non-collinear constrained vertices (below).
//
// Operators (option `weights`, as laplacian_editing.h): cotan (default): the cotangent
// Laplacian of cotan_laplacian.h (PSD sign convention; delta_i = the area-weighted
// mean-curvature normal, unnormalized); uniform: the umbrella operator of uniform_laplacian.h
// (delta_i = p_i - mean of its neighbours). The 1-ring fit is unweighted for both.
//
// Exactness: M annihilates every global linearized similarity of the rest mesh, x = s p +
// h x p + t (then each T_i = s I + [h]_x exactly and L x = T delta, as L 1 = 0), so
//   - handles at rest give the rest mesh, a translation of every handle translates the mesh, and
//     a uniform scaling of every handle about any centre scales the mesh (energy 0, exactly);
//   - a rotation by theta of every handle gives the rotated mesh up to O(theta^2) (R = I +
//     [theta a]_x + O(theta^2) is a linearized similarity to first order).
// Limitation (the paper's own): a large rotation is fitted by s I + [h]_x, which scales
// directions perpendicular to the axis by sqrt(s^2 + |h|^2) and the axis direction by s, so
// details are distorted (not only rotated) where the 1-rings turn by more than ~30-45 degrees;
// ARAP has no such error but iterates.
// The same family is also the null space of M on every component: a component with fewer than
// 3 constrained vertices, or with collinear ones, leaves a similarity (a rotation about the
// line, at least) free, so factorize() refuses it with InvalidArgument.
//
// Stages: the Model holds L, delta, the blocks M_ij (9 doubles per 1-ring entry), A = M^T M
// (lower block triangle, 9 doubles per 2-ring pair) and a fill-reducing order (AMD, or METIS
// with ordering=metis) of the 2-ring vertex graph, computed once and expanded to the 3
// coordinates of each unconstrained vertex at each factorize(); factorize() splits A and
// factorizes A_uu (3 #unconstrained rows); solve() is one back-substitution (direct:
// iterations = 1, StopReason::Direct), on SolveOptions::threads threads (>= 2: the two halves of
// the elimination tree concurrently; the result does not depend on the thread count).
//
// Reported energy: E(x) / ||delta||^2 = ||L x - T(x) delta||^2 / ||delta||^2 (the raw E when
// delta = 0); 0 for the rest pose and for any similarity of it.
//
// Memory (cotan, 43k vertices): ~0.5 KB/vertex of M blocks, ~0.8 KB/vertex of A, and the
// factor of the 3n system (bench/README.md).
#pragma once

#include <memory>

#include "common/status.h"
#include "deform/deformer.h"
#include "deform/laplacian_editing.h"
#include "linalg/sparse_cholesky.h"
#include "mesh/mesh.h"

namespace deform {

struct LseOptions {
  LaplacianWeights weights = LaplacianWeights::Cotan;  ///< the operator L (and delta = L p)
  CholeskyOptions solver;  ///< backend, ordering and threads of the 3n x 3n system
};

/// Precomputes LSE on a triangle mesh: L, delta, the per-vertex similarity fits, M and M^T M,
/// and the fill-reducing order.
/// @param[in] mesh  #V x 3 positions, #F x 3 triangles.
/// Errors: InvalidArgument for bad ids, non-finite positions, or repeated ids in a face (named;
/// weightless faces contribute no cotangent weight, cotan_laplacian.h); ResourceExhausted /
/// NumericalFailure when the ordering fails. The Model's factorize() additionally refuses
/// (InvalidArgument) a connected component whose constrained vertices are fewer than 3 or collinear
/// at rest (named by its size and first vertex).
Result<std::unique_ptr<Model>> make_lse_model(const TriangleMesh& mesh, const LseOptions& options);

}  // namespace deform
