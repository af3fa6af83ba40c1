#include "client/client.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include "grpc/health/v1/health.grpc.pb.h"
#include "io/frame_codec.h"
#include "linalg/worker_pool.h"

namespace deform::client {

const char* status_code_name(grpc::StatusCode code) {
  switch (code) {
    case grpc::StatusCode::OK: return "OK";
    case grpc::StatusCode::CANCELLED: return "CANCELLED";
    case grpc::StatusCode::UNKNOWN: return "UNKNOWN";
    case grpc::StatusCode::INVALID_ARGUMENT: return "INVALID_ARGUMENT";
    case grpc::StatusCode::DEADLINE_EXCEEDED: return "DEADLINE_EXCEEDED";
    case grpc::StatusCode::NOT_FOUND: return "NOT_FOUND";
    case grpc::StatusCode::ALREADY_EXISTS: return "ALREADY_EXISTS";
    case grpc::StatusCode::PERMISSION_DENIED: return "PERMISSION_DENIED";
    case grpc::StatusCode::UNAUTHENTICATED: return "UNAUTHENTICATED";
    case grpc::StatusCode::RESOURCE_EXHAUSTED: return "RESOURCE_EXHAUSTED";
    case grpc::StatusCode::FAILED_PRECONDITION: return "FAILED_PRECONDITION";
    case grpc::StatusCode::ABORTED: return "ABORTED";
    case grpc::StatusCode::OUT_OF_RANGE: return "OUT_OF_RANGE";
    case grpc::StatusCode::UNIMPLEMENTED: return "UNIMPLEMENTED";
    case grpc::StatusCode::INTERNAL: return "INTERNAL";
    case grpc::StatusCode::UNAVAILABLE: return "UNAVAILABLE";
    case grpc::StatusCode::DATA_LOSS: return "DATA_LOSS";
    default: return "UNKNOWN";
  }
}

std::string describe(const grpc::Status& status) {
  if (status.ok()) return "OK";
  return std::string(status_code_name(status.error_code())) + ": " + status.error_message();
}

Result<std::vector<std::uint32_t>> parse_id_list(const std::string& text) {
  std::vector<std::uint32_t> ids;
  const auto number = [](std::string_view s, std::uint32_t* v) {
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), *v);
    return ec == std::errc() && end == s.data() + s.size() && !s.empty();
  };
  std::size_t begin = 0;
  while (begin <= text.size()) {
    std::size_t end = text.find(',', begin);
    if (end == std::string::npos) end = text.size();
    const std::string_view item(text.data() + begin, end - begin);
    begin = end + 1;
    if (item.empty()) continue;
    const std::size_t dash = item.find('-');
    std::uint32_t a = 0, b = 0;
    const bool ok = dash == std::string_view::npos
                        ? number(item, &a) && number(item, &b)
                        : number(item.substr(0, dash), &a) && number(item.substr(dash + 1), &b);
    if (!ok || b < a) return invalid_argument("bad id or id range '" + std::string(item) + "'");
    if (b - a > 100'000'000u)
      return invalid_argument("id range '" + std::string(item) + "' is too long");
    for (std::uint64_t v = a; v <= b; ++v) ids.push_back(static_cast<std::uint32_t>(v));
  }
  return ids;
}

v1::MeshFormat mesh_format_from_extension(const std::string& path_or_name) {
  std::string ext = path_or_name;
  const auto dot = ext.rfind('.');
  if (dot != std::string::npos) ext = ext.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  if (ext == "obj") return v1::MESH_FORMAT_OBJ;
  if (ext == "off") return v1::MESH_FORMAT_OFF;
  if (ext == "ply") return v1::MESH_FORMAT_PLY;
  if (ext == "stl") return v1::MESH_FORMAT_STL;
  if (ext == "mesh") return v1::MESH_FORMAT_MEDIT;
  if (ext == "drc") return v1::MESH_FORMAT_DRACO;
  return v1::MESH_FORMAT_UNSPECIFIED;
}

grpc::Status mesh_format_of(const std::string& path, v1::MeshFormat* format) {
  *format = mesh_format_from_extension(path);
  if (*format == v1::MESH_FORMAT_UNSPECIFIED) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        "cannot tell the mesh format of '" + path +
                            "' (use .obj, .off, .ply, .stl, .mesh or .drc)");
  }
  return grpc::Status::OK;
}

