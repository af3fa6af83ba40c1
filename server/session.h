// Sessions: a mesh with its precomputed method (Model), its groups and factorization
// (Deformer), the newest handle targets and the solver state. Solves of one session are
// serialized: at most one solve task is queued or running, as the session's SolveStage says
// (solve_stage.h, where every transition is); solver work runs on the shared solver pool with
// a share of the cores lent by SolverThreads.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "common/timing.h"
#include "deform/deformer.h"
#include "deform/groups.h"
#include "ffd/controls.h"
#include "mesh/mesh.h"
#include "server/drive.h"
#include "server/metrics.h"
#include "server/options.h"
#include "server/sim_clock.h"
#include "server/solve_stage.h"
#include "server/solver_threads.h"
#include "server/thread_pool.h"
#include "server/timer.h"
#include "stream/quantization.h"

namespace deform::server {

using Clock = deform::Clock;

class EditStream;

/// The result of one solve, as handed to the attached stream for encoding.
struct SolvedState {
  GridState q;                 ///< quantized positions
  std::uint64_t sequence = 0;  ///< newest update included
  std::int64_t client_time_ns = 0;
  SolveReport report;
  double queue_ms = 0;
  Clock::time_point update_received{};  ///< when the newest included update arrived
  bool refinement = false;
  /// It includes a client update not answered before (latency is measured for these frames).
  bool answers_update = false;
  std::uint64_t generation = 0;  ///< groups generation this state was solved with
  /// Simulated sessions: the simulated time this solve integrated (SolveStats' simulation).
  std::optional<StepPlan> simulation;
};

struct SessionInit {
  std::string label;
  std::string method;
  MethodOptions options;  ///< effective options (every key)
  Mesh rest;
  std::unique_ptr<Model> model;
  QuantizationGrid grid;
  double quantization = 0;          ///< the grid step as a fraction of the diagonal
  std::vector<int> implicit_fixed;  ///< unreferenced vertices: held at rest in every group set
  bool strict = false;              ///< created strict (for snapshots)
  std::string owner;                ///< identity that created it ("" = anonymous)
  /// Auxiliary inputs as parsed (role, mesh), and the lattice as given: kept for snapshots.
  std::vector<std::pair<std::string, Mesh>> inputs;
  std::optional<LatticeSpec> lattice;
};

/// What a snapshot records of a session's editing state.
struct EditingState {
  std::vector<VertexGroup> groups;  ///< empty: no groups
  Eigen::MatrixX3d targets;         ///< #constrained x 3
  std::uint64_t last_sequence = 0;
  SessionDrive drive;  ///< the newest drive (None: none came)
  /// Simulated sessions: the body after the newest step (null before the first), its clock.
  std::shared_ptr<const SimulationFrame> simulation;
  std::uint64_t simulation_frames = 0;
  bool simulation_paused = false;
};

/// A simulated session's clock, as GetSession shows it.
struct SimulationInfo {
  ClockState clock = ClockState::Detached;
  double simulated_seconds = 0;
  std::uint64_t frames = 0, frames_late = 0, frames_dropped = 0;
  double frame_seconds = 0, time_scale = 1;
};

/// How a stream starts a simulated session's clock (Attach.time_scale, Attach.paused).
struct SimulationStart {
  double time_scale = 0;  ///< 0 = 1 (real time)
  bool paused = false;
};

struct GroupsResult {
  std::size_t constrained = 0;
  std::size_t free = 0;
  double factorize_ms = 0;
};

/// Counters shown by GetSession.
struct SessionStats {
  std::uint64_t updates_received = 0;
  std::uint64_t updates_dropped = 0;
  std::uint64_t frames_sent = 0;
  std::uint64_t refinement_frames = 0;
  std::uint64_t last_sequence = 0;
};

/// The newest frame a client acknowledged (with a matching checksum): where a reconnecting
/// client resumes.
struct AckedFrame {
  std::uint64_t frame_id = 0;
  std::shared_ptr<const GridState> q;
  std::uint64_t checksum = 0;
};

/// What a Session needs from the server around it.
struct SessionContext {
  ThreadPool& solver_pool;
  SolverThreads& solver_threads;
  Timer& timer;
  Metrics& metrics;
  StreamOptions stream;
  /// Asked before a factorization released while idle is built again (the memory budget);
  /// null admits everything.
  std::function<Status(std::size_t bytes)> admit_factorization = nullptr;
  /// Simulated sessions keep a copy of their body after every step, for snapshots.
  bool keep_simulation = false;
};

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(std::string id, SessionInit init, const SessionContext& context);
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
  ~Session();

