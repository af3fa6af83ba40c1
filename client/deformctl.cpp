// deformctl: the command-line client of deformd.
#include <fcntl.h>
#include <malloc.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <Eigen/Geometry>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numbers>
#include <set>
#include <sstream>
#include <thread>

#include "client/client.h"
#include "client/edit_command.h"
#include "client/global_options.h"
#include "client/load.h"
#include "client/metrics_text.h"
#include "client/replay.h"
#include "client/scenario.h"
#include "client/shape_commands.h"
#include "client/simulate.h"
#include "io/asset.h"
#include "io/io_detail.h"
#include "io/mesh_io.h"
#include "mesh/primitives.h"

namespace {

using namespace deform;
using namespace deform::client;

int fail(const grpc::Status& s) {
  std::fprintf(stderr, "error: %s\n", describe(s).c_str());
  return 1;
}

int fail(const Status& s) {
  std::fprintf(stderr, "error: %s\n", s.to_string().c_str());
  return 1;
}

// "key=value" pairs from --opt.
Result<MethodOptions> parse_options(const std::vector<std::string>& pairs) {
  MethodOptions out;
  for (const auto& p : pairs) {
    const auto eq = p.find('=');
    if (eq == std::string::npos || eq == 0)
      return invalid_argument("--opt '" + p + "' is not key=value");
    out[p.substr(0, eq)] = p.substr(eq + 1);
  }
  return out;
}

// "1,2,5-9" -> {1,2,5,6,7,8,9}
Result<std::vector<std::uint32_t>> parse_ids(const std::string& text) {
  std::vector<std::uint32_t> ids;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    const auto dash = item.find('-');
    try {
      if (dash == std::string::npos) {
        ids.push_back(static_cast<std::uint32_t>(std::stoul(item)));
      } else {
        const auto a = std::stoul(item.substr(0, dash)), b = std::stoul(item.substr(dash + 1));
        if (b < a || b - a > 100'000'000) return invalid_argument("bad id range '" + item + "'");
        for (auto v = a; v <= b; ++v) ids.push_back(static_cast<std::uint32_t>(v));
      }
    } catch (const std::exception&) {
      return invalid_argument("bad vertex id '" + item + "'");
    }
  }
  return ids;
}

// NAME:fixed:IDS or NAME:handle:IDS
Result<v1::VertexGroup> parse_group(const std::string& spec) {
  const auto a = spec.find(':');
  const auto b = a == std::string::npos ? a : spec.find(':', a + 1);
  if (b == std::string::npos)
    return invalid_argument("--group '" + spec + "' is not NAME:fixed|handle:IDS");
  v1::VertexGroup g;
  g.set_name(spec.substr(0, a));
  const std::string role = spec.substr(a + 1, b - a - 1);
  if (role == "fixed") {
    g.set_role(v1::VertexGroup::ROLE_FIXED);
  } else if (role == "handle") {
    g.set_role(v1::VertexGroup::ROLE_HANDLE);
  } else {
    return invalid_argument("--group '" + spec + "': role must be fixed or handle");
  }
  DEFORM_ASSIGN_OR_RETURN(auto ids, parse_ids(spec.substr(b + 1)));
  for (auto v : ids) g.add_vertices(v);
  return g;
}

v1::Codec parse_codec(const std::string& c) {
  return c == "raw" ? v1::CODEC_RAW_FLOAT32 : v1::CODEC_DRACO;
}

std::string fmt_ms(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", v);
  return b;
}

// Writes positions X as the file `mesh_path` (parsed locally) with new positions: its own
// polygons, and OBJ to OBJ every other line of it with normals recomputed (io/asset.h).
Status write_result(const std::string& mesh_path, const Eigen::MatrixX3d& X,
                    const std::string& out_path) {
  DEFORM_ASSIGN_OR_RETURN(const MeshAsset asset, read_mesh_asset_file(mesh_path));
  if (vertex_count(asset.mesh) != X.rows())
    return internal_error("vertex count mismatch writing the result");
  return write_mesh_asset_file(asset, X, out_path);
}

// Writes a control structure at the scenario's last frame: a cage with its file's faces, a
// lattice as points.
Status write_controls(const Scenario& scenario, const v1::Controls& controls,
                      const std::string& out_path) {
  if (scenario.controls.kind == ControlKind::Vertices)
    return invalid_argument("--controls-out: scenario '" + scenario.name + "' has no controls");
  const int n = static_cast<int>(controls.point_count());
  if (controls.rest_positions_size() != 3 * n)
    return internal_error("the server did not return the control points' rest positions");
  Eigen::MatrixX3d rest(n, 3);
  for (int i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) rest(i, c) = controls.rest_positions(3 * i + c);
  DEFORM_ASSIGN_OR_RETURN(const Eigen::MatrixX3d C, final_control_positions(scenario, rest));
  if (scenario.controls.kind == ControlKind::Cage)
    return write_result(scenario.controls.cage_path, C, out_path);
  TriangleMesh points;
  points.V = C;
  return write_mesh_file(Mesh(points), out_path);
}

// ---------------------------------------------------------------------------------------------

