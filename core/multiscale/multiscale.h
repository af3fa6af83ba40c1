// Multi-scale editing (Kobbelt et al. 1998; Botsch & Sorkine 2008, section 6; the lectures'
// three operators): decompose the surface into a smooth base and details, edit the base with a
// chosen base deformer, add the details back in the edited base's local frames.
//
//   Decomposition (per constraint set, in factorize()): the base B minimizes
//       |B - P|^2 + (scale h)^4 |L B|^2 / m^2
//   with the constrained vertices and the mesh's boundary vertices held at rest (b_i = p_i),
//   L the cotangent Laplacian (cotan_laplacian.h), m the mean vertex area (total area / #V: the
//   bi-Laplacian L M^-1 L with the mass lumped to its mean, which keeps the system SPD on
//   weightless faces) and h the mean edge length: (I + (scale h)^4 L^2 / m^2) B = P on the free
//   vertices, one factorization. On a regular mesh a wave of length w is damped by
//   1 / (1 + (2 pi scale h / w)^4): features shorter than about 2 pi scale edges go into the
//   details, longer ones stay in the base. scale = 0: B = P (no details: the base method).
//   Details: detail_frames.h (per vertex, in the base's normal-tangent frame).
//   Editing: the base method (option `base`: any vertex-handle surface method of the registry,
//   built by prepare_model on the base mesh with the options it takes passed through), factorized
//   for the same constrained set; its targets are the session's (held vertices have b_i = p_i).
//   Reconstruction: x_i = b'_i + [t' s' n']_i d_i, linear time.
// A frame costs the base's solve (warm-started from the previous frame's base, in the state)
// plus the detail pass. Constrained vertices get their targets (zero details). A rigid motion
// of every handle moves the mesh by that motion exactly when the base method reproduces it
// (arap, converged; laplacian and lse reproduce translations exactly, lse rotations to
// O(angle^2), laplacian not at all: its base shears, the frames still follow the base's normals).
// SolveReport: the base's (iterations, energy of the base, convergence), total_ms including the
// detail pass.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "common/status.h"
#include "deform/deformer.h"
#include "deform/methods.h"
#include "linalg/sparse_cholesky.h"
#include "mesh/mesh.h"

namespace deform {

struct MultiscaleOptions {
  /// The base method's registry name ("laplacian", "lse", "arap").
  std::string base = "laplacian";
  /// The options passed to the base method (each one it lists).
  MethodOptions base_options;
  /// Detail scale in mean edge lengths, >= 0, finite; 0 = no decomposition. The default is
  /// the largest that keeps detail better than plain Laplacian editing on both shared large
  /// edits (README, "Multi-scale editing"): larger scales put thin creases (camelhead's mouth)
  /// into large details, whose re-added offsets fold them as the base bends.
  double scale = 1.0;
  CholeskyOptions solver;  ///< the decomposition's factorization
};

/// Precomputes the decomposition's operator. Errors: InvalidArgument for bad ids, non-finite
/// positions, repeated ids in a face, a scale out of range or a base that is not a vertex-handle
/// surface method (named).
Result<std::unique_ptr<Model>> make_multiscale_model(const TriangleMesh& mesh,
                                                     const MultiscaleOptions& options);

/// The decomposition's operator A = I + (scale h)^4 L^2 / m^2 (see above), #V x #V, symmetric,
/// full storage; the identity for scale = 0. Errors: InvalidArgument as cotan_laplacian.
Result<Eigen::SparseMatrix<double>> smoothing_operator(const TriangleMesh& mesh, double scale);

/// The base surface: rows `held` (sorted, unique) of B are those of P, the others solve
/// A_uu B_u = P_u - A_uh P_h (one factorization). Errors: NumericalFailure when the
/// factorization breaks down or B is not finite.
Result<Eigen::MatrixX3d> smooth_base(const Eigen::SparseMatrix<double>& A,
                                     const Eigen::MatrixX3d& P, const std::vector<int>& held,
                                     const CholeskyOptions& solver = {});

/// The method's registry entry: options `base` (the vertex-handle surface methods of `bases`,
/// default the first), `scale`, and every option of those methods (passed to the base when it
/// lists it; a value other than the listed default is refused naming the base otherwise).
MethodSpec multiscale_spec(const std::vector<MethodSpec>& bases);

}  // namespace deform
