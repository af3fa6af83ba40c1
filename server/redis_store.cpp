#include "server/redis_store.h"

#include <hiredis/hiredis.h>
#include <spdlog/spdlog.h>

#include <cstdlib>

#include "server/metrics.h"

namespace deform::server {
namespace {

// KEYS: lease, fence, handoff. ARGV: replica id, lease ms. Free, or this replica's already:
// a new token, the lease set to it, a pending handoff request cleared ({1, token}). Held by
// another: {0, its value}.
constexpr const char* kAcquire = R"lua(
local v = redis.call('GET', KEYS[1])
if v and string.sub(v, 1, string.len(ARGV[1]) + 1) ~= ARGV[1] .. ' ' then return {0, v} end
local t = redis.call('INCR', KEYS[2])
redis.call('PERSIST', KEYS[2])
redis.call('SET', KEYS[1], ARGV[1] .. ' ' .. t, 'PX', ARGV[2])
redis.call('DEL', KEYS[3])
return {1, t}
)lua";

// KEYS: lease, handoff, fence. ARGV: lease value, lease ms, token. Ours: extended, and 1 when
// a handoff is requested (else 0). Another's, or a larger token was handed out since ours: -1.
// Lapsed with nobody taking it since (or Redis lost it): ours again with the same token, 2.
constexpr const char* kRenew = R"lua(
local v = redis.call('GET', KEYS[1])
if v == ARGV[1] then
  redis.call('PEXPIRE', KEYS[1], ARGV[2])
  return redis.call('EXISTS', KEYS[2])
end
if v then return -1 end
local f = tonumber(redis.call('GET', KEYS[3]) or '0')
if f > tonumber(ARGV[3]) then return -1 end
redis.call('SET', KEYS[3], ARGV[3])
redis.call('SET', KEYS[1], ARGV[1], 'PX', ARGV[2])
return 2
)lua";

// KEYS: lease, blob. ARGV: lease value, data. Writes only under the writer's own lease (1);
// another's: 0; none (lapsed, or Redis lost it): -1.
constexpr const char* kWrite = R"lua(
local v = redis.call('GET', KEYS[1])
if v == ARGV[1] then
  redis.call('SET', KEYS[2], ARGV[2])
  return 1
end
if v then return 0 end
return -1
)lua";

// KEYS: lease. ARGV: lease value.
constexpr const char* kRelease = R"lua(
if redis.call('GET', KEYS[1]) ~= ARGV[1] then return 0 end
redis.call('DEL', KEYS[1])
return 1
)lua";

// KEYS: lease, mesh, state, handoff, fence. ARGV: lease value. The fence outlives the session
// for a day: a former holder renewing finds a larger token than its own and lets go.
constexpr const char* kRemove = R"lua(
if redis.call('GET', KEYS[1]) ~= ARGV[1] then return 0 end
redis.call('DEL', KEYS[1], KEYS[2], KEYS[3], KEYS[4])
redis.call('PEXPIRE', KEYS[5], 86400000)
return 1
)lua";

timeval to_timeval(int ms) {
  timeval tv;
  tv.tv_sec = ms / 1000;
  tv.tv_usec = (ms % 1000) * 1000;
  return tv;
}

}  // namespace

std::string redis_key(const char* kind, const std::string& id) {
  return std::string("deform:") + kind + ":" + id;
}

void RedisStore::ReplyFree::operator()(redisReply* r) const {
  if (r) freeReplyObject(r);
}

Result<std::unique_ptr<RedisStore>> RedisStore::create(const RedisOptions& options,
                                                       Metrics* metrics) {
  const auto colon = options.address.rfind(':');
  if (colon == std::string::npos || colon == 0)
    return invalid_argument("--redis '" + options.address + "' is not host:port");
  const std::string host = options.address.substr(0, colon);
  char* end = nullptr;
  const long port = std::strtol(options.address.c_str() + colon + 1, &end, 10);
  if (*end != '\0' || port <= 0 || port > 65535)
    return invalid_argument("--redis '" + options.address + "': bad port");
  if (options.replica_id.empty() || options.replica_id.find(' ') != std::string::npos)
    return invalid_argument("--replica-id must be a non-empty name without spaces");
  if (options.lease_ms < 10) return invalid_argument("--lease-ms must be at least 10");
  return std::unique_ptr<RedisStore>(
      new RedisStore(options, host, static_cast<int>(port), metrics));
}

RedisStore::RedisStore(RedisOptions options, std::string host, int port, Metrics* metrics)
    : options_(std::move(options)), host_(std::move(host)), port_(port), metrics_(metrics) {
  if (metrics_) metrics_->set_redis_up(false);
}

RedisStore::~RedisStore() {
  std::lock_guard lock(mu_);
  drop_connection_locked();
}

