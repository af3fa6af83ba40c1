#include "server/config.h"

#include <toml++/toml.h>

#include <CLI/CLI.hpp>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <sstream>

#include "common/number_text.h"
#include "server/version.h"
#include "stream/quantization.h"

namespace deform::server {

std::string env_name(const std::string& flag_name) {
  std::string out = "DEFORMD_";
  for (const char c : flag_name)
    out += c == '-' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

namespace {

// Options that are not settings: they name no value of ServerOptions.
bool is_setting(const CLI::Option& o) {
  const std::string name = o.get_single_name();
  return !name.empty() && name != "help" && name != "version" && name != "config";
}

// A TOML value as the text a flag would carry.
Result<std::string> value_text(const toml::node& node) {
  if (const auto* s = node.as_string()) return s->get();
  if (const auto* i = node.as_integer()) return std::to_string(i->get());
  if (const auto* b = node.as_boolean()) return std::string(b->get() ? "true" : "false");
  if (const auto* f = node.as_floating_point()) {
    std::ostringstream out;
    out.precision(17);
    out << f->get();
    return out.str();
  }
  return invalid_argument("the value must be a string, number or boolean (no tables or arrays)");
}

}  // namespace

void add_server_options(CLI::App& app, ServerOptions& options, std::string& config_file) {
  // deformd serves metrics by default; the struct's default (off) suits in-process servers.
  options.metrics_address = "127.0.0.1:9464";
  app.add_option("--config", config_file,
                 "TOML file of settings: `name = value` lines, names as the flags without '--' "
                 "(flags and environment variables take precedence over it)")
      ->envname("DEFORMD_CONFIG")
      ->check(CLI::ExistingFile);
  app.add_option("--address", options.address, "host:port to listen on (port 0 picks a free port)")
      ->capture_default_str();
  app.add_option("--threads", options.solver_threads,
                 "solver threads (0 = one per hardware thread)")
      ->capture_default_str()
      ->check(CLI::Range(0, 1024));
  app.add_option("--log-level", options.log.level,
                 "trace, debug, info, warn, error, critical or off")
      ->capture_default_str()
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  app.add_option("--log-format", options.log.format,
                 "text (one line per record) or json (one JSON object per line: time, level, "
                 "logger, message)")
      ->capture_default_str()
      ->check(CLI::IsMember({"text", "json"}));
  app.add_option("--quantization", options.quantization,
                 "default frame quantization step, as a fraction of the bounding-box diagonal")
      ->capture_default_str()
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            // The grid's own rule and message (text that is no number: the conversion's).
            double v = 0;
            if (!read_number(text, &v)) return "";
            const auto grid = QuantizationGrid::for_bounds({}, v);
            return grid.is_ok() ? "" : grid.status().message();
          },
          "in [2^" + std::to_string(std::ilogb(QuantizationGrid::kMinFraction)) + ", 1]",
          "quantization"));
  // Sizes and counts are unsigned in ServerOptions, where a negative value would wrap around to
  // a huge limit: each has its range.
  constexpr std::int64_t kTiB = std::int64_t{1} << 40;
  app.add_option("--max-sessions", options.limits.max_sessions, "most sessions held at once")
      ->capture_default_str()
      ->check(CLI::Range(1, 1'000'000));
  app.add_option("--max-vertices", options.limits.max_vertices, "most vertices per mesh")
      ->capture_default_str()
      ->check(CLI::Range(4, 2'147'483'647));
  app.add_option("--max-upload-bytes", options.limits.max_upload_bytes, "largest mesh upload")
      ->capture_default_str()
      ->check(CLI::Range(std::int64_t{1}, kTiB));
  app.add_option("--max-message-bytes", options.limits.max_message_bytes,
                 "largest gRPC message received")
      ->capture_default_str()
      ->check(CLI::Range(1024, 2'147'483'647));
  app.add_option("--draco-memory-bytes", options.limits.draco_memory_bytes,
                 "address-space limit of the sandboxed decoder of uploaded Draco meshes")
      ->capture_default_str()
      ->check(CLI::Range(std::int64_t{16} << 20, 64 * kTiB));
  app.add_option("--max-memory-bytes", options.limits.max_memory_bytes,
                 "memory all sessions may hold together (0 = 60% of RAM)")
      ->capture_default_str()
      ->check(CLI::Range(std::int64_t{0}, 1024 * kTiB));
  app.add_flag("--strict-meshes", options.limits.strict_meshes,
               "refuse meshes with defects (degenerate, duplicate or non-manifold faces, "
               "unreferenced vertices) in every CreateSession and Deform, as their strict does");
  app.add_option("--max-uploads", options.limits.max_concurrent_uploads,
                 "CreateSession uploads open at once (more are RESOURCE_EXHAUSTED)")
      ->capture_default_str()
      ->check(CLI::Range(1, 4096));
  app.add_option("--upload-idle-s", options.limits.upload_idle_s,
                 "an upload that sends nothing for this long is cancelled")
      ->capture_default_str()
      ->check(CLI::Range(0.001, 86'400.0));
  app.add_option(
         "--factorization-ttl-s", options.limits.factorization_ttl_s,
         "an idle session frees its factorization after this long (rebuilt on the next edit)")
      ->capture_default_str()
      ->check(CLI::Range(0.001, 1e9));
  app.add_option("--session-ttl-s", options.limits.session_ttl_s,
                 "an idle session is closed after this long")
      ->capture_default_str()
      ->check(CLI::Range(0.001, 1e9));
  app.add_option("--max-factorizations", options.limits.max_concurrent_factorizations,
                 "mesh precomputations and factorizations run at once")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  app.add_option("--credit-window", options.stream.credit_window,
                 "frames a stream may have written but unacknowledged")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  app.add_option("--max-lag-ms", options.stream.max_lag_ms,
                 "close a stream whose client acknowledges nothing for this long while frames wait")
      ->capture_default_str()
      ->check(CLI::Range(10, 3'600'000));
  app.add_option("--refine-delay-ms", options.stream.refine_delay_ms,
                 "iterative methods: keep refining once no update came for this long (an update "
                 "that comes during a refinement ends it after the current iteration)")
      ->capture_default_str()
      ->check(CLI::Range(0, 60'000));
  app.add_option("--refine-settle-delay-ms", options.stream.refine_settle_delay_ms,
                 "the same, after a solve that met the method's own tolerance (refined then to "
                 "the tighter --refine-grid-steps rule)")
      ->capture_default_str()
      ->check(CLI::Range(0, 60'000));
  app.add_option("--refine-chunk-iterations", options.stream.refine_chunk_iterations,
                 "iterations per refinement frame")
      ->capture_default_str()
      ->check(CLI::Range(1, 10'000));
  app.add_option("--refine-anderson", options.stream.refine_anderson,
                 "ARAP refinement after the handles stop: Anderson acceleration with this window "
                 "(0 = plain iterations; the drag's iterations are never accelerated)")
      ->capture_default_str()
      ->check(CLI::Range(0, 32));
  app.add_option("--refine-tolerance", options.stream.refine_tolerance,
                 "refinement stops when the estimated energy still to lose is below this "
                 "fraction of the energy (negative: the method's tolerance, as a relative change "
                 "per iteration); ARAP only with --refine-grid-steps 0")
      ->capture_default_str()
      ->check(CLI::Range(-1.0, 1.0));
  app.add_option("--refine-grid-steps", options.stream.refine_grid_steps,
                 "ARAP refinement stops when no vertex has more than this many quantization "
                 "steps still to travel at the observed rate of convergence (0: the "
                 "--refine-tolerance energy rule)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1000.0));
  app.add_option(
         "--frame-part-vertices", options.stream.frame_part_vertices,
         "split Draco frames into parts of this many vertices, coded in parallel (0 = never)")
      ->capture_default_str()
      ->check(CLI::Range(0, 1 << 30));
  app.add_option("--frame-max-parts", options.stream.frame_max_parts,
                 "most parts per frame (0 = one per hardware thread)")
      ->capture_default_str()
      ->check(CLI::Range(0, 64));
  app.add_option("--shutdown-grace", options.shutdown_grace_s,
                 "seconds open calls get to finish on SIGINT/SIGTERM")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 3600.0));
  app.add_option("--metrics-address", options.metrics_address,
                 "host:port of the Prometheus /metrics endpoint (empty disables it)")
      ->capture_default_str();
  app.add_option("--data-dir", options.data_dir,
                 "keep session snapshots here and restore them at start (empty: memory only)");
  app.add_option("--snapshot-interval-ms", options.snapshot_interval_ms,
                 "while a session is edited, snapshot its targets at most this often")
      ->capture_default_str()
      ->check(CLI::Range(10, 3'600'000));
  app.add_option("--redis", options.replication.redis,
                 "host:port of a Redis shared by replicas: sessions (mesh and state, written like "
                 "--data-dir snapshots) and per-session leases live there, and a replica asked "
                 "for a session it does not hold restores it from there (empty: off)");
  app.add_option("--replica-id", options.replication.replica_id,
                 "this replica's name in Redis leases, unique per replica (default: "
                 "<hostname>:<port>)");
  app.add_option("--lease-ms", options.replication.lease_ms,
                 "with --redis: a replica that stops renewing a session's lease (renewed every "
                 "third of it) loses the session to another after this long")
      ->capture_default_str()
      ->check(CLI::Range(30, 600'000));
  app.add_option("--tls-cert", options.security.tls_cert, "PEM certificate chain: serve TLS")
      ->check(CLI::ExistingFile);
  app.add_option("--tls-key", options.security.tls_key, "PEM private key of --tls-cert")
      ->check(CLI::ExistingFile);
  app.add_option("--tls-client-ca", options.security.tls_client_ca,
                 "PEM CA bundle: require client certificates signed by it (mutual TLS)")
      ->check(CLI::ExistingFile);
  app.add_option("--tokens", options.security.tokens_file,
                 "file of 'TOKEN IDENTITY' lines: every call needs 'authorization: Bearer TOKEN'")
      ->check(CLI::ExistingFile);
  app.add_option("--port-file", options.port_file,
                 "write the bound port to this file once listening");
  // A range check lets NaN through (every comparison with it is false): floating-point
  // settings refuse NaN and infinities first.
  const CLI::Validator finite([](std::string& text) { return non_finite_number_error(text); }, "",
                              "finite");
  for (CLI::Option* o : app.get_options()) {
    if (!is_setting(*o)) continue;
    o->envname(env_name(o->get_single_name()));
    if (o->get_type_name().find("FLOAT") != std::string::npos) o->check(finite);
  }
  app.footer(
      "Every setting comes, in this order of precedence, from its flag, its environment variable "
      "(shown as Env: above, DEFORMD_ and the flag's name in upper case with '_' for '-'), the "
      "--config file (key = the flag's name without '--', e.g. max-sessions = 64) or its "
      "default.");
}

Status apply_config_file(CLI::App& app, const std::string& path) {
  toml::table table;
  try {
    table = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    return invalid_argument("config " + path + ":" + std::to_string(e.source().begin.line) + ": " +
                            std::string(e.description()));
  }
  for (auto&& [key, node] : table) {
    const std::string name(key.str());
    const std::string where = "config " + path + ":" + std::to_string(key.source().begin.line);
    CLI::Option* option = app.get_option_no_throw("--" + name);
    if (option == nullptr || !is_setting(*option))
      return invalid_argument(where + ": unknown key '" + name + "' (see deformd --help)");
    auto text = value_text(node);
    if (!text.is_ok())
      return invalid_argument(where + ": '" + name + "': " + text.status().message());
    if (option->count() > 0) continue;  // a flag or the environment set it
    try {
      option->add_result(*text);
      option->run_callback();
    } catch (const CLI::Error& e) {
      return invalid_argument(where + ": '" + name + "' = " + *text + ": " + e.what());
    }
  }
  return Status::ok();
}

int parse_server_command_line(int argc, char** argv, ServerOptions& options) {
  CLI::App app{"deformd: real-time mesh deformation server (gRPC, deform.v1.Deformation)"};
  app.set_version_flag("--version", kVersion);
  std::string config_file;
  add_server_options(app, options, config_file);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (!config_file.empty()) {
    if (const Status s = apply_config_file(app, config_file); !s.is_ok()) {
      std::fprintf(stderr, "deformd: %s\n", s.message().c_str());
      return 2;
    }
  }
  return -1;
}

}  // namespace deform::server
