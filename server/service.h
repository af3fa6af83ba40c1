// The deform.v1.Deformation service: handlers translate between the wire and core/, and run
// heavy work (parsing, precomputation, factorization, one-shot solves) on a bounded pool so
// gRPC's threads stay free.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <span>
#include <string_view>

#include "deform/snapshot/v1/snapshot.pb.h"
#include "deform/v1/deform.grpc.pb.h"
#include "mesh/validate.h"
#include "server/metrics.h"
#include "server/options.h"
#include "server/request_validation.h"
#include "server/session.h"
#include "server/thread_pool.h"
#include "server/timer.h"

namespace deform::server {

class SnapshotStore;
class Replication;
struct LoadedSession;

/// A session just built, with what it took.
struct BuiltSession {
  std::shared_ptr<Session> session;
  double parse_ms = 0, validate_ms = 0, precompute_ms = 0, factorize_ms = 0;
  ValidationReport report;
  std::vector<Repair> repairs;  ///< the defects accepted and their treatments (mesh/repair.h)
};

class DeformationService final : public v1::Deformation::CallbackService {
 public:
  /// `tokens_required`: every call must carry a bearer token (the server installs the
  /// interceptor that checks it).
  explicit DeformationService(const ServerOptions& options, bool tokens_required = false);
  ~DeformationService() override;

  grpc::ServerReadReactor<v1::CreateSessionRequest>* CreateSession(
      grpc::CallbackServerContext* context, v1::CreateSessionResponse* response) override;
  grpc::ServerUnaryReactor* SetGroups(grpc::CallbackServerContext* context,
                                      const v1::SetGroupsRequest* request,
                                      v1::SetGroupsResponse* response) override;
  grpc::ServerBidiReactor<v1::EditRequest, v1::EditResponse>* Edit(
      grpc::CallbackServerContext* context) override;
  grpc::ServerUnaryReactor* Deform(grpc::CallbackServerContext* context,
                                   const v1::DeformRequest* request,
                                   v1::DeformResponse* response) override;
  grpc::ServerUnaryReactor* GetSession(grpc::CallbackServerContext* context,
                                       const v1::GetSessionRequest* request,
                                       v1::SessionInfo* response) override;
  grpc::ServerUnaryReactor* ListSessions(grpc::CallbackServerContext* context,
                                         const v1::ListSessionsRequest* request,
                                         v1::ListSessionsResponse* response) override;
  grpc::ServerUnaryReactor* CloseSession(grpc::CallbackServerContext* context,
                                         const v1::CloseSessionRequest* request,
                                         v1::CloseSessionResponse* response) override;
  grpc::ServerUnaryReactor* ListMethods(grpc::CallbackServerContext* context,
                                        const v1::ListMethodsRequest* request,
                                        v1::ListMethodsResponse* response) override;
  grpc::ServerUnaryReactor* GetServerInfo(grpc::CallbackServerContext* context,
                                          const v1::GetServerInfoRequest* request,
                                          v1::ServerInfo* response) override;

  SessionManager& sessions() { return sessions_; }
  /// Refuses new sessions, uploads, one-shot calls and attaches with UNAVAILABLE from now on.
  void begin_drain() { draining_ = true; }
  bool draining() const { return draining_; }
  /// Calls being handled right now (unary calls, uploads, Edit streams).
  int inflight() const { return inflight_.load(); }
  /// Counts a call in flight for as long as the returned guard lives.
  struct CallGuard {
    std::atomic<int>* counter;
    explicit CallGuard(std::atomic<int>* c) : counter(c) { ++*counter; }
    CallGuard(CallGuard&& o) noexcept : counter(o.counter) { o.counter = nullptr; }
    CallGuard(const CallGuard&) = delete;
    ~CallGuard() {
      if (counter) --*counter;
    }
  };
  CallGuard track_call() { return CallGuard(&inflight_); }
  /// UNAVAILABLE while draining or restoring.
  Status admit_new_work() const;
  /// RESOURCE_EXHAUSTED when `extra` more bytes would exceed the memory budget (what the
  /// sessions hold plus the buffers of uploads in progress).
  Status admit_memory(std::size_t extra, const char* what) const;
  /// Memory reserved for work in progress (a parse, a precomputation), counted against the
  /// budget until it ends.
  class Reservation {
   public:
    explicit Reservation(DeformationService& service) : service_(service) {}
    Reservation(const Reservation&) = delete;
    Reservation& operator=(const Reservation&) = delete;
    ~Reservation() { release(); }
    /// RESOURCE_EXHAUSTED naming `what` when `bytes` more do not fit.
    Status add(std::size_t bytes, const char* what);
    void release();

   private:
    DeformationService& service_;
    std::size_t bytes_ = 0;
  };
  /// Reserves a place for an upload (--max-uploads); RESOURCE_EXHAUSTED when all are taken.
  /// The guard gives it back.
  Result<std::shared_ptr<CallGuard>> admit_upload();
  /// Counts `bytes` more of upload buffers or work in progress against the memory budget
  /// (RESOURCE_EXHAUSTED naming `what` when they do not fit); release_bytes gives them back.
  Status reserve_bytes(std::size_t bytes, const char* what = "the upload");
  void release_bytes(std::size_t bytes);
  /// Reserves a place for a precomputation or factorization; RESOURCE_EXHAUSTED when too many
  /// run or wait already. The guard gives it back.
  Result<std::shared_ptr<CallGuard>> admit_heavy_work();
  std::size_t memory_budget() const { return memory_budget_; }
  /// The caller of a call (see auth.h). Errors: Unauthenticated.
  Result<std::string> caller(const grpc::CallbackServerContext& context) const;
  /// The session `id`, if the caller owns it. Errors: NotFound, PermissionDenied, DataLoss...
  Result<std::shared_ptr<Session>> owned_session(const grpc::CallbackServerContext& context,
                                                 const std::string& id);

