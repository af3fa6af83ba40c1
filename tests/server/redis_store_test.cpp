// RedisStore against a real redis-server on loopback: leases (acquire, renew, expiry,
// takeover, handoff), fencing (a former holder's write is refused and the new holder's value
// stays), a corrupted value answered as DataLoss like a corrupt --data-dir file, and a Redis
// that is down, hung or restarted (errors within the timeouts, then reconnection).
#include "server/redis_store.h"

#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <thread>

#include "support/redis_server.h"

namespace deform::server {
namespace {

using testing::RedisServer;
using Renewal = RedisStore::Renewal;
using Write = RedisStore::Write;

#define REQUIRE_REDIS()                                                          \
  do {                                                                           \
    if (!testing::have_redis()) GTEST_SKIP() << "redis-server is not installed"; \
  } while (0)

std::unique_ptr<RedisStore> store(const std::string& address, const std::string& replica,
                                  int lease_ms = 300) {
  RedisOptions o;
  o.address = address;
  o.replica_id = replica;
  o.lease_ms = lease_ms;
  auto s = RedisStore::create(o);
  EXPECT_TRUE(s.is_ok()) << s.status().to_string();
  return s.is_ok() ? std::move(s).value() : nullptr;
}

snap::SessionState state_with_sequence(std::uint64_t sequence) {
  snap::SessionState st;
  st.set_last_sequence(sequence);
  st.add_targets(1.5);
  return st;
}

snap::SessionMesh mesh_of(const std::string& id, const std::string& owner) {
  snap::SessionMesh m;
  m.set_session_id(id);
  m.set_method("arap");
  m.set_owner(owner);
  for (int i = 0; i < 300; ++i) m.mutable_mesh()->add_positions(0.25 * i);
  return m;
}

TEST(RedisStore, RefusesBadOptions) {
  RedisOptions o;
  o.replica_id = "a";
  o.address = "nocolon";
  EXPECT_EQ(RedisStore::create(o).status().code(), ErrorCode::InvalidArgument);
  o.address = "127.0.0.1:99999";
  EXPECT_EQ(RedisStore::create(o).status().code(), ErrorCode::InvalidArgument);
  o.address = "127.0.0.1:6379";
  o.replica_id = "with space";
  EXPECT_EQ(RedisStore::create(o).status().code(), ErrorCode::InvalidArgument);
}

TEST(RedisStore, LeaseIsHeldRenewedLapsesAndIsTakenOver) {
  REQUIRE_REDIS();
  RedisServer redis;
  auto a = store(redis.address(), "a");
  auto b = store(redis.address(), "b");
  auto got = a->acquire("s1");
  ASSERT_TRUE(got.is_ok()) << got.status().to_string();
  ASSERT_TRUE(got->held);
  const std::uint64_t first = got->token;
  EXPECT_EQ(redis.cli({"GET", "deform:lease:s1"}), "a " + std::to_string(first) + "\n");

  auto other = b->acquire("s1");
  ASSERT_TRUE(other.is_ok());
  EXPECT_FALSE(other->held);
  EXPECT_EQ(other->holder, "a");

  // Renewed past several lease times, it stays a's.
  for (int i = 0; i < 5; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    EXPECT_EQ(*a->renew("s1", first), Renewal::Held);
  }
  EXPECT_FALSE(b->acquire("s1")->held);

  // Not renewed, it lapses and b takes it with a larger token; a has lost it.
  std::this_thread::sleep_for(std::chrono::milliseconds(450));
  auto taken = b->acquire("s1");
  ASSERT_TRUE(taken.is_ok());
  ASSERT_TRUE(taken->held);
  EXPECT_GT(taken->token, first);
  EXPECT_EQ(*a->renew("s1", first), Renewal::Lost);
  EXPECT_EQ(*b->renew("s1", taken->token), Renewal::Held);

  // Even once b's lease lapsed too, a cannot take it back by renewing: b held it since.
  std::this_thread::sleep_for(std::chrono::milliseconds(450));
  EXPECT_EQ(*a->renew("s1", first), Renewal::Lost);
  // b, whom nobody replaced, takes it back with the same token.
  EXPECT_EQ(*b->renew("s1", taken->token), Renewal::Retaken);
  EXPECT_EQ(*b->renew("s1", taken->token), Renewal::Held);
}

TEST(RedisStore, FormerHoldersWritesAreFenced) {
  REQUIRE_REDIS();
  RedisServer redis;
  auto a = store(redis.address(), "a", 200);
  auto b = store(redis.address(), "b", 200);
  const std::uint64_t ta = a->acquire("s1")->token;
  ASSERT_EQ(*a->write_mesh(mesh_of("s1", "alice"), ta), Write::Done);
  ASSERT_EQ(*a->write_state("s1", ta, state_with_sequence(7)), Write::Done);

  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // a's lease lapses
  auto got = b->acquire("s1");
  ASSERT_TRUE(got->held);
  ASSERT_EQ(*b->write_state("s1", got->token, state_with_sequence(9)), Write::Done);

  // a's late writes change nothing: not the state, not the mesh, and it cannot delete them.
  EXPECT_EQ(*a->write_state("s1", ta, state_with_sequence(8)), Write::NotHolder);
  EXPECT_EQ(*a->write_mesh(mesh_of("s1", "mallory"), ta), Write::NotHolder);
  EXPECT_FALSE(*a->remove("s1", ta));
  EXPECT_EQ(*a->write_state("s1", got->token, state_with_sequence(8)), Write::NotHolder)
      << "b's token under a's name is not b's lease";
  auto loaded = b->load("s1");
  ASSERT_TRUE(loaded.is_ok());
  ASSERT_TRUE(loaded->status.is_ok()) << loaded->status.to_string();
  EXPECT_EQ(loaded->state.last_sequence(), 9u);
  EXPECT_EQ(loaded->mesh.owner(), "alice");

  // Removed by its holder, the session is gone; the fence stays, so a stays out.
  EXPECT_TRUE(*b->remove("s1", got->token));
  EXPECT_FALSE(*b->has_session("s1"));
  EXPECT_EQ(b->load("s1").status().code(), ErrorCode::NotFound);
  EXPECT_EQ(*a->renew("s1", ta), Renewal::Lost);
}

TEST(RedisStore, HandoffIsSignalledToTheHolderAndClearedByTheNext) {
  REQUIRE_REDIS();
  RedisServer redis;
  auto a = store(redis.address(), "a");
  auto b = store(redis.address(), "b");
  const std::uint64_t ta = a->acquire("s1")->token;
  EXPECT_EQ(*a->renew("s1", ta), Renewal::Held);
  ASSERT_TRUE(b->request_handoff("s1", std::chrono::seconds(5)).is_ok());
  EXPECT_EQ(*a->renew("s1", ta), Renewal::HandoffRequested);
  ASSERT_TRUE(a->release("s1", ta).is_ok());
  auto got = b->acquire("s1");
  ASSERT_TRUE(got->held);
  EXPECT_EQ(*b->renew("s1", got->token), Renewal::Held) << "the request is cleared";
  // A release by a former holder does nothing.
  ASSERT_TRUE(a->release("s1", ta).is_ok());
  EXPECT_EQ(*b->renew("s1", got->token), Renewal::Held);
}

TEST(RedisStore, CorruptedValueIsDataLoss) {
  REQUIRE_REDIS();
  RedisServer redis;
  auto a = store(redis.address(), "a");
  const std::uint64_t t = a->acquire("s1")->token;
  ASSERT_EQ(*a->write_mesh(mesh_of("s1", ""), t), Write::Done);
  ASSERT_EQ(*a->write_state("s1", t, state_with_sequence(3)), Write::Done);
  ASSERT_TRUE(a->load("s1")->status.is_ok());

  redis.cli({"SETRANGE", "deform:mesh:s1", "200", "Z"});
  auto loaded = a->load("s1");
  ASSERT_TRUE(loaded.is_ok());
  EXPECT_EQ(loaded->status.code(), ErrorCode::DataLoss);
  EXPECT_NE(loaded->status.message().find("session 's1' mesh snapshot: checksum mismatch"),
            std::string::npos)
      << loaded->status.message();
  EXPECT_EQ(loaded->status.message().find("redis://"), std::string::npos)
      << "the message reaches clients: no address";
  EXPECT_NE(loaded->file.find("deform:mesh:s1"), std::string::npos) << loaded->file;

  ASSERT_EQ(*a->write_mesh(mesh_of("s1", ""), t), Write::Done);
  redis.cli({"SET", "deform:state:s1", "torn"});
  loaded = a->load("s1");
  EXPECT_EQ(loaded->status.code(), ErrorCode::DataLoss);
  EXPECT_NE(loaded->status.message().find("state snapshot"), std::string::npos);
}

TEST(RedisStore, DownOrHungRedisIsAnErrorWithinTheTimeouts) {
  REQUIRE_REDIS();
  {
    // Nothing listens.
    auto a = store("127.0.0.1:" + std::to_string(testing::free_port()), "a");
    const auto start = std::chrono::steady_clock::now();
    auto got = a->acquire("s1");
    EXPECT_EQ(got.status().code(), ErrorCode::Unavailable);
    EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(1));
    EXPECT_EQ(a->link(), RedisLink::Down);
    EXPECT_GE(a->errors(), 1u);
    EXPECT_FALSE(a->last_error().empty());
    // Calls right after a failure do not connect again (no busy loop), and fail at once.
    for (int i = 0; i < 100; ++i) EXPECT_FALSE(a->has_session("s1").is_ok());
  }
  // A Redis that stops answering (SIGSTOP): the command timeout ends the call.
  RedisServer redis;
  auto a = store(redis.address(), "a");
  ASSERT_TRUE(a->acquire("s1").is_ok());
  redis.process().signal(SIGSTOP);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(a->has_session("s1").status().code(), ErrorCode::Unavailable);
  const auto took = std::chrono::steady_clock::now() - start;
  EXPECT_LT(took, std::chrono::milliseconds(1500));
  EXPECT_EQ(a->link(), RedisLink::Down);
  redis.process().signal(SIGCONT);
}

TEST(RedisStore, ReconnectsAfterARestartAndRetakesItsLease) {
  REQUIRE_REDIS();
  RedisServer redis;
  auto a = store(redis.address(), "a", 1000);
  const std::uint64_t t = a->acquire("s1")->token;
  ASSERT_EQ(*a->write_mesh(mesh_of("s1", ""), t), Write::Done);
  EXPECT_EQ(a->link(), RedisLink::Up);
  redis.stop();
  EXPECT_FALSE(a->renew("s1", t).is_ok());
  EXPECT_EQ(a->link(), RedisLink::Down);
  EXPECT_EQ(a->outages(), 1u);
  redis.start();  // empty
  Result<Write> w = unavailable("not yet");
  for (int i = 0; i < 50 && !w.is_ok(); ++i) {
    w = a->write_state("s1", t, state_with_sequence(4));
    if (!w.is_ok()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(w.is_ok()) << w.status().to_string();
  EXPECT_EQ(*w, Write::NoLease) << "no lease is not another's: the renewal decides";
  const Result<Renewal> r = a->renew("s1", t);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(*r, Renewal::Retaken) << "Redis lost the lease: it is retaken, the blobs rewritten";
  EXPECT_EQ(a->link(), RedisLink::Up);
  EXPECT_FALSE(*a->has_session("s1"));
  EXPECT_EQ(*a->write_mesh(mesh_of("s1", ""), t), Write::Done);
  EXPECT_TRUE(*a->has_session("s1"));
  EXPECT_EQ(a->outages(), 1u);
}

}  // namespace
}  // namespace deform::server
