// The viewer's link to a deformd: one session for the loaded mesh, its groups, and one Edit
// stream whose frames a reader thread decodes (EditClient: the exact integer state) and
// publishes for the UI thread together with the figures the overlay shows.
//
// Life of a session: create() uploads the mesh without groups (so that a free-form method can
// report its control points before anything is selected); bind() sends the fixed and handle
// groups (SetGroups) and opens the stream, reopening it when the groups change; send() streams
// the handle group's absolute affine target.
#pragma once

#include <atomic>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "client/client.h"
#include "deform/groups.h"

namespace deform::view {

/// The overlay's figures, as of the newest frame.
struct StreamStats {
  std::uint64_t frames = 0;             ///< frames received on this session's streams
  std::uint64_t refinement_frames = 0;  ///< of which the server marked as refinements
  std::uint64_t bytes = 0;              ///< payload bytes received
  double latency_ms = 0;       ///< newest frame answering a new update: update sent -> decoded
  double fps = 0;              ///< frames decoded in the last second
  double bytes_per_frame = 0;  ///< mean payload over the last second's frames
  int iterations = 0;          ///< the newest frame's solve
  double energy = 0;
  bool converged = false;
  bool refinement = false;     ///< the newest frame is a refinement (handles unchanged)
  bool checksum_ok = true;     ///< every frame so far matched the server's checksum
  std::uint64_t sequence = 0;  ///< newest update the frames include
};

class RemoteSession {
 public:
  explicit RemoteSession(const client::ConnectOptions& options);
  /// Ends the stream and closes the session on the server.
  ~RemoteSession();
  RemoteSession(const RemoteSession&) = delete;
  RemoteSession& operator=(const RemoteSession&) = delete;

  client::DeformClient& client() { return client_; }
  grpc::Status list_methods(v1::ListMethodsResponse* out) { return client_.list_methods(out); }

  /// Creates the session (closing any previous one). `header` gives method, options, lattice;
  /// its groups are left empty. Errors: the server's.
  grpc::Status create(const client::MeshUpload& mesh, v1::CreateSessionHeader header,
                      const std::vector<client::AuxUpload>& inputs);
  const v1::CreateSessionResponse& created() const { return created_; }
  bool has_session() const { return !created_.session_id().empty(); }

  /// Sends the groups "fixed" and "handle" (an empty one is left out) and (re)opens the Edit
  /// stream with `iterations` per frame (0 = the method's option). Errors: the server's.
  grpc::Status bind(const std::vector<int>& fixed, const std::vector<int>& handle, int iterations);
  bool streaming() const { return edit_ != nullptr; }
  /// Sends the handle group's target A * rest. Returns false when the stream is broken.
  bool send(const Affine& handle_target);

  /// Frames received that include the newest update sent (all frames before the first send).
  std::uint64_t frames_since_send() const;
  /// The newest decoded positions (file order), when newer than `*version` (then updated).
  bool latest(std::uint64_t* version, Eigen::MatrixX3d* X) const;
  StreamStats stats() const;
  /// Why the stream ended, when it ended on its own ("" while it runs).
  std::string stream_error() const;
  /// Ends the stream (if any) and closes the session.
  void close();

 private:
  void stop_stream();
  void read_frames();

  client::DeformClient client_;
  v1::CreateSessionResponse created_;
  std::unique_ptr<client::EditClient> edit_;
  std::thread reader_;
  std::uint64_t sequence_ = 0;

  mutable std::mutex mu_;  // guards what follows, written by the reader thread
  Eigen::MatrixX3d positions_;
  std::uint64_t version_ = 0;
  StreamStats stats_;
  std::deque<std::pair<client::Clock::time_point, std::size_t>> recent_;  // last second's frames
  std::string stream_error_;
  std::uint64_t last_sent_ = 0;        // sequence of the newest update sent
  std::uint64_t frames_covering_ = 0;  // frames with sequence >= last_sent_
};

}  // namespace deform::view
