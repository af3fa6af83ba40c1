// The client library: a thin, synchronous wrapper over deform.v1 for tools and tests.
// Calls return grpc::Status (the server's code and message, untouched); the Edit stream is
// wrapped by EditClient, which decodes frames into the exact integer state the server holds.
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "common/status.h"
#include "deform/v1/deform.grpc.pb.h"
#include "ffd/controls.h"
#include "linalg/worker_pool.h"
#include "mesh/mesh.h"
#include "stream/quantization.h"

namespace deform::client {

namespace v1 = ::deform::v1;
using Clock = std::chrono::steady_clock;

/// "INVALID_ARGUMENT", "UNAVAILABLE", ...
const char* status_code_name(grpc::StatusCode code);
/// "INVALID_ARGUMENT: face 3 references vertex 9 ..." (or "OK").
std::string describe(const grpc::Status& status);
/// Vertex or control-point ids written as a comma-separated list of ids and inclusive ranges:
/// "1,2,10-20". Errors: InvalidArgument naming the bad item (not a number, a reversed range).
Result<std::vector<std::uint32_t>> parse_id_list(const std::string& text);

struct ConnectOptions {
  std::string address = "127.0.0.1:50051";
  std::chrono::milliseconds timeout{30'000};   ///< deadline of unary calls
  std::size_t max_receive_bytes = 256u << 20;  ///< keyframes of huge meshes can be large
  std::string token;     ///< sent as 'authorization: Bearer TOKEN' on every call
  std::string tls_ca;    ///< PEM file of the CA that signed the server: use TLS
  std::string tls_cert;  ///< PEM client certificate (mutual TLS), with tls_key
  std::string tls_key;
  std::string tls_server_name;  ///< override the name checked in the server's certificate
  /// How long a call keeps retrying UNAVAILABLE (a replica restarting, a session moving to
  /// another replica behind a balancer), with exponential backoff from 50 ms to 0.25 s; an Edit
  /// stream that breaks reconnects, resumes from its newest frame and resends the updates the
  /// server may not hold. 0 = never retry: the first UNAVAILABLE is returned.
  std::chrono::milliseconds retry_for{20'000};
  /// Called when a call meets its first retryable failure and starts retrying (not with
  /// retry_for 0), with that status: a tool tells its user why it waits. Unset: silent.
  std::function<void(const grpc::Status&)> on_retry;
  /// Told of the sessions this client's calls create and close: open = true just before a
  /// CreateSession, with the id it proposes (so a session still being built is known), and
  /// false once a CloseSession ended it. A tool that is interrupted closes what is still open.
  std::function<void(const std::string& session_id, bool open)> on_session;
};

/// 16 random lowercase hexadecimal digits: the session id create_session proposes.
std::string random_session_id();
/// Whether a call's status is worth retrying: the server (or the balancer in front of it) could
/// not take the call now, and the same call may succeed later (UNAVAILABLE, but not a failed
/// TLS handshake).
bool retryable(const grpc::Status& status);
/// Whether a broken Edit stream should be reopened: as retryable(), plus the ways a stream
/// ends when the process or connection behind it goes away (INTERNAL or UNKNOWN with a reset
/// stream). Not CANCELLED: the server cancels a stream that another one replaced, and that
/// client must not take the session back.
bool retryable_stream(const grpc::Status& status);

/// What to upload: a file's bytes (format from its extension) or arrays.
struct MeshUpload {
  v1::MeshFormat format = v1::MESH_FORMAT_UNSPECIFIED;
  std::string bytes;      ///< file content (any format but ARRAYS)
  v1::MeshArrays arrays;  ///< for MESH_FORMAT_ARRAYS
};

/// An auxiliary input of a session (CreateSessionHeader.inputs): its role ("cage") and upload.
struct AuxUpload {
  std::string role;
  MeshUpload upload;
};

/// Reads a mesh file for upload; the format comes from the extension. Errors: NOT_FOUND or
/// INVALID_ARGUMENT (unknown extension).
grpc::Status load_upload(const std::string& path, MeshUpload* out);
/// Raw arrays of an in-memory mesh.
MeshUpload upload_from_mesh(const TriangleMesh& mesh);
/// A lattice (degree, and its box when it has one) as CreateSessionHeader.lattice; the padding
/// is left unset (the server's default) for the caller to set.
void lattice_to_wire(const LatticeSpec& spec, v1::Lattice* out);

/// The wire format of a file extension ("obj", ".ply", ...), or UNSPECIFIED.
v1::MeshFormat mesh_format_from_extension(const std::string& path_or_name);
/// The format of the mesh file `path` from its extension; INVALID_ARGUMENT naming the path and
/// the known extensions when there is none. Commands check their output paths with it before
/// any call, so that a name like out.txt is refused instead of written empty.
grpc::Status mesh_format_of(const std::string& path, v1::MeshFormat* format);

class DeformClient {
 public:
  explicit DeformClient(const ConnectOptions& options);
  /// Uses an existing channel (tests).
  DeformClient(std::shared_ptr<grpc::Channel> channel, const ConnectOptions& options = {});

  /// Uploads the mesh and then each auxiliary input in chunks of `chunk_bytes` (1 MiB
  /// default) and creates a session; the header's format, total_bytes and inputs are filled in,
  /// and its session_id, when empty, with a random proposal (see random_session_id).
  grpc::Status create_session(const MeshUpload& mesh, const v1::CreateSessionHeader& header,
                              v1::CreateSessionResponse* out, std::size_t chunk_bytes = 1u << 20,
                              const std::vector<AuxUpload>& inputs = {});
  grpc::Status set_groups(const std::string& session_id, const std::vector<v1::VertexGroup>& groups,
                          v1::SetGroupsResponse* out);
  grpc::Status get_session(const std::string& session_id, v1::SessionInfo* out);
  grpc::Status list_sessions(v1::ListSessionsResponse* out);
  grpc::Status close_session(const std::string& session_id);
  grpc::Status list_methods(v1::ListMethodsResponse* out);
  grpc::Status server_info(v1::ServerInfo* out);
  grpc::Status deform(const v1::DeformRequest& request, v1::DeformResponse* out);
  /// grpc.health.v1 Check of `service` ("" = the whole server); `serving` tells the answer.
  grpc::Status health(const std::string& service, bool* serving);

  v1::Deformation::Stub& stub() { return *stub_; }
  /// Sets the deadline (unary calls) and the credentials metadata of a call, and the session it
  /// concerns as `x-deform-session` metadata: a balancer in front of replicas routes on it.
  void prepare(grpc::ClientContext& context, bool deadline = true,
               const std::string& session_id = "") const;
  /// Runs `attempt` (one call on a fresh context) until it succeeds, fails with a status that
  /// is not retryable(), or retry_for has passed.
  template <class Attempt>
  grpc::Status retrying(Attempt&& attempt) const;
  /// Before a retry: gives the channel up to a second to (re)connect. A call made while the
  /// channel is in its reconnection backoff fails at once, and the backoff outlasts a quick
  /// restart of the server.
  void await_channel() const;
  const std::shared_ptr<grpc::Channel>& channel() const { return channel_; }
  const ConnectOptions& options() const { return options_; }

 private:
  void set_deadline(grpc::ClientContext& context) const { prepare(context); }
  grpc::Status create_session_once(const MeshUpload& mesh, const v1::CreateSessionHeader& header,
                                   v1::CreateSessionResponse* out, std::size_t chunk_bytes,
                                   const std::vector<AuxUpload>& inputs);

  ConnectOptions options_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Deformation::Stub> stub_;
};

/// A decoded frame, with client-side timing.
struct ReceivedFrame {
  v1::Frame frame;             ///< as received (payload included)
  Clock::time_point received;  ///< when the message arrived
  Clock::time_point decoded;   ///< when the state was updated
  bool checksum_ok = true;
};

/// Where a reconnecting client resumes: its newest acknowledged frame and state.
struct ResumePoint {
  std::uint64_t frame_id = 0;
  GridState state;
};

/// Exponential backoff with jitter over a total time budget.
class Backoff {
 public:
  explicit Backoff(std::chrono::milliseconds budget);
  /// Sleeps before the next attempt; false (without sleeping) when the budget is spent.
  bool wait();

 private:
  Clock::time_point deadline_;
  std::chrono::milliseconds delay_{50};
};

/// One reconnection of an Edit stream: why the stream broke, how long editing paused (from the
/// break to the first frame of the new stream) and what was resent.
struct Reconnection {
  grpc::Status cause;
  Clock::time_point broke;             ///< when the old stream was found broken
  std::uint64_t resumed_sequence = 0;  ///< Attached.last_sequence of the new stream
  int updates_resent = 0;
  int attempts = 0;  ///< attaches tried, the successful one included
  double pause_ms = 0;
};

/// Bytes of a frame's payload (the single buffer or all parts).
std::size_t payload_bytes(const v1::Frame& frame);

/// One Edit stream. Reads and writes may happen on two different threads (one reader; writers
/// are serialized). Every applied frame is acknowledged (which returns flow-control credit to
/// the server), with the checksum of the state the client computed.
class EditClient {
 public:
  /// Opens the stream, attaches and waits for the `attached` answer. With `resume`, the
  /// attach asks to continue from that frame (see Attached.resumed).
  /// Errors: the server's status (NOT_FOUND, FAILED_PRECONDITION...).
  static grpc::Status open(DeformClient& client, const v1::Attach& attach,
                           std::unique_ptr<EditClient>* out, const ResumePoint* resume = nullptr);
  ~EditClient();

  /// Sends an update. Returns false when the stream is broken for good (see finish()). With
  /// retries on, the update is also kept until the server's store holds it
  /// (Frame.durable_sequence), and a broken stream is reopened by the next read(), which
  /// resends the updates the new stream's session does not have.
  bool send(const v1::HandleUpdate& update);
  /// Asks for a keyframe.
  bool request_keyframe();
  /// Simulated sessions: pause, resume, step or reset the clock (an error ends the stream).
  bool control_simulation(v1::SimulationControl::Action action);
  /// Blocks for the next frame, applies it to the state and acknowledges it. Returns false at
  /// the end of the stream (then finish() tells why). A stream that breaks with a
  /// retryable_stream() status is reopened here (see send()) while retry_for allows. A frame that
  /// cannot be decoded or whose checksum does not match sets checksum_ok = false (the server
  /// answers the Ack with a keyframe).
  bool read(ReceivedFrame* out);
  /// Acknowledge frames automatically (default true). Tests turn it off to play a client
  /// that stops reading.
  void set_auto_ack(bool on) { auto_ack_ = on; }
  /// The newest frame applied and acknowledged, for resuming on another stream.
  ResumePoint resume_point() const;
  /// Test hook: flips one coordinate of the state and of its stored copy, as a corrupted
  /// client would; the next delta then fails its checksum.
  void corrupt_state_for_testing();
  /// Half-closes (no more updates) without reading: the server then ends the stream, and a
  /// read() blocked on another thread returns false. Safe to call from a thread other than the
  /// reader's, and more than once.
  void close_writes();
  /// Half-closes (no more updates), drains remaining frames and returns the final status.
  grpc::Status finish();
  /// Cancels the stream.
  void cancel();

  /// Every reconnection so far, oldest first.
  const std::vector<Reconnection>& reconnections() const { return reconnections_; }
  const v1::Attached& attached() const { return attached_; }
  const QuantizationGrid& grid() const { return grid_; }
  /// The integer state after the newest frame.
  const GridState& state() const { return state_; }
  /// The state as positions: origin + step * q.
  Eigen::MatrixX3d positions() const;

 private:
  EditClient() = default;
  /// Opens a stream on a fresh context and attaches (resuming from `resume` if given).
  grpc::Status attach(const ResumePoint* resume);
  /// After the stream ended: reopens it if the end is retryable and the budget allows, and
  /// resends the kept updates past the new session's last sequence. False: the stream is over
  /// (ended_ holds why).
  bool reconnect();
  bool apply(const v1::Frame& frame);
  bool write(const v1::EditRequest& request);

  DeformClient* client_ = nullptr;
  v1::Attach attach_;
  std::unique_ptr<grpc::ClientContext> context_;
  std::optional<grpc::Status> ended_;  // the stream's final status, once known
  bool cancelled_ = false;
  std::deque<v1::HandleUpdate> kept_;  // sent updates the server's store may not hold yet
  static constexpr std::size_t kMaxKeptUpdates = 1u << 16;
  bool pending_pause_ = false;  // the next frame ends a reconnection's pause
  std::vector<Reconnection> reconnections_;
  std::mutex write_mu_;
  bool auto_ack_ = true;
  std::uint64_t last_frame_id_ = 0;
  std::map<std::uint64_t, GridState> history_;  // recent frames' states, for delta bases
  std::unique_ptr<grpc::ClientReaderWriter<v1::EditRequest, v1::EditResponse>> stream_;
  v1::Attached attached_;
  QuantizationGrid grid_;
  GridState state_;
  std::vector<std::int32_t> scratch_ids_, scratch_values_;
  std::unique_ptr<deform::WorkerPool>
      codec_pool_;  // decodes frame parts concurrently; made when needed
  bool writes_done_ = false;
};

template <class Attempt>
grpc::Status DeformClient::retrying(Attempt&& attempt) const {
  Backoff backoff(options_.retry_for);
  for (bool told = false;; told = true) {
    grpc::Status s = attempt();
    if (s.ok() || !retryable(s)) return s;
    if (!told && options_.on_retry && options_.retry_for.count() > 0) options_.on_retry(s);
    if (!backoff.wait()) return s;
    await_channel();
  }
}

}  // namespace deform::client