  /// Parses, validates, precomputes and registers a session (and factorizes its groups).
  /// `cancelled` is polled between the phases. Runs on the caller's thread.
  /// A session restored under its id (spec.id) is not counted against the memory budget
  /// (it was admitted when created) unless `admit_restored` (a restore from Redis: created on
  /// another replica).
  Result<BuiltSession> build_session(const SessionSpec& spec,
                                     const std::atomic<bool>* cancelled = nullptr,
                                     bool admit_restored = false);

  /// Persistence (no-ops without --data-dir and --redis). A failure is logged, counted
  /// (metrics, GetServerInfo) and returned as Unavailable naming the session, not the file.
  /// persist_mesh also records the marker pairs the session was built with (`markers`, from
  /// its SessionSpec: the model consumed them and the session does not keep them); with
  /// --redis it takes the session's lease first.
  Status persist_mesh(const Session& session, const std::vector<std::pair<int, int>>& markers);
  Status persist_state(Session& session, bool only_if_changed);
  /// A session closed: its snapshot and its Redis keys go.
  void forget(const std::string& session_id);
  /// A session dropped from this replica (another holds it now): only its local snapshot goes.
  void forget_snapshot(const std::string& session_id);
  /// Rebuilds a stored session (from --data-dir or Redis) under its id, at its state's
  /// targets and sequence. Errors: ResourceExhausted (the session limit), else DataLoss
  /// naming the session and what went wrong.
  /// `admit`: count it against the memory budget (build_session's admit_restored).
  Result<std::shared_ptr<Session>> restore_session(const LoadedSession& stored, bool admit = false);
  /// --redis: connects this replica (named `replica_id`) to Redis and starts renewing leases.
  /// Errors: InvalidArgument for a bad address.
  Status start_replication(const std::string& replica_id);
  /// Draining, after the final snapshot: lets every Redis lease go.
  void release_leases();
  /// Closes a session nobody was told about and removes its snapshot.
  void discard_session(const std::string& id);
  /// Opens --data-dir and restores every session in it on the precompute pool, then calls
  /// `done` (the server turns SERVING). Errors: FailedPrecondition when the folder is unusable.
  Status restore_async(std::function<void()> done);
  /// Snapshots every session's state (at shutdown); false when any snapshot failed.
  bool persist_all();
  const ServerOptions& options() const { return options_; }
  ThreadPool& heavy_pool() { return heavy_pool_; }
  ThreadPool& solver_pool() { return solver_pool_; }
  SolverThreads& solver_threads() { return solver_threads_; }
  Timer& timer() { return timer_; }
  Metrics& metrics() { return metrics_; }
  /// The host:port the server is bound to, for GetServerInfo (DeformServer::start sets it once
  /// listening: with port 0 only then is the port known).
  void set_listen_address(const std::string& address);

 private:
  // Declaration order matters: the pools are destroyed (running their queued tasks) before
  // the sessions and the timer those tasks refer to; the destructor stops the timer first.
  const ServerOptions options_;
  const bool tokens_required_;
  const std::size_t memory_budget_;
  std::atomic<int> heavy_inflight_{0};
  std::atomic<int> uploads_{0};
  std::atomic<std::size_t> reserved_bytes_{0};  ///< uploads' buffers and builds in progress
  std::mutex reserve_mu_;                       ///< orders reserve_bytes' check and add
  std::atomic<bool> draining_{false};
  std::atomic<int> inflight_{0};
  std::atomic<bool> restoring_{false};
  Timer timer_;
  Metrics metrics_;
  SolverThreads solver_threads_;  ///< the cores lent to running solves (outlives the pools)
  std::unique_ptr<SnapshotStore> store_;
  std::shared_ptr<Replication> replication_;  ///< --redis (stopped and released first)
  SessionManager sessions_;
  ThreadPool solver_pool_;    ///< solves and frame encoding
  ThreadPool heavy_pool_;     ///< uploads' parsing and precomputation, factorizations, Deform
  ThreadPool snapshot_pool_;  ///< snapshot writes (fsync stays off the solver threads)

  Status snapshot_failed(const std::string& session_id, const Status& s);
  std::atomic<std::uint64_t> snapshot_failures_{0};
  std::mutex snapshot_error_mu_;
  std::string last_snapshot_error_;  ///< the newest failure: session and code
  const std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
  std::mutex listen_address_mu_;
  std::string listen_address_;

  void schedule_snapshots();
  void restore_all();
  void schedule_reaper();
  void reap();
};

/// Fills SessionInfo for a session.
void session_info(const Session& session, v1::SessionInfo* out);
/// What a store records of a session's mesh and how it is deformed (`markers`: the marker
/// pairs it was built with).
snapshot::v1::SessionMesh session_mesh(const Session& session,
                                       const std::vector<std::pair<int, int>>& markers);

}  // namespace deform::server
