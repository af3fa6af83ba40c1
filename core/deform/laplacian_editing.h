// Laplacian editing on differential coordinates, the non-rotating variant (Lipman et al. 2004,
// "Differential coordinates for interactive mesh editing"; Sorkine et al. 2004, "Laplacian
// surface editing", section 3 without the implicit transformations): the positions x that best
// keep the rest differential coordinates delta = L p while the constrained vertices follow
// their targets t,
//   hard constraints:  min ||L x - delta||^2  subject to x_c = t   (x_c eliminated)
//   soft constraints:  min ||L x - delta||^2 + w^2 ||x_c - t||^2
// solved through the normal equations (L^T L x = L^T delta, restricted / augmented): one
// factorization per constraint set, one back-substitution with the three coordinates as three
// right-hand sides per solve. Direct: iterations = 1, StopReason::Direct.
//
// Operators (option `weights`):
//   cotan (default): L = the cotangent Laplacian of cotan_laplacian.h (PSD sign convention;
//       delta_i is the area-weighted mean-curvature normal, unnormalized).
//   uniform: the umbrella operator of uniform_laplacian.h, row-normalized, so
//       delta_i = p_i - (mean of the neighbours of i).
// Soft weight: w^2 = soft_weight * mean(diag(L^T L)), i.e. `soft_weight` is relative to the
// typical diagonal of the normal equations, which makes it independent of the mesh's scale and
// resolution; the handle error decays like 1/soft_weight. With soft constraints the solve covers
// every vertex, and the constrained rows of the result are the least-squares solution, which
// misses the targets by O(1/soft_weight) (the one departure from Deformer::solve's "constrained
// rows equal their targets").
//
// Reported energy: ||L x - delta||^2 / ||delta||^2 (the Laplacian term only, also with soft
// constraints); 0 for the rest pose.
//
// Limitation, by design of this variant: delta is expressed in the global frame, so rotating the
// handles does not rotate the details (a rotated handle set gives a sheared, not a rotated,
// surface). Translating every handle by t translates the mesh by t exactly (L 1 = 0).
#pragma once

#include <memory>

#include "common/status.h"
#include "deform/deformer.h"
#include "linalg/sparse_cholesky.h"
#include "mesh/mesh.h"

namespace deform {

enum class LaplacianWeights { Cotan, Uniform };
enum class ConstraintMode { Hard, Soft };

struct LaplacianEditingOptions {
  LaplacianWeights weights = LaplacianWeights::Cotan;
  ConstraintMode constraints = ConstraintMode::Hard;
  double soft_weight = 100.0;  ///< > 0; relative to mean(diag(L^T L)); soft constraints only
  CholeskyOptions solver;
};

/// Precomputes the operator, delta and L^T L. Errors: InvalidArgument for bad ids, non-finite
/// positions, repeated ids in a face (named), or options out of range. Weightless faces
/// contribute no cotangent weight (cotan_laplacian.h).
Result<std::unique_ptr<Model>> make_laplacian_editing_model(const TriangleMesh& mesh,
                                                            const LaplacianEditingOptions& options);

}  // namespace deform