grpc::Status load_upload(const std::string& path, MeshUpload* out) {
  if (grpc::Status s = mesh_format_of(path, &out->format); !s.ok()) return s;
  std::ifstream in(path, std::ios::binary);
  if (!in) return grpc::Status(grpc::StatusCode::NOT_FOUND, "cannot open '" + path + "'");
  std::ostringstream ss;
  ss << in.rdbuf();
  out->bytes = ss.str();
  return grpc::Status::OK;
}

MeshUpload upload_from_mesh(const TriangleMesh& mesh) {
  MeshUpload u;
  u.format = v1::MESH_FORMAT_ARRAYS;
  auto* p = u.arrays.mutable_positions();
  p->Reserve(static_cast<int>(mesh.V.size()));
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i)
    for (int c = 0; c < 3; ++c) p->Add(mesh.V(i, c));
  auto* t = u.arrays.mutable_triangles();
  t->Reserve(static_cast<int>(mesh.F.size()));
  for (Eigen::Index i = 0; i < mesh.F.rows(); ++i)
    for (int c = 0; c < 3; ++c) t->Add(static_cast<std::uint32_t>(mesh.F(i, c)));
  return u;
}

// ---------------------------------------------------------------------------------------------

namespace {
std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::shared_ptr<grpc::Channel> make_channel(const ConnectOptions& options) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(
      static_cast<int>(std::min<std::size_t>(options.max_receive_bytes, INT32_MAX)));
  args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, 60'000);
  // The channel's own reconnection backoff (1 s, growing to 2 min by default) would keep
  // failing our retries long after a restarted server is back: retry the connection as often
  // as the calls (Backoff) do.
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 1000);
  std::shared_ptr<grpc::ChannelCredentials> credentials = grpc::InsecureChannelCredentials();
  if (!options.tls_ca.empty() || !options.tls_cert.empty()) {
    grpc::SslCredentialsOptions ssl;
    if (!options.tls_ca.empty()) ssl.pem_root_certs = read_text(options.tls_ca);
    if (!options.tls_cert.empty()) {
      ssl.pem_cert_chain = read_text(options.tls_cert);
      ssl.pem_private_key = read_text(options.tls_key);
    }
    credentials = grpc::SslCredentials(ssl);
    if (!options.tls_server_name.empty()) args.SetSslTargetNameOverride(options.tls_server_name);
  }
  return grpc::CreateCustomChannel(options.address, credentials, args);
}
}  // namespace

DeformClient::DeformClient(const ConnectOptions& options)
    : DeformClient(make_channel(options), options) {}

DeformClient::DeformClient(std::shared_ptr<grpc::Channel> channel, const ConnectOptions& options)
    : options_(options), channel_(std::move(channel)), stub_(v1::Deformation::NewStub(channel_)) {}

void DeformClient::prepare(grpc::ClientContext& context, bool deadline,
                           const std::string& session_id) const {
  if (deadline) context.set_deadline(std::chrono::system_clock::now() + options_.timeout);
  // Metadata rather than CallCredentials: gRPC drops call credentials on insecure channels.
  if (!options_.token.empty()) context.AddMetadata("authorization", "Bearer " + options_.token);
  if (!session_id.empty()) context.AddMetadata("x-deform-session", session_id);
}

std::string random_session_id() {
  thread_local std::mt19937_64 rng(
      std::random_device{}() ^ static_cast<std::uint64_t>(Clock::now().time_since_epoch().count()));
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(rng()));
  return text;
}

bool retryable(const grpc::Status& status) {
  if (status.error_code() != grpc::StatusCode::UNAVAILABLE) return false;
  // A TLS handshake that failed (an untrusted or misnamed certificate, a plain client of a TLS
  // server) fails the same way every time: say so at once.
  std::string m = status.error_message();
  std::transform(m.begin(), m.end(), m.begin(), [](unsigned char c) { return std::tolower(c); });
  return m.find("handshake") == std::string::npos && m.find("ssl") == std::string::npos &&
         m.find("certificate") == std::string::npos;
}

