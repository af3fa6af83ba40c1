#include "client/simulate.h"

#include <algorithm>
#include <condition_variable>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

namespace deform::client {
namespace {

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

Clock::duration seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

}  // namespace

grpc::Status simulate(DeformClient& client, const Scenario& scenario,
                      const SimulateOptions& options, SimulateResult* result) {
  if (scenario.controls.kind != ControlKind::Vertices) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        "scenario '" + scenario.name +
                            "' moves a cage or lattice; a simulation is dragged by groups of the "
                            "mesh's own vertices");
  }
  if (options.drag_fps <= 0)
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "the drag rate must be positive");
  ScenarioSession session;
  if (grpc::Status s = ScenarioSession::create(
          client, scenario, options.method, options.options,
          options.label.empty() ? "simulate " + scenario.name : options.label, 0,
          options.keep_session, &session);
      !s.ok())
    return s;
  result->created = session.created();
  result->session_id = session.id();
  result->vertex_count = static_cast<int>(result->created.vertex_count());

  v1::SessionInfo info;
  if (grpc::Status s = client.get_session(result->session_id, &info); !s.ok()) return s;
  if (!info.has_simulation()) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        "method '" + info.method() + "' is not simulated (not driven by time)");
  }

  v1::Attach attach;
  attach.set_session_id(result->session_id);
  attach.set_codec(options.codec);
  attach.set_time_scale(options.time_scale);
  std::unique_ptr<EditClient> edit;
  if (grpc::Status s = EditClient::open(client, attach, &edit); !s.ok()) return s;

  const int total = static_cast<int>(scenario.frames.size());
  const double drag_s = total / options.drag_fps;
  const double duration = options.duration_s > 0 ? options.duration_s : drag_s + 2.0;
  const auto start = Clock::now();
  const auto deadline = start + seconds(duration);

  // The drag: scenario frame k at start + k / drag_fps (sequence k + 1). The recording ends at
  // the deadline: the stream is half-closed, the server ends it and the blocked read returns.
  std::vector<Clock::time_point> sent(static_cast<std::size_t>(total));
  std::mutex mu;
  std::condition_variable cv;
  bool done = false;
  std::thread sender([&] {
    for (int k = 0; k < total; ++k) {
      const auto when = start + seconds(k / options.drag_fps);
      {
        std::unique_lock lock(mu);
        if (cv.wait_until(lock, std::min(when, deadline), [&] { return done; })) return;
        if (Clock::now() >= deadline) break;
        sent[static_cast<std::size_t>(k)] = Clock::now();
      }
      if (!edit->send(scenario_update(scenario, k))) return;
    }
    std::unique_lock lock(mu);
    cv.wait_until(lock, deadline, [&] { return done; });
    edit->close_writes();
  });

  std::vector<double> latency;
  std::uint64_t answered = 0;
  ReceivedFrame f;
  while (edit->read(&f)) {
    const v1::SolveStats& st = f.frame.stats();
    SimulatedFrame r;
    r.t_ms = ms_between(start, f.decoded);
    r.simulated_s = st.simulated_seconds();
    r.simulated_frames = static_cast<int>(st.simulated_frames());
    r.late_ms = st.late_ms();
    r.solve_ms = st.solve_ms();
    r.encode_ms = st.encode_ms();
    r.bytes = payload_bytes(f.frame);
    r.sequence = f.frame.sequence();
    r.energy = st.energy();
    result->bytes += r.bytes;
    result->frames.push_back(r);
    // Each update's latency: to the first frame that includes it (or a newer one).
    for (; answered < r.sequence && answered < static_cast<std::uint64_t>(total); ++answered) {
      Clock::time_point t;
      {
        std::lock_guard lock(mu);
        t = sent[answered];
      }
      if (t != Clock::time_point{}) latency.push_back(ms_between(t, f.decoded));
    }
  }
  {
    std::lock_guard lock(mu);
    done = true;
  }
  cv.notify_all();
  sender.join();
  const grpc::Status ended = edit->finish();
  result->wall_s = std::chrono::duration<double>(Clock::now() - start).count();
  result->final_positions = edit->positions();
  result->update_latency = summarize(latency);
  if (!ended.ok() && ended.error_code() != grpc::StatusCode::CANCELLED) return ended;

  if (grpc::Status s = client.get_session(result->session_id, &info); !s.ok()) return s;
  result->simulated_s = info.simulation().simulated_seconds();
  result->simulated_frames = info.simulation().frames();
  result->frames_late = info.simulation().frames_late();
  result->frames_dropped = info.simulation().frames_dropped();
  return grpc::Status::OK;
}

nlohmann::json simulate_report(const Scenario& scenario, const SimulateOptions& options,
                               const SimulateResult& r) {
  using nlohmann::json;
  json frames = json::array();
  std::vector<double> step_ms, late_ms;
  for (const SimulatedFrame& f : r.frames) {
    frames.push_back({{"t_ms", f.t_ms},
                      {"simulated_s", f.simulated_s},
                      {"simulated_frames", f.simulated_frames},
                      {"late_ms", f.late_ms},
                      {"solve_ms", f.solve_ms},
                      {"encode_ms", f.encode_ms},
                      {"bytes", f.bytes},
                      {"sequence", f.sequence},
                      {"energy", f.energy}});
    if (f.simulated_frames > 0) {
      step_ms.push_back(f.solve_ms);
      late_ms.push_back(f.late_ms);
    }
  }
  auto summary = [](const LatencySummary& s) {
    return json{{"p50", s.p50}, {"p90", s.p90}, {"p99", s.p99}, {"max", s.max}, {"mean", s.mean}};
  };
  json opts = json::object();
  for (const auto& [k, v] : r.created.options()) opts[k] = v;
  const double n = static_cast<double>(r.frames.size());
  return {
      {"scenario", scenario.name},
      {"method", r.created.method()},
      {"options", opts},
      {"vertices", r.vertex_count},
      {"drag_fps", options.drag_fps},
      {"time_scale", options.time_scale > 0 ? options.time_scale : 1.0},
      {"wall_s", r.wall_s},
      {"simulated_s", r.simulated_s},
      {"real_time_factor", r.wall_s > 0 ? r.simulated_s / r.wall_s : 0.0},
      {"simulated_frames", r.simulated_frames},
      {"frames_received", r.frames.size()},
      {"frames_per_s", r.wall_s > 0 ? n / r.wall_s : 0.0},
      {"frames_late", r.frames_late},
      {"frames_dropped", r.frames_dropped},
      {"update_latency_ms", summary(r.update_latency)},
      {"step_ms", summary(summarize(step_ms))},
      {"late_ms", summary(summarize(late_ms))},
      {"bits_per_vertex",
       n > 0 && r.vertex_count > 0 ? 8.0 * static_cast<double>(r.bytes) / n / r.vertex_count : 0.0},
      {"frames", frames}};
}

}  // namespace deform::client