  const std::string& id() const { return id_; }
  const std::string& owner() const { return owner_; }
  double quantization() const { return quantization_; }
  bool strict() const { return strict_; }
  std::int64_t created_unix_ms() const { return created_unix_ms_; }
  const std::string& label() const { return label_; }
  const std::string& method() const { return method_; }
  const MethodOptions& options() const { return options_; }
  const Mesh& rest() const { return rest_; }
  const Eigen::MatrixX3d& rest_positions() const { return positions(rest_); }
  const QuantizationGrid& grid() const { return grid_; }
  const BoundingBox& bounds() const { return bounds_; }
  int vertex_count() const { return deform::vertex_count(rest_); }
  const Model& model() const { return *model_; }
  /// What the groups select, how many there are and their rest positions (the mesh's vertices
  /// for ControlKind::Vertices).
  ControlKind control_kind() const { return model_->control_kind(); }
  int control_count() const { return model_->control_count(); }
  const Eigen::MatrixX3d& control_rest() const { return *control_rest_; }
  /// The box targets are checked against (convert.h apply_targets): the mesh's and the control
  /// points' rest positions.
  const BoundingBox& target_bounds() const { return target_bounds_; }
  const std::vector<std::pair<std::string, Mesh>>& inputs() const { return inputs_; }
  const std::optional<LatticeSpec>& lattice() const { return lattice_; }

  /// Validates and factorizes a new set of groups; targets reset to rest and the attached
  /// stream (if any) gets a keyframe of the new rest state. Runs on the caller's thread.
  /// `admit(bytes)` is asked before the new factorization replaces the old one.
  Result<GroupsResult> set_groups(std::vector<VertexGroup> groups,
                                  const std::function<Status(std::size_t)>& admit = nullptr);
  bool has_groups() const;
  /// Names and roles of the groups (vertices included).
  std::vector<VertexGroup> groups() const;

  /// A ticket for attach(), taken before the stream tells its client it is attached: streams
  /// attach in ticket order whatever order their attach() calls reach the session in.
  std::uint64_t attach_ticket();
  /// Attaches an editor stream, replacing (and returning) the previous one, to be closed by the
  /// caller. A stream whose ticket is older than the attached stream's was superseded before it
  /// got here: it is not attached and is returned itself. Errors: FailedPrecondition when the
  /// session has no groups yet.
  Result<std::shared_ptr<EditStream>> attach(const std::shared_ptr<EditStream>& stream,
                                             int iterations, std::uint64_t ticket,
                                             SimulationStart simulation = {});
  /// Detaches `stream` if it is the attached one.
  void detach(const EditStream* stream);
  bool editing() const;
  /// Ends the attached stream (if any) with `reason`, and refuses later attaches with it (an
  /// Edit racing a CloseSession or the shutdown); used when the session is closed.
  void end_stream(const Status& reason);

  /// Applies an update (newest by arrival wins, whatever its sequence number; frames and
  /// stats report the sequence of the update applied last) and schedules a solve. `apply(groups,
  /// control_rest, targets)` writes the update's targets into a copy of the current ones; its
  /// errors are returned (NotFound for an unknown group, InvalidArgument...) and change nothing.
  /// FailedPrecondition without groups. A `drive` other than None replaces the session's (an
  /// update without one keeps it).
  template <class Apply>
  Status post_update(std::uint64_t sequence, std::int64_t client_time_ns, Apply&& apply,
                     SessionDrive drive = {});
  /// Schedules a solve of the current targets even if nothing changed (a fresh keyframe).
  void request_solve();