// Iterations per frame or call (0 = the method's own), and update rates (0 = closed loop).
const CLI::Range kIterationRange(0, 100'000);
const CLI::Range kRateRange(0.0, 10'000.0);

// The sessions this run has open. Ctrl-C or SIGTERM would otherwise leave them on the server,
// holding memory until its idle timeout (24 h by default): the signal thread closes them first.
class OpenSessions {
 public:
  void set(const std::string& id, bool open) {
    std::lock_guard lock(mu_);
    if (open) {
      ids_.insert(id);
    } else {
      ids_.erase(id);
    }
  }
  std::vector<std::string> take() {
    std::lock_guard lock(mu_);
    std::vector<std::string> out(ids_.begin(), ids_.end());
    ids_.clear();
    return out;
  }
  /// Set by commands whose sessions are meant to outlive the run (create, --keep).
  std::atomic<bool> keep{false};

 private:
  std::mutex mu_;
  std::set<std::string> ids_;
};

OpenSessions& open_sessions() {
  static OpenSessions sessions;
  return sessions;
}

struct Common {
  std::string server = "127.0.0.1:50051";
  double timeout_s = 120;
  double retry_for_s = 20;
  std::string token, tls_ca, tls_cert, tls_key, tls_server_name;
  ConnectOptions connect() const {
    ConnectOptions o;
    o.address = server;
    o.timeout = std::chrono::milliseconds(static_cast<long>(timeout_s * 1000));
    o.retry_for = std::chrono::milliseconds(static_cast<long>(retry_for_s * 1000));
    o.token = token;
    o.tls_ca = tls_ca;
    o.tls_cert = tls_cert;
    o.tls_key = tls_key;
    o.tls_server_name = tls_server_name;
    o.on_session = [](const std::string& id, bool open) { open_sessions().set(id, open); };
    // Say once per run why a command waits (load opens many clients; one line is enough).
    o.on_retry = [address = server, retry_for = retry_for_s](const grpc::Status& s) {
      static std::atomic<bool> told{false};
      if (told.exchange(true)) return;
      std::fprintf(stderr,
                   "deformctl: %s: %s; retrying for up to %g s (--retry-for 0: fail at once)\n",
                   address.c_str(), describe(s).c_str(), retry_for);
    };
    return o;
  }
};

// Closes the sessions the run still has open, unless they are meant to stay: a command that
// failed half way, or was interrupted, leaves nothing behind. `why` (may be null) is said first.
void close_open_sessions(const Common& common, const char* why) {
  const std::vector<std::string> ids = open_sessions().take();
  if (ids.empty() || open_sessions().keep) return;
  if (why) {
    std::fprintf(stderr, "\ndeformctl: %s; closing %zu session%s\n", why, ids.size(),
                 ids.size() == 1 ? "" : "s");
  }
  ConnectOptions o = common.connect();
  o.retry_for = std::chrono::milliseconds(0);
  o.timeout = std::chrono::milliseconds(2000);
  o.on_retry = nullptr;
  o.on_session = nullptr;
  DeformClient client(o);
  for (const std::string& id : ids) (void)client.close_session(id);
}

// SIGINT and SIGTERM: the handler hands the signal to a thread through a pipe (all a handler may
// do), and that thread closes the open sessions and ends the process as the signal would (exit
// code 128 + signal). A second signal acts as if none were handled (SA_RESETHAND). A handler, not
// sigwait: threads that libraries start before main (OpenBLAS's) do not block signals, and the
// kernel may hand a signal to any of them.
int g_signal_pipe[2] = {-1, -1};

extern "C" void on_stop_signal(int sig) {
  const unsigned char byte = static_cast<unsigned char>(sig);
  [[maybe_unused]] const ssize_t n = ::write(g_signal_pipe[1], &byte, 1);
}

void close_sessions_on_signal(Common common) {
  unsigned char sig = 0;
  ssize_t n = 0;
  while ((n = ::read(g_signal_pipe[0], &sig, 1)) < 0 && errno == EINTR) {
  }
  if (n != 1) return;
  close_open_sessions(common, sig == SIGINT ? "interrupted" : "terminated");
  std::_Exit(128 + sig);
}

void handle_stop_signals(const Common& common) {
  if (::pipe2(g_signal_pipe, O_CLOEXEC) != 0) return;  // no cleanup, the default action stays
  // The thread keeps a copy of the settings: it may outlive main's.
  std::thread(close_sessions_on_signal, common).detach();
  struct sigaction action = {};
  action.sa_handler = on_stop_signal;
  action.sa_flags = SA_RESETHAND;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

int run_demo(const Common& common, const std::string& method,
             const std::vector<std::string>& opt_pairs, int frames, int iterations,
             const std::string& out) {
  v1::MeshFormat out_format;
  if (auto s = mesh_format_of(out, &out_format); !s.ok()) return fail(s);
  auto opts = parse_options(opt_pairs);
  if (!opts.is_ok()) return fail(opts.status());
  // A bar standing on the xy-plane: the bottom rings are held, the top rings are dragged
  // sideways and twisted, as a user would bend it.
  const int radial = 32, axial = 48;
  const double height = 2.0;
  TriangleMesh bar = cylinder(radial, axial, 0.2, height);
  v1::VertexGroup base, top;
  base.set_name("base");
  base.set_role(v1::VertexGroup::ROLE_FIXED);
  top.set_name("top");
  top.set_role(v1::VertexGroup::ROLE_HANDLE);
  for (int v = 0; v < bar.vertex_count(); ++v) {
    const double z = bar.V(v, 2);
    if (z < 0.05 * height) base.add_vertices(static_cast<std::uint32_t>(v));
    if (z > 0.95 * height) top.add_vertices(static_cast<std::uint32_t>(v));
  }
  std::printf(
      "demo: a generated bar, %d vertices, %d triangles; base %d vertices fixed, top %d dragged\n",
      bar.vertex_count(), bar.face_count(), base.vertices_size(), top.vertices_size());

  DeformClient client(common.connect());
  v1::CreateSessionHeader header;
  header.set_method(method);
  header.set_label("deformctl demo");
  for (const auto& [k, v] : *opts) (*header.mutable_options())[k] = v;
  *header.add_groups() = base;
  *header.add_groups() = top;
  v1::CreateSessionResponse created;
  if (auto s = client.create_session(upload_from_mesh(bar), header, &created); !s.ok())
    return fail(s);
  std::printf("session %s: method %s, precompute %s ms, factorize %s ms\n",
              created.session_id().c_str(), created.method().c_str(),
              fmt_ms(created.timings().precompute_ms()).c_str(),
              fmt_ms(created.timings().factorize_ms()).c_str());

  v1::Attach attach;
  attach.set_session_id(created.session_id());
  attach.set_iterations(static_cast<std::uint32_t>(iterations));
  std::unique_ptr<EditClient> edit;
  if (auto s = EditClient::open(client, attach, &edit); !s.ok()) return fail(s);

  std::vector<double> latency;
  double bytes = 0, energy = 0;
  Eigen::Matrix<double, 3, 4> last = Eigen::Matrix<double, 3, 4>::Zero();
  ReceivedFrame f;
  for (int k = 0; k < frames; ++k) {
    const double t = static_cast<double>(k + 1) / frames;
    // Rotate the top about the y axis through the base centre while shifting it, up to 50 degrees.
    const double angle = t * 50.0 * std::numbers::pi / 180.0;
    Eigen::Matrix3d R = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitY()).toRotationMatrix();
    Eigen::Vector3d shift(0.6 * t, 0.0, -0.2 * t);
    Eigen::Vector3d pivot(0, 0, 0.5 * height);
    Eigen::Vector3d trans = pivot - R * pivot + shift;
    v1::HandleUpdate u;
    u.set_sequence(static_cast<std::uint64_t>(k) + 1);
    v1::GroupTarget* gt = u.add_targets();
    gt->set_group("top");
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        gt->mutable_affine()->add_m(R(r, c));
        last(r, c) = R(r, c);
      }
      gt->mutable_affine()->add_m(trans[r]);
      last(r, 3) = trans[r];
    }
    const auto sent = Clock::now();
    if (!edit->send(u)) return fail(edit->finish());
    do {
      if (!edit->read(&f)) return fail(edit->finish());
    } while (f.frame.sequence() < u.sequence());
    latency.push_back(std::chrono::duration<double, std::milli>(f.decoded - sent).count());
    bytes += static_cast<double>(client::payload_bytes(f.frame));
    energy = f.frame.stats().energy();
  }
  const Eigen::MatrixX3d X = edit->positions();
  if (auto s = edit->finish(); !s.ok()) return fail(s);

  double handle_err = 0;
  for (auto v : top.vertices()) {
    const Eigen::Vector3d p = bar.V.row(v).transpose();
    const Eigen::Vector3d target = last.leftCols<3>() * p + last.col(3);
    handle_err = std::max(handle_err, (X.row(v).transpose() - target).norm());
  }
  const LatencySummary lat = summarize(latency);
  std::printf(
      "streamed %d frames: latency p50 %s ms, p99 %s ms, max %s ms; %.1f bits/vertex per frame\n",
      frames, fmt_ms(lat.p50).c_str(), fmt_ms(lat.p99).c_str(), fmt_ms(lat.max).c_str(),
      8.0 * bytes / frames / bar.vertex_count());
  std::printf("final energy %.6g; handles within %.3g of their targets (quantization step %.3g)\n",
              energy, handle_err, edit->grid().step);
  bar.V = X;
  if (Status s = write_mesh_file(Mesh(bar), out); !s.is_ok()) return fail(s);
  std::printf("wrote %s\n", out.c_str());
  (void)client.close_session(created.session_id());
  return 0;
}

// `replay --settle`'s summary line: energies after the last update, and when refining stopped.
void print_settle(const ReplayOptions& o, const ReplayResult& result) {
  const SettleSummary s = summarize_settle(result);
  auto energy = [&](double e) {
    char buf[64];
    if (o.reference_energy > 0) {
      std::snprintf(buf, sizeof buf, "%.7g (%+.3f%%)", e, 100 * (e / o.reference_energy - 1));
    } else {
      std::snprintf(buf, sizeof buf, "%.7g", e);
    }
    return std::string(buf);
  };
  std::printf(
      "settle %.2f s: energy +250 ms %s, +1 s %s, final %s; %d refinement frames (%d "
      "iterations), last at +%.0f ms%s\n",
      o.settle_s, energy(s.energy_at_250ms).c_str(), energy(s.energy_at_1s).c_str(),
      energy(s.final_energy).c_str(), s.refinement_frames, s.refinement_iterations,
      s.last_refinement_ms, s.converged ? ", converged" : "");
}

