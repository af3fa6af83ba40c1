// Configuration of deformd: one struct of sub-structs with defaults, parsed once in main().
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace deform::server {

struct LimitOptions {
  std::size_t max_sessions = 256;
  std::size_t max_vertices = 5'000'000;         ///< per mesh
  std::size_t max_upload_bytes = 1ull << 30;    ///< per CreateSession upload (1 GiB)
  std::size_t max_message_bytes = 64ull << 20;  ///< per gRPC message received (64 MiB)
  std::size_t max_concurrent_factorizations =
      1;                                      ///< mesh precomputations and factorizations at once
  std::size_t max_queued_factorizations = 8;  ///< waiting beyond those; more is RESOURCE_EXHAUSTED
  /// Memory all sessions may hold together (meshes, models, factorizations); 0 = 60% of RAM.
  std::size_t max_memory_bytes = 0;
  /// An idle session (no stream, no call) loses its factorization after this long (it is rebuilt
  /// on the next edit) and is closed after session_ttl_s.
  double factorization_ttl_s = 300;
  double session_ttl_s = 24 * 3600;
  std::size_t draco_memory_bytes = 2ull << 30;  ///< address space of the sandboxed Draco decoder
  std::size_t max_concurrent_uploads = 16;      ///< CreateSession uploads open at once
  /// An upload that sends nothing for this long is cancelled (the client sees CANCELLED).
  double upload_idle_s = 30;
  /// What a session's peak memory is estimated at, per vertex, before anything is built (the
  /// benchmarks' peak RSS growth of an ARAP session is 580-930 B/vertex): a mesh whose
  /// estimate does not fit the budget is refused before its precomputation starts.
  std::size_t estimated_bytes_per_vertex = 1024;
  /// Every CreateSession and Deform is strict (as if its `strict` were set): meshes with the
  /// defects mesh/repair.h treats are refused instead (deformd --strict-meshes).
  bool strict_meshes = false;
};

struct StreamOptions {
  /// Frames written but not yet acknowledged, at most (the client's Ack returns credit).
  int credit_window = 2;
  /// A stream whose client acknowledges nothing for this long while frames wait is closed
  /// with RESOURCE_EXHAUSTED (the client stopped reading).
  int max_lag_ms = 10'000;
  /// Iterative methods: when no update arrives for this long after a solve that did not
  /// converge, the server keeps iterating and streams refinement frames. Longer than the gap
  /// between a 60 Hz drag's updates; a refinement that starts in a slower drag's pause ends at
  /// the next update after at most one iteration (Session::superseded).
  int refine_delay_ms = 30;
  /// The same delay after a solve that met the method's own (looser) stopping rule, to be
  /// refined to the refinement's rule below: once the handles have rested this long (or
  /// refine_delay_ms, if longer).
  int refine_settle_delay_ms = 250;
  /// Iterations per refinement frame.
  int refine_chunk_iterations = 8;
  /// Refinement iterations per target set, at most (then the solve is left as it is).
  int refine_max_iterations = 2000;
  /// Refinement solves of surface ARAP: Anderson acceleration with this window (iterates
  /// kept; SolveOptions::accelerate); 0 = plain iterations. Drag solves never accelerate.
  int refine_anderson = 5;
  /// Refinement solves: stop when the estimated energy still to lose is below this fraction
  /// of the energy (StopRule::EstimatedExcess); negative = the method's own tolerance and rule.
  double refine_tolerance = 1e-5;
  /// Refinement solves of ARAP: stop instead when no vertex has more than this many
  /// quantization steps still to travel (SolveOptions::move_tolerance): later iterations would
  /// not change the frame a client sees. The estimate assumes a steady rate, which accelerated
  /// iterations do not keep, hence a two-hundredth of a step: replaying armadillo-wave's drag
  /// with different updates merged (as load merges them) and refining as deformd does, 12
  /// histories stopped up to 3.2 steps short of the converged mesh at 0.02, 24 at most 0.2 at
  /// 0.005, for ~20% more iterations. 0 = the energy rule above.
  double refine_grid_steps = 0.005;
  /// Draco frames for clients that accept parts (Attach.accept_parts) are split into one part
  /// per this many vertices (or changed entries), at most frame_max_parts (0 = one per hardware
  /// thread), coded concurrently; 0 never splits.
  int frame_part_vertices = 16384;
  int frame_max_parts = 0;
};

struct SecurityOptions {
  std::string tls_cert;       ///< PEM certificate chain: serve TLS (with tls_key)
  std::string tls_key;        ///< PEM private key
  std::string tls_client_ca;  ///< PEM CA bundle: require and verify client certificates (mTLS)
  std::string tokens_file;    ///< "TOKEN IDENTITY" lines: require a bearer token on every call
};

struct LogOptions {
  std::string level = "info";  ///< trace, debug, info, warn, error, critical or off
  /// "text": one human line per record; "json": one JSON object per line (time, level, logger,
  /// message) for log collectors.
  std::string format = "text";
};

/// Replicas that share their sessions through Redis (server/replication.h): each session is
/// held by one replica under a lease; the others restore it from Redis on demand.
struct ReplicationOptions {
  std::string redis;       ///< host:port of Redis; empty: sessions are this replica's own
  std::string replica_id;  ///< this replica's name in leases, unique; empty: <hostname>:<port>
  /// A replica that stops renewing a lease (it died) loses it after this long; leases are
  /// renewed every third of it.
  int lease_ms = 1000;
};

struct ServerOptions {
  /// host:port to listen on; port 0 picks a free port (see DeformServer::port()).
  std::string address = "127.0.0.1:50051";
  /// Solver threads; 0 = one per hardware thread.
  std::size_t solver_threads = 0;
  /// Default quantization step of frames, as a fraction of the rest bounding-box diagonal.
  double quantization = 1.0 / 16384.0;
  LimitOptions limits;
  StreamOptions stream;
  SecurityOptions security;
  /// host:port of the Prometheus /metrics endpoint; empty disables it.
  std::string metrics_address;
  /// Folder for session snapshots; empty keeps sessions in memory only.
  std::string data_dir;
  /// While a session is edited, its targets are snapshotted at most this often.
  int snapshot_interval_ms = 1000;
  ReplicationOptions replication;
  LogOptions log;
  /// deformd's process settings (main.cpp), kept here so that flags, environment and config file
  /// set them like the rest (server/config.h): seconds open calls get to finish on SIGINT/SIGTERM,
  /// and a file to write the bound port to once listening (empty: none).
  double shutdown_grace_s = 5.0;
  std::string port_file;
};

}  // namespace deform::server
