#include "server/service.h"

#include <malloc.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <new>
#include <span>

#include "io/asset.h"
#include "io/frame_codec.h"
#include "io/mesh_io.h"
#include "mesh/components.h"
#include "mesh/mesh_arrays.h"
#include "mesh/validate.h"
#include "server/auth.h"
#include "server/call_boundary.h"
#include "server/convert.h"
#include "server/draco_sandbox.h"
#include "server/edit_stream.h"
#include "server/redis_store.h"
#include "server/replication.h"
#include "server/snapshot.h"
#include "server/status_map.h"
#include "server/version.h"

namespace deform::server {
namespace {

using CallGuard = DeformationService::CallGuard;

template <class Fn>
grpc::ServerUnaryReactor* finish_now(grpc::CallbackServerContext* context,
                                     DeformationService& service, const char* rpc, Fn&& fn) {
  CallGuard guard = service.track_call();
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  reactor->Finish(finish_call(service.metrics(), rpc, guarded(std::forward<Fn>(fn))));
  return reactor;
}

template <class Fn>
grpc::ServerUnaryReactor* finish_later(grpc::CallbackServerContext* context,
                                       DeformationService& service, ThreadPool& pool,
                                       const char* rpc, Fn fn) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  // std::function needs copyable captures: share the guard.
  auto guard = std::make_shared<CallGuard>(service.track_call());
  Metrics* metrics = &service.metrics();
  pool.submit([reactor, rpc, fn = std::move(fn), guard, metrics]() mutable {
    reactor->Finish(finish_call(*metrics, rpc, guarded(fn)));
  });
  return reactor;
}

void fill_validation(const ValidationReport& r, const std::vector<Repair>& repairs,
                     v1::ValidationSummary* out) {
  out->set_components(static_cast<std::uint32_t>(r.component_count));
  out->set_boundary_loops(static_cast<std::uint32_t>(r.boundary_loop_count));
  out->set_consistently_oriented(r.consistently_oriented);
  if (r.component_count > 1) {
    out->add_warnings(std::to_string(r.component_count) +
                      " connected components: one without a constrained vertex follows the "
                      "nearest constrained one (method option free_components)");
  }
  if (r.boundary_loop_count > 0)
    out->add_warnings(std::to_string(r.boundary_loop_count) + " boundary loops");
  if (!r.consistently_oriented) out->add_warnings("faces are not consistently oriented");
  if (r.unreferenced_vertices.count > 0) {
    out->add_warnings(std::to_string(r.unreferenced_vertices.count) +
                      " unreferenced vertices (in no face) are held at their rest positions");
  }
  for (const Repair& repair : repairs) {
    if (repair.kind == "unreferenced_vertices") continue;  // warned about above
    out->add_warnings(repair.describe());
  }
  for (const Repair& repair : repairs) {
    v1::Repair* p = out->add_repairs();
    p->set_kind(repair.kind);
    p->set_count(static_cast<std::uint32_t>(repair.count));
    for (int id : repair.first) p->add_first_ids(static_cast<std::uint32_t>(id));
    p->set_treatment(repair.treatment);
  }
}

int face_count(const Mesh& m) {
  return std::visit([](const auto& x) { return static_cast<int>(x.F.rows()); }, m);
}
int tet_count(const Mesh& m) {
  const auto* t = std::get_if<TetMesh>(&m);
  return t ? static_cast<int>(t->T.rows()) : 0;
}

// ---------------------------------------------------------------------------------------------

// Cancels an upload that sends nothing for `idle`: checked on the service's timer, which must
// not touch the reactor after it is done (ended() under the watch's lock).
class UploadWatch : public std::enable_shared_from_this<UploadWatch> {
 public:
  UploadWatch(Timer& timer, grpc::CallbackServerContext* context, double idle_s)
      : timer_(timer),
        context_(context),
        idle_(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(idle_s))) {}
  void start() {
    touch();
    arm();
  }
  void touch() { last_ns_.store(Clock::now().time_since_epoch().count()); }
  void ended() {
    std::lock_guard lock(mu_);
    context_ = nullptr;
  }

 private:
  void arm() {
    timer_.after(idle_ / 4 + std::chrono::milliseconds(1), [weak = weak_from_this()] {
      if (auto self = weak.lock()) self->check();
    });
  }
  void check() {
    std::lock_guard lock(mu_);
    if (!context_) return;
    const Clock::time_point last{Clock::duration(last_ns_.load())};
    if (Clock::now() - last >= idle_) {
      spdlog::info("CreateSession: upload idle for {:.1f} s, cancelled",
                   std::chrono::duration<double>(idle_).count());
      context_->TryCancel();
      context_ = nullptr;
      return;
    }
    arm();
  }

  Timer& timer_;
  std::mutex mu_;
  grpc::CallbackServerContext* context_;  // null once the upload ended
  const Clock::duration idle_;
  std::atomic<Clock::rep> last_ns_{0};
};

class CreateSessionReactor final : public grpc::ServerReadReactor<v1::CreateSessionRequest> {
 public:
  CreateSessionReactor(DeformationService& service, grpc::CallbackServerContext* context,
                       v1::CreateSessionResponse* response)
      : service_(service),
        context_(context),
        guard_(service.track_call()),
        response_(response),
        start_(Clock::now()),
        watch_(std::make_shared<UploadWatch>(service.timer(), context,
                                             service.options().limits.upload_idle_s)) {
    watch_->start();
    StartRead(&request_);
  }
  ~CreateSessionReactor() override {
    watch_->ended();
    free_upload();
  }

  void OnReadDone(bool ok) override {
    if (!ok) {  // the upload is complete
      watch_->ended();
      if (!have_header_) {
        done(invalid_argument("CreateSession: the stream ended without a header message"));
        return;
      }
      upload_ms_ = ms_since(start_);
      auto slot = service_.admit_heavy_work();
      if (!slot.is_ok()) {
        done(slot.status());
        return;
      }
      service_.heavy_pool().submit(
          [this, slot = *slot] { done(guarded([this] { return build(); })); });
      return;
    }
    watch_->touch();
    const Status s = guarded([this] { return take(request_); });
    if (!s.is_ok()) {
      watch_->ended();
      done(s);
      return;
    }
    StartRead(&request_);
  }

  void OnCancel() override { cancelled_ = true; }
  void OnDone() override {
    // A session whose creator never got its id (cancelled, past its deadline, or cut off by the
    // shutdown while the answer was on its way) must not exist.
    if (!created_id_.empty() && context_->IsCancelled()) service_.discard_session(created_id_);
    delete this;
  }

 private:
  void done(const Status& s) {
    if (!s.is_ok()) free_upload();
    Finish(finish_call(service_.metrics(), "CreateSession", s));
  }

