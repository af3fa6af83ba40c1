#include "server/edit_stream.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>

#include "server/call_boundary.h"
#include "server/convert.h"
#include "server/request_validation.h"

namespace deform::server {
namespace {

// Vertices on which the first keyframe picks its Draco predictor.
constexpr int kPredictorSample = 8192;

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// Sets the frame's Draco payload: one buffer, or parts.
void set_payload(v1::Frame* frame, std::vector<std::string> parts) {
  if (parts.size() == 1) {
    frame->set_payload(std::move(parts[0]));
    return;
  }
  for (std::string& p : parts) frame->add_payload_parts(std::move(p));
}

std::size_t total_size(const std::vector<std::string>& parts) {
  std::size_t n = 0;
  for (const auto& p : parts) n += p.size();
  return n;
}

}  // namespace

int EditStream::parts_for(std::size_t count) const {
  if (!accept_parts_ || options_.frame_part_vertices <= 0) return 1;
  const int most = options_.frame_max_parts > 0 ? options_.frame_max_parts : WorkerPool::resolve(0);
  const std::size_t parts = count / static_cast<std::size_t>(options_.frame_part_vertices);
  return static_cast<int>(std::clamp<std::size_t>(parts, 1, static_cast<std::size_t>(most)));
}

WorkerPool* EditStream::codec_pool(int parts) {
  if (parts <= 1) return nullptr;
  if (!codec_pool_)
    codec_pool_ = std::make_unique<WorkerPool>(std::min(parts, WorkerPool::resolve(0)));
  return codec_pool_->threads() > 1 ? codec_pool_.get() : nullptr;
}

EditStream::EditStream(EditReactor* reactor, DeformationService& service)
    : service_(service), options_(service.options().stream), reactor_(reactor) {}

bool EditStream::bind(std::shared_ptr<Session> session, v1::Codec codec, bool accept_parts,
                      std::uint64_t resume_frame_id, std::uint64_t resume_checksum) {
  session_ = std::move(session);
  codec_ = codec == v1::CODEC_UNSPECIFIED ? v1::CODEC_DRACO : codec;
  accept_parts_ = accept_parts;
  if (resume_frame_id == 0) return false;
  const AckedFrame acked = session_->acked();
  if (acked.frame_id != resume_frame_id || acked.checksum != resume_checksum || !acked.q)
    return false;
  std::lock_guard lock(mu_);
  base_ = acked.q;
  base_id_ = acked.frame_id;
  need_keyframe_ = false;
  return true;
}

void EditStream::write_first(v1::EditResponse message) {
  std::lock_guard lock(mu_);
  if (finishing_ || writing_) return;
  out_ = std::move(message);
  writing_ = true;
  reactor_->StartWrite(&out_);
}

Status EditStream::check_lag_locked(Clock::time_point now) const {
  if (unacked_.empty()) return Status::ok();
  const double lag = ms_between(unacked_.front().written, now);
  if (lag <= options_.max_lag_ms) return Status::ok();
  char buf[160];
  std::snprintf(buf, sizeof buf,
                "the client acknowledged no frame for %.1f s (limit %.1f s): it stopped reading; "
                "stream closed",
                lag / 1000.0, options_.max_lag_ms / 1000.0);
  return resource_exhausted(buf);
}

void EditStream::publish(std::shared_ptr<const SolvedState> state) {
  Status lagging;
  bool drain_here = false;
  {
    std::lock_guard lock(mu_);
    if (finishing_) return;
    pending_ = std::move(state);
    lagging = check_lag_locked(Clock::now());
    // A keyframe (the stream's first frame, or one after a reset) costs several deltas: it is
    // encoded on another solver thread, so that the session's next solve (a drag's first
    // update, queued right behind the attach) does not wait for it.
    const bool keyframe = need_keyframe_ || !base_;
    if (lagging.is_ok()) drain_here = maybe_drain_locked(/*here=*/!keyframe);
  }
  if (!lagging.is_ok()) {
    service_.metrics().count_stream_cutoff();
    finish(lagging);
    return;
  }
  // On the publishing (solver) thread: the frame is encoded and written before that thread goes
  // on (with the deferred rotation fit), instead of competing with it from another thread.
  if (drain_here) drain();
}

bool EditStream::backlogged() {
  std::lock_guard lock(mu_);
  return pending_ != nullptr && !finishing_;
}

void EditStream::arm_lag_check_locked() {
  if (lag_check_scheduled_ || unacked_.empty()) return;
  // Blocked by credits: if no Ack comes in time, the client has stopped reading.
  lag_check_scheduled_ = true;
  const auto wait = unacked_.front().written + std::chrono::milliseconds(options_.max_lag_ms) +
                    std::chrono::milliseconds(1) - Clock::now();
  std::weak_ptr<EditStream> weak = weak_from_this();
  service_.timer().after(wait, [weak] {
    if (auto self = weak.lock()) self->on_lag_timer();
  });
}

void EditStream::on_lag_timer() {
  Status s;
  {
    std::lock_guard lock(mu_);
    lag_check_scheduled_ = false;
    if (!pending_ || finishing_) return;  // not blocked any more
    s = check_lag_locked(Clock::now());
    if (s.is_ok()) arm_lag_check_locked();  // still blocked, by a younger frame
  }
  if (!s.is_ok()) {
    service_.metrics().count_stream_cutoff();
    finish(s);
  }
}

bool EditStream::maybe_drain_locked(bool here) {
  if (finishing_ || writing_ || !pending_) return false;
  if (static_cast<int>(unacked_.size()) >= options_.credit_window) {
    arm_lag_check_locked();
    return false;
  }
  writing_ = true;
  if (here) return true;
  service_.solver_pool().submit([self = shared_from_this()] { self->drain(); });
  return false;
}

void EditStream::drain() {
  std::shared_ptr<const SolvedState> state;
  Bases bases;
  {
    std::lock_guard lock(mu_);
    state = std::move(pending_);
    pending_.reset();
    if (!state || finishing_) {
      writing_ = false;
      return;
    }
    if (!need_keyframe_ && base_) {
      bases.base = base_;
      bases.base_id = base_id_;
      bases.previous = previous_;
      bases.previous_id = previous_id_;
    }
    need_keyframe_ = false;
  }
  // The backlog is gone once the state is taken: a session that held back its next solve goes
  // on now, while this frame is encoded and written. (Outside our lock: the session locks
  // itself first and then calls into this stream.)
  session_->stream_ready();
  v1::EditResponse message;
  v1::Frame::Kind kind = v1::Frame::KIND_KEYFRAME;
  const Status s = encode(*state, bases, message, &kind);
  if (!s.is_ok()) {
    {
      std::lock_guard lock(mu_);
      writing_ = false;
    }
    finish(s);
    return;
  }
  std::unique_lock lock(mu_);
  if (finishing_) {
    writing_ = false;
    return;
  }
  const v1::Frame& f = message.frame();
  std::size_t payload_bytes = f.payload().size();
  for (const std::string& part : f.payload_parts()) payload_bytes += part.size();
  service_.metrics().observe_encode(kind == v1::Frame::KIND_KEYFRAME      ? "keyframe"
                                    : kind == v1::Frame::KIND_DELTA_DENSE ? "delta_dense"
                                                                          : "delta_sparse",
                                    f.stats().encode_ms() / 1000.0, payload_bytes);
  unacked_.push_back(Sent{f.frame_id(), std::make_shared<const GridState>(state->q), f.checksum(),
                          Clock::now(), state->update_received, state->answers_update});
  counters_.bytes += payload_bytes;
  (kind == v1::Frame::KIND_KEYFRAME      ? counters_.keyframes
   : kind == v1::Frame::KIND_DELTA_DENSE ? counters_.dense
                                         : counters_.sparse)++;
  out_ = std::move(message);
  reactor_->StartWrite(&out_);
}

Status EditStream::encode(const SolvedState& state, const Bases& bases, v1::EditResponse& out,
                          v1::Frame::Kind* kind) {
  const auto start = Clock::now();
  const int n = static_cast<int>(state.q.size() / 3);
  v1::Frame* frame = out.mutable_frame();
  frame->set_codec(codec_);
  if (codec_ == v1::CODEC_RAW_FLOAT32) {
    // Raw clients get absolute float positions in every frame.
    std::string payload(static_cast<std::size_t>(n) * 12, '\0');
    float* f = reinterpret_cast<float*>(payload.data());
    const QuantizationGrid& grid = session_->grid();
    for (int i = 0; i < n; ++i) {
      for (int c = 0; c < 3; ++c) {
        f[3 * i + c] = static_cast<float>(grid.origin[c] +
                                          grid.step * state.q[static_cast<std::size_t>(3 * i + c)]);
      }
    }
    frame->set_payload(std::move(payload));
    *kind = v1::Frame::KIND_KEYFRAME;
  } else if (!bases.base) {
    DracoFrameOptions o;
    const int parts = parts_for(static_cast<std::size_t>(n));
    WorkerPool* pool = codec_pool(parts);
    if (predict_difference_ < 0) {
      // First keyframe: pick the Draco predictor that suits this mesh's vertex order, on a
      // prefix of the vertices (the order's locality shows there as well as in the whole; two
      // full encodes made the first frame of a stream three times as slow as a keyframe).
      const int sample = std::min(n, kPredictorSample);
      o.predict_difference = true;
      DEFORM_ASSIGN_OR_RETURN(auto with,
                              encode_draco_points_parts(state.q.data(), sample, 1, o, nullptr));
      o.predict_difference = false;
      DEFORM_ASSIGN_OR_RETURN(auto without,
                              encode_draco_points_parts(state.q.data(), sample, 1, o, nullptr));
      predict_difference_ = total_size(with) <= total_size(without) ? 1 : 0;
    }
    {
      o.predict_difference = predict_difference_ == 1;
      DEFORM_ASSIGN_OR_RETURN(auto payload,
                              encode_draco_points_parts(state.q.data(), n, parts, o, pool));
      set_payload(frame, std::move(payload));
    }
    *kind = v1::Frame::KIND_KEYFRAME;
  } else {
    // Delta to the newest acknowledged frame, or to the extrapolation of the two newest
    // (smooth drags move vertices at nearly constant speed), whichever residual is smaller in
    // L1; then coded sparse (changed vertices only) or dense, whichever is smaller.
    const GridState& b = *bases.base;
    GridState dense(state.q.size());
    std::int64_t l1_delta = 0, l1_predicted = 0;
    if (bases.previous) {
      const GridState& p = *bases.previous;
      for (std::size_t k = 0; k < dense.size(); ++k) {
        const std::int32_t d = state.q[k] - b[k];
        l1_delta += std::abs(d);
        l1_predicted += std::abs(d - (b[k] - p[k]));
      }
    }
    const bool predicted = bases.previous && l1_predicted < l1_delta;
    if (predicted) {
      const GridState& p = *bases.previous;
      for (std::size_t k = 0; k < dense.size(); ++k) dense[k] = state.q[k] - (2 * b[k] - p[k]);
      frame->set_prediction_frame_id(bases.previous_id);
    } else {
      for (std::size_t k = 0; k < dense.size(); ++k) dense[k] = state.q[k] - b[k];
    }
    std::size_t changed = 0;
    for (int i = 0; i < n; ++i) {
      const std::size_t k = 3 * static_cast<std::size_t>(i);
      changed += (dense[k] | dense[k + 1] | dense[k + 2]) != 0;
    }
    // The sparse coding only when it can win (at most half the vertices changed).
    std::vector<std::int32_t> ids, values;
    if (changed > 0 && 2 * changed <= static_cast<std::size_t>(n) + 1) {
      ids.reserve(changed);
      values.reserve(3 * changed);
      for (int i = 0; i < n; ++i) {
        const std::size_t k = 3 * static_cast<std::size_t>(i);
        if (dense[k] | dense[k + 1] | dense[k + 2]) {
          ids.push_back(i);
          values.insert(values.end(), {dense[k], dense[k + 1], dense[k + 2]});
        }
      }
    }
    DracoFrameOptions o;
    o.predict_difference = predict_difference_ == 1;
    std::vector<std::string> best;
    *kind = v1::Frame::KIND_DELTA_SPARSE;
    if (!ids.empty() && 2 * ids.size() <= static_cast<std::size_t>(n) + 1) {
      const int parts = parts_for(ids.size());
      DEFORM_ASSIGN_OR_RETURN(best,
                              encode_draco_sparse_parts(ids, values, parts, o, codec_pool(parts)));
    }
    if (5 * changed >= static_cast<std::size_t>(n)) {
      const int parts = parts_for(static_cast<std::size_t>(n));
      DEFORM_ASSIGN_OR_RETURN(
          auto d, encode_draco_points_parts(dense.data(), n, parts, o, codec_pool(parts)));
      if (best.empty() || total_size(d) < total_size(best)) {
        best = std::move(d);
        *kind = v1::Frame::KIND_DELTA_DENSE;
      }
    }
    if (!best.empty()) set_payload(frame, std::move(best));  // none: nothing changed
    frame->set_base_frame_id(bases.base_id);
  }
  frame->set_kind(*kind);
  frame->set_frame_id(session_->next_frame_id());
  frame->set_sequence(state.sequence);
  frame->set_durable_sequence(session_->durable_sequence());
  frame->set_client_time_ns(state.client_time_ns);
  frame->set_checksum(state_checksum(state.q));
  frame->set_vertex_count(static_cast<std::uint32_t>(n));
  frame->set_refinement(state.refinement);
  v1::SolveStats* stats = frame->mutable_stats();
  solve_report_to_proto(state.report, stats);
  stats->set_queue_ms(state.queue_ms);
  if (const std::optional<StepPlan>& sim = state.simulation) {
    stats->set_simulated_seconds(sim->simulated);
    stats->set_simulated_frames(static_cast<std::uint32_t>(sim->frames));
    stats->set_late_ms(sim->late_ms);
    stats->set_frames_late(sim->late);
    stats->set_frames_dropped(sim->dropped);
  }
  stats->set_encode_ms(ms_between(start, Clock::now()));
  return Status::ok();
}

void EditStream::on_ack(std::uint64_t frame_id, std::uint64_t checksum) {
  AckedFrame acked;
  {
    std::lock_guard lock(mu_);
    acked = ack_locked(frame_id, checksum);
  }
  // Lock order is session, then stream: tell the session only after unlocking.
  if (acked.q) session_->set_acked(std::move(acked));
}

AckedFrame EditStream::ack_locked(std::uint64_t frame_id, std::uint64_t checksum) {
  AckedFrame acked;
  auto it = std::find_if(unacked_.begin(), unacked_.end(),
                         [frame_id](const Sent& s) { return s.frame_id == frame_id; });
  if (it == unacked_.end()) return acked;  // a duplicate or stale ack
  if (it->answers_update) {
    service_.metrics().observe_update_to_ack(
        std::chrono::duration<double>(Clock::now() - it->update_received).count());
  }
  if (it->checksum == checksum) {
    previous_ = std::move(base_);
    previous_id_ = base_id_;
    base_ = it->q;
    base_id_ = it->frame_id;
    acked = AckedFrame{it->frame_id, it->q, it->checksum};
  } else {
    ++counters_.checksum_mismatches;
    service_.metrics().count_checksum_mismatch();
    need_keyframe_ = true;
    base_.reset();  // deltas again only against frames acknowledged after the keyframe
    base_id_ = 0;
    previous_.reset();
    previous_id_ = 0;
    spdlog::warn("Edit session={} frame {}: client checksum mismatch; sending a keyframe",
                 session_->id(), frame_id);
  }
  unacked_.erase(unacked_.begin(), it + 1);
  maybe_drain_locked();
  return acked;
}

void EditStream::force_keyframe() {
  std::lock_guard lock(mu_);
  need_keyframe_ = true;
  base_.reset();
  base_id_ = 0;
  previous_.reset();
  previous_id_ = 0;
}

void EditStream::finish(const Status& status) {
  EditReactor* reactor = nullptr;
  {
    std::lock_guard lock(mu_);
    if (finishing_ || reactor_ == nullptr) return;
    finishing_ = true;
    closed_.store(true);
    pending_.reset();
    reactor = reactor_;
  }
  // Outside the lock: Finish may run OnDone inline.
  reactor->Finish(finish_call(service_.metrics(), "Edit", status,
                              session_ ? std::string_view(session_->id()) : std::string_view()));
}

bool EditStream::start_read(v1::EditRequest* request) {
  std::lock_guard lock(mu_);
  if (finishing_ || reactor_ == nullptr) return false;
  reactor_->StartRead(request);
  return true;
}

void EditStream::on_write_done(bool ok) {
  if (!ok) {
    // The client is gone; OnDone follows once the stream is finished.
    finish(cancelled("write failed: the client went away"));
    std::lock_guard lock(mu_);
    writing_ = false;
    return;
  }
  bool frame = false, refinement = false;
  {
    std::lock_guard lock(mu_);
    frame = out_.has_frame();
    refinement = frame && out_.frame().refinement();
    if (frame && !unacked_.empty() && unacked_.back().frame_id == out_.frame().frame_id() &&
        unacked_.back().answers_update) {
      service_.metrics().observe_update_to_frame(
          std::chrono::duration<double>(Clock::now() - unacked_.back().update_received).count());
    }
    writing_ = false;
    maybe_drain_locked();
  }
  if (frame && session_) session_->count_frame_sent(refinement);
}

void EditStream::on_done() {
  {
    std::lock_guard lock(mu_);
    reactor_ = nullptr;
    finishing_ = true;
    closed_.store(true);
    pending_.reset();
  }
  if (session_) session_->detach(this);
}

// ---------------------------------------------------------------------------------------------

EditReactor::EditReactor(DeformationService& service, grpc::CallbackServerContext* context)
    : service_(service),
      context_(context),
      guard_(service.track_call()),
      stream_(std::make_shared<EditStream>(this, service)) {
  stream_->start_read(&request_);
}

void EditReactor::OnReadDone(bool ok) {
  if (!ok) {
    stream_->finish(Status::ok());  // the client closed its side
    return;
  }
  const Status s = guarded([this] { return handle(request_); });
  if (!s.is_ok()) {
    stream_->finish(s);
    return;
  }
  stream_->start_read(&request_);
}

Status EditReactor::handle(const v1::EditRequest& request) {
  if (request.kind_case() != v1::EditRequest::kAttach && !attached_) {
    return failed_precondition("the first message of an Edit stream must be attach");
  }
  switch (request.kind_case()) {
    case v1::EditRequest::kAttach:
      if (attached_) return invalid_argument("attach was sent twice on one stream");
      return handle_attach(request.attach());
    case v1::EditRequest::kUpdate: {
      const v1::HandleUpdate& u = request.update();
      DEFORM_ASSIGN_OR_RETURN(SessionDrive drive, read_drive(u, stream_->session()->method()));
      const BoundingBox& bounds = stream_->session()->target_bounds();
      return stream_->session()->post_update(
          u.sequence(), u.client_time_ns(),
          [&u, &bounds](const GroupSet& groups, const Eigen::MatrixX3d& rest,
                        Eigen::MatrixX3d& targets) {
            return apply_targets(u.targets(), groups, rest, bounds, targets);
          },
          std::move(drive));
    }
    case v1::EditRequest::kAck:
      stream_->on_ack(request.ack().frame_id(), request.ack().checksum());
      return Status::ok();
    case v1::EditRequest::kRequestKeyframe:
      stream_->force_keyframe();
      stream_->session()->request_solve();
      return Status::ok();
    case v1::EditRequest::kSimulation: {
      DEFORM_ASSIGN_OR_RETURN(ClockEvent event, clock_event_from_proto(request.simulation()));
      return stream_->session()->control_simulation(event);
    }
    default:
      return invalid_argument(
          "empty EditRequest: set attach, update, ack, request_keyframe or simulation");
  }
}

Status EditReactor::handle_attach(const v1::Attach& attach) {
  DEFORM_RETURN_IF_ERROR(service_.admit_new_work());
  DEFORM_ASSIGN_OR_RETURN(std::shared_ptr<Session> session,
                          service_.owned_session(*context_, attach.session_id()));
  if (!session->has_groups()) {
    return failed_precondition("session '" + session->id() +
                               "' has no groups; call SetGroups first");
  }
  const v1::Codec codec = attach.codec();
  if (codec != v1::CODEC_UNSPECIFIED && codec != v1::CODEC_DRACO &&
      codec != v1::CODEC_RAW_FLOAT32) {
    return invalid_argument("attach.codec " + std::to_string(codec) + " is not supported");
  }
  if (!std::isfinite(attach.time_scale()) || attach.time_scale() < 0 ||
      attach.time_scale() > kMaxTimeScale) {
    return invalid_argument("attach.time_scale must be between 0 (real time) and " +
                            std::to_string(static_cast<int>(kMaxTimeScale)));
  }
  if ((attach.time_scale() != 0 || attach.paused()) && !session->simulated()) {
    return invalid_argument(
        "attach.time_scale and attach.paused apply to simulated sessions; "
        "method '" +
        session->method() + "' is not driven by time");
  }
  if (attach.iterations() > kMaxIterationsPerCall) {
    return invalid_argument("attach.iterations is too large (at most " +
                            std::to_string(kMaxIterationsPerCall) + ")");
  }
  const bool resumed = stream_->bind(session, codec, attach.accept_parts(),
                                     attach.resume_frame_id(), attach.resume_checksum());

  v1::EditResponse hello;
  v1::Attached* a = hello.mutable_attached();
  a->set_session_id(session->id());
  grid_to_proto(session->grid(), a->mutable_grid());
  a->set_vertex_count(static_cast<std::uint32_t>(session->vertex_count()));
  a->set_codec(codec == v1::CODEC_UNSPECIFIED ? v1::CODEC_DRACO : codec);
  for (const VertexGroup& g : session->groups()) group_to_proto(g, false, a->add_groups());
  a->set_last_sequence(session->stats().last_sequence);
  a->set_resumed(resumed);
  spdlog::debug("Edit attached session={} codec={} resumed={}", session->id(),
                v1::Codec_Name(a->codec()), resumed);
  // The client may act on "attached" (e.g. attach a second stream) before attach() below runs:
  // the ticket taken first keeps the streams' order.
  const std::uint64_t ticket = session->attach_ticket();
  stream_->write_first(std::move(hello));

  DEFORM_ASSIGN_OR_RETURN(std::shared_ptr<EditStream> previous,
                          session->attach(stream_, static_cast<int>(attach.iterations()), ticket,
                                          SimulationStart{attach.time_scale(), attach.paused()}));
  if (previous)
    previous->finish(cancelled("another stream attached to session '" + session->id() + "'"));
  attached_ = true;
  return Status::ok();
}

void EditReactor::OnWriteDone(bool ok) {
  stream_->on_write_done(ok);
}

void EditReactor::OnCancel() {
  stream_->finish(cancelled("the client cancelled the stream"));
}

void EditReactor::OnDone() {
  stream_->on_done();
  delete this;
}

}  // namespace deform::server