  /// A method driven by "time" (MethodSpec::drives): once a stream attaches, the session steps
  /// itself at the method's time_step, scaled by the stream's time_scale (sim_clock.h).
  bool simulated() const { return simulated_; }
  /// Pause, resume, step or reset the simulation (SimulationControl). Errors:
  /// FailedPrecondition for a session that is not simulated or has no stream attached.
  Status control_simulation(ClockEvent event);
  /// The clock of a simulated session (nothing for others).
  std::optional<SimulationInfo> simulation() const;
  /// Restores a snapshot's simulation (after restore()): the first solve continues from `body`.
  /// Errors: InvalidArgument when the body does not match the mesh.
  Status restore_simulation(std::shared_ptr<const SimulationFrame> body, std::uint64_t frames,
                            bool paused);
  /// The editing state, for a snapshot; `only_if_changed` returns nothing when it is the same as
  /// at the previous call (clearing the mark either way).
  std::optional<EditingState> editing_state(bool only_if_changed);
  /// Restores targets and sequence from a snapshot (after set_groups). Errors: InvalidArgument
  /// when the targets do not match the groups.
  Status restore(const Eigen::MatrixX3d& targets, std::uint64_t last_sequence,
                 SessionDrive drive = {});
  /// The attached stream took its waiting state: a solve held back for it may run.
  void stream_ready();
  /// Frees the factorization (kept: mesh, model, groups, targets); the next solve
  /// refactorizes. Returns the bytes freed. No-op while a stream is attached.
  std::size_t release_factorization();
  bool factorized() const;
  /// Where the session's solve scheduling is (tests and diagnostics).
  SolveStage solve_stage() const;

  SessionStats stats() const;
  void count_frame_sent(bool refinement);
  /// Frame ids are unique per session (across reconnects), from 1.
  std::uint64_t next_frame_id();
  void set_acked(AckedFrame frame);
  AckedFrame acked() const;
  std::size_t memory_bytes() const;
  /// Seconds since the last request touched this session.
  double idle_seconds() const;
  void touch();
  /// The newest update sequence the server's store (Redis or --data-dir) holds of this
  /// session (Frame.durable_sequence); 0 before the first write.
  std::uint64_t durable_sequence() const { return durable_sequence_.load(); }
  void set_durable_sequence(std::uint64_t sequence) { durable_sequence_.store(sequence); }

 private:
  struct Binding {
    GroupSet groups;
    std::shared_ptr<const Deformer> deformer;  ///< null after release_factorization()
    std::uint64_t generation = 0;
    std::size_t factorization_bytes = 0;  ///< of the deformer, kept once it is released
  };

  // What one solve task works on, taken from the session under its lock.
  struct SolveJob {
    std::shared_ptr<const Binding> binding;
    Eigen::MatrixX3d targets;
    SessionDrive drive;
    std::shared_ptr<EditStream> stream;
    std::shared_ptr<SolvedState> state;
    int iterations = 0;
    std::uint64_t epoch = 0;
    bool reset = false;  ///< simulated: start from rest (SimulationControl RESET)
    std::shared_ptr<const SimulationFrame> restore;  ///< simulated: continue from a snapshot
  };