  // Frees the upload's buffers and gives their bytes back to the budget; after a large refused
  // upload the allocator returns the memory to the system too.
  void free_upload() {
    std::lock_guard lock(upload_mu_);
    const bool large = reserved_ > (std::size_t{16} << 20);
    free_upload_locked();
    if (large) malloc_trim(0);
  }
  // Holds upload_mu_.
  void free_upload_locked() {
    mesh_ = Upload{};
    inputs_.clear();
    service_.release_bytes(reserved_);
    reserved_ = 0;
  }

  Status take(const v1::CreateSessionRequest& r) {
    // gRPC runs successive callbacks of a reactor one at a time but possibly on different
    // threads, ordered inside the library; this uncontended lock makes that order explicit
    // (and visible to ThreadSanitizer) for the upload state that build() reads on the pool.
    std::lock_guard lock(upload_mu_);
    const LimitOptions& limits = service_.options().limits;
    switch (r.part_case()) {
      case v1::CreateSessionRequest::kHeader: {
        if (have_header_) return invalid_argument("CreateSession: header sent twice");
        DEFORM_ASSIGN_OR_RETURN(owner_, service_.caller(*context_));
        DEFORM_RETURN_IF_ERROR(service_.admit_new_work());
        have_header_ = true;
        header_ = r.header();
        DEFORM_RETURN_IF_ERROR(check_create_header(header_, limits));
        mesh_.format = header_.format();
        for (const v1::AuxInput& in : header_.inputs()) inputs_[in.role()].format = in.format();
        DEFORM_RETURN_IF_ERROR(service_.sessions().admit());
        DEFORM_ASSIGN_OR_RETURN(upload_slot_, service_.admit_upload());
        return Status::ok();
      }
      case v1::CreateSessionRequest::kData:
        if (!have_header_)
          return invalid_argument("CreateSession: the first message must be the header");
        return append_data(mesh_, r.data(), "the mesh");
      case v1::CreateSessionRequest::kArrays:
        if (!have_header_)
          return invalid_argument("CreateSession: the first message must be the header");
        return append_arrays(mesh_, r.arrays(), "the mesh");
      case v1::CreateSessionRequest::kAux: {
        if (!have_header_)
          return invalid_argument("CreateSession: the first message must be the header");
        const v1::AuxChunk& a = r.aux();
        auto in = inputs_.find(a.role());
        if (in == inputs_.end()) {
          return invalid_argument("CreateSession: aux chunk for input '" + a.role() +
                                  "', which header.inputs does not declare");
        }
        const std::string what = "auxiliary input '" + a.role() + "'";
        if (!a.data().empty()) DEFORM_RETURN_IF_ERROR(append_data(in->second, a.data(), what));
        if (a.has_arrays()) DEFORM_RETURN_IF_ERROR(append_arrays(in->second, a.arrays(), what));
        return Status::ok();
      }
      default:
        return invalid_argument("CreateSession: empty message (set header, data, arrays or aux)");
    }
  }

  // One upload of the call: the mesh, or an auxiliary input.
  struct Upload {
    v1::MeshFormat format = v1::MESH_FORMAT_UNSPECIFIED;
    std::string data;
    std::vector<double> positions;
    std::vector<std::uint32_t> triangles;
    std::vector<std::uint32_t> tets;
  };

  // Holds upload_mu_.
  Status append_data(Upload& u, const std::string& chunk, const std::string& what) {
    if (u.format == v1::MESH_FORMAT_ARRAYS) {
      return invalid_argument("CreateSession: data chunks sent for " + what +
                              ", whose format is MESH_FORMAT_ARRAYS; send arrays");
    }
    DEFORM_RETURN_IF_ERROR(count_received(chunk.size()));
    DEFORM_RETURN_IF_ERROR(make_room(u.data, chunk.size()));
    u.data.append(chunk);
    return Status::ok();
  }

  // Holds upload_mu_.
  Status append_arrays(Upload& u, const v1::MeshArrays& a, const std::string& what) {
    if (u.format != v1::MESH_FORMAT_ARRAYS) {
      return invalid_argument("CreateSession: arrays chunks sent for " + what +
                              ", whose format is not MESH_FORMAT_ARRAYS");
    }
    DEFORM_RETURN_IF_ERROR(
        count_received(8 * static_cast<std::size_t>(a.positions_size()) +
                       4 * static_cast<std::size_t>(a.triangles_size() + a.tetrahedra_size())));
    DEFORM_RETURN_IF_ERROR(make_room(u.positions, static_cast<std::size_t>(a.positions_size())));
    DEFORM_RETURN_IF_ERROR(make_room(u.triangles, static_cast<std::size_t>(a.triangles_size())));
    DEFORM_RETURN_IF_ERROR(make_room(u.tets, static_cast<std::size_t>(a.tetrahedra_size())));
    u.positions.insert(u.positions.end(), a.positions().begin(), a.positions().end());
    u.triangles.insert(u.triangles.end(), a.triangles().begin(), a.triangles().end());
    u.tets.insert(u.tets.end(), a.tetrahedra().begin(), a.tetrahedra().end());
    return Status::ok();
  }

  // Every upload of the call counts towards max_upload_bytes.
  Status count_received(std::size_t bytes) {
    received_ += bytes;
    return received_ > service_.options().limits.max_upload_bytes ? upload_too_large()
                                                                  : Status::ok();
  }

  // Counts `bytes` more of this upload's buffers against the memory budget. Holds upload_mu_.
  // Makes room for `add` more elements in a buffer of the upload, counting what the buffer
  // allocates (its capacity, grown by half at a time) against the memory budget. Holds
  // upload_mu_.
  template <class Buffer>
  Status make_room(Buffer& buffer, std::size_t add) {
    const std::size_t need = buffer.size() + add;
    if (need <= buffer.capacity()) return Status::ok();
    const std::size_t capacity = std::max(need, buffer.capacity() + buffer.capacity() / 2);
    const std::size_t bytes = (capacity - buffer.capacity()) * sizeof(typename Buffer::value_type);
    DEFORM_RETURN_IF_ERROR(service_.reserve_bytes(bytes));
    reserved_ += bytes;
    buffer.reserve(capacity);
    return Status::ok();
  }

  Status upload_too_large() const {
    return resource_exhausted("CreateSession: upload exceeds the limit of " +
                              std::to_string(service_.options().limits.max_upload_bytes) +
                              " bytes");
  }

