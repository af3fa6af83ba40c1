#include "server/session.h"

#include <algorithm>
#include <cassert>
#include <iomanip>
#include <random>
#include <sstream>

#include "deform/methods.h"
#include "server/edit_stream.h"

namespace deform::server {
namespace {

// Whether `method` is driven by "time" (a simulation stepped by the session itself).
bool driven_by_time(const std::string& method) {
  const Result<const MethodSpec*> spec = find_method(method);
  if (!spec.is_ok()) return false;
  const auto& drives = spec.value()->drives;
  return std::find(drives.begin(), drives.end(), "time") != drives.end();
}

// Simulated seconds per frame: the method's time_step option (the effective options hold it).
double frame_seconds(const MethodOptions& options) {
  const auto it = options.find("time_step");
  if (it == options.end()) return 1.0 / 60;
  try {
    const double dt = std::stod(it->second);
    return dt > 0 ? dt : 1.0 / 60;
  } catch (...) {
    return 1.0 / 60;  // the method refused the session already if it were malformed
  }
}

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

}  // namespace

Session::Session(std::string id, SessionInit init, const SessionContext& context)
    : id_(std::move(id)),
      owner_(std::move(init.owner)),
      quantization_(init.quantization),
      strict_(init.strict),
      created_unix_ms_(std::chrono::duration_cast<std::chrono::milliseconds>(
                           std::chrono::system_clock::now().time_since_epoch())
                           .count()),
      label_(std::move(init.label)),
      method_(std::move(init.method)),
      options_(std::move(init.options)),
      rest_(std::move(init.rest)),
      model_(std::move(init.model)),
      grid_(init.grid),
      implicit_fixed_(std::move(init.implicit_fixed)),
      bounds_(bounding_box(positions(rest_))),
      control_rest_(model_->control_rest() ? model_->control_rest() : &positions(rest_)),
      target_bounds_(bounding_box_union(bounds_, bounding_box(*control_rest_))),
      inputs_(std::move(init.inputs)),
      lattice_(std::move(init.lattice)),
      pool_(context.solver_pool),
      threads_(context.solver_threads),
      timer_(context.timer),
      metrics_(context.metrics),
      stream_options_(context.stream),
      admit_factorization_(context.admit_factorization),
      simulated_(driven_by_time(method_)),
      keep_simulation_(context.keep_simulation) {
  if (simulated_) clock_.emplace(SimulationClock::Config{frame_seconds(options_), 1, 8});
  touch();
}

Session::~Session() = default;

void Session::touch() {
  last_touch_ns_.store(now_ns());
}

double Session::idle_seconds() const {
  return static_cast<double>(now_ns() - last_touch_ns_.load()) * 1e-9;
}

Result<GroupsResult> Session::set_groups(std::vector<VertexGroup> groups,
                                         const std::function<Status(std::size_t)>& admit) {
  touch();
  // Unreferenced mesh vertices are held at rest when the groups select mesh vertices; a
  // control structure moves every vertex through its coordinates.
  const bool vertices = control_kind() == ControlKind::Vertices;
  DEFORM_ASSIGN_OR_RETURN(GroupSet set,
                          GroupSet::create(std::move(groups), control_count(),
                                           vertices ? implicit_fixed_ : std::vector<int>{}));
  const auto start = Clock::now();
  DEFORM_ASSIGN_OR_RETURN(std::unique_ptr<Deformer> deformer, model_->factorize(set.constrained()));
  if (admit) DEFORM_RETURN_IF_ERROR(admit(deformer->memory_bytes()));
  GroupsResult result;
  result.factorize_ms = ms_since(start);
  metrics_.observe_factorize(result.factorize_ms / 1000.0);
  result.constrained = set.constrained().size();
  result.free = static_cast<std::size_t>(control_count()) - result.constrained;

  std::unique_ptr<SolveState> prepared = deformer->make_state();
  const Deformer* prepared_for = deformer.get();
  auto binding = std::make_shared<Binding>();
  Eigen::MatrixX3d targets = set.rest_targets(control_rest());
  binding->groups = std::move(set);
  binding->factorization_bytes = deformer->memory_bytes();
  binding->deformer = std::move(deformer);
  {
    std::lock_guard lock(mu_);
    binding->generation = next_generation_++;
    binding_ = std::move(binding);
    prepared_state_ = std::move(prepared);
    prepared_for_ = prepared_for;
    solved_targets_ = targets;
    targets_ = std::move(targets);
    ++edit_version_;
    ++epoch_;
    refined_iterations_ = 0;
    pending_.since = Clock::now();
    // Without a stream there is no one to solve for: the next attach solves.
    if (stream_) transition_locked(SolveEvent::TargetsChanged);
  }
  return result;
}

bool Session::has_groups() const {
  std::lock_guard lock(mu_);
  return binding_ != nullptr;
}

std::vector<VertexGroup> Session::groups() const {
  std::lock_guard lock(mu_);
  return binding_ ? binding_->groups.groups() : std::vector<VertexGroup>{};
}

std::uint64_t Session::attach_ticket() {
  std::lock_guard lock(mu_);
  return next_ticket_++;
}

Result<std::shared_ptr<EditStream>> Session::attach(const std::shared_ptr<EditStream>& stream,
                                                    int iterations, std::uint64_t ticket,
                                                    SimulationStart simulation) {
  touch();
  std::lock_guard lock(mu_);
  if (!ended_.is_ok()) return ended_;
  if (!binding_)
    return failed_precondition("session '" + id_ + "' has no groups; call SetGroups first");
  if (stream_ && ticket < stream_ticket_) return stream;  // a newer stream got here first
  std::shared_ptr<EditStream> previous = std::move(stream_);
  stream_ = stream;
  stream_ticket_ = ticket;
  iterations_ = iterations;
  ++epoch_;
  pending_.since = Clock::now();
  if (clock_) {
    // The first frame shows the body as it is; the clock's frames follow from there.
    clock_->set_time_scale(simulation.time_scale, pending_.since);
    clock_->on(ClockEvent::Attached, pending_.since);
    if (simulation.paused) clock_->on(ClockEvent::Pause, pending_.since);
    ++tick_generation_;  // a tick armed for the previous stream is void
  }
  transition_locked(SolveEvent::TargetsChanged);  // the new stream starts with a frame of them
  return previous;
}

void Session::detach(const EditStream* stream) {
  std::lock_guard lock(mu_);
  if (stream_.get() != stream) return;
  stream_.reset();
  if (clock_) {
    clock_->on(ClockEvent::Detached, Clock::now());
    ++tick_generation_;
  }
}

bool Session::editing() const {
  std::lock_guard lock(mu_);
  return stream_ != nullptr;
}

void Session::end_stream(const Status& reason) {
  std::shared_ptr<EditStream> stream;
  {
    std::lock_guard lock(mu_);
    ended_ = reason;  // a stream attaching after this (it raced the close) is refused
    stream = std::move(stream_);
    stream_.reset();
    if (clock_) {
      clock_->on(ClockEvent::Detached, Clock::now());
      ++tick_generation_;
    }
  }
  if (stream) stream->finish(reason);
}

std::optional<EditingState> Session::editing_state(bool only_if_changed) {
  std::lock_guard lock(mu_);
  const bool stale = edit_version_ != snapshot_version_;
  snapshot_version_ = edit_version_;
  if (only_if_changed && !stale) return std::nullopt;
  EditingState s;
  if (binding_) {
    s.groups = binding_->groups.groups();
    s.targets = targets_;
  }
  s.drive = drive_;
  s.last_sequence = stats_.last_sequence;
  if (clock_) {
    s.simulation = simulation_copy_;
    s.simulation_frames = clock_->frames();
    s.simulation_paused =
        clock_->state() == ClockState::Paused || clock_->state() == ClockState::DetachedPaused;
  }
  return s;
}

Status Session::restore(const Eigen::MatrixX3d& targets, std::uint64_t last_sequence,
                        SessionDrive drive) {
  std::lock_guard lock(mu_);
  if (!binding_) return invalid_argument("no groups to restore targets for");
  if (targets.rows() != targets_.rows()) {
    return invalid_argument("the snapshot holds " + std::to_string(targets.rows()) +
                            " targets for " + std::to_string(targets_.rows()) +
                            " constrained vertices");
  }
  if (!targets.allFinite()) return invalid_argument("the snapshot holds non-finite targets");
  targets_ = targets;
  solved_targets_ = targets;
  drive_ = std::move(drive);
  stats_.last_sequence = last_sequence;
  pending_.sequence = last_sequence;
  ++epoch_;
  if (stream_) transition_locked(SolveEvent::TargetsChanged);
  return Status::ok();
}

Status Session::restore_simulation(std::shared_ptr<const SimulationFrame> body,
                                   std::uint64_t frames, bool paused) {
  std::lock_guard lock(mu_);
  if (!clock_) return invalid_argument("method '" + method_ + "' holds no simulation");
  if (body) {
    if (body->X.rows() != vertex_count() || body->V.rows() != vertex_count())
      return invalid_argument("the snapshot's simulation has " + std::to_string(body->X.rows()) +
                              " points for " + std::to_string(vertex_count()) + " vertices");
    if (!body->X.allFinite() || !body->V.allFinite())
      return invalid_argument("the snapshot's simulation is not finite");
  }
  restored_simulation_ = body;
  simulation_copy_ = std::move(body);
  clock_->restore(frames, paused);
  return Status::ok();
}

Status Session::control_simulation(ClockEvent event) {
  std::lock_guard lock(mu_);
  if (!clock_) {
    return failed_precondition("session '" + id_ + "' uses method '" + method_ +
                               "', which is not simulated (not driven by time)");
  }
  const auto now = Clock::now();
  if (!stream_ || !clock_->on(event, now)) {
    return failed_precondition(std::string("the simulation cannot ") + clock_event_name(event) +
                               " while its clock is " + clock_state_name(clock_->state()));
  }
  ++tick_generation_;  // a tick armed before this event is void
  switch (event) {
    case ClockEvent::Resume: arm_tick_locked(); break;
    case ClockEvent::Reset:
      reset_pending_ = true;
      if (binding_) {
        targets_ = binding_->groups.rest_targets(control_rest());
        solved_targets_ = targets_;
      }
      simulation_copy_.reset();
      ++edit_version_;
      ++epoch_;
      [[fallthrough]];
    case ClockEvent::Step:
      if (!pending_.client_update) pending_.since = now;
      transition_locked(SolveEvent::TargetsChanged);
      break;
    default: break;  // Pause: no frame; Attached and Detached do not come from clients
  }
  return Status::ok();
}

std::optional<SimulationInfo> Session::simulation() const {
  std::lock_guard lock(mu_);
  if (!clock_) return std::nullopt;
  SimulationInfo info;
  info.clock = clock_->state();
  info.simulated_seconds = clock_->simulated_seconds();
  info.frames = clock_->frames();
  info.frames_late = clock_->frames_late();
  info.frames_dropped = clock_->frames_dropped();
  info.frame_seconds = clock_->config().frame_dt;
  info.time_scale = clock_->config().time_scale;
  return info;
}

void Session::arm_tick_locked() {
  if (!clock_ || !stream_ || stage_ != SolveStage::Idle) return;
  const std::optional<Clock::time_point> due = clock_->next_due();
  if (!due) return;
  const std::uint64_t generation = ++tick_generation_;
  std::weak_ptr<Session> weak = weak_from_this();
  timer_.after(std::max(Clock::duration::zero(), *due - Clock::now()), [weak, generation] {
    if (auto self = weak.lock()) self->tick(generation);
  });
}

void Session::tick(std::uint64_t generation) {
  std::lock_guard lock(mu_);
  if (generation != tick_generation_ || !clock_ || clock_->state() != ClockState::Running ||
      !stream_)
    return;
  if (!pending_.client_update) pending_.since = Clock::now();
  transition_locked(SolveEvent::TargetsChanged);
}

void Session::stream_ready() {
  std::lock_guard lock(mu_);
  transition_locked(SolveEvent::StreamReady);
}

void Session::request_solve() {
  std::lock_guard lock(mu_);
  if (!binding_) return;
  ++epoch_;
  pending_.since = Clock::now();
  transition_locked(SolveEvent::TargetsChanged);
}

void Session::transition_locked(SolveEvent event) {
  const std::optional<SolveTransition> t = next_stage(stage_, event);
  assert(t && "a solve event that cannot happen in the session's stage");
  if (!t) return;
  stage_ = t->next;
  if (t->queue_task) pool_.submit([self = shared_from_this()] { self->solve_task(); });
}

SolveStage Session::solve_stage() const {
  std::lock_guard lock(mu_);
  return stage_;
}

void Session::refine(std::uint64_t epoch) {
  if (pool_.queued() > 0) {
    // Other sessions' fresh updates wait for a solver: they go first; try again later.
    defer_refinement(epoch, stream_options_.refine_delay_ms);
    return;
  }
  {
    std::lock_guard lock(mu_);
    if (epoch != epoch_ || !binding_ || !stream_) return;
    if (stage_ == SolveStage::Idle) {
      pending_.since = Clock::now();
      transition_locked(SolveEvent::RefineDue);
      return;
    }
  }
  // The solve of these targets is still finishing (its deferred rotation fit outlasts the
  // delay on a large mesh: ~35 ms at 692k vertices), or a keyframe is being answered: the
  // refinement is still due, once that task is done.
  defer_refinement(epoch, stream_options_.refine_delay_ms);
}

namespace {
bool same_targets(const Eigen::MatrixX3d& a, const Eigen::MatrixX3d& b) {
  return a.rows() == b.rows() && a == b;
}
}  // namespace

bool Session::superseded(std::uint64_t epoch) const {
  std::lock_guard lock(mu_);
  return epoch != epoch_;
}

void Session::defer_refinement(std::uint64_t epoch, int delay_ms) {
  std::weak_ptr<Session> weak = weak_from_this();
  timer_.after(std::chrono::milliseconds(std::max(1, delay_ms)), [weak, epoch] {
    if (auto self = weak.lock()) self->refine(epoch);
  });
}

std::optional<Session::SolveJob> Session::take_job_locked() {
  const bool refinement = stage_ == SolveStage::QueuedRefine;
  // A simulation keeps its time whatever the client takes: its newest frame replaces one the
  // stream still holds (latest wins), so it is never held.
  if (!clock_ && stream_ && stream_->backlogged()) {
    // The stream still holds an unsent state (its client is slow): solving now would only
    // replace it. The stream calls stream_ready() when it has taken it.
    transition_locked(SolveEvent::TaskHeld);
    return std::nullopt;
  }
  transition_locked(SolveEvent::TaskStarted);
  SolveJob job;
  job.binding = binding_;
  job.targets = targets_;
  job.drive = drive_;
  job.stream = stream_;
  job.iterations =
      refinement ? std::max(iterations_, stream_options_.refine_chunk_iterations) : iterations_;
  job.epoch = epoch_;
  job.state = std::make_shared<SolvedState>();
  job.state->sequence = pending_.sequence;
  job.state->client_time_ns = pending_.client_time_ns;
  job.state->refinement = refinement;
  job.state->update_received = pending_.since;
  job.state->answers_update =
      clock_ ? pending_.client_update : !refinement && pending_.sequence > 0;
  pending_.client_update = false;
  if (clock_) {
    const std::uint64_t late = clock_->frames_late(), dropped = clock_->frames_dropped();
    const StepPlan plan = clock_->take(Clock::now());
    metrics_.count_simulation(plan.frames, plan.late - late, plan.dropped - dropped);
    job.drive = SessionDrive{Drive::Kind::Time, plan.seconds, nullptr};
    job.state->simulation = plan;
    job.reset = std::exchange(reset_pending_, false);
    job.restore = std::move(restored_simulation_);
    restored_simulation_.reset();
  }
  return job;
}

Status Session::ensure_factorized(SolveJob& job) {
  if (job.binding->deformer) return Status::ok();
  // Released while idle: factorize again (on this solver thread; the first frame waits), if the
  // memory budget still has room for it.
  if (admit_factorization_)
    DEFORM_RETURN_IF_ERROR(admit_factorization_(job.binding->factorization_bytes));
  DEFORM_ASSIGN_OR_RETURN(std::unique_ptr<Deformer> deformer,
                          model_->factorize(job.binding->groups.constrained()));
  auto rebound = std::make_shared<Binding>();
  rebound->groups = job.binding->groups;
  rebound->deformer = std::move(deformer);
  rebound->generation = job.binding->generation;
  rebound->factorization_bytes = rebound->deformer->memory_bytes();
  {
    std::lock_guard lock(mu_);
    if (binding_ == job.binding) binding_ = rebound;
  }
  job.binding = std::move(rebound);
  return Status::ok();
}

void Session::forget_failed_targets(const SolveJob& job) {
  std::lock_guard lock(mu_);
  if (binding_->generation != job.binding->generation) return;
  targets_ = solved_targets_;
  if (job.drive == drive_) drive_ = X_drive_;  // unless a newer drive came meanwhile
  ++edit_version_;
  ++epoch_;
}

bool Session::plan_refinement(const SolveJob& job, const SolveReport& report) {
  const Deformer& deformer = *job.binding->deformer;
  // A drag solve that met its own stopping rule (a relative change per iteration, which stops
  // early on slow convergence) is refined too when refinements have a tighter rule of their
  // own: a held handle settles to the converged answer, whichever path led to its targets.
  const bool tighter_rule =
      (stream_options_.refine_tolerance >= 0 || stream_options_.refine_grid_steps > 0) &&
      !job.state->refinement && !X_settled_;
  const bool more = deformer.iterative() && (!report.converged || tighter_rule) &&
                    report.stop_reason != StopReason::Cancelled && job.stream != nullptr;
  bool refine_now = false;
  {
    std::lock_guard lock(mu_);
    if (job.state->refinement) refined_iterations_ += report.iterations;
    refine_now =
        more && job.epoch == epoch_ && refined_iterations_ < stream_options_.refine_max_iterations;
  }
  if (refine_now && (!job.state->refinement || pool_.queued() > 0)) {
    // The handles may have stopped: refine once no update came for a while (longer after a
    // drag solve that met its own rule: it is close already, and a slow drag's pauses should
    // not spend a core on it). A refinement in progress also yields to other sessions' queued
    // updates.
    const bool close = !job.state->refinement && report.converged;
    const int delay = stream_options_.refine_delay_ms;
    defer_refinement(job.epoch,
                     close ? std::max(delay, stream_options_.refine_settle_delay_ms) : delay);
    return false;
  }
  return refine_now;
}

namespace {

// A refinement solve (handles at rest) may accelerate and iterate to a tighter stopping rule:
// its cost is not on a drag's update-to-frame path.
void set_refinement_options(const StreamOptions& stream, double grid_step, SolveOptions& options) {
  options.accelerate = stream.refine_anderson;
  if (stream.refine_tolerance >= 0) {
    options.tolerance = stream.refine_tolerance;
    options.stop_rule = StopRule::EstimatedExcess;
  }
  options.move_tolerance = stream.refine_grid_steps * grid_step;
}

}  // namespace

bool Session::solve_and_publish(SolveJob& job) {
  SolvedState& state = *job.state;
  const Deformer& deformer = *job.binding->deformer;
  state.queue_ms = ms_since(state.update_received);
  state.generation = job.binding->generation;
  if (!state.refinement) metrics_.observe_queue(state.queue_ms / 1000.0);

  // A simulation reset, or a snapshot's body, starts from a new solve state below.
  if (job.reset || job.restore) solved_generation_ = 0;
  if (job.binding->generation != solved_generation_) {
    X_ = rest_positions();
    std::unique_ptr<SolveState> prepared;
    {
      std::lock_guard lock(mu_);
      if (prepared_for_ == &deformer) prepared = std::move(prepared_state_);
      prepared_state_.reset();
      prepared_for_ = nullptr;
    }
    solve_state_ = prepared ? std::move(prepared) : deformer.make_state();
    solved_generation_ = job.binding->generation;
    // The rest pose is the exact solution of rest targets, for every method.
    X_targets_ = job.binding->groups.rest_targets(control_rest());
    X_drive_ = SessionDrive{};
    X_report_ = SolveReport{};
    X_report_.converged = true;
    X_settled_ = true;
    if (job.restore && solve_state_->load_simulation(*job.restore).is_ok()) X_ = job.restore->X;
  }
  // A simulation's frame that integrates no time is answered as a solve of the same drive.
  const bool same_drive =
      job.drive.kind == Drive::Kind::Time ? job.drive.parameter == 0 : job.drive == X_drive_;
  if (!state.refinement && same_targets(job.targets, X_targets_) && same_drive && !job.restore) {
    // Already solved (a new stream's first frame, a keyframe request, an update that moved
    // nothing): publish X_ as it is, without a solve for the next update to queue behind.
    state.report = X_report_;
    return publish_solved(job, plan_refinement(job, state.report), /*deferred=*/false);
  }
  SolveOptions options;
  options.max_iterations = job.iterations;
  options.drive = job.drive.view();
  // The rotation fit of the result runs after the frame is handed to the stream and encoded
  // (below), while it travels and the client decodes it: off the update-to-frame path, same
  // positions (deformer.h).
  options.defer_last_local_step = deformer.iterative();
  if (state.refinement) set_refinement_options(stream_options_, grid_.step, options);
  // A solve for a stream that ended, or while the server stops, ends after its iteration; so
  // does a refinement once newer targets came in (a drag resumed): they go first, from the
  // positions it reached, instead of waiting for the rest of its chunk.
  options.should_stop = [this, stream = job.stream.get(), refinement = state.refinement,
                         epoch = job.epoch] {
    return threads_.stopped() || (stream && stream->closed()) || (refinement && superseded(epoch));
  };
  Result<SolveReport> report = [&] {
    SolverThreads::Lease cores = threads_.acquire();
    options.threads = cores.threads();
    options.pool = cores.pool();
    return deformer.solve(job.targets, X_, options, *solve_state_);
  }();
  if (!report.is_ok()) {
    // The solver state may hold garbage now: start the next solve from rest.
    solved_generation_ = 0;
    forget_failed_targets(job);
    if (job.stream) job.stream->finish(report.status().with_context("solve failed"));
    return false;
  }
  state.report = std::move(report).value();
  X_targets_ = job.targets;
  X_drive_ = job.drive;
  X_report_ = state.report;
  X_settled_ = state.refinement && state.report.converged;
  if (clock_ && keep_simulation_) keep_simulation(state);
  metrics_.observe_solve(state.report.total_ms / 1000.0, state.report.iterations);
  if (state.refinement && state.report.stop_reason == StopReason::Cancelled &&
      superseded(job.epoch)) {
    return false;  // its frame would only delay the newer targets' (solved next, from here)
  }
  return publish_solved(job, plan_refinement(job, state.report), options.defer_last_local_step);
}

bool Session::publish_solved(SolveJob& job, bool refine_now, bool deferred) {
  SolvedState& state = *job.state;
  const Deformer& deformer = *job.binding->deformer;
  const int clamped = grid_.quantize(X_, state.q);
  if (clamped > 0) {
    solved_generation_ = 0;
    forget_failed_targets(job);
    if (job.stream) {
      job.stream->finish(
          numerical_failure(std::to_string(clamped) +
                            " coordinates left the quantization grid (the solve diverged)"));
    }
  } else {
    std::lock_guard lock(mu_);
    if (binding_->generation == job.binding->generation) solved_targets_ = std::move(job.targets);
  }
  if (clamped == 0 && job.stream) job.stream->publish(std::move(job.state));
  if (deferred && solved_generation_ != 0) {
    // On this thread only: the client decoding the frame just written wants the other core.
    SolverThreads::Lease counted = threads_.acquire(/*single_thread=*/true);
    (void)deformer.finish_deferred(*solve_state_, 1);
  }
  return refine_now;
}

void Session::keep_simulation(const SolvedState& state) {
  auto body = std::make_shared<SimulationFrame>();
  if (!solve_state_->save_simulation(body.get())) return;
  std::lock_guard lock(mu_);
  if (state.generation != binding_->generation) return;  // new groups start from rest
  simulation_copy_ = std::move(body);
  ++edit_version_;
}

void Session::solve_task() {
  std::optional<SolveJob> job;
  {
    std::lock_guard lock(mu_);
    job = take_job_locked();
  }
  if (!job) return;
  if (Status s = ensure_factorized(*job); !s.is_ok()) {
    if (job->stream) job->stream->finish(s.with_context("refactorizing"));
    std::lock_guard lock(mu_);
    transition_locked(SolveEvent::TaskFailed);
    return;
  }
  const bool refine_now = solve_and_publish(*job);
  std::lock_guard lock(mu_);
  transition_locked(refine_now && job->epoch == epoch_ ? SolveEvent::TaskFinishedRefineNext
                                                       : SolveEvent::TaskFinished);
  arm_tick_locked();  // a simulation's next frame
}

SessionStats Session::stats() const {
  std::lock_guard lock(mu_);
  return stats_;
}

void Session::count_frame_sent(bool refinement) {
  std::lock_guard lock(mu_);
  ++stats_.frames_sent;
  if (refinement) ++stats_.refinement_frames;
}

std::uint64_t Session::next_frame_id() {
  std::lock_guard lock(mu_);
  return next_frame_id_++;
}

void Session::set_acked(AckedFrame frame) {
  std::lock_guard lock(mu_);
  if (frame.frame_id > acked_.frame_id) acked_ = std::move(frame);
}

AckedFrame Session::acked() const {
  std::lock_guard lock(mu_);
  return acked_;
}

std::size_t Session::release_factorization() {
  std::lock_guard lock(mu_);
  // A simulation's solve state is its body (positions, velocities): kept.
  if (clock_ || !binding_ || !binding_->deformer || stream_ || has_task(stage_)) return 0;
  const std::size_t freed = binding_->deformer->memory_bytes();
  auto released = std::make_shared<Binding>();
  released->groups = binding_->groups;
  released->generation = binding_->generation;
  released->factorization_bytes = binding_->factorization_bytes;
  binding_ = std::move(released);
  solve_state_.reset();
  prepared_state_.reset();
  prepared_for_ = nullptr;
  solved_generation_ = 0;  // the next solve starts from rest: the warm start went with it
  return freed;
}

bool Session::factorized() const {
  std::lock_guard lock(mu_);
  return binding_ && binding_->deformer;
}

std::size_t Session::memory_bytes() const {
  std::size_t bytes = model_->memory_bytes();
  bytes += std::visit(
      [](const auto& m) { return static_cast<std::size_t>(m.V.size() * 8 + m.F.size() * 4); },
      rest_);
  if (const auto* t = std::get_if<TetMesh>(&rest_))
    bytes += static_cast<std::size_t>(t->T.size() * 4);
  std::lock_guard lock(mu_);
  if (binding_) {
    if (binding_->deformer) bytes += binding_->deformer->memory_bytes();
    bytes += static_cast<std::size_t>(targets_.size() * 8);
  }
  bytes += static_cast<std::size_t>(X_.size() * 8);
  return bytes;
}

// ---------------------------------------------------------------------------------------------

SessionManager::SessionManager(std::size_t max_sessions, const SessionContext& context)
    : max_sessions_(max_sessions), context_(context), seed_(std::random_device{}()) {
  seed_ = (seed_ << 32) ^ static_cast<std::uint64_t>(Clock::now().time_since_epoch().count());
}

std::string SessionManager::new_id() {
  std::mt19937_64 rng(seed_ ^ (0x9E3779B97F4A7C15ull * ++counter_));
  std::ostringstream s;
  s << std::hex << std::setfill('0') << std::setw(16) << rng();
  return s.str();
}

Status SessionManager::admit() const {
  std::lock_guard lock(mu_);
  if (sessions_.size() >= max_sessions_) {
    return resource_exhausted("the server holds its maximum of " + std::to_string(max_sessions_) +
                              " sessions; close one first");
  }
  return Status::ok();
}

Result<std::shared_ptr<Session>> SessionManager::create(SessionInit init,
                                                        const std::string& given_id) {
  std::lock_guard lock(mu_);
  if (sessions_.size() >= max_sessions_) {
    return resource_exhausted("the server holds its maximum of " + std::to_string(max_sessions_) +
                              " sessions; close one first");
  }
  std::string id = given_id;
  if (id.empty()) {
    do {
      id = new_id();
    } while (sessions_.count(id) || broken_.count(id));
  } else if (sessions_.count(id) || broken_.count(id)) {
    return already_exists("session id '" + id + "' is taken");
  }
  auto session = std::make_shared<Session>(id, std::move(init), context_);
  sessions_.emplace(id, session);
  return session;
}

Result<std::shared_ptr<Session>> SessionManager::get(const std::string& id) const {
  std::lock_guard lock(mu_);
  auto it = sessions_.find(id);
  if (it != sessions_.end()) return it->second;
  if (auto b = broken_.find(id); b != broken_.end()) return b->second;
  if (restoring_) return unavailable("the server is restoring its sessions; retry shortly");
  return not_found("session '" + id + "' does not exist");
}

void SessionManager::add_broken(const std::string& id, const Status& reason) {
  std::lock_guard lock(mu_);
  broken_[id] = reason;
}

void SessionManager::set_restoring(bool restoring) {
  std::lock_guard lock(mu_);
  restoring_ = restoring;
}

Status SessionManager::close(const std::string& id, std::optional<Status> reason) {
  std::shared_ptr<Session> session;
  {
    std::lock_guard lock(mu_);
    auto it = sessions_.find(id);
    if (it == sessions_.end()) {
      if (broken_.erase(id)) return Status::ok();  // closing a broken session discards it
      return not_found("session '" + id + "' does not exist");
    }
    session = std::move(it->second);
    sessions_.erase(it);
  }
  session->end_stream(reason ? *reason : not_found("session '" + id + "' was closed"));
  return Status::ok();
}

std::vector<std::shared_ptr<Session>> SessionManager::list() const {
  std::lock_guard lock(mu_);
  std::vector<std::shared_ptr<Session>> out;
  out.reserve(sessions_.size());
  for (const auto& [id, s] : sessions_) out.push_back(s);
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a->id() < b->id(); });
  return out;
}

std::size_t SessionManager::memory_bytes() const {
  std::size_t total = 0;
  for (const auto& s : list()) total += s->memory_bytes();
  return total;
}

std::size_t SessionManager::size() const {
  std::lock_guard lock(mu_);
  return sessions_.size();
}

}  // namespace deform::server
