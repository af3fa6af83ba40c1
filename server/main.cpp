// deformd: the deformation server.
#include <pthread.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <fstream>
#include <iostream>

#include "server/server.h"
#include "server/version.h"

int main(int argc, char** argv) {
  deform::server::ServerOptions options;
  std::string log_level = "info";
  std::string port_file;
  double grace_s = 5.0;

  CLI::App app{"deformd: real-time mesh deformation server (gRPC, deform.v1.Deformation)"};
  app.set_version_flag("--version", deform::server::kVersion);
  app.add_option("--address", options.address, "host:port to listen on (port 0 picks a free port)")
      ->capture_default_str();
  app.add_option("--threads", options.solver_threads,
                 "solver threads (0 = one per hardware thread)")
      ->capture_default_str();
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, critical or off")
      ->capture_default_str()
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  app.add_option("--quantization", options.quantization,
                 "default frame quantization step, as a fraction of the bounding-box diagonal")
      ->capture_default_str()
      ->check(CLI::Range(1e-9, 1.0));
  app.add_option("--max-sessions", options.limits.max_sessions, "most sessions held at once")
      ->capture_default_str();
  app.add_option("--max-vertices", options.limits.max_vertices, "most vertices per mesh")
      ->capture_default_str();
  app.add_option("--max-upload-bytes", options.limits.max_upload_bytes, "largest mesh upload")
      ->capture_default_str();
  app.add_option("--max-message-bytes", options.limits.max_message_bytes,
                 "largest gRPC message received")
      ->capture_default_str();
  app.add_option("--draco-memory-bytes", options.limits.draco_memory_bytes,
                 "address-space limit of the sandboxed decoder of uploaded Draco meshes")
      ->capture_default_str();
  app.add_option("--max-memory-bytes", options.limits.max_memory_bytes,
                 "memory all sessions may hold together (0 = 60% of RAM)")
      ->capture_default_str();
  app.add_flag("--strict-meshes", options.limits.strict_meshes,
               "refuse meshes with defects (degenerate, duplicate or non-manifold faces, "
               "unreferenced vertices) in every CreateSession and Deform, as their strict does");
  app.add_option("--max-uploads", options.limits.max_concurrent_uploads,
                 "CreateSession uploads open at once (more are RESOURCE_EXHAUSTED)")
      ->capture_default_str();
  app.add_option("--upload-idle-s", options.limits.upload_idle_s,
                 "an upload that sends nothing for this long is cancelled")
      ->capture_default_str();
  app.add_option(
         "--factorization-ttl-s", options.limits.factorization_ttl_s,
         "an idle session frees its factorization after this long (rebuilt on the next edit)")
      ->capture_default_str();
  app.add_option("--session-ttl-s", options.limits.session_ttl_s,
                 "an idle session is closed after this long")
      ->capture_default_str();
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
                 "per iteration)")
      ->capture_default_str()
      ->check(CLI::Range(-1.0, 1.0));
  app.add_option(
         "--frame-part-vertices", options.stream.frame_part_vertices,
         "split Draco frames into parts of this many vertices, coded in parallel (0 = never)")
      ->capture_default_str()
      ->check(CLI::Range(0, 1 << 30));
  app.add_option("--frame-max-parts", options.stream.frame_max_parts,
                 "most parts per frame (0 = one per hardware thread)")
      ->capture_default_str()
      ->check(CLI::Range(0, 64));
  app.add_option("--shutdown-grace", grace_s, "seconds open calls get to finish on SIGINT/SIGTERM")
      ->capture_default_str();
  options.metrics_address = "127.0.0.1:9464";
  app.add_option("--metrics-address", options.metrics_address,
                 "host:port of the Prometheus /metrics endpoint (empty disables it)")
      ->capture_default_str();
  app.add_option("--data-dir", options.data_dir,
                 "keep session snapshots here and restore them at start (empty: memory only)");
  app.add_option("--snapshot-interval-ms", options.snapshot_interval_ms,
                 "while a session is edited, snapshot its targets at most this often")
      ->capture_default_str()
      ->check(CLI::Range(10, 3'600'000));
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
  app.add_option("--port-file", port_file, "write the bound port to this file once listening");
  CLI11_PARSE(app, argc, argv);

  auto logger = spdlog::stderr_color_mt("deformd");
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::from_str(log_level));
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ %v");

  // Signals are taken synchronously by this thread; every other thread inherits the mask.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  std::signal(SIGPIPE, SIG_IGN);

  auto server = deform::server::DeformServer::start(options);
  if (!server.is_ok()) {
    spdlog::critical("{}", server.status().message());
    return 1;
  }
  if (!port_file.empty()) {
    const std::string tmp = port_file + ".tmp";
    {
      std::ofstream out(tmp);
      out << (*server)->port() << "\n";
    }
    std::rename(tmp.c_str(), port_file.c_str());
  }

  int sig = 0;
  sigwait(&signals, &sig);
  spdlog::info("received {}, shutting down", sig == SIGINT ? "SIGINT" : "SIGTERM");
  const bool saved =
      (*server)->shutdown(std::chrono::milliseconds(static_cast<long>(grace_s * 1000)));
  (*server)->wait();
  return saved ? 0 : 1;  // a final snapshot that failed loses sessions: say so to the supervisor
}
