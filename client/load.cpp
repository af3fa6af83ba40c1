#include "client/load.h"

#include <sys/resource.h>

#include <atomic>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

namespace deform::client {
namespace {

double seconds(Clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// Everything the workers record, behind one mutex (a few thousand samples a second at most).
struct Shared {
  std::mutex mu;
  std::vector<double> latency_ms;  // measured window
  std::vector<double> recent_ms;   // since the last progress line
  std::uint64_t frames = 0, answered = 0, bytes = 0, sent = 0, checksum_failures = 0, errors = 0;
  std::vector<std::string> messages;
  std::vector<double> pauses_ms;  // every reconnection's pause, all sessions

  void error(const std::string& m) {
    std::lock_guard lock(mu);
    ++errors;
    if (messages.size() < 8) messages.push_back(m);
  }
};

class Worker {
 public:
  Worker(DeformClient& client, const Scenario& scenario, const LoadOptions& options,
         std::string session, Shared& shared, Clock::time_point measure_from,
         Clock::time_point stop_at)
      : client_(client),
        scenario_(scenario),
        options_(options),
        session_(std::move(session)),
        shared_(shared),
        measure_from_(measure_from),
        stop_at_(stop_at) {}

  void run() {
    v1::Attach a;
    a.set_session_id(session_);
    a.set_codec(options_.codec);
    a.set_iterations(static_cast<std::uint32_t>(std::max(0, options_.iterations)));
    if (grpc::Status s = EditClient::open(client_, a, &edit_); !s.ok()) {
      shared_.error("attach " + session_ + ": " + describe(s));
      return;
    }
    if (options_.rate > 0) {
      open_loop();
    } else {
      closed_loop();
    }
    {
      std::lock_guard lock(shared_.mu);
      for (const Reconnection& r : edit_->reconnections()) shared_.pauses_ms.push_back(r.pause_ms);
    }
    const grpc::Status s = edit_->finish();
    if (!s.ok() && s.error_code() != grpc::StatusCode::CANCELLED)
      shared_.error(session_ + ": " + describe(s));
  }

 private:
  v1::HandleUpdate next_update(std::uint64_t seq) const {
    const int k = static_cast<int>((seq - 1) % scenario_.frames.size());
    v1::HandleUpdate u = scenario_update(scenario_, k);
    u.set_sequence(seq);
    return u;
  }

  void record(const ReceivedFrame& f, Clock::time_point sent, bool answers) {
    const bool measured = f.received >= measure_from_;
    std::lock_guard lock(shared_.mu);
    if (!f.checksum_ok) ++shared_.checksum_failures;
    if (!measured) return;
    ++shared_.frames;
    shared_.bytes += payload_bytes(f.frame);
    if (answers) {
      const double ms = std::chrono::duration<double, std::milli>(f.decoded - sent).count();
      ++shared_.answered;
      shared_.latency_ms.push_back(ms);
      shared_.recent_ms.push_back(ms);
    }
  }

  void closed_loop() {
    ReceivedFrame f;
    for (std::uint64_t seq = 1; Clock::now() < stop_at_; ++seq) {
      const auto sent = Clock::now();
      if (!edit_->send(next_update(seq))) return;
      {
        std::lock_guard lock(shared_.mu);
        ++shared_.sent;
      }
      do {
        if (!edit_->read(&f)) return;
        record(f, sent, f.frame.sequence() >= seq);
      } while (f.frame.sequence() < seq);
    }
  }

  void open_loop() {
    const std::size_t capacity =
        static_cast<std::size_t>(options_.rate * options_.duration_s * 1.2) + 64;
    std::vector<Clock::time_point> sent_at(capacity);
    std::mutex sent_mu;
    std::atomic<std::uint64_t> last_sent{0};
    std::thread sender([&] {
      const auto period = std::chrono::duration<double>(1.0 / options_.rate);
      const auto start = Clock::now();
      for (std::uint64_t seq = 1; seq < capacity; ++seq) {
        const auto when = start + std::chrono::duration_cast<Clock::duration>(
                                      period * static_cast<double>(seq - 1));
        if (when >= stop_at_) break;
        std::this_thread::sleep_until(when);
        {
          std::lock_guard lock(sent_mu);
          sent_at[seq] = Clock::now();
        }
        if (!edit_->send(next_update(seq))) break;
        last_sent = seq;
        std::lock_guard lock(shared_.mu);
        ++shared_.sent;
      }
      // Let the last frames arrive, then end the stream.
      std::this_thread::sleep_until(stop_at_ + std::chrono::milliseconds(300));
      edit_->cancel();
    });
    ReceivedFrame f;
    std::uint64_t answered = 0;
    while (edit_->read(&f)) {
      const std::uint64_t seq = f.frame.sequence();
      const bool answers = seq > answered && seq < capacity;
      Clock::time_point t;
      if (answers) {
        std::lock_guard lock(sent_mu);
        t = sent_at[seq];
        answered = seq;
      }
      record(f, t, answers);
    }
    sender.join();
  }

  DeformClient& client_;
  const Scenario& scenario_;
  const LoadOptions& options_;
  const std::string session_;
  Shared& shared_;
  const Clock::time_point measure_from_, stop_at_;
  std::unique_ptr<EditClient> edit_;
};

}  // namespace

grpc::Status run_load(DeformClient& client, const Scenario& scenario, const LoadOptions& options,
                      LoadResult* result, const LoadProgress& progress) {
  if (grpc::Status s = check_scenario_frames(scenario); !s.ok()) return s;
  const auto setup_start = Clock::now();
  MeshUpload upload;
  if (grpc::Status s = load_upload(scenario.mesh_path, &upload); !s.ok()) return s;
  v1::CreateSessionHeader header;
  std::vector<AuxUpload> inputs;
  if (grpc::Status s = scenario_header(scenario, options.method, options.options, &header, &inputs);
      !s.ok())
    return s;
  std::vector<std::string> ids;
  auto close_all = [&] {
    for (const auto& id : ids) (void)client.close_session(id);
  };
  for (int i = 0; i < options.sessions; ++i) {
    header.set_label("load " + scenario.name + " #" + std::to_string(i));
    v1::CreateSessionResponse r;
    if (grpc::Status s = client.create_session(upload, header, &r, 1u << 20, inputs); !s.ok()) {
      close_all();
      return s;
    }
    ids.push_back(r.session_id());
    result->vertices = static_cast<int>(r.vertex_count());
    if (grpc::Status s = check_scenario_vertices(scenario, r); !s.ok()) {
      close_all();
      return s;
    }
  }
  result->sessions = options.sessions;
  result->setup_s = seconds(Clock::now() - setup_start);

  Shared shared;
  const auto start = Clock::now();
  const auto measure_from = start + std::chrono::duration_cast<Clock::duration>(
                                        std::chrono::duration<double>(options.warmup_s));
  const auto stop_at = measure_from + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(options.duration_s));
  std::vector<std::unique_ptr<Worker>> workers;
  std::vector<std::thread> threads;
  for (const auto& id : ids) {
    workers.push_back(
        std::make_unique<Worker>(client, scenario, options, id, shared, measure_from, stop_at));
    threads.emplace_back([w = workers.back().get()] { w->run(); });
  }

