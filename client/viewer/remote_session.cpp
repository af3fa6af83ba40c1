#include "client/viewer/remote_session.h"

namespace deform::view {
namespace {

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             client::Clock::now().time_since_epoch())
      .count();
}

void add_group(const char* name, v1::VertexGroup::Role role, const std::vector<int>& ids,
               std::vector<v1::VertexGroup>* out) {
  if (ids.empty()) return;
  v1::VertexGroup g;
  g.set_name(name);
  g.set_role(role);
  for (const int v : ids) g.add_vertices(static_cast<std::uint32_t>(v));
  out->push_back(std::move(g));
}

}  // namespace

RemoteSession::RemoteSession(const client::ConnectOptions& options) : client_(options) {}

RemoteSession::~RemoteSession() {
  close();
}

grpc::Status RemoteSession::create(const client::MeshUpload& mesh, v1::CreateSessionHeader header,
                                   const std::vector<client::AuxUpload>& inputs) {
  close();
  header.clear_groups();
  if (header.label().empty()) header.set_label("deform-view");
  v1::CreateSessionResponse created;
  grpc::Status s = client_.create_session(mesh, header, &created, 1u << 20, inputs);
  if (s.ok()) created_ = std::move(created);
  return s;
}

grpc::Status RemoteSession::bind(const std::vector<int>& fixed, const std::vector<int>& handle,
                                 int iterations) {
  if (!has_session())
    return grpc::Status(grpc::StatusCode::FAILED_PRECONDITION, "no session: load and connect");
  stop_stream();
  std::vector<v1::VertexGroup> groups;
  add_group("fixed", v1::VertexGroup::ROLE_FIXED, fixed, &groups);
  add_group("handle", v1::VertexGroup::ROLE_HANDLE, handle, &groups);
  v1::SetGroupsResponse set;
  if (grpc::Status s = client_.set_groups(created_.session_id(), groups, &set); !s.ok()) return s;
  v1::Attach attach;
  attach.set_session_id(created_.session_id());
  attach.set_codec(v1::CODEC_DRACO);
  attach.set_accept_parts(true);
  attach.set_iterations(static_cast<std::uint32_t>(std::max(0, iterations)));
  if (grpc::Status s = client::EditClient::open(client_, attach, &edit_); !s.ok()) return s;
  {
    std::lock_guard lock(mu_);
    stream_error_.clear();
  }
  reader_ = std::thread([this] { read_frames(); });
  return grpc::Status::OK;
}

bool RemoteSession::send(const Affine& a) {
  if (!edit_) return false;
  v1::HandleUpdate u;
  u.set_sequence(++sequence_);
  {
    std::lock_guard lock(mu_);
    last_sent_ = sequence_;
    frames_covering_ = 0;
  }
  u.set_client_time_ns(now_ns());
  v1::GroupTarget* t = u.add_targets();
  t->set_group("handle");
  for (int i = 0; i < 12; ++i) t->mutable_affine()->add_m(a(i / 4, i % 4));
  return edit_->send(u);
}

void RemoteSession::read_frames() {
  client::ReceivedFrame f;
  std::uint64_t answered = 0;  // newest update sequence seen, for the latency figure
  while (edit_->read(&f)) {
    const Eigen::MatrixX3d X = edit_->positions();
    const std::size_t bytes = client::payload_bytes(f.frame);
    std::lock_guard lock(mu_);
    positions_ = X;
    ++version_;
    StreamStats& s = stats_;
    ++s.frames;
    s.bytes += bytes;
    s.refinement = f.frame.refinement();
    if (s.refinement) ++s.refinement_frames;
    s.iterations = static_cast<int>(f.frame.stats().iterations());
    s.energy = f.frame.stats().energy();
    s.converged = f.frame.stats().converged();
    s.checksum_ok = s.checksum_ok && f.checksum_ok;
    s.sequence = f.frame.sequence();
    if (f.frame.sequence() >= last_sent_) ++frames_covering_;
    if (f.frame.sequence() > answered && f.frame.client_time_ns() > 0) {
      answered = f.frame.sequence();
      const auto decoded_ns =
          std::chrono::duration_cast<std::chrono::nanoseconds>(f.decoded.time_since_epoch())
              .count();
      s.latency_ms = static_cast<double>(decoded_ns - f.frame.client_time_ns()) / 1e6;
    }
    recent_.emplace_back(f.decoded, bytes);
    while (!recent_.empty() && f.decoded - recent_.front().first > std::chrono::seconds(1))
      recent_.pop_front();
    std::size_t sum = 0;
    for (const auto& r : recent_) sum += r.second;
    s.fps = static_cast<double>(recent_.size());
    s.bytes_per_frame = static_cast<double>(sum) / static_cast<double>(recent_.size());
  }
  std::lock_guard lock(mu_);
  stream_error_ = "the Edit stream ended";
}

void RemoteSession::stop_stream() {
  if (!edit_) return;
  edit_->close_writes();
  if (reader_.joinable()) reader_.join();
  const grpc::Status s = edit_->finish();
  edit_.reset();
  std::lock_guard lock(mu_);
  stream_error_ = s.ok() ? "" : client::describe(s);
}

bool RemoteSession::latest(std::uint64_t* version, Eigen::MatrixX3d* X) const {
  std::lock_guard lock(mu_);
  if (version_ == *version) return false;
  *version = version_;
  *X = positions_;
  return true;
}

std::uint64_t RemoteSession::frames_since_send() const {
  std::lock_guard lock(mu_);
  return frames_covering_;
}

StreamStats RemoteSession::stats() const {
  std::lock_guard lock(mu_);
  return stats_;
}

std::string RemoteSession::stream_error() const {
  std::lock_guard lock(mu_);
  return stream_error_;
}

void RemoteSession::close() {
  stop_stream();
  if (has_session()) (void)client_.close_session(created_.session_id());
  created_.Clear();
  std::lock_guard lock(mu_);
  stats_ = {};
  recent_.clear();
}

}  // namespace deform::view