bool retryable_stream(const grpc::Status& status) {
  switch (status.error_code()) {
    case grpc::StatusCode::UNAVAILABLE: return retryable(status);
    case grpc::StatusCode::INTERNAL:
    case grpc::StatusCode::UNKNOWN: {
      // A proxy whose upstream died resets the stream; the server's own INTERNAL errors say
      // something else and are not retried.
      const std::string& m = status.error_message();
      return m.find("RST_STREAM") != std::string::npos ||
             m.find("Stream removed") != std::string::npos ||
             m.find("Received http2 header with status") != std::string::npos ||
             m.find("Socket closed") != std::string::npos;
    }
    default: return false;
  }
}

void DeformClient::await_channel() const {
  channel_->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(1));
}

Backoff::Backoff(std::chrono::milliseconds budget) : deadline_(Clock::now() + budget) {}

bool Backoff::wait() {
  thread_local std::minstd_rand rng(std::random_device{}());
  // Jitter keeps many clients that lost the same replica from retrying in lockstep.
  std::uniform_real_distribution<double> jitter(0.8, 1.2);
  const auto sleep = std::chrono::duration_cast<Clock::duration>(delay_ * jitter(rng));
  if (Clock::now() + sleep > deadline_) return false;
  std::this_thread::sleep_for(sleep);
  delay_ = std::min(delay_ * 2, std::chrono::milliseconds(250));
  return true;
}

namespace {

std::size_t upload_size(const MeshUpload& u) {
  if (u.format != v1::MESH_FORMAT_ARRAYS) return u.bytes.size();
  return 8 * static_cast<std::size_t>(u.arrays.positions_size()) +
         4 * static_cast<std::size_t>(u.arrays.triangles_size() + u.arrays.tetrahedra_size());
}

// Writes one upload in messages of about chunk_bytes; `part(request, arrays)` clears the request
// and returns where its file bytes go (a string; arrays false) or its arrays (arrays true), as
// (data, arrays) with the other one null.
template <class Part>
bool write_upload(grpc::ClientWriter<v1::CreateSessionRequest>& writer, const MeshUpload& u,
                  std::size_t chunk_bytes, Part&& part) {
  v1::CreateSessionRequest request;
  bool ok = true;
  if (u.format != v1::MESH_FORMAT_ARRAYS) {
    for (std::size_t off = 0; ok && off < u.bytes.size(); off += chunk_bytes) {
      part(request, false).first->assign(u.bytes, off, chunk_bytes);
      ok = writer.Write(request);
    }
    return ok;
  }
  // Split the arrays so that every message stays around chunk_bytes.
  const auto& a = u.arrays;
  const int per_doubles = static_cast<int>(std::max<std::size_t>(3, chunk_bytes / 8 / 3 * 3));
  const int per_ids = static_cast<int>(std::max<std::size_t>(12, chunk_bytes / 4 / 12 * 12));
  auto send = [&](const auto& field, int per, auto target) {
    for (int off = 0; ok && off < field.size(); off += per) {
      auto* out = target(part(request, true).second);
      out->Add(field.begin() + off, field.begin() + std::min(field.size(), off + per));
      ok = writer.Write(request);
    }
  };
  send(a.positions(), per_doubles, [](v1::MeshArrays* m) { return m->mutable_positions(); });
  send(a.triangles(), per_ids, [](v1::MeshArrays* m) { return m->mutable_triangles(); });
  send(a.tetrahedra(), per_ids, [](v1::MeshArrays* m) { return m->mutable_tetrahedra(); });
  return ok;
}

}  // namespace

void lattice_to_wire(const LatticeSpec& spec, v1::Lattice* out) {
  out->clear_degree();
  for (int d : spec.degree) out->add_degree(static_cast<std::uint32_t>(d));
  if (spec.box) {
    const auto& [lo, hi] = *spec.box;
    v1::BoundingBox* b = out->mutable_box();
    b->mutable_min()->set_x(lo.x());
    b->mutable_min()->set_y(lo.y());
    b->mutable_min()->set_z(lo.z());
    b->mutable_max()->set_x(hi.x());
    b->mutable_max()->set_y(hi.y());
    b->mutable_max()->set_z(hi.z());
  }
}