  Status build() {
    std::lock_guard lock(upload_mu_);
    SessionSpec spec;
    spec.format = header_.format();
    spec.bytes = mesh_.data;
    spec.positions = mesh_.positions;
    spec.triangles = mesh_.triangles;
    spec.tetrahedra = mesh_.tets;
    for (const auto& [role, u] : inputs_) {
      spec.inputs.push_back(AuxSpec{role, u.format, u.data, u.positions, u.triangles, u.tets});
    }
    DEFORM_ASSIGN_OR_RETURN(spec.lattice,
                            lattice_from_proto(header_.has_lattice(), header_.lattice()));
    DEFORM_ASSIGN_OR_RETURN(spec.markers, markers_from_proto(header_.markers()));
    spec.method = header_.method();
    spec.options = options_from_proto(header_.options());
    spec.label = header_.label();
    spec.quantization = header_.quantization();
    spec.strict = header_.strict();
    spec.owner = owner_;
    DEFORM_ASSIGN_OR_RETURN(spec.proposed_id, proposed_session_id(header_.session_id()));
    DEFORM_ASSIGN_OR_RETURN(spec.groups, groups_from_proto(header_.groups()));
    DEFORM_ASSIGN_OR_RETURN(BuiltSession built, service_.build_session(spec, &cancelled_));
    free_upload_locked();
    const std::shared_ptr<Session>& session = built.session;
    Status saved = service_.persist_mesh(*session, spec.markers);
    if (saved.is_ok() && !spec.groups.empty()) saved = service_.persist_state(*session, false);
    if (saved.is_ok() && cancelled_.load()) {
      saved = deform::cancelled("CreateSession was cancelled by the client");
    }
    if (!saved.is_ok()) {
      service_.discard_session(session->id());
      return saved;
    }
    created_id_ = session->id();

    v1::Timings* t = response_->mutable_timings();
    t->set_factorize_ms(built.factorize_ms);
    response_->set_session_id(session->id());
    response_->set_vertex_count(static_cast<std::uint32_t>(session->vertex_count()));
    response_->set_face_count(static_cast<std::uint32_t>(face_count(session->rest())));
    response_->set_tet_count(static_cast<std::uint32_t>(tet_count(session->rest())));
    bounding_box_to_proto(session->bounds(), response_->mutable_bounding_box());
    t->set_parse_ms(built.parse_ms);
    t->set_validate_ms(built.validate_ms);
    t->set_precompute_ms(built.precompute_ms);
    t->set_upload_ms(upload_ms_);
    response_->set_method(session->method());
    options_to_proto(session->options(), response_->mutable_options());
    fill_validation(built.report, built.repairs, response_->mutable_validation());
    grid_to_proto(session->grid(), response_->mutable_grid());
    controls_to_proto(session->model(), session->control_rest(), session->lattice(), true,
                      response_->mutable_controls());
    response_->set_memory_bytes(session->memory_bytes());
    spdlog::info(
        "session {} created: {} vertices, method {}, parse {:.1f} ms, precompute {:.1f} ms",
        session->id(), session->vertex_count(), session->method(), built.parse_ms,
        built.precompute_ms);
    return Status::ok();
  }

  DeformationService& service_;
  grpc::CallbackServerContext* context_;
  CallGuard guard_;
  std::string owner_;
  v1::CreateSessionResponse* response_;
  v1::CreateSessionRequest request_;
  v1::CreateSessionHeader header_;
  bool have_header_ = false;
  std::atomic<bool> cancelled_{false};
  std::size_t received_ = 0;
  std::mutex upload_mu_;  // guards the upload state below (take() and build())
  Upload mesh_;
  std::map<std::string, Upload> inputs_;  // auxiliary inputs by role, as the header declares
  Clock::time_point start_;
  double upload_ms_ = 0;
  std::string created_id_;  // set once the session exists and its snapshot is written
  std::shared_ptr<UploadWatch> watch_;
  std::shared_ptr<DeformationService::CallGuard> upload_slot_;  // counts this open upload
  std::size_t reserved_ = 0;  // upload buffer bytes counted against the memory budget
};

// Gives a restored simulated session the body and clock of its snapshot.
Status restore_simulation(const snap::SimulationState& wire, Session& session) {
  const int n = session.vertex_count();
  if (wire.positions_size() != 3 * n || wire.velocities_size() != 3 * n) {
    return invalid_argument("the snapshot's simulation has " +
                            std::to_string(wire.positions_size()) + " coordinates for " +
                            std::to_string(n) + " vertices");
  }
  auto body = std::make_shared<SimulationFrame>();
  body->X.resize(n, 3);
  body->V.resize(n, 3);
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < 3; ++c) {
      body->X(r, c) = wire.positions(3 * r + c);
      body->V(r, c) = wire.velocities(3 * r + c);
    }
  }
  const std::optional<SimulationInfo> clock = session.simulation();
  body->time = clock ? static_cast<double>(wire.frames()) * clock->frame_seconds : 0;
  return session.restore_simulation(std::move(body), wire.frames(), wire.paused());
}

}  // namespace

// ---------------------------------------------------------------------------------------------

namespace {
std::size_t default_memory_budget() {
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
  if (pages <= 0 || page <= 0) return std::size_t{8} << 30;
  return static_cast<std::size_t>(0.6 * static_cast<double>(pages) * static_cast<double>(page));
}
}  // namespace

DeformationService::DeformationService(const ServerOptions& options, bool tokens_required)
    : options_(options),
      tokens_required_(tokens_required),
      memory_budget_(options.limits.max_memory_bytes ? options.limits.max_memory_bytes
                                                     : default_memory_budget()),
      sessions_(options.limits.max_sessions,
                SessionContext{solver_pool_, solver_threads_, timer_, metrics_, options.stream,
                               [this](std::size_t bytes) {
                                 return admit_memory(bytes, "refactorizing the session");
                               },
                               /*keep_simulation=*/!options.data_dir.empty()}),
      solver_pool_(options.solver_threads ? options.solver_threads
                                          : std::max(1u, std::thread::hardware_concurrency()),
                   "solver"),
      heavy_pool_(std::max<std::size_t>(1, options.limits.max_concurrent_factorizations),
                  "precompute"),
      snapshot_pool_(1, "snapshot") {
  metrics_.set_session_counter([this] {
    std::map<std::string, double> by_state{{"ready", 0}, {"factorized", 0}, {"editing", 0}};
    for (const auto& s : sessions_.list()) {
      by_state[s->editing() ? "editing" : (s->has_groups() ? "factorized" : "ready")] += 1;
    }
    return by_state;
  });
  schedule_reaper();
}

Status DeformationService::admit_memory(std::size_t extra, const char* what) const {
  const std::size_t used = sessions_.memory_bytes() + reserved_bytes_.load();
  if (used + extra <= memory_budget_) return Status::ok();
  char buf[384];
  std::snprintf(buf, sizeof buf,
                "%s needs %.1f MiB but the sessions, uploads and builds already hold %.1f MiB of "
                "the server's %.1f MiB "
                "budget; close "
                "sessions or raise --max-memory-bytes",
                what, static_cast<double>(extra) / (1 << 20), static_cast<double>(used) / (1 << 20),
                static_cast<double>(memory_budget_) / (1 << 20));
  return resource_exhausted(buf);
}