int run_replay(const Common& common, const std::string& scenario_path, const std::string& method,
               const std::vector<std::string>& opt_pairs, int iterations, double rate,
               const std::string& codec, const std::string& out, const std::string& report_path,
               const std::string& controls_out, bool keep, bool quiet, double settle_s,
               double reference_energy) {
  v1::MeshFormat out_format;
  if (!out.empty())
    if (auto s = mesh_format_of(out, &out_format); !s.ok()) return fail(s);
  auto scenario = load_scenario(scenario_path);
  if (!scenario.is_ok()) return fail(scenario.status());
  auto opts = parse_options(opt_pairs);
  if (!opts.is_ok()) return fail(opts.status());
  ReplayOptions o;
  o.method = method;
  o.options = *opts;
  o.iterations = iterations;
  o.rate = rate;
  o.codec = parse_codec(codec);
  o.keep_session = keep;
  o.settle_s = settle_s;
  o.reference_energy = reference_energy;
  DeformClient client(common.connect());
  ReplayResult result;
  const bool tty = !quiet && isatty(fileno(stderr));
  auto progress = [&](int done, int total) {
    if (tty) std::fprintf(stderr, "\rreplay %s: frame %d/%d", scenario->name.c_str(), done, total);
  };
  const grpc::Status s = replay(client, *scenario, o, &result, progress);
  if (tty) std::fprintf(stderr, "\n");
  if (!s.ok()) return fail(s);
  if (!quiet) {
    std::printf("%s: %d vertices, %zu frames, method %s, session %s\n", scenario->name.c_str(),
                result.vertex_count, result.frames.size(), result.created.method().c_str(),
                result.session_id.c_str());
    std::printf("latency ms: p50 %s  p90 %s  p99 %s  max %s\n", fmt_ms(result.latency.p50).c_str(),
                fmt_ms(result.latency.p90).c_str(), fmt_ms(result.latency.p99).c_str(),
                fmt_ms(result.latency.max).c_str());
    std::printf("%.1f bits/vertex per frame; %llu updates dropped; wall %.2f s\n",
                result.bits_per_vertex, static_cast<unsigned long long>(result.updates_dropped),
                result.wall_s);
    if (settle_s > 0) print_settle(o, result);
    for (const Reconnection& r : result.reconnections) {
      std::printf("reconnected after %s: paused %.0f ms, resumed at update %llu, %d resent\n",
                  describe(r.cause).c_str(), r.pause_ms,
                  static_cast<unsigned long long>(r.resumed_sequence), r.updates_resent);
    }
  }
  if (!report_path.empty()) {
    std::ofstream r(report_path);
    r << replay_report(*scenario, o, result).dump(2) << "\n";
    if (!r) return fail(internal_error("cannot write report '" + report_path + "'"));
    if (!quiet) std::printf("wrote %s\n", report_path.c_str());
  }
  if (!out.empty()) {
    if (Status st = write_result(scenario->mesh_path, result.final_positions, out); !st.is_ok())
      return fail(st);
    if (!quiet) std::printf("wrote %s\n", out.c_str());
  }
  if (!controls_out.empty()) {
    if (Status st = write_controls(*scenario, result.created.controls(), controls_out); !st.is_ok())
      return fail(st);
    if (!quiet) std::printf("wrote %s\n", controls_out.c_str());
  }
  return 0;
}

// `deformctl create`'s control structure flags.
struct Controls {
  std::string cage;
  std::vector<std::string> inputs;  // ROLE:FILE
  std::string lattice;              // "L,M,N"
  std::string lattice_box;          // "X0,Y0,Z0,X1,Y1,Z1"
  double lattice_padding = -1;
  std::string markers;  // --markers FILE (.cons)
};

Result<std::vector<double>> parse_numbers(const std::string& text, std::size_t count,
                                          const char* flag) {
  std::vector<double> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0' || !std::isfinite(v))
      return invalid_argument(std::string(flag) + ": '" + item + "' is not a number");
    out.push_back(v);
  }
  if (out.size() != count) {
    return invalid_argument(std::string(flag) + " needs " + std::to_string(count) +
                            " comma-separated numbers, got " + std::to_string(out.size()));
  }
  return out;
}

// `--input ROLE:FILE` flags into auxiliary inputs.
Result<std::vector<AuxUpload>> load_inputs(const std::vector<std::string>& specs) {
  std::vector<AuxUpload> out;
  for (const std::string& spec : specs) {
    const auto colon = spec.find(':');
    if (colon == std::string::npos || colon == 0 || colon + 1 == spec.size())
      return invalid_argument("--input '" + spec + "': give ROLE:FILE (e.g. pose:bent.obj)");
    AuxUpload in{spec.substr(0, colon), {}};
    if (auto s = load_upload(spec.substr(colon + 1), &in.upload); !s.ok())
      return invalid_argument("--input " + in.role + ": " + s.error_message());
    out.push_back(std::move(in));
  }
  return out;
}

// The flags into the header and the inputs to upload.
Status apply_controls(const Controls& c, v1::CreateSessionHeader& header,
                      std::vector<AuxUpload>& inputs) {
  if (!c.cage.empty()) {
    AuxUpload cage{"cage", {}};
    if (auto s = load_upload(c.cage, &cage.upload); !s.ok())
      return invalid_argument("--cage: " + s.error_message());
    inputs.push_back(std::move(cage));
  }
  DEFORM_ASSIGN_OR_RETURN(std::vector<AuxUpload> more, load_inputs(c.inputs));
  for (AuxUpload& in : more) inputs.push_back(std::move(in));
  if (c.lattice.empty() && c.lattice_box.empty() && c.lattice_padding < 0) return Status::ok();
  LatticeSpec spec;
  if (!c.lattice.empty()) {
    DEFORM_ASSIGN_OR_RETURN(const std::vector<double> d, parse_numbers(c.lattice, 3, "--lattice"));
    for (std::size_t a = 0; a < 3; ++a) {
      if (d[a] != std::floor(d[a]) || d[a] < 1 || d[a] > kMaxLatticeDegree)
        return invalid_argument("--lattice: degrees are integers from 1 to " +
                                std::to_string(kMaxLatticeDegree));
      spec.degree[a] = static_cast<int>(d[a]);
    }
  }
  if (!c.lattice_box.empty()) {
    DEFORM_ASSIGN_OR_RETURN(const std::vector<double> b,
                            parse_numbers(c.lattice_box, 6, "--lattice-box"));
    spec.box = std::array<Eigen::Vector3d, 2>{Eigen::Vector3d(b[0], b[1], b[2]),
                                              Eigen::Vector3d(b[3], b[4], b[5])};
  }
  v1::Lattice* l = header.mutable_lattice();
  lattice_to_wire(spec, l);
  if (c.lattice_padding >= 0) l->set_padding(c.lattice_padding);
  return Status::ok();
}

void print_controls(const v1::Controls& c) {
  if (c.kind() == "vertices" || c.kind().empty()) return;
  std::fprintf(stderr, "controls: %s of %u points", c.kind().c_str(), c.point_count());
  if (c.kind() == "lattice" && c.lattice().degree_size() == 3) {
    std::fprintf(stderr, " (degree %u x %u x %u)", c.lattice().degree(0), c.lattice().degree(1),
                 c.lattice().degree(2));
  }
  std::map<std::string, double> figures(c.precompute_figures().begin(),
                                        c.precompute_figures().end());
  for (const auto& [name, value] : figures) std::fprintf(stderr, "; %s %.4g", name.c_str(), value);
  std::fprintf(stderr, "\n");
}

