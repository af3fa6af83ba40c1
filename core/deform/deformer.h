// The runtime interface every deformation method implements, split in three stages so that
// moving handles never refactorizes:
//
//   Model     = method + mesh + options; everything that depends on the mesh alone
//               (Laplacians, weights, rest edge vectors). Built once per session.
//   Deformer  = Model + constraint set (which vertices are constrained); holds the
//               factorization. Built when the groups change. Immutable.
//   solve()   = Deformer + targets (where the constrained vertices go). Called per frame.
//
// Vocabulary (CGAL's): the *constrained vertices* are the handles and the fixed vertices; their
// *targets* are absolute positions; every other vertex is *unconstrained* and is solved for.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/status.h"

namespace deform {

class WorkerPool;

/// What a session's groups select and its targets move: the mesh's own vertices, or the points
/// of a control structure that moves the mesh (free-form deformation: a cage's vertices, a
/// lattice's points). Group ids, targets and Deformer::constrained() index these points.
enum class ControlKind {
  Vertices,  ///< the mesh's vertices (handle-driven methods)
  Cage,      ///< the vertices of a closed cage (an auxiliary input), in its file order
  Lattice,   ///< the points of a lattice (i + (l+1) * (j + (m+1) * k))
};
const char* control_kind_name(ControlKind k);

/// A method's options as key=value strings, from the wire or the command line.
using MethodOptions = std::map<std::string, std::string>;

/// How SolveOptions::tolerance is read by iterative methods. With d_k = E_{k-1} - E_k the
/// energy decrease of iteration k:
enum class StopRule {
  /// stop when d_k <= tolerance * E_{k-1}: a relative change per iteration (stops early when
  /// convergence is slow: a small step is not a small distance to the minimum).
  RelativeChange,
  /// stop when d_k * r / (1 - r) <= tolerance * E_k, the estimated energy still to lose at a
  /// linear rate r, r being the largest of the last three ratios d_i / d_{i-1} within this
  /// solve (at least three decreases measured; r >= 1 never stops). A change at the energy's
  /// rounding level stops under either rule.
  EstimatedExcess,
};

/// What else drives a solve, for methods whose MethodSpec::drives names more than "targets"
/// (the wire's HandleUpdate.drive; "time" is the server's clock for simulated sessions).
/// A method ignores the kinds it is not driven by (the server refuses them before solving).
struct Drive {
  enum class Kind {
    None,       ///< targets alone
    Parameter,  ///< "parameter": a scalar (e.g. an interpolation's t in [0, 1])
    Pose,       ///< "pose": a whole pose of an auxiliary source mesh (#source vertices x 3)
    Time,       ///< "time": advance a simulation by `parameter` seconds
  };
  Kind kind = Kind::None;
  double parameter = 0;
  const Eigen::MatrixX3d* pose = nullptr;  ///< Pose: not owned, valid during the solve
};

/// Per-call controls of a solve.
struct SolveOptions {
  /// What drives this solve beside the targets (Drive::Kind::None for handle-driven methods).
  Drive drive;
  /// Iterative methods: iterations to run at most; 0 means the method's `iterations` option.
  int max_iterations = 0;
  /// Iterative methods: stop when |E_{k-1} - E_k| <= tolerance * E_{k-1}, E_k being the energy
  /// after iteration k; a negative value means the method's `tolerance` option; 0 disables the
  /// test (exactly max_iterations iterations run).
  double tolerance = -1;
  StopRule stop_rule = StopRule::RelativeChange;
  /// ARAP (surface and elements): when > 0, convergence is read on the positions instead of
  /// the energy. With m_k the largest distance a vertex moved in iteration k, the solve stops
  /// when m_k r / (1 - r) <= move_tolerance (a length), r being the largest of the last three
  /// ratios m_i / m_{i-1} within this solve (at least four moves measured; r >= 1 never stops),
  /// or when nothing moved. An energy minimum can be flat (on armadillo-wave two runs whose
  /// energies agreed to 5e-6 differed by 18 quantization steps): this rule bounds how far every
  /// vertex still has to go. Other methods ignore it.
  double move_tolerance = 0;
  /// Surface ARAP (spokes and rims, spokes): Anderson acceleration of the local-global
  /// iteration on the positions (anderson.h) with a window of this many iterates, each
  /// accelerated step kept only when it does not raise the energy (else the plain step), so
  /// the energy still never increases; 0 = plain iterations (a drag's one iteration per update
  /// keeps its cost). The history stays in the SolveState across accelerated solves with the
  /// same targets (refinement in chunks) and is dropped by any other solve. Other methods
  /// ignore it.
  int accelerate = 0;
  /// Polled between iterations; returning true ends the solve with StopReason::Cancelled and
  /// the positions of the last completed iteration.
  std::function<bool()> should_stop;
  int threads = 0;  ///< 0 = all hardware threads
  /// A pool lent by the caller for this solve's data-parallel loops, used instead of `threads`
  /// (a server lends its one shared pool to whichever session solves, instead of every solve
  /// state starting threads of its own). Null: the solve state's own pool of `threads`.
  WorkerPool* pool = nullptr;
  /// Methods with a local step after each linear solve (surface ARAP): end the solve right
  /// after its last global step and leave that iteration's local step (the rotation fit of the
  /// result, which the next iteration needs) for Deformer::finish_deferred() or the next solve.
  /// A caller can then publish the positions first and fit while they travel; the positions of
  /// every later solve are exactly those of an undeferred run. The deferred iteration's energy
  /// is not known yet: SolveReport::energy is then the previous iterate's energy (one iteration
  /// behind), and the tolerance test sees it an iteration late. Other methods ignore it.
  bool defer_last_local_step = false;
};

enum class StopReason {
  Direct,         ///< a single linear solve (non-iterative method)
  Converged,      ///< the tolerance test passed
  MaxIterations,  ///< ran out of iterations before converging
  Cancelled,      ///< should_stop returned true
};
const char* stop_reason_name(StopReason r);

/// What a solve did. Energies are the method's energy of the positions after each iteration
/// (for ARAP with optimal rotations), normalized as documented by the method.
/// At most this many entries in SolveReport::energies, whatever the iteration count.
constexpr std::size_t kEnergyHistory = 1024;

struct SolveReport {
  int iterations = 0;
  double energy = 0;
  /// Energy after each iteration: the first kEnergyHistory - 1, then the newest (so memory stays
  /// bounded for any iteration count, and back() is always the final energy).
  std::vector<double> energies;
  bool converged = false;
  StopReason stop_reason = StopReason::Direct;
  double local_ms = 0;   ///< time in local steps (rotation fits), iterative methods
  double global_ms = 0;  ///< time in the linear solves
  double total_ms = 0;
};

/// Mutable per-caller state of solves on one Deformer: warm-start data (ARAP rotations) and
/// scratch buffers, so that nothing is allocated per iteration. Made by Deformer::make_state();
/// one state must not be used by two solves at once.
/// The body of a method driven by "time" (a simulation): positions and velocities of every
/// point, in the mesh's vertex order, and the simulated seconds so far.
struct SimulationFrame {
  Eigen::MatrixX3d X, V;
  double time = 0;
};

class SolveState {
 public:
  virtual ~SolveState() = default;
  /// Methods driven by "time": copies the simulation into *out and returns true (false before
  /// the first solve, and for every other method). For snapshots of a simulated session.
  virtual bool save_simulation(SimulationFrame* out) const { return false; }
  /// Methods driven by "time": replaces the simulation (restoring a snapshot); the next solve
  /// continues from it. Others: InvalidArgument.
  virtual Status load_simulation(const SimulationFrame& in) {
    return invalid_argument("this method holds no simulation");
  }
};

/// A method bound to a mesh and a constraint set: factorized, immutable, thread-safe.
class Deformer {
 public:
  Deformer() = default;
  Deformer(const Deformer&) = delete;
  Deformer& operator=(const Deformer&) = delete;
  virtual ~Deformer() = default;