Status DeformationService::Reservation::add(std::size_t bytes, const char* what) {
  DEFORM_RETURN_IF_ERROR(service_.reserve_bytes(bytes, what));
  bytes_ += bytes;
  return Status::ok();
}

void DeformationService::Reservation::release() {
  service_.release_bytes(bytes_);
  bytes_ = 0;
}

Result<std::shared_ptr<DeformationService::CallGuard>> DeformationService::admit_upload() {
  const int limit = static_cast<int>(options_.limits.max_concurrent_uploads);
  if (uploads_.load() >= limit) {
    return resource_exhausted(std::to_string(uploads_.load()) + " uploads are open (at most " +
                              std::to_string(limit) + "); retry later");
  }
  return std::make_shared<CallGuard>(&uploads_);
}

Status DeformationService::reserve_bytes(std::size_t bytes, const char* what) {
  // Checked and added under one lock, so that concurrent builds cannot all pass one check.
  std::lock_guard lock(reserve_mu_);
  DEFORM_RETURN_IF_ERROR(admit_memory(bytes, what));
  reserved_bytes_ += bytes;
  return Status::ok();
}

void DeformationService::release_bytes(std::size_t bytes) {
  reserved_bytes_ -= bytes;
}

Result<std::shared_ptr<DeformationService::CallGuard>> DeformationService::admit_heavy_work() {
  const int limit = static_cast<int>(options_.limits.max_concurrent_factorizations +
                                     options_.limits.max_queued_factorizations);
  if (heavy_inflight_.load() >= limit) {
    return resource_exhausted(
        std::to_string(heavy_inflight_.load()) +
        " mesh precomputations or factorizations are running or waiting (at most " +
        std::to_string(limit) + "); retry later");
  }
  return std::make_shared<CallGuard>(&heavy_inflight_);
}

void DeformationService::schedule_reaper() {
  const double shortest =
      std::min(options_.limits.factorization_ttl_s, options_.limits.session_ttl_s);
  const auto period =
      std::chrono::milliseconds(std::clamp<long>(static_cast<long>(shortest * 250), 50, 5000));
  timer_.after(period, [this] {
    heavy_pool_.submit([this] {
      reap();
      schedule_reaper();
    });
  });
}

void DeformationService::reap() {
  for (const auto& s : sessions_.list()) {
    if (s->editing()) continue;
    const double idle = s->idle_seconds();
    if (idle > options_.limits.session_ttl_s) {
      if (sessions_.close(s->id()).is_ok()) {
        forget(s->id());
        spdlog::info("session {} expired after {:.0f} s idle", s->id(), idle);
      }
    } else if (idle > options_.limits.factorization_ttl_s && s->factorized()) {
      const std::size_t freed = s->release_factorization();
      if (freed > 0) {
        spdlog::info("session {}: factorization released after {:.0f} s idle ({:.1f} MiB)", s->id(),
                     idle, static_cast<double>(freed) / (1 << 20));
      }
    }
  }
}

DeformationService::~DeformationService() {
  timer_.stop();
  if (replication_) replication_->stop();
  replication_.reset();
}

Status DeformationService::admit_new_work() const {
  if (draining_) return unavailable("the server is shutting down and takes no new work");
  if (restoring_) return unavailable("the server is restoring its sessions; retry shortly");
  return Status::ok();
}

Result<BuiltSession> DeformationService::build_session(const SessionSpec& spec,
                                                       const std::atomic<bool>* cancelled,
                                                       bool admit_restored) {
  auto is_cancelled = [cancelled] { return cancelled && cancelled->load(); };
  if (is_cancelled()) return deform::cancelled("CreateSession was cancelled by the client");
  BuiltSession out;
  // The parse and the precomputation hold their estimated memory until the session exists
  // (its own figure counts from then on). Sessions restored from --data-dir were admitted when
  // created; one restored from Redis was admitted by another replica, not by this one.
  Reservation held(*this);
  ReserveMemory reserve = nullptr;
  if (spec.id.empty() || admit_restored) {
    reserve = [&held](std::size_t bytes, const char* what) { return held.add(bytes, what); };
  }
  DEFORM_ASSIGN_OR_RETURN(PreparedSession prepared, prepare_session(spec, options_, reserve));
  ParsedMesh& parsed = prepared.parsed;
  out.parse_ms = parsed.parse_ms;
  out.validate_ms = parsed.validate_ms;
  out.precompute_ms = prepared.precompute_ms;
  if (is_cancelled()) return deform::cancelled("CreateSession was cancelled by the client");

  SessionInit init;
  init.label = spec.label;
  init.method = prepared.method->name;
  init.options = std::move(prepared.options);
  init.rest = std::move(parsed.mesh);
  init.model = std::move(prepared.model);
  init.grid = prepared.grid;
  init.quantization = prepared.quantization;
  init.implicit_fixed = std::move(parsed.unreferenced);
  init.strict = spec.strict || options_.limits.strict_meshes;
  init.owner = spec.owner;
  init.inputs = std::move(prepared.inputs);
  init.lattice = spec.lattice;
  if (!spec.proposed_id.empty() && replication_) {
    // Taken by a session another replica holds or held: its id stays its own.
    DEFORM_ASSIGN_OR_RETURN(const bool taken, replication_->exists(spec.proposed_id));
    if (taken) return already_exists("session id '" + spec.proposed_id + "' is taken");
  }
  DEFORM_ASSIGN_OR_RETURN(
      out.session, sessions_.create(std::move(init), spec.id.empty() ? spec.proposed_id : spec.id));
  held.release();  // the session's own memory counts now; its factorization is admitted below
  // A method not driven by group targets (interpolate, register, transfer) is bound to its
  // groups at once, even to none: its streams need no SetGroups first.
  const auto& drives = prepared.method->drives;
  const bool by_targets = std::find(drives.begin(), drives.end(), "targets") != drives.end();
  if (!spec.groups.empty() || !by_targets) {
    Result<GroupsResult> g = out.session->set_groups(spec.groups, [this](std::size_t bytes) {
      return admit_memory(bytes, "the factorization");
    });
    if (!g.is_ok()) {
      (void)sessions_.close(out.session->id());
      return g.status().with_context("groups");
    }
    out.factorize_ms = g->factorize_ms;
  }
  out.report = std::move(parsed.report);
  out.repairs = std::move(parsed.repairs);
  return out;
}

void DeformationService::discard_session(const std::string& id) {
  if (sessions_.close(id).is_ok())
    spdlog::info("session {} discarded: its creator was not told", id);
  forget(id);
}

