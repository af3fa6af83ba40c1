// Replaying a recorded scenario against a server: upload, groups, then the frames over one
// Edit stream, closed loop (next update when the frame covering the previous one arrived) or
// open loop at a fixed rate. Used by `deformctl replay` and the integration tests.
#pragma once

#include <functional>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "client/client.h"
#include "client/scenario.h"
#include "deform/deformer.h"

namespace deform::client {

struct ReplayOptions {
  std::string method;  ///< empty: the scenario's default (Scenario::default_method)
  MethodOptions options;
  int iterations = 0;  ///< per frame, iterative methods; 0 = the method's option
  double rate = 0;     ///< updates per second (open loop); 0 = closed loop (as fast as answered)
  v1::Codec codec = v1::CODEC_DRACO;
  std::string label;
  bool keep_session = false;  ///< leave the session open at the end
  double quantization = 0;    ///< 0 = the server's default
  /// After the frame answering the last update, keep the stream open this long (seconds) and
  /// record the refinement frames that arrive (ReplayResult::settle); 0 = close at once.
  double settle_s = 0;
  /// The converged energy of the last frame's targets, when known (> 0): the settle summary
  /// then gives each energy's relative excess over it.
  double reference_energy = 0;
};

struct FrameRecord {
  int frame = 0;               ///< scenario frame index (0-based) this record answers
  std::uint64_t sequence = 0;  ///< newest update included
  double latency_ms = 0;       ///< update sent -> frame decoded
  std::size_t bytes = 0;       ///< payload bytes
  std::string kind;            ///< keyframe, delta_dense, delta_sparse
  double solve_ms = 0, encode_ms = 0, queue_ms = 0;  ///< the server's figures
  double local_ms = 0, global_ms = 0;                ///< of solve_ms: rotation fits, linear solves
  double decode_ms = 0;  ///< frame received -> decoded and checked, in this client
  int iterations = 0;
  double energy = 0;
  bool checksum_ok = true;
};

/// A frame that arrived while settling (after the frame answering the last update).
struct SettleRecord {
  double t_ms = 0;  ///< last update sent -> this frame decoded
  double energy = 0;
  int iterations = 0;  ///< of this frame's solve
  bool converged = false;
  bool refinement = false;  ///< marked as a refinement by the server
  double solve_ms = 0;      ///< the server's: this frame's solve, its local and global steps
  double local_ms = 0;
  double global_ms = 0;
  double encode_ms = 0;
};

/// The energy of the newest frame (the last update's answer, or a settle frame) at given times
/// after the last update was sent.
struct SettleSummary {
  double energy_at_250ms = 0, energy_at_1s = 0, final_energy = 0;
  double last_refinement_ms = 0;  ///< when the newest refinement frame arrived (0: none)
  int refinement_frames = 0;
  int refinement_iterations = 0;
  bool converged = false;  ///< the newest frame said its solve converged
};

struct LatencySummary {
  double p50 = 0, p90 = 0, p99 = 0, max = 0, mean = 0;
};
/// Nearest-rank percentiles of a sample (empty -> zeros).
LatencySummary summarize(std::vector<double> values);

struct ReplayResult {
  std::string session_id;
  int vertex_count = 0;
  v1::CreateSessionResponse created;
  std::vector<FrameRecord> frames;
  std::uint64_t frames_received = 0;  ///< every frame, including ones that answered nothing new
  std::uint64_t bytes_received = 0;   ///< payload bytes of every frame
  Eigen::MatrixX3d final_positions;   ///< the client's state after the last frame, file order
  double wall_s = 0;                  ///< the whole replay: upload, precompute, frames
  double stream_s = 0;                ///< first update sent -> last frame decoded
  LatencySummary latency;
  double bits_per_vertex = 0;         ///< mean payload bits per frame / vertex count
  std::uint64_t updates_dropped = 0;  ///< by the server (GetSession at the end)
  /// Frames after the last update's answer, within ReplayOptions::settle_s; final_positions
  /// then include them.
  std::vector<SettleRecord> settle;
  /// Each time the stream broke and was reopened (a replica restarted or failed over).
  std::vector<Reconnection> reconnections;
};

/// The settle figures of a replay (the last update's answer as the frame at its latency).
SettleSummary summarize_settle(const ReplayResult& result);

/// Progress: frames done so far, total.
using ReplayProgress = std::function<void(int done, int total)>;

grpc::Status replay(DeformClient& client, const Scenario& scenario, const ReplayOptions& options,
                    ReplayResult* result, const ReplayProgress& progress = nullptr);

/// The JSON report: {"scenario","method","frames":[...],"latency_ms":{p50,p90,p99,max,mean},
/// "bits_per_vertex",...}; with settling, "settle":[{t_ms,energy,iterations,converged,
/// refinement,solve_ms,local_ms,global_ms,encode_ms}...] and "settle_summary" (SettleSummary; with
/// a reference energy, each energy's relative excess over it too); "reconnections":[{cause,
/// pause_ms,resumed_sequence,updates_resent,attempts}...].
nlohmann::json replay_report(const Scenario& scenario, const ReplayOptions& options,
                             const ReplayResult& result);

/// The HandleUpdate for scenario frame k (sequence k + 1).
v1::HandleUpdate scenario_update(const Scenario& scenario, int k);
/// Scenario groups on the wire.
std::vector<v1::VertexGroup> scenario_groups(const Scenario& scenario);

/// The scenario's control structure for a new session: a lattice into the header, a cage (read
/// from its file) as the auxiliary input "cage"; nothing for a scenario of vertex groups.
/// Errors: NOT_FOUND or INVALID_ARGUMENT reading the cage.
grpc::Status scenario_controls(const Scenario& scenario, v1::CreateSessionHeader* header,
                               std::vector<AuxUpload>* inputs);
/// The same for a one-shot Deform request.
grpc::Status scenario_controls(const Scenario& scenario, v1::DeformRequest* request);
/// Whether `method` (this build's registry; a method it does not know is left to the server)
/// can replay `scenario`: INVALID_ARGUMENT, saying what to use instead, when the scenario's
/// groups index other points than the method's (mesh vertices, a cage's or a lattice's points),
/// or when the method needs an auxiliary input a scenario does not carry (a target, a pose).
grpc::Status check_scenario_method(const Scenario& scenario, const std::string& method);

/// INVALID_ARGUMENT when the session `created` from the scenario's mesh has another vertex count
/// than the scenario's `vertices` check (0: none), naming both; else OK.
grpc::Status check_scenario_vertices(const Scenario& scenario,
                                     const v1::CreateSessionResponse& created);
/// INVALID_ARGUMENT "scenario 'NAME' has no frames" for a scenario without frames (nothing to
/// replay, stream or deform to); else OK.
grpc::Status check_scenario_frames(const Scenario& scenario);
/// The CreateSession header of a scenario's session: its method (`method`, or the scenario's
/// default; check_scenario_method first), options, groups and control structure (into
/// *inputs).
grpc::Status scenario_header(const Scenario& scenario, const std::string& method,
                             const MethodOptions& options, v1::CreateSessionHeader* header,
                             std::vector<AuxUpload>* inputs);
/// A session made from a scenario (its mesh and scenario_header), closed when this goes away
/// unless it is kept.
class ScenarioSession {
 public:
  ScenarioSession() = default;
  ScenarioSession(const ScenarioSession&) = delete;
  ScenarioSession& operator=(const ScenarioSession&) = delete;
  ~ScenarioSession();

  /// Uploads the scenario's mesh (and control structure) and creates the session. Errors:
  /// reading the files, and CreateSession's.
  static grpc::Status create(DeformClient& client, const Scenario& scenario,
                             const std::string& method, const MethodOptions& options,
                             const std::string& label, double quantization, bool keep,
                             ScenarioSession* out);
  const v1::CreateSessionResponse& created() const { return created_; }
  const std::string& id() const { return created_.session_id(); }

 private:
  DeformClient* client_ = nullptr;
  v1::CreateSessionResponse created_;
  bool keep_ = false;
};

/// `method`, or the scenario's default method when it is empty.
std::string scenario_method(const Scenario& scenario, const std::string& method);

}  // namespace deform::client
