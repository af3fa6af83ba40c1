#include "client/replay.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numeric>
#include <thread>

#include "deform/methods.h"

namespace deform::client {
namespace {

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

const char* kind_name(v1::Frame::Kind k) {
  switch (k) {
    case v1::Frame::KIND_KEYFRAME: return "keyframe";
    case v1::Frame::KIND_DELTA_DENSE: return "delta_dense";
    case v1::Frame::KIND_DELTA_SPARSE: return "delta_sparse";
    default: return "unknown";
  }
}

FrameRecord record_of(const ReceivedFrame& f, int frame_index, Clock::time_point sent) {
  FrameRecord r;
  r.frame = frame_index;
  r.sequence = f.frame.sequence();
  r.latency_ms = ms_between(sent, f.decoded);
  r.bytes = payload_bytes(f.frame);
  r.kind = kind_name(f.frame.kind());
  r.solve_ms = f.frame.stats().solve_ms();
  r.encode_ms = f.frame.stats().encode_ms();
  r.local_ms = f.frame.stats().local_ms();
  r.global_ms = f.frame.stats().global_ms();
  r.queue_ms = f.frame.stats().queue_ms();
  r.decode_ms = ms_between(f.received, f.decoded);
  r.iterations = static_cast<int>(f.frame.stats().iterations());
  r.energy = f.frame.stats().energy();
  r.checksum_ok = f.checksum_ok;
  return r;
}

nlohmann::json controls_report(const v1::Controls& c) {
  nlohmann::json figures = nlohmann::json::object();
  for (const auto& [name, value] : c.precompute_figures()) figures[name] = value;
  return {{"kind", c.kind().empty() ? "vertices" : c.kind()},
          {"points", c.point_count()},
          {"precompute_figures", figures}};
}

// Reads the frames that follow the last update's answer for `seconds` after the last update
// was sent (`last_sent`), or until a converged refinement frame (the server's last for these
// targets): a second thread half-closes the stream then, so the server ends it and the blocked
// read returns. Frames decoded after the deadline are not recorded.
void settle(EditClient& edit, Clock::time_point last_sent, double seconds, ReplayResult* result) {
  const auto deadline = last_sent + std::chrono::duration_cast<Clock::duration>(
                                        std::chrono::duration<double>(seconds));
  std::mutex mu;
  std::condition_variable cv;
  bool done = false;
  std::thread closer([&] {
    std::unique_lock lock(mu);
    cv.wait_until(lock, deadline, [&] { return done; });
    edit.close_writes();
  });
  ReceivedFrame f;
  while (edit.read(&f)) {
    ++result->frames_received;
    result->bytes_received += payload_bytes(f.frame);
    if (f.decoded > deadline) continue;
    const v1::SolveStats& st = f.frame.stats();
    result->settle.push_back({ms_between(last_sent, f.decoded), st.energy(),
                              static_cast<int>(st.iterations()), st.converged(),
                              f.frame.refinement(), st.solve_ms(), st.local_ms(), st.global_ms(),
                              st.encode_ms()});
    if (f.frame.refinement() && st.converged()) {
      std::lock_guard lock(mu);
      done = true;
      cv.notify_one();
    }
  }
  {
    std::lock_guard lock(mu);
    done = true;
  }
  cv.notify_one();
  closer.join();
}

// The energy of the newest frame decoded by `t_ms` after the last update was sent.
double energy_at(const ReplayResult& result, double t_ms) {
  double e = result.frames.empty() ? 0.0 : result.frames.back().energy;
  for (const SettleRecord& r : result.settle) {
    if (r.t_ms > t_ms) break;
    e = r.energy;
  }
  return e;
}

nlohmann::json settle_report(const ReplayOptions& options, const ReplayResult& result) {
  using nlohmann::json;
  json frames = json::array();
  for (const SettleRecord& r : result.settle) {
    frames.push_back({{"t_ms", r.t_ms},
                      {"energy", r.energy},
                      {"iterations", r.iterations},
                      {"converged", r.converged},
                      {"refinement", r.refinement},
                      {"solve_ms", r.solve_ms},
                      {"local_ms", r.local_ms},
                      {"global_ms", r.global_ms},
                      {"encode_ms", r.encode_ms}});
  }
  const SettleSummary s = summarize_settle(result);
  json summary = {{"seconds", options.settle_s},
                  {"energy_at_250ms", s.energy_at_250ms},
                  {"energy_at_1s", s.energy_at_1s},
                  {"final_energy", s.final_energy},
                  {"last_refinement_ms", s.last_refinement_ms},
                  {"refinement_frames", s.refinement_frames},
                  {"refinement_iterations", s.refinement_iterations},
                  {"converged", s.converged}};
  if (options.reference_energy > 0) {
    const double ref = options.reference_energy;
    summary["reference_energy"] = ref;
    summary["excess_at_250ms"] = s.energy_at_250ms / ref - 1;
    summary["excess_at_1s"] = s.energy_at_1s / ref - 1;
    summary["final_excess"] = s.final_energy / ref - 1;
  }
  return {{"settle", frames}, {"settle_summary", summary}};
}

}  // namespace

SettleSummary summarize_settle(const ReplayResult& result) {
  SettleSummary s;
  s.energy_at_250ms = energy_at(result, 250);
  s.energy_at_1s = energy_at(result, 1000);
  s.final_energy = energy_at(result, std::numeric_limits<double>::infinity());
  for (const SettleRecord& r : result.settle) {
    s.converged = r.converged;
    if (!r.refinement) continue;
    ++s.refinement_frames;
    s.refinement_iterations += r.iterations;
    s.last_refinement_ms = r.t_ms;
  }
  return s;
}

LatencySummary summarize(std::vector<double> v) {
  LatencySummary s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto rank = [&v](double p) {
    const std::size_t i = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())));
    return v[std::min(v.size() - 1, i == 0 ? 0 : i - 1)];
  };
  s.p50 = rank(0.50);
  s.p90 = rank(0.90);
  s.p99 = rank(0.99);
  s.max = v.back();
  s.mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  return s;
}