grpc::Status DeformClient::create_session(const MeshUpload& mesh,
                                          const v1::CreateSessionHeader& header,
                                          v1::CreateSessionResponse* out, std::size_t chunk_bytes,
                                          const std::vector<AuxUpload>& inputs) {
  // The session's id is proposed here, so that a balancer routes this call where every later
  // call about the session goes (CreateSessionHeader.session_id). A retried upload starts over:
  // a server that was unavailable kept nothing of it.
  // An id another session holds (ALREADY_EXISTS) was never this client's.
  auto taken = [this](const grpc::Status& s, const std::string& id) {
    if (s.error_code() == grpc::StatusCode::ALREADY_EXISTS && options_.on_session)
      options_.on_session(id, false);
  };
  if (!header.session_id().empty()) {
    if (options_.on_session) options_.on_session(header.session_id(), true);
    grpc::Status s =
        retrying([&] { return create_session_once(mesh, header, out, chunk_bytes, inputs); });
    taken(s, header.session_id());
    return s;
  }
  v1::CreateSessionHeader proposed = header;
  for (int attempt = 0;; ++attempt) {
    proposed.set_session_id(random_session_id());
    if (options_.on_session) options_.on_session(proposed.session_id(), true);
    grpc::Status s =
        retrying([&] { return create_session_once(mesh, proposed, out, chunk_bytes, inputs); });
    // Taken (one chance in 2^64 per session held): propose another.
    taken(s, proposed.session_id());
    if (s.error_code() != grpc::StatusCode::ALREADY_EXISTS || attempt == 3) return s;
  }
}

grpc::Status DeformClient::create_session_once(const MeshUpload& mesh,
                                               const v1::CreateSessionHeader& header,
                                               v1::CreateSessionResponse* out,
                                               std::size_t chunk_bytes,
                                               const std::vector<AuxUpload>& inputs) {
  grpc::ClientContext context;
  prepare(context, true, header.session_id());
  auto writer = stub_->CreateSession(&context, out);
  v1::CreateSessionRequest request;
  v1::CreateSessionHeader* h = request.mutable_header();
  *h = header;
  h->set_format(mesh.format);
  h->set_total_bytes(upload_size(mesh));
  for (const AuxUpload& in : inputs) {
    v1::AuxInput* d = h->add_inputs();
    d->set_role(in.role);
    d->set_format(in.upload.format);
    d->set_total_bytes(upload_size(in.upload));
  }
  bool ok = writer->Write(request);
  using Part = std::pair<std::string*, v1::MeshArrays*>;
  ok = ok && write_upload(*writer, mesh, chunk_bytes, [](v1::CreateSessionRequest& r, bool arrays) {
         r.Clear();
         return arrays ? Part{nullptr, r.mutable_arrays()} : Part{r.mutable_data(), nullptr};
       });
  for (const AuxUpload& in : inputs) {
    ok =
        ok &&
        write_upload(
            *writer, in.upload, chunk_bytes, [&in](v1::CreateSessionRequest& r, bool arrays) {
              r.Clear();
              v1::AuxChunk* a = r.mutable_aux();
              a->set_role(in.role);
              return arrays ? Part{nullptr, a->mutable_arrays()} : Part{a->mutable_data(), nullptr};
            });
  }
  writer->WritesDone();
  return writer->Finish();  // a failed Write shows up here with the server's status
}

grpc::Status DeformClient::set_groups(const std::string& session_id,
                                      const std::vector<v1::VertexGroup>& groups,
                                      v1::SetGroupsResponse* out) {
  v1::SetGroupsRequest request;
  request.set_session_id(session_id);
  for (const auto& g : groups) *request.add_groups() = g;
  return retrying([&] {
    grpc::ClientContext context;
    prepare(context, true, session_id);
    return stub_->SetGroups(&context, request, out);
  });
}

grpc::Status DeformClient::get_session(const std::string& session_id, v1::SessionInfo* out) {
  v1::GetSessionRequest request;
  request.set_session_id(session_id);
  return retrying([&] {
    grpc::ClientContext context;
    prepare(context, true, session_id);
    return stub_->GetSession(&context, request, out);
  });
}

grpc::Status DeformClient::list_sessions(v1::ListSessionsResponse* out) {
  return retrying([&] {
    grpc::ClientContext context;
    set_deadline(context);
    return stub_->ListSessions(&context, v1::ListSessionsRequest(), out);
  });
}