Status DeformationService::snapshot_failed(const std::string& session_id, const Status& s) {
  spdlog::error("snapshot of session {} failed: {}", session_id, s.to_string());
  metrics_.count_snapshot_failure();
  ++snapshot_failures_;
  {
    std::lock_guard lock(snapshot_error_mu_);
    last_snapshot_error_ = "session " + session_id + ": " + error_code_name(s.code());
  }
  // The client learns that it failed, not where the server keeps its files.
  return unavailable("the server could not write session '" + session_id +
                     "''s snapshot to its data directory (see the server's log)");
}

snap::SessionMesh session_mesh(const Session& session,
                               const std::vector<std::pair<int, int>>& markers) {
  snap::SessionMesh m;
  m.set_session_id(session.id());
  m.set_label(session.label());
  m.set_method(session.method());
  options_to_proto(session.options(), m.mutable_options());
  m.set_quantization(session.quantization());
  mesh_to_arrays(session.rest(), m.mutable_mesh());
  m.set_strict(session.strict());
  m.set_owner(session.owner());
  m.set_created_unix_ms(session.created_unix_ms());
  for (const auto& [role, mesh] : session.inputs()) {
    snap::AuxMesh* a = m.add_inputs();
    a->set_role(role);
    mesh_to_arrays(mesh, a->mutable_mesh());
  }
  if (session.lattice()) lattice_to_proto(*session.lattice(), m.mutable_lattice());
  markers_to_proto(markers, m.mutable_markers());
  return m;
}

Status DeformationService::persist_mesh(const Session& session,
                                        const std::vector<std::pair<int, int>>& markers) {
  if (!store_ && !replication_) return Status::ok();
  const snap::SessionMesh m = session_mesh(session, markers);
  if (store_) {
    const Status s = store_->write_mesh(m);
    if (!s.is_ok()) return snapshot_failed(session.id(), s);
  }
  if (replication_) {
    const Status s = replication_->add(m, markers);
    if (!s.is_ok()) {
      // The outage itself is logged once, by the store.
      spdlog::debug("session {}: cannot be written to Redis: {}", session.id(), s.message());
      return unavailable("the server could not write session '" + session.id() +
                         "' to its session store (see the server's log)");
    }
  }
  return Status::ok();
}

Status DeformationService::persist_state(Session& session, bool only_if_changed) {
  if (!store_ && !replication_) return Status::ok();
  // Capture and write under the session's store locks (always in this order): a concurrent
  // writer neither shares the temporary file nor puts an older state over this one.
  std::unique_lock<std::recursive_mutex> held, replica_held;
  if (store_) held = store_->lock(session.id());
  if (replication_) replica_held = replication_->lock(session.id());
  std::optional<EditingState> state = session.editing_state(only_if_changed);
  if (!state) return Status::ok();
  snap::SessionState st;
  for (const VertexGroup& g : state->groups) group_to_proto(g, true, st.add_groups());
  st.mutable_targets()->Reserve(static_cast<int>(state->targets.size()));
  for (Eigen::Index r = 0; r < state->targets.rows(); ++r)
    for (int c = 0; c < 3; ++c) st.add_targets(state->targets(r, c));
  st.set_last_sequence(state->last_sequence);
  if (state->drive.kind == Drive::Kind::Parameter) st.set_parameter(state->drive.parameter);
  if (state->drive.kind == Drive::Kind::Pose) {
    const Eigen::MatrixX3d& P = *state->drive.pose;
    auto* xyz = st.mutable_pose()->mutable_xyz();
    xyz->Reserve(static_cast<int>(P.size()));
    for (Eigen::Index r = 0; r < P.rows(); ++r)
      for (int c = 0; c < 3; ++c) xyz->Add(P(r, c));
  }
  if (state->simulation) {
    snap::SimulationState* sim = st.mutable_simulation();
    const SimulationFrame& body = *state->simulation;
    sim->mutable_positions()->Reserve(static_cast<int>(body.X.size()));
    sim->mutable_velocities()->Reserve(static_cast<int>(body.V.size()));
    for (Eigen::Index r = 0; r < body.X.rows(); ++r) {
      for (int c = 0; c < 3; ++c) {
        sim->add_positions(body.X(r, c));
        sim->add_velocities(body.V(r, c));
      }
    }
    sim->set_frames(state->simulation_frames);
    sim->set_paused(state->simulation_paused);
  }
  st.set_saved_unix_ms(std::chrono::duration_cast<std::chrono::milliseconds>(
                           std::chrono::system_clock::now().time_since_epoch())
                           .count());
  Status result = Status::ok();
  if (store_) {
    const Status s = store_->write_state(session.id(), st);
    if (!s.is_ok()) result = snapshot_failed(session.id(), s);
    if (s.is_ok() && !replication_) session.set_durable_sequence(st.last_sequence());
  }
  if (replication_) {
    // A failure is the store's to log (once per outage) and count; the session is rewritten
    // once Redis answers.
    const Status s = replication_->write_state(session.id(), st);
    if (s.is_ok()) session.set_durable_sequence(st.last_sequence());
    if (!s.is_ok() && result.is_ok()) {
      result = s.code() == ErrorCode::Unavailable
                   ? unavailable("the server could not write session '" + session.id() +
                                 "' to its session store (see the server's log)")
                   : s;
    }
  }
  return result;
}

void DeformationService::forget(const std::string& session_id) {
  if (store_) store_->remove(session_id);
  if (replication_) replication_->remove(session_id);
}

void DeformationService::forget_snapshot(const std::string& session_id) {
  if (store_) store_->remove(session_id);
}

Status DeformationService::start_replication(const std::string& replica_id) {
  RedisOptions o;
  o.address = options_.replication.redis;
  o.replica_id = replica_id;
  o.lease_ms = options_.replication.lease_ms;
  DEFORM_ASSIGN_OR_RETURN(std::unique_ptr<RedisStore> store, RedisStore::create(o, &metrics_));
  replication_ = std::make_shared<Replication>(*this, std::move(store));
  replication_->start();
  spdlog::info("replica '{}': sessions in Redis at {}, leases of {} ms", replica_id, o.address,
               o.lease_ms);
  // With --data-dir the snapshots start once its sessions are restored (restore_async).
  if (options_.data_dir.empty()) schedule_snapshots();
  return Status::ok();
}

void DeformationService::release_leases() {
  if (replication_) replication_->release_all();
}

bool DeformationService::persist_all() {
  if (!store_ && !replication_) return true;
  bool ok = true;
  for (const auto& s : sessions_.list()) ok = persist_state(*s, false).is_ok() && ok;
  return ok;
}

void DeformationService::schedule_snapshots() {
  timer_.after(std::chrono::milliseconds(options_.snapshot_interval_ms), [this] {
    snapshot_pool_.submit([this] {
      for (const auto& s : sessions_.list()) (void)persist_state(*s, true);
      schedule_snapshots();
    });
  });
}

