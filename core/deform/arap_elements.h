// As-rigid-as-possible deformation with one rotation per ELEMENT (triangle or tetrahedron): the
// ARAP_ENERGY_TYPE_ELEMENTS of libigl, the per-element ARAP of Liu et al. 2008 ("A local/global
// approach to mesh parameterization") for triangles and of Chao et al. 2010 / Sorkine & Alexa
// 2007's volumetric variant for tetrahedra. Selected with `arap` option energy=elements; the
// only energy for tetrahedral meshes.
//
//   E = sum_elements e sum_{edges jk of e} w^e_jk |(x_j - x_k) - R_e (p_j - p_k)|^2
//
// with w^e_jk the element's cotangent weight (triangles: cot of the opposite angle / 2;
// tetrahedra: l_kl cot(theta_kl) / 6 at the opposite edge, tet_laplacian.h), unclamped: each
// element's weighted edge covariance is (area x projector) or (volume x identity), PSD, so
// negative weights are safe and a rigid motion is the minimizer with E = 0. Reported energy: E
// with the optimal rotations divided by sum w |p_j - p_k|^2 (= 2 x total area, 3 x total volume).
// Global matrix: the cotangent Laplacian of the elements (the same as for spokes_and_rims on
// triangles). Everything else (solve loop, stopping rule, warm start, threads, layout) is as in
// arap.h; the rotations live per element in the SolveState.
#pragma once

#include <memory>

#include "common/status.h"
#include "deform/arap.h"
#include "deform/deformer.h"
#include "mesh/mesh.h"

namespace deform {

/// Precomputes element ARAP on a triangle or tetrahedral mesh (options.energy is ignored).
/// Errors: InvalidArgument for bad ids, non-finite positions, degenerate tetrahedra (named; a
/// weightless triangle has no weight, cotan_laplacian.h), or
/// options out of range.
Result<std::unique_ptr<Model>> make_arap_elements_model(const Mesh& mesh,
                                                        const ArapOptions& options);

}  // namespace deform
