// Sessions in Redis (deformd --redis): each session's mesh and state blobs (framed as in
// --data-dir, snapshot.h, so a torn or corrupted value is DataLoss like a corrupt file), and a
// per-session lease that says which replica holds it.
//
// Keys, for session ID:
//   deform:mesh:ID     framed snap::SessionMesh
//   deform:state:ID    framed snap::SessionState
//   deform:lease:ID    "<replica-id> <token>", expiring after the lease time unless renewed
//   deform:fence:ID    the newest token handed out (INCR): each acquisition gets a larger one
//   deform:handoff:ID  set by a replica that wants the session; its holder then lets it go
//
// Every write of a mesh or state is a script that writes only while the lease is the writer's
// own (value and token): a replica whose lease expired and was taken by another can never
// overwrite the new holder's state. One connection (hiredis, synchronous) serves every call
// under a mutex, with connect and command timeouts: a Redis that is down costs a call at most
// those, never a hang. After a failure the connection is dropped and made again by a later
// call, at most every reconnect_interval_ms (no busy loop).
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "common/status.h"
#include "server/snapshot.h"

struct redisContext;
struct redisReply;

namespace deform::server {

class Metrics;

struct RedisOptions {
  std::string address;     ///< host:port of the Redis server
  std::string replica_id;  ///< this replica's name in leases; unique per replica
  int lease_ms = 1000;     ///< a lease lapses this long after its last renewal
  int connect_timeout_ms = 200;
  int command_timeout_ms = 500;
  int reconnect_interval_ms = 100;  ///< after a failure, connect again at most this often
};

/// The connection's state. Connecting: no call has finished yet. Transitions (all in
/// RedisStore::note_link): a call that reaches Redis makes it Up, one that cannot makes it
/// Down; each Up -> Down is an outage (logged once, counted), each Down -> Up a recovery.
enum class RedisLink { Connecting, Up, Down };

class RedisStore {
 public:
  /// Errors: InvalidArgument when `address` is not host:port or the replica id is empty or
  /// holds a space. Does not connect: the first call does. `metrics` (may be null) gets the
  /// link state and the errors.
  static Result<std::unique_ptr<RedisStore>> create(const RedisOptions& options,
                                                    Metrics* metrics = nullptr);
  ~RedisStore();
  RedisStore(const RedisStore&) = delete;
  RedisStore& operator=(const RedisStore&) = delete;

  /// The outcome of acquire(): the lease and its token, or the replica holding it now.
  struct Acquired {
    bool held = false;
    std::uint64_t token = 0;  ///< when held
    std::string holder;       ///< when not: the holder's replica id
  };
  /// Takes session `id`'s lease if it is free or already this replica's (a new token then),
  /// and clears a handoff request. Errors: Unavailable (Redis unreachable), Internal.
  Result<Acquired> acquire(const std::string& id);

  enum class Renewal {
    Held,              ///< renewed
    HandoffRequested,  ///< renewed, and another replica asks for the session
    Retaken,  ///< the lease had lapsed (or Redis lost it) and nobody took it since: it is ours
              ///< again with the same token, but Redis may have lost the blobs: rewrite them
    Lost,     ///< another replica holds it, or held it since: drop the session
  };
  /// Extends the lease `token` of session `id`.
  Result<Renewal> renew(const std::string& id, std::uint64_t token);
  /// Lets the lease go if it is still `token`.
  Status release(const std::string& id, std::uint64_t token);
  /// Asks the holder of session `id` to let it go (the key lives `ttl`).
  Status request_handoff(const std::string& id, std::chrono::milliseconds ttl);

  enum class Write {
    Done,       ///< written
    NotHolder,  ///< another replica holds the lease: nothing written
    NoLease,    ///< nobody does (it lapsed, or Redis lost it): nothing written; renew() says
                ///< whether it is still ours
  };
  /// Writes while the lease is `token`.
  Result<Write> write_mesh(const snap::SessionMesh& mesh, std::uint64_t token);
  Result<Write> write_state(const std::string& id, std::uint64_t token,
                            const snap::SessionState& state);
  /// Deletes the session's blobs, lease and handoff request while the lease is `token`; false
  /// when it is not. The fence stays (expiring after a day), so a replica that held the
  /// session before cannot take it back.
  Result<bool> remove(const std::string& id, std::uint64_t token);

  /// Reaches Redis (PING): the link state is known afterwards. Errors: Unavailable.
  Status ping();
  /// Whether Redis has session `id`'s mesh.
  Result<bool> has_session(const std::string& id);
  /// Session `id`'s blobs, decoded (their status is DataLoss when they are corrupt). Errors:
  /// NotFound when Redis has no mesh for it, Unavailable.
  Result<LoadedSession> load(const std::string& id);

  const std::string& address() const { return options_.address; }
  const std::string& replica_id() const { return options_.replica_id; }
  std::chrono::milliseconds lease() const { return std::chrono::milliseconds(options_.lease_ms); }
  RedisLink link() const;
  /// Up -> Down transitions so far.
  std::uint64_t outages() const;
  /// Calls that failed (unreachable, timed out, or refused by Redis).
  std::uint64_t errors() const;
  /// The newest failure's message ("" before any).
  std::string last_error() const;

 private:
  RedisStore(RedisOptions options, std::string host, int port, Metrics* metrics);
  struct ReplyFree {
    void operator()(redisReply* r) const;
  };
  using Reply = std::unique_ptr<redisReply, ReplyFree>;
  /// Runs one command. Errors: Unavailable when Redis cannot be reached or did not answer in
  /// time, Internal when it answered an error.
  Result<Reply> command(const std::vector<std::string>& args);
  /// A Lua script's reply (EVAL script numkeys keys... args...).
  Result<Reply> eval(const char* script, const std::vector<std::string>& keys,
                     const std::vector<std::string>& args);
  Status connect_locked();
  void drop_connection_locked();
  /// The one place the link state changes (and outages and recoveries are logged).
  void note_link_locked(bool reached, const std::string& error);
  Status failed_locked(Status s);
  std::string lease_value(std::uint64_t token) const;

  const RedisOptions options_;
  const std::string host_;
  const int port_;
  Metrics* const metrics_;
  mutable std::mutex mu_;
  redisContext* context_ = nullptr;
  std::chrono::steady_clock::time_point last_attempt_{};
  RedisLink link_ = RedisLink::Connecting;
  std::uint64_t outages_ = 0;
  std::uint64_t errors_ = 0;
  std::uint64_t errors_this_outage_ = 0;
  std::string last_error_;
};

/// The key of session `id`'s blob or record of `kind` ("mesh", "state", "lease", "fence",
/// "handoff").
std::string redis_key(const char* kind, const std::string& id);

}  // namespace deform::server