Status DeformationService::restore_async(std::function<void()> done) {
  DEFORM_ASSIGN_OR_RETURN(store_, SnapshotStore::open(options_.data_dir));
  restoring_ = true;
  sessions_.set_restoring(true);
  heavy_pool_.submit([this, done = std::move(done)] {
    restore_all();
    sessions_.set_restoring(false);
    restoring_ = false;
    schedule_snapshots();
    done();
  });
  return Status::ok();
}

Result<std::shared_ptr<Session>> DeformationService::restore_session(const LoadedSession& l,
                                                                     bool admit) {
  DEFORM_RETURN_IF_ERROR(l.status);
  std::shared_ptr<Session> restored;
  Status s = guarded([&]() -> Status {
    SessionSpec spec;
    spec.format = v1::MESH_FORMAT_ARRAYS;
    set_arrays(l.mesh.mesh(), spec);
    spec.method = l.mesh.method();
    spec.options = options_from_proto(l.mesh.options());
    spec.label = l.mesh.label();
    spec.quantization = l.mesh.quantization();
    spec.strict = l.mesh.strict();
    spec.owner = l.mesh.owner();
    spec.id = l.session_id;
    for (const snap::AuxMesh& a : l.mesh.inputs()) {
      AuxSpec& in = spec.inputs.emplace_back();
      in.role = a.role();
      in.format = v1::MESH_FORMAT_ARRAYS;
      set_arrays(a.mesh(), in);
    }
    DEFORM_ASSIGN_OR_RETURN(spec.lattice,
                            lattice_from_proto(l.mesh.has_lattice(), l.mesh.lattice()));
    DEFORM_ASSIGN_OR_RETURN(spec.markers, markers_from_proto(l.mesh.markers()));
    if (l.has_state) {
      DEFORM_ASSIGN_OR_RETURN(spec.groups, groups_from_proto(l.state.groups()));
    }
    DEFORM_ASSIGN_OR_RETURN(BuiltSession built, build_session(spec, nullptr, admit));
    restored = built.session;
    if (l.has_state && built.session->has_groups()) {
      const auto& t = l.state.targets();
      Eigen::MatrixX3d targets(t.size() / 3, 3);
      for (int r = 0; r < targets.rows(); ++r)
        for (int c = 0; c < 3; ++c) targets(r, c) = t[3 * r + c];
      DEFORM_ASSIGN_OR_RETURN(SessionDrive drive, read_drive(l.state, spec.method));
      DEFORM_RETURN_IF_ERROR(
          built.session->restore(targets, l.state.last_sequence(), std::move(drive)));
      if (l.state.has_simulation()) {
        DEFORM_RETURN_IF_ERROR(restore_simulation(l.state.simulation(), *built.session));
      }
    }
    return Status::ok();
  });
  if (!s.is_ok()) {
    // A session built but not restored to its state is not kept.
    if (restored) (void)sessions_.close(l.session_id);
    // The server's limits pass; anything else is wrong with what was stored.
    if (s.code() == ErrorCode::ResourceExhausted) return s;
    return data_loss("session '" + l.session_id + "' could not be restored: " + s.message());
  }
  return restored;
}

void DeformationService::restore_all() {
  const auto start = Clock::now();
  int restored = 0, broken = 0;
  int in_redis = 0;
  for (SnapshotStore::Loaded& l : store_->load_all()) {
    if (replication_ && replication_->in_redis(l.session_id)) {
      // Redis has the last word: its copy is as new as this one or newer (another replica
      // held the session since), and is restored from there when asked for.
      forget_snapshot(l.session_id);
      ++in_redis;
      continue;
    }
    Result<std::shared_ptr<Session>> session = restore_session(l);  // l.status when unreadable
    if (session.is_ok()) {
      ++restored;
      if (l.has_state) (*session)->set_durable_sequence(l.state.last_sequence());
      if (replication_) {
        auto markers = markers_from_proto(l.mesh.markers());
        replication_->adopt(*session, markers.is_ok() ? std::move(markers).value()
                                                      : std::vector<std::pair<int, int>>{});
      }
    } else {
      const Status& s = session.status();
      ++broken;
      spdlog::error("{} ({})", s.message(), l.file);
      sessions_.add_broken(l.session_id,
                           s.code() == ErrorCode::DataLoss ? s : data_loss(s.message()));
    }
  }
  spdlog::info("restored {} sessions from {} in {:.0f} ms ({} unreadable, {} left to Redis)",
               restored, store_->dir(), ms_since(start), broken, in_redis);
}

grpc::ServerReadReactor<v1::CreateSessionRequest>* DeformationService::CreateSession(
    grpc::CallbackServerContext* context, v1::CreateSessionResponse* response) {
  return new CreateSessionReactor(*this, context, response);
}

Result<std::string> DeformationService::caller(const grpc::CallbackServerContext& context) const {
  return caller_identity(context, tokens_required_);
}

Result<std::shared_ptr<Session>> DeformationService::owned_session(
    const grpc::CallbackServerContext& context, const std::string& id) {
  DEFORM_ASSIGN_OR_RETURN(std::string who, caller(context));
  Result<std::shared_ptr<Session>> found = sessions_.get(id);
  // A session this replica does not hold may be in Redis: restored here on demand.
  if (!found.is_ok() && found.status().code() == ErrorCode::NotFound && replication_)
    return replication_->miss(id);
  DEFORM_ASSIGN_OR_RETURN(std::shared_ptr<Session> session, std::move(found));
  // Registered by a restore from Redis but not yet at its state.
  if (replication_ && replication_->restoring(id)) return Replication::restoring_status(id);
  DEFORM_RETURN_IF_ERROR(check_owner(id, session->owner(), who));
  return session;
}

grpc::ServerUnaryReactor* DeformationService::SetGroups(grpc::CallbackServerContext* context,
                                                        const v1::SetGroupsRequest* request,
                                                        v1::SetGroupsResponse* response) {
  // Identity and ownership first, admission second: a stranger's call takes no work slot.
  Result<std::shared_ptr<Session>> owned = owned_session(*context, request->session_id());
  if (!owned.is_ok())
    return finish_now(context, *this, "SetGroups", [&] { return owned.status(); });
  auto slot = admit_heavy_work();
  if (!slot.is_ok()) return finish_now(context, *this, "SetGroups", [&] { return slot.status(); });
  return finish_later(
      context, *this, heavy_pool_, "SetGroups",
      [this, request, response, session = *owned, slot = *slot]() -> Status {
        DEFORM_ASSIGN_OR_RETURN(std::vector<VertexGroup> groups,
                                groups_from_proto(request->groups()));
        DEFORM_ASSIGN_OR_RETURN(GroupsResult result,
                                session->set_groups(std::move(groups), [this](std::size_t bytes) {
                                  return admit_memory(bytes, "the factorization");
                                }));
        (void)persist_state(*session, false);  // a failure is logged, counted and in GetServerInfo
        response->set_constrained_vertex_count(static_cast<std::uint32_t>(result.constrained));
        response->set_free_vertex_count(static_cast<std::uint32_t>(result.free));
        response->set_factorize_ms(result.factorize_ms);
        response->set_memory_bytes(session->memory_bytes());
        spdlog::info("session {}: {} groups, {} constrained vertices, factorized in {:.1f} ms",
                     session->id(), request->groups_size(), result.constrained,
                     result.factorize_ms);
        return Status::ok();
      });
}