// What the server found in the mesh and what it did about it, one line each (stderr).
void print_validation(const v1::ValidationSummary& v) {
  std::fprintf(stderr, "validation: %u components, %u boundary loops, %s\n", v.components(),
               v.boundary_loops(),
               v.consistently_oriented() ? "consistently oriented" : "not consistently oriented");
  for (const std::string& w : v.warnings()) std::fprintf(stderr, "  %s\n", w.c_str());
}

int run_create(const Common& common, const std::string& mesh_path, const std::string& method,
               const std::vector<std::string>& opt_pairs,
               const std::vector<std::string>& group_specs, const std::string& groups_from,
               const std::string& label, const Controls& controls, bool strict) {
  auto opts = parse_options(opt_pairs);
  if (!opts.is_ok()) return fail(opts.status());
  MeshUpload upload;
  if (auto s = load_upload(mesh_path, &upload); !s.ok()) return fail(s);
  v1::CreateSessionHeader header;
  std::vector<AuxUpload> inputs;
  if (Status s = apply_controls(controls, header, inputs); !s.is_ok()) return fail(s);
  header.set_method(method);
  if (Status s = add_markers(method, controls.markers, header.mutable_markers()); !s.is_ok())
    return fail(s);
  header.set_label(label.empty() ? mesh_path : label);
  header.set_strict(strict);
  for (const auto& [k, v] : *opts) (*header.mutable_options())[k] = v;
  for (const auto& spec : group_specs) {
    auto g = parse_group(spec);
    if (!g.is_ok()) return fail(g.status());
    *header.add_groups() = *g;
  }
  Scenario groups_scenario;
  if (!groups_from.empty()) {
    auto sc = load_scenario(groups_from);
    if (!sc.is_ok()) return fail(sc.status());
    groups_scenario = std::move(sc).value();
    for (auto& g : scenario_groups(groups_scenario)) *header.add_groups() = std::move(g);
  }
  DeformClient client(common.connect());
  v1::CreateSessionResponse r;
  if (auto s = client.create_session(upload, header, &r, 1u << 20, inputs); !s.ok()) return fail(s);
  if (!groups_from.empty()) {
    // Groups of another mesh may well be in range here, and select nonsense.
    groups_scenario.mesh_path = mesh_path;
    if (grpc::Status s = check_scenario_vertices(groups_scenario, r); !s.ok()) {
      (void)client.close_session(r.session_id());
      return fail(grpc::Status(s.error_code(), "--groups-from: " + s.error_message()));
    }
  }
  std::printf("%s\n", r.session_id().c_str());
  std::fprintf(stderr,
               "%u vertices, %u triangles, %u tets; method %s; parse %s ms, validate %s ms, "
               "precompute %s ms",
               r.vertex_count(), r.face_count(), r.tet_count(), r.method().c_str(),
               fmt_ms(r.timings().parse_ms()).c_str(), fmt_ms(r.timings().validate_ms()).c_str(),
               fmt_ms(r.timings().precompute_ms()).c_str());
  if (header.groups_size() > 0)
    std::fprintf(stderr, ", factorize %s ms", fmt_ms(r.timings().factorize_ms()).c_str());
  std::fprintf(stderr, "\n");
  print_validation(r.validation());
  print_controls(r.controls());
  return 0;
}

const char* state_name(v1::SessionInfo::State s) {
  switch (s) {
    case v1::SessionInfo::STATE_READY: return "ready";
    case v1::SessionInfo::STATE_FACTORIZED: return "factorized";
    case v1::SessionInfo::STATE_EDITING: return "editing";
    default: return "?";
  }
}

const char* clock_name(v1::Simulation::ClockState c) {
  switch (c) {
    case v1::Simulation::CLOCK_STATE_RUNNING: return "running";
    case v1::Simulation::CLOCK_STATE_PAUSED: return "paused";
    default: return "detached";
  }
}

int run_sessions(const Common& common, bool json_out) {
  DeformClient client(common.connect());
  v1::ListSessionsResponse r;
  if (auto s = client.list_sessions(&r); !s.ok()) return fail(s);
  if (json_out) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& s : r.sessions()) {
      a.push_back({{"session_id", s.session_id()},
                   {"label", s.label()},
                   {"method", s.method()},
                   {"state", state_name(s.state())},
                   {"vertices", s.vertex_count()},
                   {"frames_sent", s.frames_sent()},
                   {"updates_received", s.updates_received()},
                   {"updates_dropped", s.updates_dropped()},
                   {"memory_bytes", s.memory_bytes()},
                   {"idle_seconds", s.idle_seconds()}});
      if (s.has_simulation()) {
        const v1::Simulation& sim = s.simulation();
        a.back()["simulation"] = {{"clock", clock_name(sim.clock())},
                                  {"simulated_seconds", sim.simulated_seconds()},
                                  {"frames", sim.frames()},
                                  {"frames_late", sim.frames_late()},
                                  {"frames_dropped", sim.frames_dropped()}};
      }
    }
    std::printf("%s\n", a.dump(2).c_str());
    return 0;
  }
  std::printf("%-17s %-10s %-11s %9s %8s %10s  %s\n", "SESSION", "METHOD", "STATE", "VERTICES",
              "FRAMES", "MEMORY_MB", "LABEL");
  for (const auto& s : r.sessions()) {
    std::printf("%-17s %-10s %-11s %9u %8llu %10.1f  %s\n", s.session_id().c_str(),
                s.method().c_str(), state_name(s.state()), s.vertex_count(),
                static_cast<unsigned long long>(s.frames_sent()),
                static_cast<double>(s.memory_bytes()) / (1 << 20), s.label().c_str());
    if (s.has_simulation()) {
      const v1::Simulation& sim = s.simulation();
      std::printf("%-17s simulated %.2f s (%llu frames, %llu late, %llu dropped), clock %s\n", "",
                  sim.simulated_seconds(), static_cast<unsigned long long>(sim.frames()),
                  static_cast<unsigned long long>(sim.frames_late()),
                  static_cast<unsigned long long>(sim.frames_dropped()), clock_name(sim.clock()));
    }
  }
  return 0;
}

int run_methods(const Common& common) {
  DeformClient client(common.connect());
  v1::ListMethodsResponse r;
  if (auto s = client.list_methods(&r); !s.ok()) return fail(s);
  for (const auto& m : r.methods()) {
    std::printf("%s%s: %s\n", m.name().c_str(), m.iterative() ? " (iterative)" : "",
                m.description().c_str());
    std::printf("  meshes: %s%s%s\n", m.surface() ? "surface" : "",
                m.surface() && m.volume() ? ", " : "", m.volume() ? "volume" : "");
    std::string inputs, drives;
    for (const auto& i : m.inputs()) inputs += (inputs.empty() ? "" : ", ") + i;
    for (const auto& i : m.optional_inputs())
      inputs += (inputs.empty() ? "" : ", ") + i + " (optional)";
    for (const auto& d : m.drives()) drives += (drives.empty() ? "" : ", ") + d;
    std::printf("  groups select: %s%s; driven by: %s\n",
                m.controls().empty() ? "vertices" : m.controls().c_str(),
                inputs.empty() ? "" : ("; inputs: " + inputs).c_str(),
                drives.empty() ? "targets" : drives.c_str());
    for (const auto& o : m.options()) {
      std::string choices;
      for (const auto& c : o.choices()) choices += (choices.empty() ? "" : "|") + c;
      std::printf("  --opt %s=%s  (%s%s%s) %s\n", o.name().c_str(), o.default_value().c_str(),
                  o.type().c_str(), choices.empty() ? "" : ": ", choices.c_str(),
                  o.description().c_str());
    }
  }
  return 0;
}

