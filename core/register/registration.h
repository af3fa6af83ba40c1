// Registration with deformation energies: fitting the session's surface x (#V x 3, rest pose
// x0) to a target shape (any vertex count) by minimizing, at outer iteration k,
//
//   E_k(x) = sum_{matched i} mu_i m_i(x_i)  +  lambda_k R(x)
//
// as the lectures build it up (and as non-rigid ICP does: Amberg, Romdhani & Vetter 2007,
// "Optimal step nonrigid ICP algorithms for surface registration", with its stiffness schedule).
//
// Matching (option `matching`), each term of weight mu_i:
//   pairs    vertex i -> target vertex i (the same vertex count): m_i = |x_i - c_i|^2, mu = 1;
//   markers  the given pairs (session vertex i, target vertex j) only, mu = marker_weight;
//   closest  every vertex -> its closest point c_i on the target's triangles, recomputed at the
//            start of every outer iteration from the incoming positions (non-rigid ICP); a
//            pair is rejected when |x_i - c_i| > max_distance x the session mesh's bounding-box
//            diagonal (0: never), or when the angle between x's area-weighted vertex normal and
//            the target triangle's normal exceeds max_normal_angle degrees (180: never);
//            m_i = |x_i - c_i|^2 (point to point) or ((x_i - c_i) . n_i)^2 with n_i the target
//            triangle's unit normal (point_to_plane), mu = 1. A rejected vertex is held at its
//            incoming position instead (c_i = x^{k-1}_i, point to point, mu = 1: counted in
//            the matching energy, not in the matched pairs or their mean distance), so that
//            the system's matrix does not depend on which pairs are rejected: point to point,
//            it is factorized once per weight of the schedule.
//   Markers, when given, are added to pairs and closest too (mu = marker_weight).
// Regularizers (option `regularizer`), all as squared distances per vertex or edge, so that
// lambda is unit-free:
//   tikhonov_initial   R = sum_i |x_i - x0_i|^2
//   tikhonov_previous  R = sum_i |x_i - x^{k-1}_i|^2 (x^{k-1}: the positions a step starts from)
//   laplacian          R = sum_i |(U x)_i - (U x0)_i|^2, U the umbrella operator
//                      (uniform_laplacian.h): the differential coordinates of the rest pose kept
//                      (not rotation-invariant: a rotation costs energy)
//   arap               R = sum_i sum_{j in N(i)} |(x_i - x_j) - R_i (x0_i - x0_j)|^2, uniform
//                      weights, R_i fitted to x^{k-1} (rotation_fit.h): one local step per outer
//                      iteration (Sorkine & Alexa 2007 with unit edge weights)
//   laplacian and arap also carry 1e-8 lambda |x - x^{k-1}|^2, which keeps the system positive
//   definite when a connected component has no matched vertex (it then stays where it is);
//   it does not move the fixed points of the iteration and is not reported.
// Schedule: lambda_k = stiffness (stiffness_final / stiffness)^(s / (stages - 1)) for stage
// s = floor(k / stage_iterations) < stages (geometric, stiff to loose), stiffness_final after
// (stiffness when stages = 1). Each outer iteration is one exact minimization of E_k over x
// with the correspondences (and, for arap, the rotations) fixed, so at a fixed weight and
// without a change of the rejected set, the reported total never increases (point to point:
// the closest points, the rotations and the positions are each block minimizers of one energy;
// a vertex that changes between matched and held changes that energy;
// point to plane does not have that property: its closest points minimize the point distance).
// Converged: past the schedule, the total changes by at most tolerance x the previous total, or
// by at most 1e-14 (the normalized total's rounding level: a fit that reaches zero converges).
//
// Each outer iteration factorizes (lambda_k K + M) (K the regularizer's matrix, M the matching
// weights), unless lambda and the weights are those of the previous iteration (point to point:
// every iteration of a stage after its first): one #V x #V factor for the three coordinates;
// point to plane, a 3#V x 3#V one, every iteration (the normals change).
//
// Reported per outer iteration (RegistrationStep, and SolveReport::energies as 4 values per
// iteration in this order): the matching term, lambda_k R, the mean distance of the matched
// pairs |x_i - c_i| (point to plane: |(x_i - c_i) . n_i|) at the new positions to the
// correspondences used, and the total E_k. The three energies are divided by #V diag^2, the
// distance by diag (diag: the session mesh's rest bounding-box diagonal), so all are unit-free.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include "common/status.h"
#include "deform/deformer.h"
#include "deform/methods.h"
#include "linalg/sparse_cholesky.h"
#include "mesh/mesh.h"
#include "register/closest_point.h"