grpc::ServerBidiReactor<v1::EditRequest, v1::EditResponse>* DeformationService::Edit(
    grpc::CallbackServerContext* context) {
  return new EditReactor(*this, context);
}

grpc::ServerUnaryReactor* DeformationService::Deform(grpc::CallbackServerContext* context,
                                                     const v1::DeformRequest* request,
                                                     v1::DeformResponse* response) {
  // Identity and the request's own checks first, admission second: a stranger's call or a bad
  // request takes no work slot.
  const Status checked = guarded([&]() -> Status {
    DEFORM_RETURN_IF_ERROR(caller(*context).status());
    DEFORM_RETURN_IF_ERROR(admit_new_work());
    if (request->iterations() > kMaxIterationsPerCall) {
      return invalid_argument("iterations is too large (at most " +
                              std::to_string(kMaxIterationsPerCall) + ")");
    }
    return Status::ok();
  });
  if (!checked.is_ok()) return finish_now(context, *this, "Deform", [&] { return checked; });
  auto slot = admit_heavy_work();
  if (!slot.is_ok()) return finish_now(context, *this, "Deform", [&] { return slot.status(); });
  return finish_later(
      context, *this, heavy_pool_, "Deform",
      [this, context, request, response, slot = *slot]() -> Status {
        SessionSpec spec;
        spec.format = request->format();
        spec.bytes = request->mesh();
        set_arrays(request->arrays(), spec);
        spec.method = request->method();
        spec.options = options_from_proto(request->options());
        spec.strict = request->strict();
        for (const v1::AuxFile& a : request->inputs()) {
          AuxSpec& in = spec.inputs.emplace_back();
          in.role = a.role();
          in.format = a.format();
          in.bytes = a.data();
          set_arrays(a.arrays(), in);
        }
        DEFORM_ASSIGN_OR_RETURN(spec.lattice,
                                lattice_from_proto(request->has_lattice(), request->lattice()));
        DEFORM_ASSIGN_OR_RETURN(spec.markers, markers_from_proto(request->markers()));
        // Held for the whole call: a one-shot Deform's model and factorization are nobody's
        // session, so only this reservation counts them.
        Reservation held(*this);
        DEFORM_ASSIGN_OR_RETURN(
            PreparedSession prepared,
            prepare_session(spec, options_,
                            [&held](std::size_t b, const char* w) { return held.add(b, w); }));
        const ParsedMesh& parsed = prepared.parsed;
        DEFORM_ASSIGN_OR_RETURN(std::vector<VertexGroup> wire_groups,
                                groups_from_proto(request->groups()));
        const Eigen::MatrixX3d& rest = positions(parsed.mesh);
        const Model& model = *prepared.model;
        const bool vertices = model.control_kind() == ControlKind::Vertices;
        const Eigen::MatrixX3d& controls = vertices ? rest : *model.control_rest();
        DEFORM_ASSIGN_OR_RETURN(
            GroupSet groups, GroupSet::create(std::move(wire_groups), model.control_count(),
                                              vertices ? parsed.unreferenced : std::vector<int>{}));
        Eigen::MatrixX3d targets = groups.rest_targets(controls);
        const BoundingBox bounds = bounding_box_union(bounding_box(rest), bounding_box(controls));
        DEFORM_RETURN_IF_ERROR(
            apply_targets(request->targets(), groups, controls, bounds, targets));
        const auto start = Clock::now();
        DEFORM_ASSIGN_OR_RETURN(std::unique_ptr<Deformer> deformer,
                                prepared.model->factorize(groups.constrained()));
        const double factorize_ms = ms_since(start);
        Eigen::MatrixX3d X = rest;
        auto state = deformer->make_state();
        DEFORM_ASSIGN_OR_RETURN(const SessionDrive drive,
                                read_drive(*request, prepared.method->name));
        SolveOptions solve_options;
        solve_options.max_iterations = static_cast<int>(request->iterations());
        solve_options.drive = drive.view();
        // The solve ends when the call does: cancelled by the client, past its deadline, or cut
        // off by the server's shutdown.
        solve_options.should_stop = [this, context] {
          return solver_threads_.stopped() || context->IsCancelled() ||
                 std::chrono::system_clock::now() > context->deadline();
        };
        SolverThreads::Lease cores = solver_threads_.acquire();
        solve_options.threads = cores.threads();
        solve_options.pool = cores.pool();
        DEFORM_ASSIGN_OR_RETURN(SolveReport report,
                                deformer->solve(targets, X, solve_options, *state));
        if (report.stop_reason == StopReason::Cancelled) {
          if (solver_threads_.stopped()) return unavailable("the server is shutting down");
          return deform::cancelled("Deform was cancelled or its deadline passed after " +
                                   std::to_string(report.iterations) + " iterations");
        }

        response->mutable_positions()->Resize(static_cast<int>(3 * X.rows()), 0.0);
        double* out = response->mutable_positions()->mutable_data();
        for (Eigen::Index i = 0; i < X.rows(); ++i)
          for (int c = 0; c < 3; ++c) out[3 * i + c] = X(i, c);
        solve_report_to_proto(report, response->mutable_stats());
        v1::Timings* t = response->mutable_timings();
        t->set_parse_ms(parsed.parse_ms);
        t->set_validate_ms(parsed.validate_ms);
        t->set_precompute_ms(prepared.precompute_ms);
        t->set_factorize_ms(factorize_ms);
        if (request->output_format() != v1::MESH_FORMAT_UNSPECIFIED) {
          DEFORM_ASSIGN_OR_RETURN(
              MeshFormat f, mesh_format_from_proto(request->output_format(), "output_format"));
          // An uploaded polygon file is written back as itself with new positions (its
          // polygons; OBJ to OBJ every line but v and vn): io/asset.h. Other uploads (Draco is
          // decoded only in the sandbox) write the triangulation.
          std::string bytes;
          const v1::MeshFormat in = request->format();
          if (in == v1::MESH_FORMAT_OBJ || in == v1::MESH_FORMAT_OFF || in == v1::MESH_FORMAT_PLY) {
            DEFORM_ASSIGN_OR_RETURN(MeshFormat source, mesh_format_from_proto(in, "format"));
            ReadLimits read_limits;  // those the upload was parsed with
            read_limits.max_vertices = options_.limits.max_vertices;
            DEFORM_ASSIGN_OR_RETURN(const MeshAsset asset,
                                    read_mesh_asset(request->mesh(), source, read_limits));
            DEFORM_ASSIGN_OR_RETURN(bytes, write_mesh_asset(asset, X, f));
          } else {
            Mesh deformed = parsed.mesh;
            std::visit([&X](auto& m) { m.V = X; }, deformed);
            DEFORM_ASSIGN_OR_RETURN(bytes, write_mesh(deformed, f));
          }
          response->set_mesh(std::move(bytes));
        }
        return Status::ok();
      });
}