void RedisStore::drop_connection_locked() {
  if (context_) redisFree(context_);
  context_ = nullptr;
}

void RedisStore::note_link_locked(bool reached, const std::string& error) {
  const RedisLink before = link_;
  if (!reached) {
    ++errors_;
    ++errors_this_outage_;
    last_error_ = error;
    if (metrics_) metrics_->count_redis_error();
  }
  link_ = reached ? RedisLink::Up : RedisLink::Down;
  if (link_ == before) return;
  if (metrics_) metrics_->set_redis_up(link_ == RedisLink::Up);
  if (link_ == RedisLink::Down) {
    if (before == RedisLink::Up) ++outages_;
    spdlog::error("Redis at {} {} (sessions held here keep serving, their writes wait): {}",
                  options_.address,
                  before == RedisLink::Up ? "stopped answering" : "cannot be reached", error);
  } else if (before == RedisLink::Down) {
    spdlog::info("Redis at {} answers again after {} failed calls", options_.address,
                 errors_this_outage_);
    errors_this_outage_ = 0;
  } else {
    spdlog::info("connected to Redis at {} as replica '{}'", options_.address, options_.replica_id);
  }
}

Status RedisStore::failed_locked(Status s) {
  drop_connection_locked();
  note_link_locked(false, s.message());
  return s;
}

Status RedisStore::connect_locked() {
  if (context_) return Status::ok();
  const auto now = std::chrono::steady_clock::now();
  if (link_ != RedisLink::Connecting &&
      now - last_attempt_ < std::chrono::milliseconds(options_.reconnect_interval_ms)) {
    return unavailable("Redis at " + options_.address + " is unreachable: " + last_error_);
  }
  last_attempt_ = now;
  redisContext* c =
      redisConnectWithTimeout(host_.c_str(), port_, to_timeval(options_.connect_timeout_ms));
  if (!c || c->err) {
    const std::string why = c ? c->errstr : "out of memory";
    if (c) redisFree(c);
    return failed_locked(unavailable("Redis at " + options_.address + ": " + why));
  }
  if (redisSetTimeout(c, to_timeval(options_.command_timeout_ms)) != REDIS_OK) {
    redisFree(c);
    return failed_locked(unavailable("Redis at " + options_.address + ": cannot set a timeout"));
  }
  context_ = c;
  return Status::ok();
}

Result<RedisStore::Reply> RedisStore::command(const std::vector<std::string>& args) {
  std::vector<const char*> argv;
  std::vector<std::size_t> lengths;
  argv.reserve(args.size());
  lengths.reserve(args.size());
  for (const std::string& a : args) {
    argv.push_back(a.data());
    lengths.push_back(a.size());
  }
  std::lock_guard lock(mu_);
  DEFORM_RETURN_IF_ERROR(connect_locked());
  Reply reply(static_cast<redisReply*>(
      redisCommandArgv(context_, static_cast<int>(argv.size()), argv.data(), lengths.data())));
  if (!reply) {
    const std::string why = context_->err ? context_->errstr : "no reply";
    return failed_locked(unavailable("Redis at " + options_.address + ": " + why));
  }
  note_link_locked(true, "");
  if (reply->type == REDIS_REPLY_ERROR) {
    // Redis answered (the link is up) but refused: counted, the connection kept.
    const std::string why(reply->str, reply->len);
    ++errors_;
    last_error_ = "Redis at " + options_.address + " refused " + args.front() + ": " + why;
    if (metrics_) metrics_->count_redis_error();
    return internal_error(last_error_);
  }
  return reply;
}

Result<RedisStore::Reply> RedisStore::eval(const char* script, const std::vector<std::string>& keys,
                                           const std::vector<std::string>& args) {
  std::vector<std::string> argv = {"EVAL", script, std::to_string(keys.size())};
  argv.insert(argv.end(), keys.begin(), keys.end());
  argv.insert(argv.end(), args.begin(), args.end());
  return command(argv);
}

std::string RedisStore::lease_value(std::uint64_t token) const {
  return options_.replica_id + " " + std::to_string(token);
}

Result<RedisStore::Acquired> RedisStore::acquire(const std::string& id) {
  DEFORM_ASSIGN_OR_RETURN(
      Reply r,
      eval(kAcquire, {redis_key("lease", id), redis_key("fence", id), redis_key("handoff", id)},
           {options_.replica_id, std::to_string(options_.lease_ms)}));
  if (r->type != REDIS_REPLY_ARRAY || r->elements != 2 ||
      r->element[0]->type != REDIS_REPLY_INTEGER)
    return internal_error("Redis: unexpected reply to the lease script");
  Acquired out;
  out.held = r->element[0]->integer == 1;
  const redisReply* second = r->element[1];
  if (out.held) {
    if (second->type != REDIS_REPLY_INTEGER)
      return internal_error("Redis: unexpected token in the lease script's reply");
    out.token = static_cast<std::uint64_t>(second->integer);
  } else {
    const std::string value =
        second->type == REDIS_REPLY_STRING ? std::string(second->str, second->len) : std::string();
    out.holder = value.substr(0, value.rfind(' '));
  }
  return out;
}