  double cpu_at_measure = -1;
  for (auto tick = start + std::chrono::seconds(1);; tick += std::chrono::seconds(1)) {
    const auto now = Clock::now();
    if (cpu_at_measure < 0 && now >= measure_from) cpu_at_measure = cpu_seconds();
    if (now >= stop_at) break;
    std::this_thread::sleep_until(std::min(tick, stop_at));
    if (progress) {
      std::vector<double> recent;
      std::uint64_t frames, answered, errors;
      {
        std::lock_guard lock(shared.mu);
        recent.swap(shared.recent_ms);
        frames = shared.frames;
        answered = shared.answered;
        errors = shared.errors;
      }
      const LatencySummary s = summarize(recent);
      progress(seconds(Clock::now() - start), frames, answered, s.p50, s.p99, errors);
    }
  }
  const double cpu_end = cpu_seconds();
  const double measured = options.duration_s;
  for (auto& t : threads) t.join();

  std::uint64_t dropped = 0;
  double simulated_s = 0;
  for (const auto& id : ids) {
    v1::SessionInfo info;
    if (!client.get_session(id, &info).ok()) continue;
    dropped += info.updates_dropped();
    if (!info.has_simulation()) continue;
    result->simulated = true;
    result->simulated_frames += info.simulation().frames();
    result->frames_late += info.simulation().frames_late();
    result->frames_dropped += info.simulation().frames_dropped();
    simulated_s += info.simulation().simulated_seconds();
  }
  if (result->simulated) {
    result->real_time_factor =
        simulated_s / (static_cast<double>(ids.size()) * seconds(stop_at - start));
  }
  close_all();