std::vector<v1::VertexGroup> scenario_groups(const Scenario& scenario) {
  std::vector<v1::VertexGroup> out;
  for (const VertexGroup& g : scenario.groups) {
    v1::VertexGroup w;
    w.set_name(g.name);
    w.set_role(g.role == GroupRole::Fixed ? v1::VertexGroup::ROLE_FIXED
                                          : v1::VertexGroup::ROLE_HANDLE);
    for (int v : g.vertices) w.add_vertices(static_cast<std::uint32_t>(v));
    out.push_back(std::move(w));
  }
  return out;
}

v1::HandleUpdate scenario_update(const Scenario& scenario, int k) {
  v1::HandleUpdate u;
  u.set_sequence(static_cast<std::uint64_t>(k) + 1);
  for (const auto& [g, A] : scenario.frames[static_cast<std::size_t>(k)].moves) {
    v1::GroupTarget* t = u.add_targets();
    t->set_group(scenario.groups[static_cast<std::size_t>(g)].name);
    auto* m = t->mutable_affine()->mutable_m();
    for (int i = 0; i < 12; ++i) m->Add(A(i / 4, i % 4));
  }
  return u;
}

grpc::Status scenario_controls(const Scenario& scenario, v1::CreateSessionHeader* header,
                               std::vector<AuxUpload>* inputs) {
  switch (scenario.controls.kind) {
    case ControlKind::Vertices: return grpc::Status::OK;
    case ControlKind::Lattice:
      lattice_to_wire(scenario.controls.lattice, header->mutable_lattice());
      return grpc::Status::OK;
    case ControlKind::Cage: {
      AuxUpload cage{"cage", {}};
      if (grpc::Status s = load_upload(scenario.controls.cage_path, &cage.upload); !s.ok())
        return s;
      inputs->push_back(std::move(cage));
      return grpc::Status::OK;
    }
  }
  return grpc::Status::OK;
}

grpc::Status scenario_controls(const Scenario& scenario, v1::DeformRequest* request) {
  v1::CreateSessionHeader header;
  std::vector<AuxUpload> inputs;
  if (grpc::Status s = scenario_controls(scenario, &header, &inputs); !s.ok()) return s;
  if (header.has_lattice()) *request->mutable_lattice() = header.lattice();
  for (const AuxUpload& in : inputs) {
    v1::AuxFile* f = request->add_inputs();
    f->set_role(in.role);
    f->set_format(in.upload.format);
    f->set_data(in.upload.bytes);
    if (in.upload.format == v1::MESH_FORMAT_ARRAYS) *f->mutable_arrays() = in.upload.arrays;
  }
  return grpc::Status::OK;
}