  // Moves the solve stage (the one place it changes) and queues a solve task when told to.
  // Holds mu_.
  void transition_locked(SolveEvent event);
  // The solve task: take the job, make sure it is factorized, solve, hand the result on.
  void solve_task();
  // Takes the newest targets for a queued task, or holds it while the stream still has a
  // frame to write (nullopt then). Holds mu_.
  std::optional<SolveJob> take_job_locked();
  // Refactorizes a binding whose factorization was released while idle.
  Status ensure_factorized(SolveJob& job);
  // Solves the job's targets into X_ and publishes the result; returns whether to refine
  // again right away.
  bool solve_and_publish(SolveJob& job);
  // A solve of `job` failed: its targets go back to those of the last good solve (unless
  // newer groups came meanwhile), so a bad target is neither kept nor snapshotted.
  void forget_failed_targets(const SolveJob& job);
  // Arms the refinement timer or says to refine at once, after a solve that did not converge.
  bool plan_refinement(const SolveJob& job, const SolveReport& report);
  // Called by the timer: starts a refinement solve if nothing changed since `epoch`.
  void refine(std::uint64_t epoch);
  // Arms the refinement timer for `epoch` (`delay_ms`, at least 1 ms).
  /// Newer targets arrived since `epoch` was taken.
  /// Quantizes X_ into the job's state and publishes it (after a solve, or for targets X_
  /// already solves); `deferred`: finish the solve's deferred local step afterwards.
  bool publish_solved(SolveJob& job, bool refine_now, bool deferred);
  bool superseded(std::uint64_t epoch) const;
  void defer_refinement(std::uint64_t epoch, int delay_ms);
  // Simulated sessions: arms the timer for the clock's next frame when nothing is queued or
  // running (a finishing solve arms it otherwise). Holds mu_.
  void arm_tick_locked();
  // Called by the timer: a frame is due (if `generation` is still the armed one).
  void tick(std::uint64_t generation);
  // Simulated sessions: makes the job's solve state start from rest or from a snapshot, and
  // keeps a copy of the body after a step.
  void prepare_simulation(SolveJob& job);
  void keep_simulation(const SolvedState& state);

  const std::string id_;
  const std::string owner_;
  const double quantization_;
  const bool strict_;
  const std::int64_t created_unix_ms_;
  const std::string label_;
  const std::string method_;
  const MethodOptions options_;
  const Mesh rest_;
  const std::unique_ptr<Model> model_;
  const QuantizationGrid grid_;
  const std::vector<int> implicit_fixed_;
  const BoundingBox bounds_;
  const Eigen::MatrixX3d* const control_rest_;  // the model's, or the mesh's vertices
  const BoundingBox target_bounds_;
  const std::vector<std::pair<std::string, Mesh>> inputs_;
  const std::optional<LatticeSpec> lattice_;
  ThreadPool& pool_;
  SolverThreads& threads_;
  Timer& timer_;
  Metrics& metrics_;
  const StreamOptions stream_options_;
  const std::function<Status(std::size_t)> admit_factorization_;
  const bool simulated_;
  const bool keep_simulation_;

  // The targets not yet taken by a solve: what the next frame will answer.
  struct Pending {
    std::uint64_t sequence = 0;       ///< newest update sequence
    std::int64_t client_time_ns = 0;  ///< its client time
    Clock::time_point since{};        ///< when the newest change arrived (latency counts from it)
    bool client_update = false;       ///< includes a client update (a newer one drops it)
  };

  mutable std::mutex mu_;
  SolveStage stage_ = SolveStage::Idle;
  std::shared_ptr<const Binding> binding_;
  std::uint64_t next_generation_ = 1;
  Eigen::MatrixX3d targets_;         ///< newest targets, binding_->groups order
  SessionDrive drive_;               ///< newest drive (HandleUpdate.drive); kept until replaced
  Eigen::MatrixX3d solved_targets_;  ///< targets of the newest successful solve (or rest)
  Pending pending_;
  Status ended_;                ///< set by end_stream(): the session is closed or the server stops
  std::uint64_t epoch_ = 0;     ///< bumped whenever the targets or groups change
  int refined_iterations_ = 0;  ///< refinement iterations spent on the current targets
  std::uint64_t next_frame_id_ = 1;
  // Simulated sessions (simulated_): the clock, the armed tick's generation (a tick that is not
  // the newest armed is ignored), a reset or a snapshot's body for the next solve, and the body
  // after the newest step (keep_simulation_).
  std::optional<SimulationClock> clock_;
  std::uint64_t tick_generation_ = 0;
  bool reset_pending_ = false;
  std::shared_ptr<const SimulationFrame> restored_simulation_;
  std::shared_ptr<const SimulationFrame> simulation_copy_;
  AckedFrame acked_;
  std::uint64_t edit_version_ = 0;      ///< bumped whenever the editing state changes
  std::uint64_t snapshot_version_ = 0;  ///< edit_version_ at the last editing_state(true)
  std::shared_ptr<EditStream> stream_;
  std::uint64_t stream_ticket_ = 0;  ///< attach_ticket() of stream_
  std::uint64_t next_ticket_ = 1;
  int iterations_ = 0;  ///< per-frame iterations override of the attached stream
  SessionStats stats_;
  std::atomic<std::int64_t> last_touch_ns_{0};
  std::atomic<std::uint64_t> durable_sequence_{0};