void session_info(const Session& session, v1::SessionInfo* out) {
  out->set_session_id(session.id());
  out->set_label(session.label());
  out->set_method(session.method());
  options_to_proto(session.options(), out->mutable_options());
  const bool groups = session.has_groups();
  out->set_state(session.editing()
                     ? v1::SessionInfo::STATE_EDITING
                     : (groups ? v1::SessionInfo::STATE_FACTORIZED : v1::SessionInfo::STATE_READY));
  out->set_vertex_count(static_cast<std::uint32_t>(session.vertex_count()));
  out->set_face_count(static_cast<std::uint32_t>(face_count(session.rest())));
  out->set_tet_count(static_cast<std::uint32_t>(tet_count(session.rest())));
  bounding_box_to_proto(session.bounds(), out->mutable_bounding_box());
  controls_to_proto(session.model(), session.control_rest(), session.lattice(), false,
                    out->mutable_controls());
  for (const VertexGroup& g : session.groups()) group_to_proto(g, false, out->add_groups());
  const SessionStats stats = session.stats();
  out->set_last_sequence(stats.last_sequence);
  out->set_frames_sent(stats.frames_sent);
  out->set_updates_received(stats.updates_received);
  out->set_updates_dropped(stats.updates_dropped);
  out->set_memory_bytes(session.memory_bytes());
  out->set_idle_seconds(session.idle_seconds());
  grid_to_proto(session.grid(), out->mutable_grid());
  if (const std::optional<SimulationInfo> sim = session.simulation())
    simulation_to_proto(*sim, out->mutable_simulation());
}

grpc::ServerUnaryReactor* DeformationService::GetSession(grpc::CallbackServerContext* context,
                                                         const v1::GetSessionRequest* request,
                                                         v1::SessionInfo* response) {
  return finish_now(context, *this, "GetSession", [&]() -> Status {
    DEFORM_ASSIGN_OR_RETURN(std::shared_ptr<Session> session,
                            owned_session(*context, request->session_id()));
    session->touch();
    session_info(*session, response);
    return Status::ok();
  });
}

grpc::ServerUnaryReactor* DeformationService::ListSessions(
    grpc::CallbackServerContext* context, const v1::ListSessionsRequest* /*request*/,
    v1::ListSessionsResponse* response) {
  return finish_now(context, *this, "ListSessions", [&]() -> Status {
    DEFORM_ASSIGN_OR_RETURN(std::string who, caller(*context));
    for (const auto& s : sessions_.list()) {
      if (s->owner() == who) session_info(*s, response->add_sessions());
    }
    return Status::ok();
  });
}

grpc::ServerUnaryReactor* DeformationService::CloseSession(grpc::CallbackServerContext* context,
                                                           const v1::CloseSessionRequest* request,
                                                           v1::CloseSessionResponse* /*response*/) {
  return finish_now(context, *this, "CloseSession", [&]() -> Status {
    auto session = owned_session(*context, request->session_id());
    // A broken (unrestorable) session may be closed by anyone who can authenticate.
    if (!session.is_ok() && session.status().code() != ErrorCode::DataLoss) return session.status();
    DEFORM_RETURN_IF_ERROR(sessions_.close(request->session_id()));
    forget(request->session_id());
    spdlog::info("session {} closed", request->session_id());
    return Status::ok();
  });
}

grpc::ServerUnaryReactor* DeformationService::ListMethods(grpc::CallbackServerContext* context,
                                                          const v1::ListMethodsRequest* /*request*/,
                                                          v1::ListMethodsResponse* response) {
  return finish_now(context, *this, "ListMethods", [&]() -> Status {
    DEFORM_RETURN_IF_ERROR(caller(*context).status());
    for (const MethodSpec& spec : method_specs()) method_to_proto(spec, response->add_methods());
    return Status::ok();
  });
}

void DeformationService::set_listen_address(const std::string& address) {
  std::lock_guard lock(listen_address_mu_);
  listen_address_ = address;
}

grpc::ServerUnaryReactor* DeformationService::GetServerInfo(
    grpc::CallbackServerContext* context, const v1::GetServerInfoRequest* /*request*/,
    v1::ServerInfo* response) {
  return finish_now(context, *this, "GetServerInfo", [&]() -> Status {
    DEFORM_RETURN_IF_ERROR(caller(*context).status());
    response->set_version(kVersion);
    response->set_draco_version(draco_version());
    response->set_max_message_bytes(options_.limits.max_message_bytes);
    response->set_max_upload_bytes(options_.limits.max_upload_bytes);
    response->set_max_sessions(static_cast<std::uint32_t>(options_.limits.max_sessions));
    response->set_solver_threads(static_cast<std::uint32_t>(solver_pool_.size()));
    response->set_max_vertices(options_.limits.max_vertices);
    response->set_metrics_port(static_cast<std::uint32_t>(metrics_.port()));
    response->set_snapshot_failures(snapshot_failures_.load());
    {
      std::lock_guard lock(snapshot_error_mu_);
      response->set_last_snapshot_error(last_snapshot_error_);
    }
    {
      std::lock_guard lock(listen_address_mu_);
      response->set_listen_address(listen_address_);
    }
    if (metrics_.port() > 0) {
      const std::string& m = options_.metrics_address;
      const std::string host = m.substr(0, m.rfind(':'));
      response->set_metrics_url("http://" + host + ":" + std::to_string(metrics_.port()) +
                                "/metrics");
    }
    response->set_tls(!options_.security.tls_cert.empty());
    response->set_mutual_tls(!options_.security.tls_cert.empty() &&
                             !options_.security.tls_client_ca.empty());
    response->set_auth_required(tokens_required_);
    response->set_data_dir(options_.data_dir);
    response->set_uptime_s(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count());
    response->set_max_memory_bytes(memory_budget_);
    if (replication_) replication_->info(response);
    return Status::ok();
  });
}

}  // namespace deform::server