namespace {

// What a scenario's groups index, for messages.
std::string points_of(ControlKind kind) {
  switch (kind) {
    case ControlKind::Vertices: return "mesh vertices";
    case ControlKind::Cage: return "the points of a cage";
    case ControlKind::Lattice: return "the points of a lattice";
  }
  return "points";
}

// The registry's methods that can replay a scenario driven by `kind`, for messages: "one of
// mvc, harmonic, ..." (or the one).
std::string methods_driven_by(ControlKind kind) {
  std::string out;
  int count = 0;
  for (const MethodSpec& m : method_specs()) {
    // A cage method's one input is the scenario's cage; any other input no scenario carries.
    const bool scenario_inputs = std::all_of(m.inputs.begin(), m.inputs.end(),
                                             [](const std::string& r) { return r == "cage"; });
    if (m.controls != kind || !scenario_inputs) continue;
    out += (out.empty() ? "" : ", ") + m.name;
    ++count;
  }
  return count > 1 ? "one of " + out : out;
}

}  // namespace

grpc::Status check_scenario_method(const Scenario& scenario, const std::string& method) {
  const std::string name = scenario_method(scenario, method);
  auto spec = find_method(name);
  if (!spec.is_ok()) return grpc::Status::OK;  // the server's registry may know it
  const MethodSpec& m = **spec;
  auto refuse = [](const std::string& message) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, message);
  };
  if (m.controls != scenario.controls.kind) {
    return refuse("scenario '" + scenario.name + "' moves " + points_of(scenario.controls.kind) +
                  " (its groups index them), and method '" + name + "' is driven by " +
                  points_of(m.controls) + ": choose " + methods_driven_by(scenario.controls.kind) +
                  ", or a scenario that moves " + points_of(m.controls));
  }
  for (const std::string& role : m.inputs) {
    if (role == "cage" && scenario.controls.kind == ControlKind::Cage) continue;
    return refuse(
        "method '" + name + "' needs the input '" + role +
        "', which a scenario does not carry: run it with `deformctl shape MESH --method " + name +
        " --input " + role + ":FILE` (or `create --input`), or replay with " +
        methods_driven_by(scenario.controls.kind));
  }
  return grpc::Status::OK;
}

grpc::Status scenario_header(const Scenario& scenario, const std::string& method,
                             const MethodOptions& options, v1::CreateSessionHeader* header,
                             std::vector<AuxUpload>* inputs) {
  if (grpc::Status s = check_scenario_method(scenario, method); !s.ok()) return s;
  if (grpc::Status s = scenario_controls(scenario, header, inputs); !s.ok()) return s;
  header->set_method(scenario_method(scenario, method));
  for (const auto& [k, v] : options) (*header->mutable_options())[k] = v;
  for (auto& g : scenario_groups(scenario)) *header->add_groups() = std::move(g);
  return grpc::Status::OK;
}

grpc::Status check_scenario_vertices(const Scenario& scenario,
                                     const v1::CreateSessionResponse& created) {
  const Status s = check_vertex_count(scenario, static_cast<int>(created.vertex_count()));
  return s.is_ok() ? grpc::Status::OK
                   : grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, s.message());
}

grpc::Status check_scenario_frames(const Scenario& scenario) {
  if (!scenario.frames.empty()) return grpc::Status::OK;
  return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                      "scenario '" + scenario.name + "' has no frames");
}

grpc::Status ScenarioSession::create(DeformClient& client, const Scenario& scenario,
                                     const std::string& method, const MethodOptions& options,
                                     const std::string& label, double quantization, bool keep,
                                     ScenarioSession* out) {
  MeshUpload upload;
  if (grpc::Status s = load_upload(scenario.mesh_path, &upload); !s.ok()) return s;
  v1::CreateSessionHeader header;
  std::vector<AuxUpload> inputs;
  if (grpc::Status s = scenario_header(scenario, method, options, &header, &inputs); !s.ok())
    return s;
  header.set_label(label);
  header.set_quantization(quantization);
  if (grpc::Status s = client.create_session(upload, header, &out->created_, 1u << 20, inputs);
      !s.ok())
    return s;
  out->client_ = &client;
  out->keep_ = keep;
  if (grpc::Status s = check_scenario_vertices(scenario, out->created_); !s.ok()) {
    out->keep_ = false;  // the destructor closes it
    return s;
  }
  return grpc::Status::OK;
}

