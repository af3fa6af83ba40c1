// Replicas sharing sessions through one real redis-server (deformd --redis), over real
// processes: a session edited on replica A survives A's SIGKILL on replica B (first answered
// UNAVAILABLE while B restores it, then at the edited sequence with the handles at that
// frame's targets, and still its creator's: a stranger gets PERMISSION_DENIED); a session held
// by a live A and asked for on B moves to B (A's stream ends UNAVAILABLE); and a Redis killed
// and restarted empty while A serves gets A's sessions back once it answers again.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "client/client.h"
#include "client/metrics_text.h"
#include "client/replay.h"
#include "client/scenario.h"
#include "deform/groups.h"
#include "support/process.h"
#include "support/redis_server.h"
#include "support/temp_dir.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using client::DeformClient;
using Clock = std::chrono::steady_clock;

constexpr const char* kAlice = "alice-token-0123456789";
constexpr const char* kMallory = "mallory-token-0123456789";

#define REQUIRE_REPLICA_SETUP()                                                  \
  do {                                                                           \
    if (!testing::have_redis()) GTEST_SKIP() << "redis-server is not installed"; \
    DEFORM_REQUIRE_SHARED("scenarios/knight-dance.json");                        \
  } while (0)

DeformClient connect(const testing::Deformd& d, const std::string& token = kAlice) {
  client::ConnectOptions o;
  o.address = d.address();
  o.token = token;
  // These tests read the replicas' own answers (UNAVAILABLE while a session is restored) and
  // retry them themselves.
  o.retry_for = std::chrono::milliseconds(0);
  return DeformClient(o);
}

// One replica of the pair: its own name, the shared Redis, short leases and snapshots.
std::vector<std::string> replica_args(const std::string& name, const testing::RedisServer& redis,
                                      const std::string& tokens, int lease_ms = 600) {
  return {"--redis",
          redis.address(),
          "--replica-id",
          name,
          "--lease-ms",
          std::to_string(lease_ms),
          "--snapshot-interval-ms",
          "50",
          "--tokens",
          tokens};
}

// Calls `call` until it answers something else than UNAVAILABLE or `timeout` passes; the
// first answer (the restore starting) is kept in *first when given.
template <class Call>
grpc::Status until_available(Call&& call, std::chrono::seconds timeout,
                             grpc::Status* first = nullptr) {
  const auto end = Clock::now() + timeout;
  grpc::Status s = call();
  if (first) *first = s;
  while (s.error_code() == grpc::StatusCode::UNAVAILABLE && Clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    s = call();
  }
  return s;
}

class Replicas : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!testing::have_redis() || testing::shared_path("scenarios/knight-dance.json").empty())
      return;
    auto s = load_scenario(testing::shared_path("scenarios/knight-dance.json"));
    ASSERT_TRUE(s.is_ok()) << s.status().to_string();
    scenario_ = std::move(s).value();
    ASSERT_TRUE(client::load_upload(scenario_.mesh_path, &upload_).ok());
    std::ofstream(tokens_.file("tokens")) << kAlice << " alice\n" << kMallory << " mallory\n";
  }
  std::string tokens() const { return tokens_.file("tokens"); }

  // An ARAP session of knight-dance created on `c`.
  std::string create(DeformClient& c) {
    v1::CreateSessionHeader h;
    h.set_method("arap");
    for (auto& g : client::scenario_groups(scenario_)) *h.add_groups() = std::move(g);
    v1::CreateSessionResponse r;
    const grpc::Status s = c.create_session(upload_, h, &r);
    EXPECT_TRUE(s.ok()) << client::describe(s);
    return r.session_id();
  }

  // Opens an Edit stream on session `id`.
  static grpc::Status open_edit(DeformClient& c, const std::string& id,
                                std::unique_ptr<client::EditClient>* edit) {
    v1::Attach attach;
    attach.set_session_id(id);
    return client::EditClient::open(c, attach, edit);
  }

  // Sends frames [from, to) of the scenario on `edit`, each read back; the last frame read.
  client::ReceivedFrame edit_frames(client::EditClient& edit, int from, int to) {
    client::ReceivedFrame f;
    for (int k = from; k < to; ++k) {
      EXPECT_TRUE(edit.send(client::scenario_update(scenario_, k)));
      do {
        if (!edit.read(&f)) {
          ADD_FAILURE() << "the stream ended at frame " << k;
          return f;
        }
      } while (f.frame.sequence() < static_cast<std::uint64_t>(k + 1));
    }
    return f;
  }

  // The largest distance of a constrained vertex of `X` from its target after `frames` frames.
  double handle_error(const Eigen::MatrixX3d& X, int frames) {
    auto mesh = load_scenario_mesh(scenario_);
    EXPECT_TRUE(mesh.is_ok());
    auto groups = GroupSet::create(scenario_.groups, vertex_count(*mesh));
    Eigen::MatrixX3d targets = groups->rest_targets(positions(*mesh));
    for (int k = 0; k < frames; ++k)
      EXPECT_TRUE(apply_frame(scenario_, k, *groups, positions(*mesh), targets).is_ok());
    double err = 0;
    for (std::size_t r = 0; r < groups->constrained().size(); ++r)
      err = std::max(
          err,
          (X.row(groups->constrained()[r]) - targets.row(static_cast<Eigen::Index>(r))).norm());
    return err;
  }

  Scenario scenario_;
  client::MeshUpload upload_;
  testing::TempDir tokens_{"deform-replicas"};
};

