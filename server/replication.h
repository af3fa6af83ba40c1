// Replicas sharing sessions through Redis (deformd --redis): the glue between the service and
// RedisStore (redis_store.h).
//
// A replica holds the sessions it created or restored, each under a lease it renews every
// third of --lease-ms, and writes their mesh (once) and state (with the --data-dir snapshots:
// at creation, when the groups change, every --snapshot-interval-ms while edited) to Redis.
// A request for a session this replica does not hold but Redis has starts a restore here and
// is answered UNAVAILABLE ("being restored on this replica; retry"): the restore takes the
// lease (asking a live holder to hand the session over, or taking a dead holder's lapsed
// lease), reads the blobs and rebuilds the session as a --data-dir restore does. A holder
// that loses its lease, or is asked for a handoff (it writes the final state and lets go),
// drops the session: its stream ends UNAVAILABLE "session moved to another replica".
//
// While Redis is down the replica keeps serving what it holds; a write that fails marks the
// session dirty, and once Redis answers again each dirty session's lease is renewed (or
// retaken, when Redis lost it) and its mesh and state rewritten.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "deform/v1/deform.pb.h"
#include "server/redis_store.h"
#include "server/thread_pool.h"

namespace deform::server {

class DeformationService;
class Session;

/// Where a session this replica knows of stands. Transitions (Replication::transition_locked,
/// the only place they happen):
///   (none) --Restore--> Restoring --Acquired--> Held      a restore on demand
///   (none) --Acquired--> Held                              created here, or adopted at start
///   Held --Handoff--> Moving                               another replica asked for it
///   any --Gone--> (none)          closed, lost, handed over, or a restore that failed
enum class ReplicaState { Restoring, Held, Moving };
enum class ReplicaEvent { Restore, Acquired, Handoff, Gone };

class Replication : public std::enable_shared_from_this<Replication> {
 public:
  Replication(DeformationService& service, std::unique_ptr<RedisStore> store);
  ~Replication();
  Replication(const Replication&) = delete;
  Replication& operator=(const Replication&) = delete;

  /// Arms the lease renewals.
  void start();
  /// Ends renewals and restores: work already queued does nothing.
  void stop();

  /// Whether Redis has session `id` (held here, elsewhere or by nobody). Errors: Unavailable.
  Result<bool> exists(const std::string& id);
  /// A session created here: takes its lease and writes its mesh. Errors: Unavailable (the
  /// creation fails: nothing unreplicated is acknowledged).
  Status add(const snap::SessionMesh& mesh, std::vector<std::pair<int, int>> markers);
  /// A session restored from --data-dir at start (one Redis did not have, or Redis could not
  /// be reached): takes its lease and writes it, or, when another replica holds the lease,
  /// drops the local copy.
  void adopt(const std::shared_ptr<Session>& session, std::vector<std::pair<int, int>> markers);
  /// Writes a state of a session held here. Errors: Unavailable when Redis did not take it
  /// (the session is dirty: rewritten once Redis answers), FailedPrecondition when another
  /// replica holds the session now (it is dropped here).
  Status write_state(const std::string& id, const snap::SessionState& state);
  /// A session closed here: its keys are deleted (fenced by its lease).
  void remove(const std::string& id);
  /// Whether Redis has session `id` (false when it cannot be reached): a --data-dir snapshot
  /// of it is then not restored at start (Redis has the last word).
  bool in_redis(const std::string& id);
  /// Whether session `id` is being restored here: registered already, but not yet at its
  /// state (lookups answer UNAVAILABLE until it is).
  bool restoring(const std::string& id) const;
  /// The answer to a lookup of a session being restored here.
  static Status restoring_status(const std::string& id);
  /// A lookup of session `id`, which this replica does not hold. Unavailable while it is
  /// being restored here (a restore started now if Redis has it), NotFound when Redis does not
  /// have it either; once, the error of a restore that failed for a passing reason
  /// (ResourceExhausted at the session limit...). A corrupt session is DataLoss from then on
  /// (SessionManager::add_broken).
  Status miss(const std::string& id);
  /// Draining: stops the renewals and lets every lease go (after the final snapshot), so
  /// another replica takes the sessions over at once.
  void release_all();

  /// Serializes capturing a session's state and writing it (like SnapshotStore::lock).
  std::unique_lock<std::recursive_mutex> lock(const std::string& id);
  /// GetServerInfo's Redis fields.
  void info(v1::ServerInfo* out) const;
  RedisStore& store() { return *store_; }

 private:
  struct Entry {
    ReplicaState state = ReplicaState::Restoring;
    std::uint64_t token = 0;  ///< the lease's; 0: none yet (Redis was down)
    bool dirty = false;       ///< Redis may lack its newest mesh or state: rewrite both
    bool lost = false;        ///< Restoring: the lease went to another replica meanwhile
    std::vector<std::pair<int, int>> markers;         ///< what the mesh blob records of them
    std::chrono::steady_clock::time_point give_up{};  ///< Restoring: waiting for the lease
  };

  bool transition_locked(const std::string& id, ReplicaEvent event);
  void arm_renewals();
  void renew_all();
  /// One session's renewal; false when Redis did not answer (the round stops).
  bool renew(const std::string& id, std::uint64_t token, ReplicaState state, bool dirty);
  /// Takes a lease for an adopted session that has none (Redis was down at start).
  bool take_lease(const std::string& id);
  /// Rewrites a session's mesh and state; false when Redis did not answer.
  bool rewrite(const std::string& id, std::uint64_t token);
  /// Writes the final state, lets the lease go and drops the session.
  void hand_over(const std::string& id, std::uint64_t token);
  /// Drops the local session (its stream ends with `why`) and its entry.
  void drop(const std::string& id, const std::string& why);
  /// One step of a restore: take the lease (or ask for it and come back), then read and build.
  void restore_step(const std::string& id);
  void build(const std::string& id, std::uint64_t token, LoadedSession loaded);
  void restore_failed(const std::string& id, std::uint64_t token, const Status& why);
  void mark_dirty(const std::string& id);

  DeformationService& service_;
  const std::unique_ptr<RedisStore> store_;
  const std::chrono::milliseconds lease_;
  mutable std::mutex mu_;
  std::map<std::string, Entry> entries_;
  /// Restores that failed for a reason that may pass (the session limit, memory): answered
  /// once to the next request for the session, which then starts another.
  std::map<std::string, Status> failed_;
  bool stopped_ = false;
  std::array<std::recursive_mutex, 32> stripes_;
  ThreadPool pool_{1, "replication"};  ///< renewals and restore steps (last: joined first)
};

}  // namespace deform::server