grpc::Status DeformClient::close_session(const std::string& session_id) {
  v1::CloseSessionRequest request;
  request.set_session_id(session_id);
  v1::CloseSessionResponse response;
  const grpc::Status s = retrying([&] {
    grpc::ClientContext context;
    prepare(context, true, session_id);
    return stub_->CloseSession(&context, request, &response);
  });
  if (options_.on_session && (s.ok() || s.error_code() == grpc::StatusCode::NOT_FOUND))
    options_.on_session(session_id, false);
  return s;
}

grpc::Status DeformClient::list_methods(v1::ListMethodsResponse* out) {
  return retrying([&] {
    grpc::ClientContext context;
    set_deadline(context);
    return stub_->ListMethods(&context, v1::ListMethodsRequest(), out);
  });
}

grpc::Status DeformClient::server_info(v1::ServerInfo* out) {
  return retrying([&] {
    grpc::ClientContext context;
    set_deadline(context);
    return stub_->GetServerInfo(&context, v1::GetServerInfoRequest(), out);
  });
}

grpc::Status DeformClient::deform(const v1::DeformRequest& request, v1::DeformResponse* out) {
  return retrying([&] {
    grpc::ClientContext context;
    set_deadline(context);
    return stub_->Deform(&context, request, out);
  });
}

grpc::Status DeformClient::health(const std::string& service, bool* serving) {
  grpc::ClientContext context;
  set_deadline(context);
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(service);
  grpc::health::v1::HealthCheckResponse response;
  auto stub = grpc::health::v1::Health::NewStub(channel_);
  grpc::Status s = stub->Check(&context, request, &response);
  *serving = s.ok() && response.status() == grpc::health::v1::HealthCheckResponse::SERVING;
  return s;
}

// ---------------------------------------------------------------------------------------------

grpc::Status EditClient::open(DeformClient& client, const v1::Attach& attach,
                              std::unique_ptr<EditClient>* out, const ResumePoint* resume) {
  std::unique_ptr<EditClient> e(new EditClient());
  e->client_ = &client;
  e->attach_ = attach;
  e->attach_.set_accept_parts(true);  // apply() decodes payload_parts
  // A session moving between replicas (or a replica restarting) answers UNAVAILABLE a while.
  if (grpc::Status s = client.retrying([&] { return e->attach(resume); }); !s.ok()) return s;
  *out = std::move(e);
  return grpc::Status::OK;
}

grpc::Status EditClient::attach(const ResumePoint* resume) {
  stream_.reset();  // a stream refers to its context: drop it first
  context_ = std::make_unique<grpc::ClientContext>();
  // No deadline: streams live as long as the user edits.
  client_->prepare(*context_, /*deadline=*/false, attach_.session_id());
  stream_ = client_->stub().Edit(context_.get());
  ended_.reset();
  v1::EditRequest request;
  *request.mutable_attach() = attach_;
  if (resume && resume->frame_id > 0) {
    request.mutable_attach()->set_resume_frame_id(resume->frame_id);
    request.mutable_attach()->set_resume_checksum(state_checksum(resume->state));
    history_[resume->frame_id] = resume->state;
    state_ = resume->state;
    last_frame_id_ = resume->frame_id;
  }
  if (!stream_->Write(request)) return stream_->Finish();
  v1::EditResponse response;
  if (!stream_->Read(&response)) return stream_->Finish();
  if (!response.has_attached()) {
    context_->TryCancel();
    return grpc::Status(grpc::StatusCode::INTERNAL,
                        "the server did not answer attach with 'attached'");
  }
  attached_ = response.attached();
  grid_.origin = Eigen::Vector3d(attached_.grid().origin().x(), attached_.grid().origin().y(),
                                 attached_.grid().origin().z());
  grid_.step = attached_.grid().step();
  if (!attached_.resumed()) {
    history_.clear();
    state_.assign(3 * static_cast<std::size_t>(attached_.vertex_count()), 0);
  }
  return grpc::Status::OK;
}