int run_health(const Common& common, const std::string& service) {
  DeformClient client(common.connect());
  bool serving = false;
  if (auto s = client.health(service, &serving); !s.ok()) return fail(s);
  std::printf("%s\n", serving ? "SERVING" : "NOT_SERVING");
  return serving ? 0 : 2;
}

int run_info(const Common& common) {
  DeformClient client(common.connect());
  v1::ServerInfo r;
  if (auto s = client.server_info(&r); !s.ok()) return fail(s);
  auto mib = [](std::uint64_t bytes) { return static_cast<unsigned long long>(bytes >> 20); };
  std::printf("deformd %s (draco %s), up %.0f s\n", r.version().c_str(), r.draco_version().c_str(),
              r.uptime_s());
  std::printf("address:     %s\n",
              r.listen_address().empty() ? common.server.c_str() : r.listen_address().c_str());
  std::printf("metrics:     %s\n", r.metrics_url().empty() ? "off" : r.metrics_url().c_str());
  std::printf("tls:         %s\n", !r.tls() ? "off" : r.mutual_tls() ? "on, mutual" : "on");
  std::printf("auth:        %s\n", r.auth_required() ? "bearer token required" : "none");
  std::printf("data dir:    %s\n",
              r.data_dir().empty() ? "none (memory only)" : r.data_dir().c_str());
  if (r.redis_address().empty()) {
    std::printf("redis:       off\n");
  } else {
    std::printf("redis:       %s, %s, replica '%s', %llu errors\n", r.redis_address().c_str(),
                r.redis_connected() ? "connected" : "NOT connected", r.replica_id().c_str(),
                static_cast<unsigned long long>(r.redis_errors()));
    if (!r.redis_last_error().empty())
      std::printf("redis error: %s\n", r.redis_last_error().c_str());
  }
  std::printf("threads:     %u solver threads\n", r.solver_threads());
  std::printf(
      "limits:      %u sessions, %llu vertices/mesh, upload %llu MiB, message %llu MiB, memory "
      "%llu MiB\n",
      r.max_sessions(), static_cast<unsigned long long>(r.max_vertices()),
      mib(r.max_upload_bytes()), mib(r.max_message_bytes()), mib(r.max_memory_bytes()));
  if (r.snapshot_failures() > 0) {
    std::printf("snapshot failures: %llu (newest: %s)\n",
                static_cast<unsigned long long>(r.snapshot_failures()),
                r.last_snapshot_error().c_str());
  }
  return 0;
}

int run_deform(const Common& common, const std::string& scenario_path, int frame,
               const std::string& method, const std::vector<std::string>& opt_pairs, int iterations,
               const std::string& out) {
  v1::MeshFormat out_format;
  if (auto s = mesh_format_of(out, &out_format); !s.ok()) return fail(s);
  auto scenario = load_scenario(scenario_path);
  if (!scenario.is_ok()) return fail(scenario.status());
  auto opts = parse_options(opt_pairs);
  if (!opts.is_ok()) return fail(opts.status());
  if (grpc::Status s = check_scenario_frames(*scenario); !s.ok()) return fail(s);
  if (frame < 0) frame = static_cast<int>(scenario->frames.size()) - 1;
  if (frame < 0 || frame >= static_cast<int>(scenario->frames.size())) {
    return fail(invalid_argument("--frame " + std::to_string(frame) + " is out of range"));
  }
  MeshUpload upload;
  if (auto s = load_upload(scenario->mesh_path, &upload); !s.ok()) return fail(s);
  v1::DeformRequest req;
  req.set_format(upload.format);
  req.set_mesh(upload.bytes);
  if (auto s = check_scenario_method(*scenario, method); !s.ok()) return fail(s);
  req.set_method(scenario_method(*scenario, method));
  if (auto s = scenario_controls(*scenario, &req); !s.ok()) return fail(s);
  for (const auto& [k, v] : *opts) (*req.mutable_options())[k] = v;
  for (auto& g : scenario_groups(*scenario)) *req.add_groups() = std::move(g);
  // Targets of frame k: every moving group at its newest matrix up to k.
  std::map<std::string, v1::GroupTarget> latest;
  for (int k = 0; k <= frame; ++k) {
    const v1::HandleUpdate update = scenario_update(*scenario, k);
    for (const auto& t : update.targets()) latest[t.group()] = t;
  }
  for (auto& [name, t] : latest) *req.add_targets() = t;
  req.set_iterations(static_cast<std::uint32_t>(iterations));
  req.set_output_format(out_format);
  DeformClient client(common.connect());
  v1::DeformResponse r;
  if (auto s = client.deform(req, &r); !s.ok()) return fail(s);
  if (Status s = detail::write_file_atomically(r.mesh(), out); !s.is_ok()) return fail(s);
  std::printf("deformed %d vertices: %u iterations, energy %.6g, solve %s ms; wrote %s\n",
              r.positions_size() / 3, r.stats().iterations(), r.stats().energy(),
              fmt_ms(r.stats().solve_ms()).c_str(), out.c_str());
  return 0;
}

// `deformctl shape`: one Deform call on a mesh file with auxiliary inputs and a drive, for the
// shape-to-shape methods (interpolate, register, transfer).
struct ShapeCall {
  std::string mesh, method, out = "shaped.obj", pose, markers;
  std::vector<std::string> inputs, opts;
  double parameter = std::numeric_limits<double>::quiet_NaN();
  int iterations = 0;
};

int run_shape(const Common& common, const ShapeCall& c) {
  v1::MeshFormat out_format;
  if (auto s = mesh_format_of(c.out, &out_format); !s.ok()) return fail(s);
  auto opts = parse_options(c.opts);
  if (!opts.is_ok()) return fail(opts.status());
  auto inputs = load_inputs(c.inputs);
  if (!inputs.is_ok()) return fail(inputs.status());
  MeshUpload upload;
  if (auto s = load_upload(c.mesh, &upload); !s.ok()) return fail(s);
  v1::DeformRequest req;
  req.set_format(upload.format);
  req.set_mesh(upload.bytes);
  req.set_method(c.method);
  for (const auto& [k, v] : *opts) (*req.mutable_options())[k] = v;
  for (const AuxUpload& in : *inputs) {
    v1::AuxFile* a = req.add_inputs();
    a->set_role(in.role);
    a->set_format(in.upload.format);
    a->set_data(in.upload.bytes);
  }
  if (Status s = add_markers(c.method, c.markers, req.mutable_markers()); !s.is_ok())
    return fail(s);
  if (!std::isnan(c.parameter) && !c.pose.empty())
    return fail(invalid_argument("give --parameter or --pose, not both"));
  if (!std::isnan(c.parameter)) req.set_parameter(c.parameter);
  if (!c.pose.empty()) {
    auto pose = read_mesh_file(c.pose);
    if (!pose.is_ok()) return fail(pose.status().with_context("--pose"));
    const Eigen::MatrixX3d& P = positions(*pose);
    for (Eigen::Index i = 0; i < P.rows(); ++i)
      for (int k = 0; k < 3; ++k) req.mutable_pose()->add_xyz(P(i, k));
  }
  req.set_iterations(static_cast<std::uint32_t>(c.iterations));
  req.set_output_format(out_format);
  DeformClient client(common.connect());
  v1::DeformResponse r;
  if (auto s = client.deform(req, &r); !s.ok()) return fail(s);
  if (Status s = detail::write_file_atomically(r.mesh(), c.out); !s.is_ok()) return fail(s);
  std::printf("%s: %d vertices, %u iterations, energy %.6g, solve %s ms; wrote %s\n",
              c.method.c_str(), r.positions_size() / 3, r.stats().iterations(), r.stats().energy(),
              fmt_ms(r.stats().solve_ms()).c_str(), c.out.c_str());
  return 0;
}