Result<RedisStore::Renewal> RedisStore::renew(const std::string& id, std::uint64_t token) {
  DEFORM_ASSIGN_OR_RETURN(
      Reply r,
      eval(kRenew, {redis_key("lease", id), redis_key("handoff", id), redis_key("fence", id)},
           {lease_value(token), std::to_string(options_.lease_ms), std::to_string(token)}));
  if (r->type != REDIS_REPLY_INTEGER)
    return internal_error("Redis: unexpected reply to the renewal script");
  switch (r->integer) {
    case 0: return Renewal::Held;
    case 1: return Renewal::HandoffRequested;
    case 2: return Renewal::Retaken;
    default: return Renewal::Lost;
  }
}

Status RedisStore::release(const std::string& id, std::uint64_t token) {
  return eval(kRelease, {redis_key("lease", id)}, {lease_value(token)}).status();
}

Status RedisStore::request_handoff(const std::string& id, std::chrono::milliseconds ttl) {
  return command({"SET", redis_key("handoff", id), options_.replica_id, "PX",
                  std::to_string(std::max<long>(1, static_cast<long>(ttl.count())))})
      .status();
}

namespace {
RedisStore::Write write_outcome(const redisReply& r) {
  if (r.type != REDIS_REPLY_INTEGER || r.integer < 0) return RedisStore::Write::NoLease;
  return r.integer == 1 ? RedisStore::Write::Done : RedisStore::Write::NotHolder;
}
}  // namespace

Result<RedisStore::Write> RedisStore::write_mesh(const snap::SessionMesh& mesh,
                                                 std::uint64_t token) {
  DEFORM_ASSIGN_OR_RETURN(
      Reply r,
      eval(kWrite, {redis_key("lease", mesh.session_id()), redis_key("mesh", mesh.session_id())},
           {lease_value(token), frame_blob(mesh.SerializeAsString())}));
  return write_outcome(*r);
}

Result<RedisStore::Write> RedisStore::write_state(const std::string& id, std::uint64_t token,
                                                  const snap::SessionState& state) {
  DEFORM_ASSIGN_OR_RETURN(Reply r,
                          eval(kWrite, {redis_key("lease", id), redis_key("state", id)},
                               {lease_value(token), frame_blob(state.SerializeAsString())}));
  return write_outcome(*r);
}

Result<bool> RedisStore::remove(const std::string& id, std::uint64_t token) {
  DEFORM_ASSIGN_OR_RETURN(
      Reply r, eval(kRemove,
                    {redis_key("lease", id), redis_key("mesh", id), redis_key("state", id),
                     redis_key("handoff", id), redis_key("fence", id)},
                    {lease_value(token)}));
  return r->type == REDIS_REPLY_INTEGER && r->integer == 1;
}

Status RedisStore::ping() {
  return command({"PING"}).status();
}

Result<bool> RedisStore::has_session(const std::string& id) {
  DEFORM_ASSIGN_OR_RETURN(Reply r, command({"EXISTS", redis_key("mesh", id)}));
  return r->type == REDIS_REPLY_INTEGER && r->integer == 1;
}

Result<LoadedSession> RedisStore::load(const std::string& id) {
  DEFORM_ASSIGN_OR_RETURN(Reply r,
                          command({"MGET", redis_key("mesh", id), redis_key("state", id)}));
  if (r->type != REDIS_REPLY_ARRAY || r->elements != 2)
    return internal_error("Redis: unexpected reply to MGET");
  const redisReply* mesh = r->element[0];
  const redisReply* state = r->element[1];
  if (mesh->type != REDIS_REPLY_STRING) return not_found("session '" + id + "' does not exist");
  const std::string mesh_blob(mesh->str, mesh->len);
  std::string state_blob;
  const bool has_state = state->type == REDIS_REPLY_STRING;
  if (has_state) state_blob.assign(state->str, state->len);
  return decode_session(id, mesh_blob, has_state ? &state_blob : nullptr,
                        [&id, this](const char* kind) {
                          return "redis://" + options_.address + "/" + redis_key(kind, id);
                        });
}

RedisLink RedisStore::link() const {
  std::lock_guard lock(mu_);
  return link_;
}

std::uint64_t RedisStore::outages() const {
  std::lock_guard lock(mu_);
  return outages_;
}

std::uint64_t RedisStore::errors() const {
  std::lock_guard lock(mu_);
  return errors_;
}

std::string RedisStore::last_error() const {
  std::lock_guard lock(mu_);
  return last_error_;
}

}  // namespace deform::server