  result->measured_s = measured;
  result->updates_sent = shared.sent;
  result->frames = shared.frames;
  result->answered = shared.answered;
  result->bytes = shared.bytes;
  result->updates_dropped = dropped;
  result->checksum_failures = shared.checksum_failures;
  result->errors = shared.errors;
  result->error_messages = shared.messages;
  result->latency = summarize(shared.latency_ms);
  result->reconnections = shared.pauses_ms.size();
  result->reconnection_pause = summarize(shared.pauses_ms);
  result->frames_per_s = static_cast<double>(shared.frames) / measured;
  if (shared.frames > 0) {
    result->bytes_per_frame =
        static_cast<double>(shared.bytes) / static_cast<double>(shared.frames);
    if (result->vertices > 0)
      result->bits_per_vertex = 8.0 * result->bytes_per_frame / result->vertices;
  }
  if (cpu_at_measure >= 0)
    result->client_cpu_percent = 100.0 * (cpu_end - cpu_at_measure) / measured;
  if (shared.errors > 0 && shared.answered == 0) {
    return grpc::Status(grpc::StatusCode::UNAVAILABLE,
                        "every session failed: " +
                            (shared.messages.empty() ? std::string("?") : shared.messages[0]));
  }
  return grpc::Status::OK;
}

nlohmann::json load_report(const Scenario& scenario, const LoadOptions& options,
                           const LoadResult& r) {
  return {{"scenario", scenario.name},
          {"method", scenario_method(scenario, options.method)},
          {"iterations_per_frame", options.iterations},
          {"sessions", r.sessions},
          {"vertices", r.vertices},
          {"mode", options.rate > 0 ? "open_loop" : "closed_loop"},
          {"rate_per_session", options.rate},
          {"duration_s", r.measured_s},
          {"warmup_s", options.warmup_s},
          {"updates_sent", r.updates_sent},
          {"updates_answered", r.answered},
          {"updates_dropped", r.updates_dropped},
          {"frames", r.frames},
          {"frames_per_s", r.frames_per_s},
          {"bytes", r.bytes},
          {"bytes_per_frame", r.bytes_per_frame},
          {"bits_per_vertex", r.bits_per_vertex},
          {"latency_ms",
           {{"p50", r.latency.p50},
            {"p90", r.latency.p90},
            {"p99", r.latency.p99},
            {"max", r.latency.max},
            {"mean", r.latency.mean}}},
          {"checksum_failures", r.checksum_failures},
          {"errors", r.errors},
          {"error_messages", r.error_messages},
          {"client_cpu_percent", r.client_cpu_percent},
          {"setup_s", r.setup_s},
          {"reconnections",
           {{"count", r.reconnections},
            {"pause_ms",
             {{"p50", r.reconnection_pause.p50},
              {"p99", r.reconnection_pause.p99},
              {"max", r.reconnection_pause.max}}}}},
          {"simulation", r.simulated ? nlohmann::json{{"frames", r.simulated_frames},
                                                      {"frames_late", r.frames_late},
                                                      {"frames_dropped", r.frames_dropped},
                                                      {"real_time_factor", r.real_time_factor}}
                                     : nlohmann::json(nullptr)}};
}

}  // namespace deform::client