bool EditClient::reconnect() {
  Reconnection r;
  r.broke = Clock::now();
  std::lock_guard lock(write_mu_);  // writers wait for the new stream
  r.cause = stream_->Finish();
  ended_ = r.cause;
  if (cancelled_ || writes_done_ || client_->options().retry_for.count() <= 0 ||
      !retryable_stream(r.cause))
    return false;
  Backoff backoff(client_->options().retry_for);
  for (;;) {
    if (!backoff.wait()) return false;
    ++r.attempts;
    client_->await_channel();
    const ResumePoint from = resume_point();
    grpc::Status s = attach(&from);
    if (s.ok()) break;
    ended_ = s;
    if (!retryable_stream(s)) return false;
  }
  // The new stream's session continues from its store's sequence, which may be older than
  // what this stream had acknowledged: send it what it is missing, in order.
  r.resumed_sequence = attached_.last_sequence();
  for (const v1::HandleUpdate& u : kept_) {
    if (u.sequence() <= r.resumed_sequence) continue;
    v1::EditRequest request;
    *request.mutable_update() = u;
    if (!stream_->Write(request)) break;  // the next read() finds the stream broken again
    ++r.updates_resent;
  }
  r.pause_ms = std::chrono::duration<double, std::milli>(Clock::now() - r.broke).count();
  reconnections_.push_back(std::move(r));
  pending_pause_ = true;
  return true;
}

EditClient::~EditClient() {
  if (stream_) context_->TryCancel();
}

bool EditClient::write(const v1::EditRequest& request) {
  std::lock_guard lock(write_mu_);
  if (writes_done_) return false;
  return stream_->Write(request);
}

bool EditClient::send(const v1::HandleUpdate& update) {
  v1::EditRequest request;
  *request.mutable_update() = update;
  std::lock_guard lock(write_mu_);
  if (writes_done_) return false;
  const bool retrying = client_->options().retry_for.count() > 0;
  if (retrying) {
    kept_.push_back(update);
    // Without a store the server reports no durable sequence: keep a bounded window.
    if (kept_.size() > kMaxKeptUpdates) kept_.pop_front();
  }
  // A failed write leaves the update kept: the reader's reconnect() resends it.
  return stream_->Write(request) || retrying;
}

bool EditClient::request_keyframe() {
  v1::EditRequest request;
  request.set_request_keyframe(true);
  return write(request);
}

bool EditClient::control_simulation(v1::SimulationControl::Action action) {
  v1::EditRequest request;
  request.mutable_simulation()->set_action(action);
  return write(request);
}

void EditClient::corrupt_state_for_testing() {
  if (state_.empty()) return;
  state_[0] += 1;
  for (auto& [id, s] : history_) s[0] += 1;
}

ResumePoint EditClient::resume_point() const {
  ResumePoint r;
  r.frame_id = last_frame_id_;
  r.state = state_;
  return r;
}

bool EditClient::read(ReceivedFrame* out) {
  v1::EditResponse response;
  for (;;) {
    if (!stream_->Read(&response)) {
      if (!reconnect()) return false;
      continue;
    }
    if (response.has_frame()) break;
  }
  out->received = Clock::now();
  out->frame = std::move(*response.mutable_frame());
  if (pending_pause_) {
    // The pause a user saw: from the break to the first frame of the new stream.
    pending_pause_ = false;
    Reconnection& r = reconnections_.back();
    r.pause_ms = std::chrono::duration<double, std::milli>(out->received - r.broke).count();
  }
  if (const std::uint64_t durable = out->frame.durable_sequence(); durable > 0) {
    // The server's store holds every update up to `durable`: they need no resending.
    std::lock_guard lock(write_mu_);
    while (!kept_.empty() && kept_.front().sequence() <= durable) kept_.pop_front();
  }

  out->checksum_ok = apply(out->frame);
  out->decoded = Clock::now();
  if (auto_ack_) {
    v1::EditRequest ack;
    ack.mutable_ack()->set_frame_id(out->frame.frame_id());
    ack.mutable_ack()->set_checksum(out->checksum_ok ? out->frame.checksum()
                                                     : ~out->frame.checksum());
    write(ack);
  }
  return true;
}

std::size_t payload_bytes(const v1::Frame& frame) {
  std::size_t n = frame.payload().size();
  for (const std::string& p : frame.payload_parts()) n += p.size();
  return n;
}