ScenarioSession::~ScenarioSession() {
  if (client_ && !keep_) (void)client_->close_session(created_.session_id());
}

std::string scenario_method(const Scenario& scenario, const std::string& method) {
  return method.empty() ? scenario.default_method() : method;
}

grpc::Status replay(DeformClient& client, const Scenario& scenario, const ReplayOptions& options,
                    ReplayResult* result, const ReplayProgress& progress) {
  const auto wall_start = Clock::now();
  if (grpc::Status s = check_scenario_frames(scenario); !s.ok()) return s;
  ScenarioSession session;
  if (grpc::Status s =
          ScenarioSession::create(client, scenario, options.method, options.options,
                                  options.label.empty() ? "replay " + scenario.name : options.label,
                                  options.quantization, options.keep_session, &session);
      !s.ok())
    return s;
  result->created = session.created();
  result->session_id = session.id();
  result->vertex_count = static_cast<int>(result->created.vertex_count());

  v1::Attach attach;
  attach.set_session_id(result->session_id);
  attach.set_codec(options.codec);
  attach.set_iterations(static_cast<std::uint32_t>(std::max(0, options.iterations)));
  std::unique_ptr<EditClient> edit;
  if (grpc::Status s = EditClient::open(client, attach, &edit); !s.ok()) return s;

  const int total = static_cast<int>(scenario.frames.size());
  const auto stream_start = Clock::now();
  std::vector<Clock::time_point> sent(static_cast<std::size_t>(total));
  ReceivedFrame f;
  auto account = [&](const ReceivedFrame& fr) {
    ++result->frames_received;
    result->bytes_received += payload_bytes(fr.frame);
  };

  if (options.rate <= 0) {
    // Closed loop: one update in flight.
    for (int k = 0; k < total; ++k) {
      sent[static_cast<std::size_t>(k)] = Clock::now();
      if (!edit->send(scenario_update(scenario, k))) return edit->finish();
      const std::uint64_t want = static_cast<std::uint64_t>(k) + 1;
      for (;;) {
        if (!edit->read(&f)) return edit->finish();
        account(f);
        if (f.frame.sequence() >= want) break;
      }
      result->frames.push_back(record_of(f, k, sent[static_cast<std::size_t>(k)]));
      if (progress) progress(k + 1, total);
    }
  } else {
    // Open loop: a sender paces updates; this thread reads whatever frames come.
    std::atomic<bool> stop{false};
    std::mutex sent_mu;
    std::thread sender([&] {
      const auto period = std::chrono::duration<double>(1.0 / options.rate);
      const auto start = Clock::now();
      for (int k = 0; k < total && !stop; ++k) {
        std::this_thread::sleep_until(start +
                                      std::chrono::duration_cast<Clock::duration>(period * k));
        {
          std::lock_guard lock(sent_mu);
          sent[static_cast<std::size_t>(k)] = Clock::now();
        }
        if (!edit->send(scenario_update(scenario, k))) break;
      }
    });
    std::uint64_t last = 0;
    while (last < static_cast<std::uint64_t>(total)) {
      if (!edit->read(&f)) break;
      account(f);
      const std::uint64_t seq = f.frame.sequence();
      if (seq == 0 || seq <= last) continue;
      last = seq;
      const int k = static_cast<int>(seq) - 1;
      Clock::time_point t;
      {
        std::lock_guard lock(sent_mu);
        t = sent[static_cast<std::size_t>(k)];
      }
      result->frames.push_back(record_of(f, k, t));
      if (progress) progress(k + 1, total);
    }
    stop = true;
    sender.join();
    if (last < static_cast<std::uint64_t>(total)) return edit->finish();
  }
  // stream_s ends with the last update's answer: settling is not part of the throughput.
  result->stream_s = std::chrono::duration<double>(Clock::now() - stream_start).count();
  if (options.settle_s > 0 && total > 0)
    settle(*edit, sent[static_cast<std::size_t>(total) - 1], options.settle_s, result);
  result->final_positions = edit->positions();
  result->reconnections = edit->reconnections();
  grpc::Status end = edit->finish();
  if (!end.ok()) return end;

  v1::SessionInfo info;
  if (client.get_session(result->session_id, &info).ok())
    result->updates_dropped = info.updates_dropped();
  result->wall_s = std::chrono::duration<double>(Clock::now() - wall_start).count();
  std::vector<double> lat;
  double bytes = 0;
  for (const auto& r : result->frames) {
    lat.push_back(r.latency_ms);
    bytes += static_cast<double>(r.bytes);
  }
  result->latency = summarize(lat);
  if (!result->frames.empty() && result->vertex_count > 0) {
    result->bits_per_vertex =
        8.0 * bytes / static_cast<double>(result->frames.size()) / result->vertex_count;
  }
  return grpc::Status::OK;
}

