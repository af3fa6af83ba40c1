// As-rigid-as-possible shape interpolation (Alexa, Cohen-Or & Levin 2000, "As-rigid-as-possible
// shape interpolation") between two poses of one mesh: pose 0 (the session's mesh) and pose 1
// (the same vertices and elements at other positions). Tetrahedral meshes as in the paper's 3-D
// variant; triangle meshes (surfaces, and planar meshes as a special case) with the triangle's
// normal as the third direction, as deformation transfer builds its frames (Sumner & Popovic
// 2004).
//
// Per element e (a tet, or a triangle completed by its normal):
//   P_e = [p1 - p0, p2 - p0, p3 - p0]   rest edge matrix (triangles: p3 - p0 = n(p), with
//                                       n(p) = (e1 x e2) / sqrt(|e1 x e2|), Sumner's scaled
//                                       normal, so that a uniform scaling gives A = s I)
//   A_e = Q_e P_e^{-1}                  the affine map of pose 0 onto pose 1 (Q_e from pose 1)
//   A_e = R_e S_e                       polar decomposition: R_e the closest proper rotation
//                                       (rotation_fit.h), S_e = R_e^T A_e symmetrized; an
//                                       element whose orientation flips between the poses
//                                       (det A_e <= 0) gets an S_e with a negative eigenvalue
//                                       and passes through a degenerate shape on the way
//   A_e(t) = R_e(t) ((1 - t) I + t S_e)
// with R_e(t) the rotation by t phi_e about R_e's axis a_e. Shortest path and continuity: the
// unit quaternion of each R_e is defined up to its sign; the elements are visited breadth first
// over the dual graph (tets sharing a face, triangles sharing an edge) of each connected
// component, starting at the component's element with the smallest rotation angle, which takes
// the shortest path (phi in [0, pi]); every other element takes the sign closest to (positive
// dot product with) the element it was reached from, so neighbouring elements turn the same
// way even where their angles cross pi (phi may then exceed pi: the long way round, as its
// neighbours go). Stretch is interpolated linearly.
//
// Positions at t: the least-squares fit of the elements' gradients to the interpolated maps,
//   E(x) = sum_e vol_e |G_e(x) - A_e(t) Pi_e|_F^2,
// G_e(x) the gradient of the piecewise-linear map of element e (3 x 3, zero along the normal for
// triangles), Pi_e the projector onto the element's rest span (I for tets, the tangent plane
// for triangles), vol_e its rest volume (area). The normal matrix is the element cotangent
// Laplacian of pose 0, independent of t: factorized once at precompute, so each t costs one
// per-element pass and one back-substitution (three coordinates as three right-hand sides).
// Translation: E is invariant under translations, so per connected component one vertex (its
// smallest id) is pinned to the straight path (1 - t) p + t q; with Anchor::Centroid (default)
// the component is then translated so that the mean of its vertices follows the straight path
// between its means in the two poses (the same minimizer of E, another translation).
//
// Exactness: t = 0 gives pose 0 and t = 1 gives pose 1 (up to the solver's rounding, both
// anchors); when pose 1 is a rigid motion (R, c) of pose 0, every frame is pose 0 rotated by
// t phi about R's axis (shortest path) and translated by the anchor's path. t outside [0, 1]
// extrapolates (any finite t is accepted: the rotations keep turning, the stretches grow
// linearly and may invert elements).
//
// Elements without a frame (weightless triangles, mesh/triangle_shape.h; tets whose volume is
// at most 1e-14 of the cube of their longest edge) carry no term; a vertex in such elements
// only is a component of its own and moves on its straight path.
//
// SolveReport of a frame: iterations = 1, StopReason::Direct; energy = energies[0] = E(x(t))
// divided by sum_e vol_e |Pi_e|^2 (2 x area, 3 x volume): 0 at t = 0 and 1 and for rigid
// pairs; local_ms = the per-element pass (rotations and right-hand side) and the energy,
// global_ms = the back-substitution, total_ms = the frame.
#pragma once

#include <Eigen/Core>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/status.h"
#include "deform/deformer.h"
#include "deform/methods.h"
#include "linalg/sparse_cholesky.h"
#include "mesh/mesh.h"