int run_simulate(const Common& common, const std::string& scenario_path, SimulateOptions o,
                 const std::vector<std::string>& opt_pairs, const std::string& integrator,
                 const std::string& codec, const std::string& report_path, const std::string& out,
                 bool quiet) {
  auto scenario = load_scenario(scenario_path);
  if (!scenario.is_ok()) return fail(scenario.status());
  auto opts = parse_options(opt_pairs);
  if (!opts.is_ok()) return fail(opts.status());
  o.options = *opts;
  if (!integrator.empty()) o.options["integrator"] = integrator;
  o.codec = parse_codec(codec);
  DeformClient client(common.connect());
  if (!quiet) {
    std::fprintf(stderr, "simulate %s: %zu drag frames at %.0f/s, method %s\n",
                 scenario->name.c_str(), scenario->frames.size(), o.drag_fps, o.method.c_str());
  }
  SimulateResult r;
  if (const grpc::Status s = simulate(client, *scenario, o, &r); !s.ok()) return fail(s);
  if (!quiet) {
    const auto opt = r.created.options();
    std::printf("%s: %d points, integrator %s, session %s\n", scenario->name.c_str(),
                r.vertex_count, opt.count("integrator") ? opt.at("integrator").c_str() : "?",
                r.session_id.c_str());
    std::printf(
        "%.2f s simulated in %.2f s (x%.3f), %zu frames received (%.1f/s); %llu frames late, %llu "
        "dropped\n",
        r.simulated_s, r.wall_s, r.wall_s > 0 ? r.simulated_s / r.wall_s : 0.0, r.frames.size(),
        r.wall_s > 0 ? static_cast<double>(r.frames.size()) / r.wall_s : 0.0,
        static_cast<unsigned long long>(r.frames_late),
        static_cast<unsigned long long>(r.frames_dropped));
    std::printf("update latency ms: p50 %s  p99 %s  max %s\n", fmt_ms(r.update_latency.p50).c_str(),
                fmt_ms(r.update_latency.p99).c_str(), fmt_ms(r.update_latency.max).c_str());
  }
  if (!report_path.empty()) {
    std::ofstream f(report_path);
    f << simulate_report(*scenario, o, r).dump(2) << "\n";
    if (!f) return fail(internal_error("cannot write report '" + report_path + "'"));
    if (!quiet) std::printf("wrote %s\n", report_path.c_str());
  }
  if (!out.empty()) {
    if (Status st = write_result(scenario->mesh_path, r.final_positions, out); !st.is_ok())
      return fail(st);
    if (!quiet) std::printf("wrote %s\n", out.c_str());
  }
  return 0;
}

int run_load_test(const Common& common, const std::string& scenario_path, const LoadOptions& base,
                  const std::vector<std::string>& opt_pairs, const std::string& codec,
                  const std::string& report_path, bool quiet) {
  auto scenario = load_scenario(scenario_path);
  if (!scenario.is_ok()) return fail(scenario.status());
  auto opts = parse_options(opt_pairs);
  if (!opts.is_ok()) return fail(opts.status());
  LoadOptions o = base;
  o.options = *opts;
  o.codec = parse_codec(codec);
  DeformClient client(common.connect());
  if (!quiet) {
    std::fprintf(
        stderr, "load: %d sessions of %s, %s, %.0f s (+%.0f s warm-up), method %s\n", o.sessions,
        scenario->name.c_str(),
        o.rate > 0 ? ("open loop at " + fmt_ms(o.rate) + " updates/s each").c_str() : "closed loop",
        o.duration_s, o.warmup_s, scenario_method(*scenario, o.method).c_str());
  }
  // On a terminal one progress line is rewritten in place; into a pipe or a log file (either
  // stream redirected) each report is a line of its own, with no carriage returns.
  const bool tty = isatty(fileno(stdout)) && isatty(fileno(stderr));
  auto progress = [&](double t, std::uint64_t frames, std::uint64_t answered, double p50,
                      double p99, std::uint64_t errors) {
    if (quiet) return;
    std::fprintf(stderr,
                 "%s[%5.1f s] %8llu frames  %8llu answered  last 1 s: p50 %6.2f ms  p99 %6.2f ms  "
                 "errors %llu%s",
                 tty ? "\r" : "", t, static_cast<unsigned long long>(frames),
                 static_cast<unsigned long long>(answered), p50, p99,
                 static_cast<unsigned long long>(errors), tty ? " " : "\n");
  };
  LoadResult r;
  const grpc::Status s = run_load(client, *scenario, o, &r, progress);
  if (!quiet && tty) std::fprintf(stderr, "\n");
  if (!s.ok()) return fail(s);
  std::printf(
      "%d sessions x %d vertices, %.0f s: %.1f frames/s, %llu updates answered, %llu dropped, %llu "
      "errors\n",
      r.sessions, r.vertices, r.measured_s, r.frames_per_s,
      static_cast<unsigned long long>(r.answered),
      static_cast<unsigned long long>(r.updates_dropped),
      static_cast<unsigned long long>(r.errors));
  std::printf("latency ms: p50 %s  p90 %s  p99 %s  max %s\n", fmt_ms(r.latency.p50).c_str(),
              fmt_ms(r.latency.p90).c_str(), fmt_ms(r.latency.p99).c_str(),
              fmt_ms(r.latency.max).c_str());
  std::printf("%.0f bytes/frame, %.1f bits/vertex; client CPU %.0f%% of one core\n",
              r.bytes_per_frame, r.bits_per_vertex, r.client_cpu_percent);
  if (r.simulated) {
    std::printf("simulation: x%.3f real time, %llu frames integrated, %llu late, %llu dropped\n",
                r.real_time_factor, static_cast<unsigned long long>(r.simulated_frames),
                static_cast<unsigned long long>(r.frames_late),
                static_cast<unsigned long long>(r.frames_dropped));
  }
  if (r.reconnections > 0) {
    std::printf("%llu streams reconnected: pause ms p50 %s  p99 %s  max %s\n",
                static_cast<unsigned long long>(r.reconnections),
                fmt_ms(r.reconnection_pause.p50).c_str(), fmt_ms(r.reconnection_pause.p99).c_str(),
                fmt_ms(r.reconnection_pause.max).c_str());
  }
  for (const auto& m : r.error_messages) std::fprintf(stderr, "error: %s\n", m.c_str());
  if (!report_path.empty()) {
    std::ofstream out(report_path);
    out << load_report(*scenario, o, r).dump(2) << "\n";
    if (!out) return fail(internal_error("cannot write report '" + report_path + "'"));
  }
  return r.errors > 0 ? 3 : 0;
}