  /// Ids of the constrained control points (Model::control_kind(): mesh vertices for
  /// handle-driven methods), sorted ascending. Rows of `targets` follow this order.
  virtual const std::vector<int>& constrained() const = 0;
  virtual int vertex_count() const = 0;
  virtual bool iterative() const = 0;
  virtual std::unique_ptr<SolveState> make_state() const = 0;

  /// Computes deformed positions.
  /// @param[in]     targets  #constrained x 3 absolute target positions of the constrained
  ///                         control points; unconstrained control points of a control
  ///                         structure stay at rest.
  /// @param[in,out] X        #V x 3 mesh vertices; on entry the warm start (ignored by direct
  ///                         methods), on exit the result; for ControlKind::Vertices with the
  ///                         constrained rows equal to their targets.
  /// @param[in]     options  iteration controls.
  /// @param[in,out] state    from make_state() of this deformer.
  /// Errors: InvalidArgument for wrong shapes or non-finite targets; NumericalFailure when the
  /// result is not finite; Cancelled is not an error (see StopReason).
  virtual Result<SolveReport> solve(const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                                    const SolveOptions& options, SolveState& state) const = 0;

  /// The argument checks every solve() starts with: `targets` has one finite row per
  /// constrained vertex, `X` one row per vertex (InvalidArgument naming the row otherwise).
  Status check_solve_inputs(const Eigen::MatrixX3d& targets, const Eigen::MatrixX3d& X) const;

