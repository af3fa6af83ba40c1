// The load and latency tester behind `deformctl load`: N concurrent sessions, each with its
// own Edit stream, replaying a scenario's frames cyclically for a bounded time, closed loop
// (next update when the frame covering the previous one arrived) or open loop (a fixed update
// rate per session). It measures end-to-end latency per update (sent -> covering frame
// decoded), throughput, bytes, dropped updates, errors and its own CPU use.
#pragma once

#include <functional>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "client/client.h"
#include "client/replay.h"
#include "client/scenario.h"

namespace deform::client {

struct LoadOptions {
  int sessions = 4;
  double duration_s = 10;
  double rate = 0;      ///< updates per second per session; 0 = closed loop
  double warmup_s = 1;  ///< measured samples start after this
  std::string method;   ///< empty: the scenario's default (Scenario::default_method)
  MethodOptions options;
  int iterations = 0;  ///< per frame; 0 = the method's option
  v1::Codec codec = v1::CODEC_DRACO;
};

struct LoadResult {
  int sessions = 0;
  int vertices = 0;
  double measured_s = 0;
  std::uint64_t updates_sent = 0;
  std::uint64_t frames = 0;    ///< frames received in the measured window
  std::uint64_t answered = 0;  ///< updates answered by a frame covering them (latency samples)
  std::uint64_t bytes = 0;     ///< payload bytes in the measured window
  std::uint64_t updates_dropped = 0;  ///< superseded on the server (GetSession at the end)
  std::uint64_t checksum_failures = 0;
  std::uint64_t errors = 0;
  std::vector<std::string> error_messages;  ///< the first few
  LatencySummary latency;
  /// Streams that broke and were reopened (a replica restarted or failed over), and the
  /// pauses they cost: from the break to the first frame of the new stream.
  std::uint64_t reconnections = 0;
  LatencySummary reconnection_pause;
  double frames_per_s = 0;  ///< all sessions together
  double bytes_per_frame = 0;
  double bits_per_vertex = 0;
  double client_cpu_percent = 0;  ///< of one core, user + system, over the measured window
  double setup_s = 0;
  /// Simulated sessions (GetSession at the end, summed over the sessions): frames of simulated
  /// time integrated, late and dropped, and the simulated seconds per second of streaming
  /// (warm-up included; 1 = every session kept real time).
  bool simulated = false;
  std::uint64_t simulated_frames = 0, frames_late = 0, frames_dropped = 0;
  double real_time_factor = 0;
};

/// Progress every second: elapsed seconds, frames so far, errors so far.
using LoadProgress =
    std::function<void(double elapsed_s, std::uint64_t frames, std::uint64_t answered,
                       double p50_ms, double p99_ms, std::uint64_t errors)>;

grpc::Status run_load(DeformClient& client, const Scenario& scenario, const LoadOptions& options,
                      LoadResult* result, const LoadProgress& progress = nullptr);

nlohmann::json load_report(const Scenario& scenario, const LoadOptions& options,
                           const LoadResult& result);

}  // namespace deform::client
