// Playing a scenario's drag on a simulated session (a method driven by "time":
// shape_matching): the session steps by itself once attached; the scenario's frames are sent
// as handle updates at a user's drag rate, and every frame the server streams is recorded for
// a fixed wall time (the drag and the wobble after it). Used by `deformctl simulate`.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "client/client.h"
#include "client/replay.h"
#include "client/scenario.h"

namespace deform::client {

struct SimulateOptions {
  std::string method = "shape_matching";
  MethodOptions options;  ///< e.g. integrator=rk4 (deformctl simulate --integrator)
  double drag_fps = 30;   ///< scenario frames sent per second of wall time
  double duration_s = 0;  ///< wall seconds recorded from the attach; 0 = the drag plus 2 s
  double time_scale = 0;  ///< Attach.time_scale: 0 = real time
  v1::Codec codec = v1::CODEC_DRACO;
  std::string label;
  bool keep_session = false;
};

/// One frame the server streamed.
struct SimulatedFrame {
  double t_ms = 0;           ///< attach -> frame decoded
  double simulated_s = 0;    ///< simulated time after it
  int simulated_frames = 0;  ///< frames of simulated time its step integrated
  double late_ms = 0;        ///< the step's start after its frame was due
  double solve_ms = 0, encode_ms = 0;
  std::size_t bytes = 0;
  std::uint64_t sequence = 0;  ///< newest update included
  double energy = 0;           ///< the goal energy after the step
};

struct SimulateResult {
  std::string session_id;
  int vertex_count = 0;
  v1::CreateSessionResponse created;
  std::vector<SimulatedFrame> frames;
  LatencySummary update_latency;  ///< update sent -> first frame including it decoded
  double wall_s = 0;              ///< attach -> end of recording
  double simulated_s = 0;         ///< at the end (GetSession)
  std::uint64_t simulated_frames = 0, frames_late = 0, frames_dropped = 0;
  std::uint64_t bytes = 0;
  Eigen::MatrixX3d final_positions;  ///< the client's state after the last frame, file order
};

/// Errors: those of the calls; INVALID_ARGUMENT for a scenario driven by a cage or lattice
/// (a simulation moves the mesh's own vertices) or a method not driven by time.
grpc::Status simulate(DeformClient& client, const Scenario& scenario,
                      const SimulateOptions& options, SimulateResult* result);

/// The JSON report: {"scenario","method","options","wall_s","simulated_s","real_time_factor",
/// "frames_received","frames_per_s","frames_late","frames_dropped","update_latency_ms":{...},
/// "step_ms":{...},"bits_per_vertex","frames":[{t_ms,simulated_s,simulated_frames,late_ms,
/// solve_ms,encode_ms,bytes,sequence,energy}...]}.
nlohmann::json simulate_report(const Scenario& scenario, const SimulateOptions& options,
                               const SimulateResult& result);

}  // namespace deform::client