  /// Runs the local step a solve with SolveOptions::defer_last_local_step left pending in
  /// `state` (nothing when none is pending; the next solve would run it otherwise).
  /// @return the normalized energy of the deferred iterate, or a negative value when nothing
  ///         was pending.
  virtual double finish_deferred(SolveState& state, int threads) const { return -1; }

  /// Bytes held by this object, the factorization included.
  virtual std::size_t memory_bytes() const = 0;
};

/// A method bound to a mesh: the constraint-independent precomputation. Immutable, thread-safe.
class Model {
 public:
  Model() = default;
  Model(const Model&) = delete;
  Model& operator=(const Model&) = delete;
  virtual ~Model() = default;

  virtual const std::string& method() const = 0;
  virtual int vertex_count() const = 0;

  /// What the groups select (ControlKind): the mesh's vertices unless the method moves the
  /// mesh through a control structure.
  virtual ControlKind control_kind() const { return ControlKind::Vertices; }
  /// Number of control points: #V for ControlKind::Vertices.
  virtual int control_count() const { return vertex_count(); }
  /// Rest positions of the control points (#controls x 3); null for ControlKind::Vertices
  /// (they are the mesh's own vertices).
  virtual const Eigen::MatrixX3d* control_rest() const { return nullptr; }
  /// Figures of the precomputation worth showing a user, by name (for example the linear
  /// precision error of a discretized coordinate type); empty for most methods.
  virtual std::map<std::string, double> precompute_figures() const { return {}; }

  /// Factorizes the method's system for a set of constrained control points.
  /// @param[in] constrained  control point ids (mesh vertices for ControlKind::Vertices),
  ///            sorted ascending, unique, in [0, control_count()).
  /// Errors: InvalidArgument when the ids are empty, unsorted, repeated or out of range, when
  /// every vertex is constrained, or when a connected component has no constrained vertex (the
  /// message names the component's size and one of its vertices; checked on the mesh graph
  /// before factorizing); NumericalFailure when the factorization breaks down. Methods with a
  /// control structure need no factorization: any subset of the control points (even none or
  /// all) is a valid constraint set. The vertex-handle methods built by prepare_model wrap
  /// their models so that a component without a constrained vertex follows, stays at rest or
  /// is refused with FailedPrecondition instead (deform/free_components.h).
  virtual Result<std::unique_ptr<Deformer>> factorize(
      const std::vector<int>& constrained) const = 0;

  /// Bytes held by this object.
  virtual std::size_t memory_bytes() const = 0;
};

}  // namespace deform