int run_metrics(const Common& common, bool raw) {
  DeformClient client(common.connect());
  v1::ServerInfo info;
  if (auto s = client.server_info(&info); !s.ok()) return fail(s);
  if (info.metrics_port() == 0) {
    return fail(Status(ErrorCode::FailedPrecondition,
                       "the server's metrics endpoint is disabled (--metrics-address)"));
  }
  const std::string host = common.server.substr(0, common.server.rfind(':'));
  std::string body, error;
  if (!fetch_metrics(host, static_cast<int>(info.metrics_port()), &body, &error)) {
    return fail(Status(ErrorCode::Unavailable, error));
  }
  if (raw) {
    std::fwrite(body.data(), 1, body.size(), stdout);
    return 0;
  }
  const std::string table = format_metrics_summary(summarize_metrics(body));
  std::fwrite(table.data(), 1, table.size(), stdout);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Every decoded frame allocates a few buffers of up to the mesh's size (Draco's attribute
  // buffers, ours). With glibc's defaults such blocks are mmapped or trimmed back to the system
  // and their pages faulted in again for every frame (milliseconds per MB of page faults); keep
  // them in the heap instead, which lowers the closed-loop frame latency of large meshes.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 128 << 20);
  CLI::App app{"deformctl: client of the deformd mesh deformation server"};
  app.require_subcommand(1);
  Common common;
  app.add_option("--server", common.server, "server address HOST:PORT")
      ->envname("DEFORM_SERVER")
      ->capture_default_str();
  app.add_option("--timeout", common.timeout_s, "deadline of unary calls, seconds")
      ->capture_default_str()
      ->check(CLI::Range(0.001, 1e6));
  app.add_option(
         "--retry-for", common.retry_for_s,
         "seconds to keep retrying UNAVAILABLE (a replica restarting or failing over), with "
         "backoff; a broken edit stream reconnects and resumes. 0: fail at once")
      ->envname("DEFORM_RETRY_FOR")
      ->check(CLI::Range(0.0, 86400.0))
      ->capture_default_str();
  app.add_option("--token", common.token, "bearer token")->envname("DEFORM_TOKEN");
  app.add_option("--tls-ca", common.tls_ca, "PEM CA of the server's certificate: connect with TLS")
      ->check(CLI::ExistingFile);
  app.add_option("--tls-cert", common.tls_cert, "PEM client certificate (mutual TLS)")
      ->check(CLI::ExistingFile);
  app.add_option("--tls-key", common.tls_key, "PEM key of --tls-cert")->check(CLI::ExistingFile);
  app.add_option("--tls-server-name", common.tls_server_name,
                 "name to check in the server's certificate");

  std::string method = "arap";
  std::vector<std::string> opts;
  int iterations = 0;

  auto* demo =
      app.add_subcommand("demo", "deform a generated bar over the server and write the result");
  std::string demo_out = "demo.obj";
  int demo_frames = 60;
  demo->add_option("--method", method, "deformation method (see `deformctl methods`)")
      ->capture_default_str();
  demo->add_option("--opt", opts, "method option key=value (repeatable)");
  demo->add_option("--frames", demo_frames, "frames to stream")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  demo->add_option("--iterations", iterations, "iterations per frame (0 = the method's option)")
      ->check(kIterationRange);
  demo->add_option("--out", demo_out, "output mesh (.obj .off .ply .stl .mesh .drc)")
      ->capture_default_str();

  auto* rep = app.add_subcommand("replay",
                                 "replay a recorded scenario (see ../shared/scenarios/README.md)");
  std::string scenario, out, report, codec = "draco";
  double rate = 0;
  bool keep = false, quiet = false;
  rep->add_option("scenario", scenario, "scenario JSON file")->required();
  // Scenario tools: the scenario's default method unless one is named.
  std::string scenario_method_name;
  const char* scenario_method_help =
      "deformation method (default: arap; mvc for a scenario driven by a cage, lattice for one "
      "driven by a lattice)";
  rep->add_option("--method", scenario_method_name, scenario_method_help);
  rep->add_option("--opt", opts, "method option key=value (repeatable)");
  rep->add_option("--iterations", iterations, "iterations per frame (0 = the method's option)")
      ->check(kIterationRange);
  rep->add_option("--rate,--fps", rate,
                  "updates per second (open loop; --fps is the old name); default: as fast as the "
                  "server answers")
      ->check(kRateRange);
  rep->add_option("--codec", codec, "frame codec")
      ->check(CLI::IsMember({"draco", "raw"}))
      ->capture_default_str();
  rep->add_option("--out", out,
                  "write the final mesh (.obj .off .ply .stl .mesh .drc) as the scenario's mesh "
                  "file with new positions: its own polygons (OBJ, OFF, PLY); OBJ to OBJ keeps "
                  "every line (texture coordinates, groups, materials) but v and vn, whose "
                  "normals are recomputed");
  std::string controls_out;
  rep->add_option("--controls-out", controls_out,
                  "write the control structure at the last frame (a cage with its faces, a "
                  "lattice's points) for scenarios driven by one");
  rep->add_option("--report", report,
                  "write a JSON report (per-frame latency, bytes, solver figures)");
  double settle_s = 0, reference_energy = 0;
  rep->add_option("--settle", settle_s,
                  "after the last update's answer, keep the stream open SECONDS after the last "
                  "update (or until a converged refinement frame) and record the refinement "
                  "frames (report: settle, settle_summary)")
      ->check(CLI::Range(0.0, 3600.0));
  rep->add_option("--reference-energy", reference_energy,
                  "the converged energy of the last frame, if known: --settle then reports each "
                  "energy's relative excess over it")
      ->check(CLI::Range(0.0, 1e300));
  rep->add_flag("--keep", keep, "keep the session open afterwards");
  rep->add_flag("--quiet", quiet, "print nothing but errors");

  auto* create = app.add_subcommand("create", "upload a mesh and create a session; prints its id");
  std::string mesh_path, groups_from, label;
  std::vector<std::string> group_specs;
  create->add_option("mesh", mesh_path, "mesh file (.obj .off .ply .stl .mesh .drc)")->required();
  create->add_option("--method", method, "deformation method")->capture_default_str();
  create->add_option("--opt", opts, "method option key=value (repeatable)");
  create->add_option("--group", group_specs,
                     "vertex group NAME:fixed|handle:IDS, ids like 1,2,10-20 (repeatable)");
  create->add_option("--groups-from", groups_from, "take the groups of a scenario file");
  create->add_option("--label", label, "label shown by `deformctl sessions`");
  bool strict = false;
  create->add_flag("--strict", strict,
                   "refuse a mesh with defects (duplicate or degenerate faces, non-manifold "
                   "elements, stray vertices...) instead of treating them (README, Definitions)");
  Controls controls;
  create->add_option("--input", controls.inputs,
                     "auxiliary input ROLE:FILE of a shape-to-shape method (pose, target, "
                     "source_rest; repeatable)");
  create
      ->add_option("--cage", controls.cage,
                   "cage of a cage method (mvc, harmonic, wachspress, barycentric): a closed "
                   "triangle mesh around the mesh, or a planar polygon for a planar mesh")
      ->check(CLI::ExistingFile);
  create->add_option("--lattice", controls.lattice,
                     "lattice of method lattice: degree L,M,N (default 3,3,3)");
  create->add_option("--lattice-box", controls.lattice_box,
                     "lattice box X0,Y0,Z0,X1,Y1,Z1 (default: the mesh's bounding box, padded)");
  create->add_option("--lattice-padding", controls.lattice_padding,
                     "padding of the default lattice box, a fraction of the diagonal (0.05)");
  create->add_option("--markers", controls.markers, kMarkersHelp)->check(CLI::ExistingFile);

  auto* sessions = app.add_subcommand("sessions", "list the server's sessions");
  bool json_out = false;
  sessions->add_flag("--json", json_out, "print JSON");

  auto* close = app.add_subcommand("close", "close a session");
  std::string session_id;
  close->add_option("session", session_id, "session id")->required();

  auto* methods = app.add_subcommand("methods", "list the deformation methods and their options");
  auto* health = app.add_subcommand("health", "check the server's health (exit 0 when SERVING)");
  std::string health_service;
  health->add_option("--service", health_service, "service name (default: the whole server)");
  auto* info = app.add_subcommand("info", "show the server's version and limits");

  auto* deform = app.add_subcommand(
      "deform", "one-shot Deform call: a scenario's mesh at one frame's targets");
  int frame = -1;
  std::string deform_out = "deformed.obj";
  deform->add_option("scenario", scenario, "scenario JSON file (mesh, groups and targets)")
      ->required();
  deform->add_option("--frame", frame, "frame whose targets to use (default: the last)")
      ->check(CLI::Range(0, 100000000));
  deform->add_option("--method", scenario_method_name, scenario_method_help);
  deform->add_option("--opt", opts, "method option key=value (repeatable)");
  deform->add_option("--iterations", iterations, "iterations (0 = the method's option)")
      ->check(kIterationRange);
  deform
      ->add_option("--out", deform_out,
                   "output mesh (.obj .off .ply .stl .mesh .drc), written by the server as "
                   "replay --out writes it: the file's own polygons, and OBJ to OBJ every line "
                   "but v and vn")
      ->capture_default_str();

  auto* shape = app.add_subcommand(
      "shape",
      "one-shot Deform of a mesh file with auxiliary inputs and a drive: the shape-to-shape "
      "methods (interpolate --input pose:B.obj --parameter T; register --input target:B.obj "
      "--parameter N; transfer --input source_rest:S.obj --pose S_posed.obj)");
  ShapeCall shape_call;
  shape->add_option("mesh", shape_call.mesh, "mesh file (the session's mesh)")
      ->required()
      ->check(CLI::ExistingFile);
  shape->add_option("--method", shape_call.method, "method (deformctl methods)")->required();
  shape->add_option("--input", shape_call.inputs, "auxiliary input ROLE:FILE (repeatable)");
  shape->add_option("--parameter", shape_call.parameter, "drive: a parameter");
  shape->add_option("--pose", shape_call.pose, "drive: a whole pose, from a mesh file's positions")
      ->check(CLI::ExistingFile);
  shape->add_option("--opt", shape_call.opts, "method option key=value (repeatable)");
  shape->add_option("--iterations", shape_call.iterations, "iterations (0 = the method's)")
      ->check(kIterationRange);
  shape->add_option("--out", shape_call.out, "output mesh (.obj .off .ply .stl .drc)")
      ->capture_default_str();
  shape->add_option("--markers", shape_call.markers, kMarkersHelp)->check(CLI::ExistingFile);

  ShapeCommands shape_commands;  // transfer, interpolate (client/shape_commands.h)
  add_shape_commands(app, shape_commands);

  auto* sim = app.add_subcommand(
      "simulate",
      "play a scenario's drag on a simulated session (shape_matching): the server steps it in "
      "time and streams every frame; records them for --duration");
  SimulateOptions sim_options;
  std::string integrator, sim_report, sim_out;
  sim->add_option("scenario", scenario, "scenario JSON file (mesh, groups and the drag)")
      ->required();
  sim->add_option("--duration", sim_options.duration_s,
                  "wall seconds to record from the attach (0 = the drag plus 2 s)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 86400.0));
  sim->add_option("--integrator", integrator,
                  "explicit_euler, symplectic_euler, implicit_euler or rk4 (default: the "
                  "method's, symplectic_euler)");
  sim->add_option("--rate,--fps", sim_options.drag_fps,
                  "drag rate: scenario frames sent per second (--fps is the old name)")
      ->capture_default_str()
      ->check(CLI::Range(0.1, 1000.0));
  sim->add_option("--time-scale", sim_options.time_scale,
                  "simulated seconds per wall second (0 = 1, real time)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1000.0));
  sim->add_option("--method", sim_options.method, "a method driven by time")->capture_default_str();
  sim->add_option("--opt", opts, "method option key=value (repeatable), e.g. alpha=0.2");
  sim->add_option("--codec", codec, "frame codec")
      ->check(CLI::IsMember({"draco", "raw"}))
      ->capture_default_str();
  sim->add_option("--report", sim_report, "write a JSON report (every frame's figures)");
  sim->add_option("--out", sim_out, "write the last frame's mesh (.obj .off .ply .stl .drc)");
  sim->add_flag("--keep", sim_options.keep_session,
                "leave the session open at the end (detached: its clock stands still)");
  sim->add_flag("--quiet", quiet, "print nothing but errors");

  auto* metrics = app.add_subcommand("metrics", "summarize the server's Prometheus metrics");
  bool metrics_raw = false;
  metrics->add_flag("--raw", metrics_raw, "print the Prometheus text as served");

  auto* load =
      app.add_subcommand("load", "load and latency test: N sessions replaying a scenario at once");
  LoadOptions load_options;
  std::string load_report_path;
  load->add_option("scenario", scenario, "scenario JSON file")->required();
  load->add_option("--sessions", load_options.sessions, "concurrent sessions, one stream each")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000));
  load->add_option("--duration", load_options.duration_s, "measured seconds")
      ->capture_default_str()
      ->check(CLI::Range(0.1, 86400.0));
  load->add_option("--warmup", load_options.warmup_s, "seconds before measuring")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 3600.0));
  load->add_option("--rate", load_options.rate,
                   "updates per second per session (open loop); 0 = closed loop")
      ->capture_default_str()
      ->check(kRateRange);
  load->add_option("--method", load_options.method, scenario_method_help);
  load->add_option("--opt", opts, "method option key=value (repeatable)");
  load->add_option("--iterations", load_options.iterations,
                   "iterations per frame (0 = the method's option)")
      ->check(kIterationRange);
  load->add_option("--codec", codec, "frame codec")
      ->check(CLI::IsMember({"draco", "raw"}))
      ->capture_default_str();
  load->add_option("--report", load_report_path, "write a JSON report");
  load->add_flag("--quiet", quiet, "no progress line");

  EditCall edit_call;
  auto* edit = add_edit_command(app, edit_call);

  share_global_options(app);  // after every subcommand
  add_value_checks(app);
  CLI11_PARSE(app, argc, argv);
  // Every flag that keeps a command's session (each is false unless its command parsed it).
  open_sessions().keep = *create || keep || sim_options.keep_session ||
                         shape_commands.transfer.keep || shape_commands.interpolate.keep;
  handle_stop_signals(common);

  const auto run = [&]() -> int {
    if (*demo) return run_demo(common, method, opts, demo_frames, iterations, demo_out);
    if (*rep)
      return run_replay(common, scenario, scenario_method_name, opts, iterations, rate, codec, out,
                        report, controls_out, keep, quiet, settle_s, reference_energy);
    if (*create)
      return run_create(common, mesh_path, method, opts, group_specs, groups_from, label, controls,
                        strict);
    if (*sessions) return run_sessions(common, json_out);
    if (*close) {
      DeformClient client(common.connect());
      if (auto s = client.close_session(session_id); !s.ok()) return fail(s);
      return 0;
    }
    if (*methods) return run_methods(common);
    if (*health) return run_health(common, health_service);
    if (*info) return run_info(common);
    if (*deform)
      return run_deform(common, scenario, frame, scenario_method_name, opts, iterations,
                        deform_out);
    if (*shape) return run_shape(common, shape_call);
    if (*sim)
      return run_simulate(common, scenario, sim_options, opts, integrator, codec, sim_report,
                          sim_out, quiet);
    if (int rc = 1; run_shape_commands(shape_commands, common.connect(), &rc)) return rc;
    if (*metrics) return run_metrics(common, metrics_raw);
    if (*load)
      return run_load_test(common, scenario, load_options, opts, codec, load_report_path, quiet);
    if (*edit) {
      const grpc::Status s = run_edit(common.connect(), edit_call);
      return s.ok() ? 0 : fail(s);
    }
    return 1;
  };
  const int rc = run();
  close_open_sessions(common, nullptr);  // what a failed command left open
  return rc;
}
