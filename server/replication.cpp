#include "server/replication.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <future>

#include "server/convert.h"
#include "server/service.h"
#include "server/session.h"
#include "server/snapshot.h"

namespace deform::server {
Status Replication::restoring_status(const std::string& id) {
  return unavailable("session '" + id + "' is being restored on this replica; retry");
}

Replication::Replication(DeformationService& service, std::unique_ptr<RedisStore> store)
    : service_(service), store_(std::move(store)), lease_(store_->lease()) {}

Replication::~Replication() {
  stop();
}

void Replication::start() {
  (void)store_->ping();  // GetServerInfo reports the link from the start; the outcome is logged
  arm_renewals();
}

void Replication::stop() {
  std::lock_guard lock(mu_);
  stopped_ = true;
}

std::unique_lock<std::recursive_mutex> Replication::lock(const std::string& id) {
  return std::unique_lock<std::recursive_mutex>(
      stripes_[std::hash<std::string>{}(id) % stripes_.size()]);
}

bool Replication::transition_locked(const std::string& id, ReplicaEvent event) {
  auto it = entries_.find(id);
  const bool known = it != entries_.end();
  switch (event) {
    case ReplicaEvent::Restore:
      if (known) return false;
      entries_[id].state = ReplicaState::Restoring;
      return true;
    case ReplicaEvent::Acquired:
      if (!known) {
        entries_[id].state = ReplicaState::Held;
        return true;
      }
      if (it->second.state != ReplicaState::Restoring) return false;
      it->second.state = ReplicaState::Held;
      return true;
    case ReplicaEvent::Handoff:
      if (!known || it->second.state != ReplicaState::Held) return false;
      it->second.state = ReplicaState::Moving;
      return true;
    case ReplicaEvent::Gone:
      if (!known) return false;
      entries_.erase(it);
      return true;
  }
  return false;
}

// ---------------------------------------------------------------------------------------------
// Sessions of this replica.

Result<bool> Replication::exists(const std::string& id) {
  return store_->has_session(id);
}

Status Replication::add(const snap::SessionMesh& mesh, std::vector<std::pair<int, int>> markers) {
  const std::string& id = mesh.session_id();
  DEFORM_ASSIGN_OR_RETURN(RedisStore::Acquired lease, store_->acquire(id));
  if (!lease.held) return unavailable("session '" + id + "' is held by another replica");
  DEFORM_ASSIGN_OR_RETURN(RedisStore::Write written, store_->write_mesh(mesh, lease.token));
  if (written != RedisStore::Write::Done)
    return unavailable("session '" + id + "''s lease was lost before its mesh was written");
  std::lock_guard l(mu_);
  transition_locked(id, ReplicaEvent::Acquired);
  Entry& e = entries_[id];
  e.token = lease.token;
  e.markers = std::move(markers);
  return Status::ok();
}

void Replication::adopt(const std::shared_ptr<Session>& session,
                        std::vector<std::pair<int, int>> markers) {
  {
    std::lock_guard l(mu_);
    transition_locked(session->id(), ReplicaEvent::Acquired);
    Entry& e = entries_[session->id()];
    e.markers = std::move(markers);
    e.dirty = true;
  }
  // Redis unreachable: the renewals take the lease once it answers.
  (void)take_lease(session->id());
}

bool Replication::take_lease(const std::string& id) {
  // Redis could not be reached when the session was restored from --data-dir: this replica
  // has served it since, so its copy is the one clients edited, unless another replica holds
  // the lease now.
  const Result<RedisStore::Acquired> lease = store_->acquire(id);
  if (!lease.is_ok()) return false;
  if (!lease->held) {
    drop(id, "replica '" + lease->holder + "' holds it");
    return true;
  }
  {
    std::lock_guard l(mu_);
    auto it = entries_.find(id);
    if (it == entries_.end()) return true;
    it->second.token = lease->token;
  }
  return rewrite(id, lease->token);
}

Status Replication::write_state(const std::string& id, const snap::SessionState& state) {
  std::uint64_t token = 0;
  {
    std::lock_guard l(mu_);
    auto it = entries_.find(id);
    if (it == entries_.end() || it->second.state == ReplicaState::Restoring)
      return failed_precondition("session '" + id + "' is not held by this replica");
    token = it->second.token;
    if (token == 0) {
      it->second.dirty = true;
      return unavailable("session '" + id + "' has no lease yet");
    }
  }
  const Result<RedisStore::Write> written = store_->write_state(id, token, state);
  if (!written.is_ok()) {
    mark_dirty(id);
    return written.status();
  }
  switch (*written) {
    case RedisStore::Write::Done: return Status::ok();
    case RedisStore::Write::NotHolder:
      drop(id, "its lease was taken");
      return failed_precondition("session '" + id + "' moved to another replica");
    case RedisStore::Write::NoLease:
      // The next renewal retakes it (and rewrites it, dirty) or finds it lost.
      mark_dirty(id);
      return unavailable("session '" + id + "''s lease lapsed; it is being renewed");
  }
  return Status::ok();
}

void Replication::mark_dirty(const std::string& id) {
  std::lock_guard l(mu_);
  if (auto it = entries_.find(id); it != entries_.end()) it->second.dirty = true;
}

void Replication::remove(const std::string& id) {
  std::uint64_t token = 0;
  {
    std::lock_guard l(mu_);
    auto it = entries_.find(id);
    if (it == entries_.end()) return;
    token = it->second.token;
    transition_locked(id, ReplicaEvent::Gone);
  }
  if (token == 0) return;
  const Result<bool> removed = store_->remove(id, token);
  if (!removed.is_ok()) {
    spdlog::warn("session {}: closed, but its Redis keys stay (Redis: {})", id,
                 removed.status().message());
  }
}

void Replication::drop(const std::string& id, const std::string& why) {
  {
    std::lock_guard l(mu_);
    transition_locked(id, ReplicaEvent::Gone);
  }
  if (service_.sessions()
          .close(id, unavailable("session '" + id + "' moved to another replica"))
          .is_ok())
    spdlog::info("session {} dropped from this replica: {}", id, why);
  service_.forget_snapshot(id);
}

void Replication::release_all() {
  {
    std::lock_guard l(mu_);
    stopped_ = true;
  }
  // Behind a renewal round already running on the pool (FIFO, one thread), which could
  // otherwise retake a lease just released.
  std::promise<void> done;
  pool_.submit([this, &done] {
    std::vector<std::pair<std::string, std::uint64_t>> held;
    {
      std::lock_guard l(mu_);
      for (const auto& [id, e] : entries_)
        if (e.token != 0) held.emplace_back(id, e.token);
    }
    for (const auto& [id, token] : held) (void)store_->release(id, token);
    if (!held.empty()) spdlog::info("released the Redis leases of {} sessions", held.size());
    done.set_value();
  });
  done.get_future().wait();
}

// ---------------------------------------------------------------------------------------------
// Renewals.

void Replication::arm_renewals() {
  service_.timer().after(lease_ / 3, [weak = weak_from_this()] {
    if (auto self = weak.lock())
      self->pool_.submit([weak] {
        if (auto self = weak.lock()) self->renew_all();
      });
  });
}

void Replication::renew_all() {
  struct Item {
    std::string id;
    std::uint64_t token;
    ReplicaState state;
    bool dirty;
  };
  std::vector<Item> items;
  {
    std::lock_guard l(mu_);
    if (stopped_) return;
    for (const auto& [id, e] : entries_) {
      if (e.state == ReplicaState::Restoring && e.token == 0) continue;  // waiting for a lease
      items.push_back({id, e.token, e.state, e.dirty});
    }
  }
  // With nothing to renew, a PING keeps the link state (GetServerInfo, metrics) current.
  if (items.empty()) (void)store_->ping();
  for (const Item& item : items) {
    const bool answered =
        item.token == 0 ? take_lease(item.id) : renew(item.id, item.token, item.state, item.dirty);
    if (!answered) break;  // Redis is down: the next round tries again
  }
  std::lock_guard l(mu_);
  if (!stopped_) arm_renewals();
}

bool Replication::renew(const std::string& id, std::uint64_t token, ReplicaState state,
                        bool dirty) {
  const Result<RedisStore::Renewal> r = store_->renew(id, token);
  if (!r.is_ok()) return false;
  using Renewal = RedisStore::Renewal;
  if (state == ReplicaState::Restoring) {
    if (*r == Renewal::Lost) {
      std::lock_guard l(mu_);
      if (auto it = entries_.find(id); it != entries_.end()) it->second.lost = true;
    }
    return true;
  }
  switch (*r) {
    case Renewal::Lost: drop(id, "another replica holds its lease"); return true;
    case Renewal::HandoffRequested: hand_over(id, token); return true;
    case Renewal::Retaken: return rewrite(id, token);
    case Renewal::Held: return dirty ? rewrite(id, token) : true;
  }
  return true;
}

bool Replication::rewrite(const std::string& id, std::uint64_t token) {
  Result<std::shared_ptr<Session>> session = service_.sessions().get(id);
  if (!session.is_ok()) return true;
  std::vector<std::pair<int, int>> markers;
  {
    std::lock_guard l(mu_);
    auto it = entries_.find(id);
    if (it == entries_.end()) return true;
    markers = it->second.markers;
    it->second.dirty = false;  // a write failing below marks it again
  }
  // Not under lock(id): persist_state below takes the stores' locks in their order.
  const Result<RedisStore::Write> mesh =
      store_->write_mesh(session_mesh(**session, markers), token);
  if (!mesh.is_ok() || *mesh == RedisStore::Write::NoLease) {
    mark_dirty(id);
    return mesh.is_ok();
  }
  if (*mesh == RedisStore::Write::NotHolder) {
    drop(id, "its lease was taken");
    return true;
  }
  const Status state = service_.persist_state(**session, false);
  if (state.code() == ErrorCode::Unavailable) return false;
  spdlog::info("session {}: mesh and state written to Redis again", id);
  return true;
}

void Replication::hand_over(const std::string& id, std::uint64_t token) {
  {
    std::lock_guard l(mu_);
    if (!transition_locked(id, ReplicaEvent::Handoff)) return;
  }
  Result<std::shared_ptr<Session>> session = service_.sessions().get(id);
  // The final state first: the next holder continues from it. Ended streams first, so that
  // no update lands after it.
  if (session.is_ok()) {
    (*session)->end_stream(unavailable("session '" + id + "' moved to another replica"));
    (void)service_.persist_state(**session, false);
  }
  (void)store_->release(id, token);
  drop(id, "handed over to the replica that asked for it");
}

// ---------------------------------------------------------------------------------------------
// Restores on demand.

bool Replication::in_redis(const std::string& id) {
  const Result<bool> has = store_->has_session(id);
  return has.is_ok() && *has;
}

bool Replication::restoring(const std::string& id) const {
  std::lock_guard l(mu_);
  auto it = entries_.find(id);
  return it != entries_.end() && it->second.state == ReplicaState::Restoring;
}

Status Replication::miss(const std::string& id) {
  const Status none = not_found("session '" + id + "' does not exist");
  if (!valid_session_id(id)) return none;
  const Status draining = unavailable("the server is shutting down and takes no new work");
  {
    std::lock_guard l(mu_);
    if (stopped_) return draining;
    if (entries_.count(id)) return restoring_status(id);
    if (auto f = failed_.find(id); f != failed_.end()) {
      const Status s = f->second;
      failed_.erase(f);
      return s;
    }
  }
  const Result<bool> has = store_->has_session(id);
  if (!has.is_ok()) {
    return unavailable("session '" + id +
                       "' is not held by this replica and the session store cannot be reached; "
                       "retry");
  }
  if (!*has) return none;
  {
    std::lock_guard l(mu_);
    if (stopped_) return draining;
    if (!transition_locked(id, ReplicaEvent::Restore)) return restoring_status(id);
    entries_[id].give_up =
        std::chrono::steady_clock::now() + 3 * lease_ + std::chrono::milliseconds(500);
  }
  spdlog::info("session {}: not held here, restoring it from Redis", id);
  pool_.submit([weak = weak_from_this(), id] {
    if (auto self = weak.lock()) self->restore_step(id);
  });
  return restoring_status(id);
}

void Replication::restore_step(const std::string& id) {
  std::chrono::steady_clock::time_point give_up;
  {
    std::lock_guard l(mu_);
    auto it = entries_.find(id);
    if (stopped_ || it == entries_.end() || it->second.state != ReplicaState::Restoring) return;
    give_up = it->second.give_up;
  }
  const Result<RedisStore::Acquired> lease = store_->acquire(id);
  if (!lease.is_ok()) {
    restore_failed(id, 0, lease.status());
    return;
  }
  if (!lease->held) {
    if (std::chrono::steady_clock::now() > give_up) {
      restore_failed(id, 0,
                     unavailable("replica '" + lease->holder + "' did not let the session go"));
      return;
    }
    // A live holder lets go at its next renewal; a dead one's lease lapses.
    (void)store_->request_handoff(id, 3 * lease_);
    const auto poll = std::max(std::chrono::milliseconds(10), lease_ / 10);
    service_.timer().after(poll, [weak = weak_from_this(), id] {
      if (auto self = weak.lock())
        self->pool_.submit([weak, id] {
          if (auto self = weak.lock()) self->restore_step(id);
        });
    });
    return;
  }
  {
    std::lock_guard l(mu_);
    if (auto it = entries_.find(id); it != entries_.end()) it->second.token = lease->token;
  }
  Result<LoadedSession> loaded = store_->load(id);
  if (!loaded.is_ok()) {
    restore_failed(id, lease->token, loaded.status());
    return;
  }
  // Precomputation takes long: on the heavy pool, while the renewals keep the lease.
  service_.heavy_pool().submit(
      [weak = weak_from_this(), id, token = lease->token, l = std::move(*loaded)]() mutable {
        if (auto self = weak.lock()) self->build(id, token, std::move(l));
      });
}

void Replication::build(const std::string& id, std::uint64_t token, LoadedSession loaded) {
  {
    std::lock_guard l(mu_);
    if (stopped_) return;
  }
  Result<std::vector<std::pair<int, int>>> markers = markers_from_proto(loaded.mesh.markers());
  const std::uint64_t sequence = loaded.has_state ? loaded.state.last_sequence() : 0;
  const Result<std::shared_ptr<Session>> session = service_.restore_session(loaded, /*admit=*/true);
  if (!session.is_ok()) {
    const Status& why = session.status();
    if (why.code() == ErrorCode::DataLoss) {
      spdlog::error("{} ({})", why.message(), loaded.file);
      service_.sessions().add_broken(id, why);
    } else {
      std::lock_guard l(mu_);
      failed_[id] = why;
    }
    restore_failed(id, token, why);
    return;
  }
  (*session)->set_durable_sequence(sequence);
  bool lost = false;
  {
    std::lock_guard l(mu_);
    auto it = entries_.find(id);
    lost = it == entries_.end() || it->second.lost;
    if (!lost) {
      transition_locked(id, ReplicaEvent::Acquired);
      if (markers.is_ok()) it->second.markers = std::move(markers).value();
    }
  }
  if (lost) {
    drop(id, "another replica took its lease while it was restored");
    return;
  }
  spdlog::info("session {} restored from Redis at sequence {}", id, sequence);
}

void Replication::restore_failed(const std::string& id, std::uint64_t token, const Status& why) {
  spdlog::warn("session {}: restore from Redis failed: {}", id, why.message());
  {
    std::lock_guard l(mu_);
    transition_locked(id, ReplicaEvent::Gone);
  }
  if (token != 0) (void)store_->release(id, token);
}

void Replication::info(v1::ServerInfo* out) const {
  out->set_redis_address(store_->address());
  out->set_redis_connected(store_->link() == RedisLink::Up);
  out->set_redis_errors(store_->errors());
  out->set_redis_last_error(store_->last_error());
  out->set_replica_id(store_->replica_id());
}

}  // namespace deform::server