TEST_F(Replicas, SessionEditedOnAKilledReplicaResumesOnAnother) {
  REQUIRE_REPLICA_SETUP();
  testing::RedisServer redis;
  testing::Deformd a(replica_args("a", redis, tokens()));
  testing::Deformd b(replica_args("b", redis, tokens()));
  DeformClient ca = connect(a);
  const std::string id = create(ca);
  ASSERT_FALSE(id.empty());
  const int edited = 20;
  {
    std::unique_ptr<client::EditClient> edit;
    ASSERT_TRUE(open_edit(ca, id, &edit).ok());
    client::ReceivedFrame f = edit_frames(*edit, 0, edited);
    EXPECT_LE(f.frame.durable_sequence(), f.frame.sequence());
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // past the snapshot interval
    // The same update again, until a frame encoded now (not one waiting from before) says
    // that the store holds the edited sequence.
    bool durable = false;
    for (int i = 0; i < 20 && !durable; ++i) {
      f = edit_frames(*edit, edited - 1, edited);
      durable = f.frame.durable_sequence() == static_cast<std::uint64_t>(edited);
    }
    EXPECT_TRUE(durable) << "durable_sequence " << f.frame.durable_sequence();
    a.process().signal(SIGKILL);
    EXPECT_EQ(a.process().wait(std::chrono::seconds(5)), 128 + SIGKILL);
  }

  DeformClient cb = connect(b);
  v1::SessionInfo info;
  grpc::Status first;
  const auto start = Clock::now();
  const grpc::Status got =
      until_available([&] { return cb.get_session(id, &info); }, std::chrono::seconds(10), &first);
  ASSERT_TRUE(got.ok()) << client::describe(got) << "\n" << b.log();
  EXPECT_LT(Clock::now() - start, std::chrono::seconds(5));
  EXPECT_EQ(first.error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_EQ(first.error_message(), "session '" + id + "' is being restored on this replica; retry");
  EXPECT_EQ(info.last_sequence(), static_cast<std::uint64_t>(edited));
  EXPECT_EQ(info.groups_size(), 3);

  // Still alice's after the failover.
  DeformClient stranger = connect(b, kMallory);
  EXPECT_EQ(stranger.get_session(id, &info).error_code(), grpc::StatusCode::PERMISSION_DENIED);

  // The edit resumes where it was: the first frame puts the handles at frame 20's targets.
  std::unique_ptr<client::EditClient> edit;
  ASSERT_TRUE(open_edit(cb, id, &edit).ok());
  EXPECT_EQ(edit->attached().last_sequence(), static_cast<std::uint64_t>(edited));
  client::ReceivedFrame f;
  ASSERT_TRUE(edit->read(&f));
  EXPECT_EQ(f.frame.sequence(), static_cast<std::uint64_t>(edited));
  EXPECT_EQ(f.frame.durable_sequence(), static_cast<std::uint64_t>(edited));
  EXPECT_LE(handle_error(edit->positions(), edited), edit->grid().max_error() * (1 + 1e-9));
  f = edit_frames(*edit, edited, edited + 1);
  EXPECT_TRUE(f.checksum_ok);
  EXPECT_TRUE(edit->finish().ok());
}

TEST_F(Replicas, CorruptSessionInRedisIsDataLossAndAnUnknownOneNotFound) {
  REQUIRE_REPLICA_SETUP();
  testing::RedisServer redis;
  std::string id;
  {
    testing::Deformd a(replica_args("a", redis, tokens()));
    DeformClient ca = connect(a);
    id = create(ca);
    a.process().signal(SIGKILL);
    a.process().wait(std::chrono::seconds(5));
  }
  // A byte flipped in the middle of the mesh blob.
  const std::string length = redis.cli({"STRLEN", "deform:mesh:" + id});
  ASSERT_GT(std::stol(length), 1000) << length;
  redis.cli({"SETRANGE", "deform:mesh:" + id, std::to_string(std::stol(length) / 2), "Z"});

  testing::Deformd b(replica_args("b", redis, tokens()));
  DeformClient cb = connect(b);
  v1::SessionInfo info;
  const grpc::Status broken =
      until_available([&] { return cb.get_session(id, &info); }, std::chrono::seconds(10));
  EXPECT_EQ(broken.error_code(), grpc::StatusCode::DATA_LOSS) << client::describe(broken);
  EXPECT_NE(broken.error_message().find("checksum"), std::string::npos) << broken.error_message();
  EXPECT_EQ(broken.error_message().find(redis.address()), std::string::npos)
      << "no server address reaches the client";
  const grpc::Status unknown = cb.get_session("0123456789abcdef", &info);
  EXPECT_EQ(unknown.error_code(), grpc::StatusCode::NOT_FOUND) << client::describe(unknown);
}

TEST_F(Replicas, SessionAskedForOnAnotherReplicaIsHandedOver) {
  REQUIRE_REPLICA_SETUP();
  testing::RedisServer redis;
  testing::Deformd a(replica_args("a", redis, tokens()));
  testing::Deformd b(replica_args("b", redis, tokens()));
  DeformClient ca = connect(a);
  const std::string id = create(ca);
  std::unique_ptr<client::EditClient> edit;
  ASSERT_TRUE(open_edit(ca, id, &edit).ok());
  edit_frames(*edit, 0, 5);

  DeformClient cb = connect(b);
  v1::SessionInfo info;
  const auto start = Clock::now();
  const grpc::Status got =
      until_available([&] { return cb.get_session(id, &info); }, std::chrono::seconds(10));
  ASSERT_TRUE(got.ok()) << client::describe(got) << "\n" << b.log();
  // A live holder lets go at its next renewal: well before its lease would lapse thrice.
  EXPECT_LT(Clock::now() - start, std::chrono::seconds(3));
  EXPECT_EQ(info.last_sequence(), 5u) << "A wrote its final state before letting go";

  // A's stream ended: the session moved.
  client::ReceivedFrame f;
  while (edit->read(&f)) {
  }
  const grpc::Status ended = edit->finish();
  EXPECT_EQ(ended.error_code(), grpc::StatusCode::UNAVAILABLE) << client::describe(ended);
  EXPECT_EQ(ended.error_message(), "session '" + id + "' moved to another replica");
  v1::ListSessionsResponse listed;
  ASSERT_TRUE(ca.list_sessions(&listed).ok());
  EXPECT_EQ(listed.sessions_size(), 0) << "A holds it no more";
}

TEST_F(Replicas, DrainingReplicaLetsItsSessionsGoAtOnce) {
  REQUIRE_REPLICA_SETUP();
  testing::RedisServer redis;
  // Leases far longer than the test: only their release lets B take the session quickly.
  testing::Deformd a(replica_args("a", redis, tokens(), 60'000));
  testing::Deformd b(replica_args("b", redis, tokens(), 60'000));
  DeformClient ca = connect(a);
  const std::string id = create(ca);
  {
    std::unique_ptr<client::EditClient> edit;
    ASSERT_TRUE(open_edit(ca, id, &edit).ok());
    edit_frames(*edit, 0, 3);
    EXPECT_TRUE(edit->finish().ok());
  }
  a.process().signal(SIGTERM);
  EXPECT_EQ(a.process().wait(std::chrono::seconds(10)), 0) << a.log();
  EXPECT_EQ(redis.cli({"EXISTS", "deform:lease:" + id}), "0\n");

  DeformClient cb = connect(b);
  v1::SessionInfo info;
  const auto start = Clock::now();
  const grpc::Status got =
      until_available([&] { return cb.get_session(id, &info); }, std::chrono::seconds(10));
  ASSERT_TRUE(got.ok()) << client::describe(got) << "\n" << b.log();
  EXPECT_LT(Clock::now() - start, std::chrono::seconds(3));
  EXPECT_EQ(info.last_sequence(), 3u) << "the final snapshot went to Redis";
}

TEST_F(Replicas, WithADataDirRedisHasTheLastWord) {
  REQUIRE_REPLICA_SETUP();
  testing::RedisServer redis;
  testing::TempDir data("deform-replica-data");
  std::vector<std::string> with_dir = replica_args("a", redis, tokens());
  with_dir.insert(with_dir.end(), {"--data-dir", data.path()});
  std::string id;
  {
    testing::Deformd a(with_dir);
    DeformClient ca = connect(a);
    id = create(ca);
    std::unique_ptr<client::EditClient> edit;
    ASSERT_TRUE(open_edit(ca, id, &edit).ok());
    edit_frames(*edit, 0, 3);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // snapshots of sequence 3
    a.process().signal(SIGKILL);
    a.process().wait(std::chrono::seconds(5));
  }
  ASSERT_TRUE(std::filesystem::exists(data.file(id + ".mesh")));
  {
    // B takes the session over and edits it further, then stops (releasing it).
    testing::Deformd b(replica_args("b", redis, tokens()));
    DeformClient cb = connect(b);
    v1::SessionInfo info;
    ASSERT_TRUE(
        until_available([&] { return cb.get_session(id, &info); }, std::chrono::seconds(10)).ok());
    std::unique_ptr<client::EditClient> edit;
    ASSERT_TRUE(open_edit(cb, id, &edit).ok());
    edit_frames(*edit, 3, 6);
    EXPECT_TRUE(edit->finish().ok());
  }
  // A restarts on its folder's older copy: Redis's newer one wins.
  testing::Deformd a(with_dir);
  DeformClient ca = connect(a);
  v1::SessionInfo info;
  const grpc::Status got =
      until_available([&] { return ca.get_session(id, &info); }, std::chrono::seconds(10));
  ASSERT_TRUE(got.ok()) << client::describe(got) << "\n" << a.log();
  EXPECT_EQ(info.last_sequence(), 6u) << a.log();
}

TEST_F(Replicas, RedisRestartedEmptyGetsTheSessionsOfTheReplicaHoldingThem) {
  REQUIRE_REPLICA_SETUP();
  testing::RedisServer redis;
  std::vector<std::string> args = replica_args("a", redis, tokens());
  args.insert(args.end(), {"--metrics-address", "127.0.0.1:0"});
  testing::Deformd a(args);
  DeformClient ca = connect(a);
  const std::string id = create(ca);
  std::unique_ptr<client::EditClient> edit;
  ASSERT_TRUE(open_edit(ca, id, &edit).ok());
  edit_frames(*edit, 0, 5);
  auto metrics = [&ca] {
    v1::ServerInfo info;
    std::string body, error;
    EXPECT_TRUE(ca.server_info(&info).ok());
    EXPECT_TRUE(
        client::fetch_metrics("127.0.0.1", static_cast<int>(info.metrics_port()), &body, &error))
        << error;
    return body;
  };

  auto connected = [&ca](bool want) {
    const auto end = Clock::now() + std::chrono::seconds(5);
    v1::ServerInfo info;
    while (Clock::now() < end) {
      if (ca.server_info(&info).ok() && info.redis_connected() == want) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  };
  ASSERT_TRUE(connected(true));
  redis.stop();
  ASSERT_TRUE(connected(false)) << "GetServerInfo reports the outage";
  // A keeps serving what it holds, and takes edits.
  v1::SessionInfo info;
  EXPECT_TRUE(ca.get_session(id, &info).ok());
  edit_frames(*edit, 5, 8);
  // A new session is refused rather than held where no other replica could find it.
  {
    v1::CreateSessionHeader h;
    h.set_method("arap");
    v1::CreateSessionResponse r;
    const grpc::Status created = ca.create_session(upload_, h, &r);
    EXPECT_EQ(created.error_code(), grpc::StatusCode::UNAVAILABLE) << client::describe(created);
  }
  v1::ServerInfo server;
  ASSERT_TRUE(ca.server_info(&server).ok());
  EXPECT_GT(server.redis_errors(), 0u);
  EXPECT_FALSE(server.redis_last_error().empty());
  std::string body = metrics();
  EXPECT_NE(body.find("\ndeform_redis_up 0\n"), std::string::npos) << body;
  EXPECT_EQ(body.find("\ndeform_redis_errors_total 0\n"), std::string::npos) << body;

  redis.start();  // empty
  ASSERT_TRUE(connected(true)) << a.log();
  body = metrics();
  EXPECT_NE(body.find("\ndeform_redis_up 1\n"), std::string::npos) << body;
  // One log line for the outage and one for the recovery, however many calls failed.
  const std::string log = a.log();
  auto count = [&log](const std::string& what) {
    int n = 0;
    for (auto at = log.find(what); at != std::string::npos; at = log.find(what, at + 1)) ++n;
    return n;
  };
  EXPECT_EQ(count("stopped answering"), 1) << log;
  EXPECT_EQ(count("answers again"), 1) << log;
  const auto end = Clock::now() + std::chrono::seconds(5);
  while (redis.cli({"EXISTS", "deform:state:" + id}) != "1\n" && Clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(redis.cli({"EXISTS", "deform:mesh:" + id}), "1\n") << a.log();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // a snapshot interval or two
  EXPECT_TRUE(edit->finish().ok()) << "A still holds the session";

  // What Redis got back is enough for another replica to take over.
  a.process().signal(SIGKILL);
  a.process().wait(std::chrono::seconds(5));
  testing::Deformd b(replica_args("b", redis, tokens()));
  DeformClient cb = connect(b);
  const grpc::Status got =
      until_available([&] { return cb.get_session(id, &info); }, std::chrono::seconds(10));
  ASSERT_TRUE(got.ok()) << client::describe(got) << "\n" << b.log();
  EXPECT_EQ(info.last_sequence(), 8u);
}

}  // namespace
}  // namespace deform