namespace deform {

class WorkerPool;

struct RegistrationOptions {
  enum class Matching { Closest, Pairs, Markers };
  enum class Regularizer { Arap, Laplacian, TikhonovInitial, TikhonovPrevious };
  Matching matching = Matching::Closest;
  bool point_to_plane = false;  ///< closest points: the distance along the target's normal
  Regularizer regularizer = Regularizer::Arap;
  double stiffness = 1.0;         ///< lambda of the first stage, > 0
  double stiffness_final = 0.01;  ///< lambda of the last stage and after, > 0
  int stages = 5;                 ///< weights in the schedule, >= 1
  int stage_iterations = 4;       ///< outer iterations per weight, >= 1
  double max_distance = 0.1;      ///< closest-point rejection, x diag; 0 = none; >= 0
  double max_normal_angle = 90;   ///< closest-point rejection, degrees in (0, 180]; 180 = none
  double marker_weight = 1;       ///< mu of each marker pair, > 0
  double tolerance = 1e-6;        ///< relative change of the total that converges; >= 0
  CholeskyOptions solver;
};

/// One outer iteration's figures (header: normalization).
struct RegistrationStep {
  int iteration = 0;  ///< k, from 0 over the whole registration
  double stiffness = 0;
  double matching = 0, regularizer = 0, total = 0;  ///< regularizer: lambda_k R
  double mean_distance = 0;
  int matched = 0;   ///< pairs used (markers included)
  int rejected = 0;  ///< closest points rejected
  bool refactorized = false;
  double ms = 0;         ///< the whole step
  double local_ms = 0;   ///< matching, rotations (arap) and energies
  double global_ms = 0;  ///< assembly, factorization (when refactorized) and solve
};

/// Per-caller state: the outer iteration count (the position in the schedule), the last
/// factorization and its key, each vertex's closest-point track, the history. Made by
/// make_state().
struct RegistrationState {
  const void* owner = nullptr;
  int iterations = 0;
  std::optional<SparseCholesky> factor;
  double factor_stiffness = -1;
  std::vector<double> factor_weights;  ///< point to point: mu per vertex of the factor
  CholeskyWorkspace workspace;
  /// Closest points: the vertices in the order they are queried (a Morton curve through the
  /// rest pose, then, from the second outer iteration on, the memory order of the triangles
  /// found in the first: consecutive queries then read the same triangles, from cache), and
  /// each one's last answer and certificates (closest_point.h) in that order, so that a vertex
  /// that moved little since is matched without a search of the hierarchy.
  std::vector<int> query_order;
  std::vector<ClosestTrack> tracks;
  std::vector<RegistrationStep> history;
};

/// A registration of one mesh to one target: immutable, thread-safe (each caller with its own
/// state), move-only.
class Registration {
 public:
  using Markers = std::vector<std::pair<int, int>>;

  /// @param[in] mesh     the session's surface (x0)
  /// @param[in] target   the shape to fit; its triangles are needed by matching=closest only
  /// @param[in] markers  optional (session vertex, target vertex) pairs; required by
  ///                     matching=markers
  /// Errors: InvalidArgument for options out of range (named), bad ids or non-finite
  /// positions of either mesh, pairs with another target vertex count (both named), markers
  /// out of range (the pair named), matching=markers without markers, matching=closest with a
  /// target without triangles.
  static Result<Registration> precompute(const TriangleMesh& mesh, const TriangleMesh& target,
                                         const Markers* markers,
                                         const RegistrationOptions& options = {});

  Registration(Registration&&) noexcept;
  Registration& operator=(Registration&&) noexcept;
  Registration(const Registration&) = delete;
  Registration& operator=(const Registration&) = delete;
  ~Registration();

  RegistrationState make_state() const;
  /// One outer iteration from X (the incoming positions, x^{k-1}); k = state.iterations, which
  /// it increments; the step is appended to state.history.
  /// @param[in,out] X     #V x 3
  /// @param[in]     pool  optional: the closest points, rotations and energy in blocks over its
  ///                      threads (the same result for any thread count, bit for bit)
  /// Errors: InvalidArgument for a wrong shape, non-finite positions or a foreign state;
  /// NumericalFailure when the system cannot be factorized or the result is not finite.
  Result<RegistrationStep> step(Eigen::MatrixX3d& X, RegistrationState& state,
                                WorkerPool* pool = nullptr) const;

  /// lambda_k of the schedule.
  double stiffness(int k) const;
  /// stages x stage_iterations: the iterations of the schedule.
  int schedule_length() const;
  int vertex_count() const;
  const RegistrationOptions& options() const;
  std::size_t memory_bytes() const;

  struct Data;

 private:
  explicit Registration(std::unique_ptr<const Data> data);
  std::unique_ptr<const Data> data_;
};

/// One-off: `iterations` outer iterations from the rest pose.
/// @return the positions after them; `history` (optional) gets every step.
Result<Eigen::MatrixX3d> register_shape(const TriangleMesh& mesh, const TriangleMesh& target,
                                        const Registration::Markers* markers, int iterations,
                                        const RegistrationOptions& options = {},
                                        std::vector<RegistrationStep>* history = nullptr);

/// The registration as a Model of the registry: factorize() takes no constrained vertices (an
/// empty set; InvalidArgument otherwise), and each solve() runs drive.parameter outer
/// iterations (Drive::Kind::Parameter, a whole number from 1 to 100000; InvalidArgument
/// otherwise) from X, continuing the schedule where the state left it, so that a client calling
/// it with 1 watches the fit converge frame by frame. SolveReport: iterations = outer iterations
/// run, energies = 4 per iteration (header), energy = the last total; converged and
/// StopReason::Converged once past the schedule the total changes by at most `tolerance`
/// relative (the remaining iterations of the call are then skipped); should_stop is polled
/// between outer iterations. Errors: those of Registration::precompute.
Result<std::unique_ptr<Model>> make_registration_model(const TriangleMesh& mesh,
                                                       const TriangleMesh& target,
                                                       const Registration::Markers* markers,
                                                       const RegistrationOptions& options = {});

/// The steps of the solves run with `state` (a registration model's SolveState), oldest first;
/// empty for any other state.
const std::vector<RegistrationStep>& registration_history(const SolveState& state);

/// The registry entry of method `register`: input "target", optional input "markers"
/// ((session vertex, target vertex) pairs), drive "parameter" (outer iterations per solve), the
/// options above by name.
MethodSpec register_spec();

}  // namespace deform