  // Solver-only state: touched only by the (single) running solve task.
  Eigen::MatrixX3d X_;
  Eigen::MatrixX3d X_targets_;  ///< the targets X_ solves
  SessionDrive X_drive_;        ///< and the drive
  SolveReport X_report_;        ///< the solve that gave X_
  bool X_settled_ = false;      ///< X_ met the refinement's stopping rule (or is the rest pose)
  std::unique_ptr<SolveState> solve_state_;
  std::uint64_t solved_generation_ = 0;
  // A solve state made by set_groups on its caller's thread for the new binding's deformer
  // (allocating one for 43k vertices takes ~20 ms: made on the solver thread, it held up the
  // first update of a fresh stream); taken by the first solve of that binding. Under mu_.
  std::unique_ptr<SolveState> prepared_state_;
  const Deformer* prepared_for_ = nullptr;
};

/// All sessions of the server.
class SessionManager {
 public:
  SessionManager(std::size_t max_sessions, const SessionContext& context);

  /// Registers a new session (under `id` when restoring one, else a fresh id). Errors:
  /// ResourceExhausted at the session limit.
  Result<std::shared_ptr<Session>> create(SessionInit init, const std::string& id = "");
  /// Registers a session that could not be restored: it answers `reason` (DataLoss).
  void add_broken(const std::string& id, const Status& reason);
  /// While restoring, lookups of unknown ids answer Unavailable instead of NotFound.
  void set_restoring(bool restoring);
  /// Errors: NotFound naming the id.
  Result<std::shared_ptr<Session>> get(const std::string& id) const;
  /// Errors: NotFound. Its stream (if any) ends with `reason`; by default NotFound "session
  /// 'ID' was closed".
  Status close(const std::string& id, std::optional<Status> reason = std::nullopt);
  std::vector<std::shared_ptr<Session>> list() const;
  std::size_t size() const;
  /// Sum of every session's memory_bytes().
  std::size_t memory_bytes() const;
  /// Checks the session limit without creating (to refuse uploads early).
  Status admit() const;

 private:
  std::string new_id();

  const std::size_t max_sessions_;
  SessionContext context_;
  mutable std::mutex mu_;
  std::unordered_map<std::string, std::shared_ptr<Session>> sessions_;
  std::unordered_map<std::string, Status> broken_;
  bool restoring_ = false;
  std::uint64_t counter_ = 0;
  std::uint64_t seed_;
};

// ---------------------------------------------------------------------------------------------

template <class Apply>
Status Session::post_update(std::uint64_t sequence, std::int64_t client_time_ns, Apply&& apply,
                            SessionDrive drive) {
  touch();
  std::lock_guard lock(mu_);
  if (!binding_)
    return failed_precondition("session '" + id_ + "' has no groups; call SetGroups first");
  Eigen::MatrixX3d next = targets_;
  DEFORM_RETURN_IF_ERROR(apply(binding_->groups, control_rest(), next));
  targets_ = std::move(next);
  if (drive.kind != Drive::Kind::None) drive_ = std::move(drive);
  ++edit_version_;
  ++stats_.updates_received;
  metrics_.count_update(pending_.client_update);
  if (pending_.client_update) ++stats_.updates_dropped;  // the previous update was never solved
  pending_.client_update = true;
  ++epoch_;
  refined_iterations_ = 0;
  // Sequence numbers are the client's labels of its updates: the newest by arrival wins, and
  // frames report its number whether it is higher or lower than the one before.
  pending_.sequence = sequence;
  stats_.last_sequence = sequence;
  pending_.client_time_ns = client_time_ns;
  pending_.since = Clock::now();
  // A running simulation takes the newest targets at its next frame (their latency counts from
  // now); otherwise they are solved at once.
  if (!clock_ || clock_->state() != ClockState::Running)
    transition_locked(SolveEvent::TargetsChanged);
  return Status::ok();
}

}  // namespace deform::server