bool EditClient::apply(const v1::Frame& frame) {
  const int n = static_cast<int>(attached_.vertex_count());
  if (static_cast<int>(frame.vertex_count()) != n) return false;
  if (frame.kind() != v1::Frame::KIND_KEYFRAME && frame.codec() != v1::CODEC_RAW_FLOAT32) {
    auto base = history_.find(frame.base_frame_id());
    if (base == history_.end()) return false;  // we no longer hold the base: ask for a keyframe
    state_ = base->second;
    if (frame.prediction_frame_id() != 0) {
      auto previous = history_.find(frame.prediction_frame_id());
      if (previous == history_.end()) return false;
      for (std::size_t k = 0; k < state_.size(); ++k)
        state_[k] = 2 * state_[k] - previous->second[k];
    }
  }
  if (frame.codec() == v1::CODEC_RAW_FLOAT32) {
    if (frame.payload().size() != static_cast<std::size_t>(n) * 12) return false;
    std::vector<float> f(static_cast<std::size_t>(3 * n));
    std::memcpy(f.data(), frame.payload().data(), frame.payload().size());
    const double inv = 1.0 / grid_.step;
    for (int i = 0; i < 3 * n; ++i) {
      state_[static_cast<std::size_t>(i)] = static_cast<std::int32_t>(
          std::nearbyint((f[static_cast<std::size_t>(i)] - grid_.origin[i % 3]) * inv));
    }
  } else {
    // One payload, or parts decoded concurrently (Frame.payload_parts).
    std::vector<std::string_view> parts;
    if (frame.payload_parts_size() > 0) {
      for (const std::string& p : frame.payload_parts()) parts.emplace_back(p);
    } else if (!frame.payload().empty()) {
      parts.emplace_back(frame.payload());
    }
    WorkerPool* pool = nullptr;
    if (parts.size() > 1) {
      const int threads = std::min(static_cast<int>(parts.size()), WorkerPool::resolve(0));
      if (!codec_pool_ && threads > 1) codec_pool_ = std::make_unique<WorkerPool>(threads);
      pool = codec_pool_.get();
    }
    switch (frame.kind()) {
      case v1::Frame::KIND_KEYFRAME:
        if (parts.empty() || !decode_draco_points_parts(parts, n, state_, pool).is_ok())
          return false;
        break;
      case v1::Frame::KIND_DELTA_DENSE: {
        if (parts.empty() || !decode_draco_points_parts(parts, n, scratch_values_, pool).is_ok())
          return false;
        for (std::size_t i = 0; i < state_.size(); ++i) state_[i] += scratch_values_[i];
        break;
      }
      case v1::Frame::KIND_DELTA_SPARSE: {
        if (parts.empty()) break;  // nothing changed
        if (!decode_draco_sparse_parts(parts, n, scratch_ids_, scratch_values_, pool).is_ok())
          return false;
        for (std::size_t k = 0; k < scratch_ids_.size(); ++k) {
          const std::size_t v = static_cast<std::size_t>(scratch_ids_[k]);
          for (std::size_t c = 0; c < 3; ++c) state_[3 * v + c] += scratch_values_[3 * k + c];
        }
        break;
      }
      default: return false;
    }
  }
  if (state_checksum(state_) != frame.checksum()) return false;
  last_frame_id_ = frame.frame_id();
  history_[frame.frame_id()] = state_;
  while (history_.size() > 6) history_.erase(history_.begin());
  return true;
}

void EditClient::close_writes() {
  std::lock_guard lock(write_mu_);
  if (!writes_done_) {
    stream_->WritesDone();
    writes_done_ = true;
  }
}

grpc::Status EditClient::finish() {
  close_writes();
  if (!stream_) return ended_.value_or(grpc::Status::OK);
  if (ended_) {  // read() already took the final status
    stream_.reset();
    return *ended_;
  }
  v1::EditResponse response;
  while (stream_->Read(&response)) {
    if (response.has_frame()) apply(response.frame());
  }
  grpc::Status s = stream_->Finish();
  stream_.reset();
  ended_ = s;
  return s;
}

void EditClient::cancel() {
  {
    std::lock_guard lock(write_mu_);
    cancelled_ = true;
  }
  context_->TryCancel();
}

Eigen::MatrixX3d EditClient::positions() const {
  Eigen::MatrixX3d X;
  grid_.dequantize(state_, X);
  return X;
}

}  // namespace deform::client