namespace deform {

class WorkerPool;

struct InterpolationOptions {
  enum class Anchor {
    Centroid,  ///< each component's vertex mean follows the straight path (default)
    Vertex,    ///< each component's smallest vertex id follows the straight path
  };
  Anchor anchor = Anchor::Centroid;
  CholeskyOptions solver;  ///< the normal equations' factorization
};

/// Per-caller scratch of ArapInterpolation::shape() (made by make_scratch(); one caller at a
/// time).
struct InterpolationScratch {
  const void* owner = nullptr;
  Eigen::MatrixX3d b;             ///< right-hand side over every vertex
  Eigen::MatrixX3d free;          ///< its unconstrained rows, then their solution
  Eigen::MatrixX3d pinned;        ///< the pinned vertices' positions at t
  std::vector<double> rotations;  ///< R_e(t) per element, row-major (the energy reuses them)
  std::vector<double> corners;    ///< R_e(t) ((1 - t) h + t s) per element corner, 3 each
  std::vector<double> partial;    ///< the energy per block of elements
  CholeskyWorkspace workspace;
};

/// The precomputed interpolation between two poses: immutable, thread-safe (each concurrent
/// caller with its own scratch), move-only.
class ArapInterpolation {
 public:
  /// Precomputes the polar decompositions, the rotation paths and the factorization.
  /// @param[in] pose0  the mesh (triangles or tetrahedra) at pose 0
  /// @param[in] pose1  #V x 3 positions of pose 1, the same vertices (and elements) as pose0
  /// Errors: InvalidArgument for a pose 1 of another vertex count (both counts named),
  /// non-finite positions (the vertex named), bad element ids (named), a mesh without vertices;
  /// NumericalFailure when the factorization breaks down.
  static Result<ArapInterpolation> precompute(const Mesh& pose0, const Eigen::MatrixX3d& pose1,
                                              const InterpolationOptions& options = {});

  ArapInterpolation(ArapInterpolation&&) noexcept;
  ArapInterpolation& operator=(ArapInterpolation&&) noexcept;
  ArapInterpolation(const ArapInterpolation&) = delete;
  ArapInterpolation& operator=(const ArapInterpolation&) = delete;
  ~ArapInterpolation();

  /// Scratch for shape(): made once per caller, reused for every t (nothing is allocated per
  /// frame after the first).
  InterpolationScratch make_scratch() const;

  /// The shape at parameter t.
  /// @param[in]     t  any finite value (0: pose 0, 1: pose 1; outside [0, 1] extrapolates)
  /// @param[out]    X  #V x 3 positions (resized when needed)
  /// @param[in,out] scratch  from make_scratch() of this object
  /// @param[in]     pool     optional: the element and vertex passes in blocks and the
  ///                         back-substitution's two halves over its threads (the same result
  ///                         for any thread count, bit for bit)
  /// Errors: InvalidArgument for a non-finite t or a foreign scratch; NumericalFailure when the
  /// result is not finite.
  Result<SolveReport> shape(double t, Eigen::MatrixX3d& X, InterpolationScratch& scratch,
                            WorkerPool* pool = nullptr) const;

  int vertex_count() const;
  /// Elements (triangles or tets) of the mesh, those without a frame included.
  int element_count() const;
  /// Per element, the rotation angle phi_e of its path in radians (0 to 2 pi after the
  /// continuity rule; 0 for elements without a frame), in element order.
  const std::vector<double>& rotation_angles() const;
  /// Figures of the precompute: "elements_flipped" (det A_e <= 0), "elements_long_way"
  /// (phi_e > pi by the continuity rule), "elements_skipped" (no frame), "max_angle_degrees",
  /// "precompute_ms", "factorize_ms".
  std::map<std::string, double> figures() const;
  std::size_t memory_bytes() const;

  struct Data;

 private:
  explicit ArapInterpolation(std::unique_ptr<const Data> data);
  std::unique_ptr<const Data> data_;
};

/// One-off: the shapes at each of `ts` (precompute, then one shape() per t).
/// Errors: those of precompute and shape.
Result<std::vector<Eigen::MatrixX3d>> interpolate_shapes(const Mesh& pose0,
                                                         const Eigen::MatrixX3d& pose1,
                                                         const std::vector<double>& ts,
                                                         const InterpolationOptions& options = {});

/// The interpolation as a Model of the method registry: its factorize() takes no constrained
/// vertices (an empty set; InvalidArgument otherwise: the shape follows t alone), and each
/// solve() reads t from SolveOptions::drive (Drive::Kind::Parameter; InvalidArgument for any
/// other drive) and returns shape(t).
/// Errors: those of ArapInterpolation::precompute.
Result<std::unique_ptr<Model>> make_interpolation_model(const Mesh& pose0,
                                                        const Eigen::MatrixX3d& pose1,
                                                        const InterpolationOptions& options = {});

/// The registry entry of method `interpolate`: input "pose" (pose 1, the session mesh's
/// vertex count; for a tetrahedral session only its positions are read), drive "parameter"
/// (t), options anchor, solver, ordering, threads.
MethodSpec interpolate_spec();

}  // namespace deform