nlohmann::json replay_report(const Scenario& scenario, const ReplayOptions& options,
                             const ReplayResult& result) {
  using nlohmann::json;
  json frames = json::array();
  for (const auto& r : result.frames) {
    frames.push_back({{"frame", r.frame},
                      {"sequence", r.sequence},
                      {"latency_ms", r.latency_ms},
                      {"bytes", r.bytes},
                      {"kind", r.kind},
                      {"solve_ms", r.solve_ms},
                      {"local_ms", r.local_ms},
                      {"global_ms", r.global_ms},
                      {"encode_ms", r.encode_ms},
                      {"queue_ms", r.queue_ms},
                      {"decode_ms", r.decode_ms},
                      {"iterations", r.iterations},
                      {"energy", r.energy},
                      {"checksum_ok", r.checksum_ok}});
  }
  // The options in effect: an Attach's iterations (--iterations) replace the session's option
  // for every frame, so the report shows that value rather than the one the session was made with.
  json opts = json::object();
  for (const auto& [k, v] : result.created.options()) opts[k] = v;
  int iterations = options.iterations;
  if (iterations > 0) {
    opts["iterations"] = std::to_string(iterations);
  } else if (const auto it = result.created.options().find("iterations");
             it != result.created.options().end()) {
    iterations = std::atoi(it->second.c_str());
  }
  const double frames_per_s =
      result.stream_s > 0 ? static_cast<double>(result.frames.size()) / result.stream_s : 0.0;
  const auto& t = result.created.timings();
  json report = {
      {"scenario", scenario.name},
      {"session_id", result.session_id},
      {"method", result.created.method()},
      {"options", opts},
      {"iterations_per_frame", iterations},
      {"mode", options.rate > 0 ? "open_loop" : "closed_loop"},
      {"rate", options.rate},  // requested updates per second (0: closed loop)
      {"fps", frames_per_s},   // measured: frames answering updates per second of streaming
      {"codec", v1::Codec_Name(options.codec)},
      {"vertices", result.vertex_count},
      {"frames", frames},
      {"frames_received", result.frames_received},
      {"bytes_received", result.bytes_received},
      {"updates_dropped", result.updates_dropped},
      {"latency_ms",
       {{"p50", result.latency.p50},
        {"p90", result.latency.p90},
        {"p99", result.latency.p99},
        {"max", result.latency.max},
        {"mean", result.latency.mean}}},
      {"bits_per_vertex", result.bits_per_vertex},
      {"wall_s", result.wall_s},
      {"stream_s", result.stream_s},
      {"frames_per_s", frames_per_s},
      {"controls", controls_report(result.created.controls())},
      {"timings_ms",
       {{"upload", t.upload_ms()},
        {"parse", t.parse_ms()},
        {"validate", t.validate_ms()},
        {"precompute", t.precompute_ms()},
        {"factorize", t.factorize_ms()}}}};
  if (options.settle_s > 0) report.update(settle_report(options, result));
  json reconnections = json::array();
  for (const Reconnection& r : result.reconnections) {
    reconnections.push_back({{"cause", describe(r.cause)},
                             {"pause_ms", r.pause_ms},
                             {"resumed_sequence", r.resumed_sequence},
                             {"updates_resent", r.updates_resent},
                             {"attempts", r.attempts}});
  }
  report["reconnections"] = reconnections;
  return report;
}

}  // namespace deform::client
