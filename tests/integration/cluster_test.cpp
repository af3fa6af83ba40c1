// Replicas behind a real load balancer with sessions in Redis: scripts/cluster.sh starts Redis,
// three deformd replicas (--redis) and nginx (deploy/nginx.conf.in) on loopback; sessions replay
// shared scenarios through nginx while a replica is killed, every replica is restarted in turn,
// or Redis restarts. Every session must complete, its last update applied, with a single
// server's final mesh to the quantization grid: Laplacian editing's answer depends on the
// targets alone; ARAP's, settled (the server refines until no vertex has a two-hundredth of a
// grid step left to travel), on the targets too, although a session restored at its last
// snapshot's targets reaches them by another path.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "client/client.h"
#include "client/replay.h"
#include "client/scenario.h"
#include "support/process.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using client::DeformClient;

const std::string kClusterScript = std::string(DEFORM_SOURCE_DIR) + "/scripts/cluster.sh";

client::ConnectOptions to(const std::string& address) {
  client::ConnectOptions o;
  o.address = address;
  o.retry_for = std::chrono::seconds(30);
  return o;
}

// The layout of scripts/cluster.sh in a temporary folder; torn down (and its logs kept in the
// folder) when the test ends.
class Cluster {
 public:
  explicit Cluster(int replicas, const std::vector<std::string>& extra = {})
      : dir_(testing::temp_dir("deform-cluster")) {
    setenv("DEFORMD", testing::binary_path("deformd").c_str(), 1);
    setenv("DEFORMCTL", testing::binary_path("deformctl").c_str(), 1);
    std::string out;
    // Snapshots every 100 ms and 1 s leases: a failover restores at most 0.1 s old state after
    // at most a lease's wait.
    std::vector<std::string> argv = {kClusterScript, "up",
                                     "--dir",        dir_,
                                     "--replicas",   std::to_string(replicas),
                                     "--",           "--snapshot-interval-ms",
                                     "100",          "--lease-ms",
                                     "1000"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    const int rc = testing::run_command(argv, &out, std::chrono::minutes(2));
    up_ = rc == 0;
    EXPECT_EQ(rc, 0) << out;
    std::ifstream env(dir_ + "/cluster.env");
    for (std::string line; std::getline(env, line);) {
      const auto eq = line.find('=');
      if (eq != std::string::npos) env_[line.substr(0, eq)] = line.substr(eq + 1);
    }
  }
  ~Cluster() {
    std::string out;
    testing::run_command({kClusterScript, "down", "--dir", dir_}, &out, std::chrono::minutes(1));
    // The logs stay for a failed test; a passing one leaves nothing behind.
    // (A process that `down` stopped may still be closing a log: the folder is removed as far
    // as it can be, never by throwing from a destructor.)
    if (!::testing::Test::HasFailure()) {
      std::error_code ec;
      std::filesystem::remove_all(dir_, ec);
    }
  }
  bool up() const { return up_; }
  std::string balancer() const { return env_.at("BALANCER"); }
  std::string replica(int k) const { return env_.at("REPLICA_" + std::to_string(k)); }
  int replicas() const { return std::stoi(env_.at("REPLICAS")); }
  int pid(int k) const {
    std::ifstream f(dir_ + "/replica-" + std::to_string(k) + ".pid");
    int p = -1;
    f >> p;
    return p;
  }
  /// Runs `cluster.sh COMMAND --dir D ARGS...`; its exit code.
  int run(const std::string& command, const std::vector<std::string>& args = {}) {
    std::vector<std::string> argv = {kClusterScript, command, "--dir", dir_};
    argv.insert(argv.end(), args.begin(), args.end());
    std::string out;
    const int rc = testing::run_command(argv, &out, std::chrono::minutes(2));
    EXPECT_EQ(rc, 0) << command << ": " << out;
    return rc;
  }
  /// Sessions each replica holds (asked directly, not through the balancer).
  std::vector<int> sessions_per_replica() const {
    std::vector<int> n;
    for (const auto& [sessions, vertices] : held()) n.push_back(sessions);
    return n;
  }
  /// Sessions and their vertices, per replica.
  std::vector<std::pair<int, long>> held() const {
    std::vector<std::pair<int, long>> n;
    for (int k = 1; k <= replicas(); ++k) {
      client::ConnectOptions o = to(replica(k));
      o.retry_for = std::chrono::milliseconds(0);
      DeformClient c(o);
      v1::ListSessionsResponse r;
      long vertices = 0;
      if (c.list_sessions(&r).ok())
        for (const auto& info : r.sessions()) vertices += info.vertex_count();
      n.emplace_back(r.sessions_size(), vertices);
    }
    return n;
  }
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  bool up_ = false;
  std::map<std::string, std::string> env_;
};

// One session replayed through the balancer on its own connection.
struct Job {
  const Scenario* scenario = nullptr;
  client::ReplayOptions options;
  std::atomic<int> done{0};
  std::atomic<bool> finished{false};
  grpc::Status status;
  client::ReplayResult result;
};

void run_jobs(const std::string& address, std::vector<std::unique_ptr<Job>>& jobs,
              const std::function<void()>& during) {
  std::vector<std::thread> threads;
  for (auto& job : jobs) {
    threads.emplace_back([&address, j = job.get()] {
      DeformClient c(to(address));
      j->status = client::replay(c, *j->scenario, j->options, &j->result,
                                 [j](int done, int) { j->done = done; });
      j->finished = true;
    });
    // Sessions arrive one after another, as users do: a burst of 33 uploads at once would meet
    // the replicas' bounded precomputation queues (RESOURCE_EXHAUSTED) instead. A large mesh's
    // creation (about a second, with the other sessions' solves) streams before the next job
    // starts, for the same reason.
    std::this_thread::sleep_for(std::chrono::milliseconds(40));
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (job->scenario->vertices > 10'000 && job->done < 1 && !job->finished &&
           std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  during();
  for (auto& t : threads) t.join();
}

// Waits until every job has streamed at least `frames` frames or ended.
bool wait_streaming(const std::vector<std::unique_ptr<Job>>& jobs, int frames,
                    std::chrono::seconds limit) {
  const auto until = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < until) {
    if (std::all_of(jobs.begin(), jobs.end(),
                    [&](const auto& j) { return j->done >= frames || j->finished; }))
      return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

double last_energy(const client::ReplayResult& r) {
  if (!r.settle.empty()) return r.settle.back().energy;
  return r.frames.empty() ? 0.0 : r.frames.back().energy;
}

// The longest of a replay's reconnection pauses (0 when its stream never broke).
double longest_pause(const client::ReplayResult& r) {
  double pause = 0;
  for (const client::Reconnection& c : r.reconnections) pause = std::max(pause, c.pause_ms);
  return pause;
}

struct Expected {
  Eigen::MatrixX3d positions;
  double energy = 0;  // of the last frame
};

// A single server's answer for the same replay: the oracle of the final meshes.
Expected single_server(const Scenario& scenario, const client::ReplayOptions& options) {
  testing::Deformd deformd;
  DeformClient c(to(deformd.address()));
  client::ReplayResult r;
  const grpc::Status s = client::replay(c, scenario, options, &r);
  EXPECT_TRUE(s.ok()) << client::describe(s);
  return {r.final_positions, last_energy(r)};
}

double grid_step(const Scenario& scenario) {
  auto mesh = load_scenario_mesh(scenario);
  EXPECT_TRUE(mesh.is_ok());
  const Eigen::MatrixX3d& X = positions(*mesh);
  return (X.colwise().maxCoeff() - X.colwise().minCoeff()).norm() / 16384.0;
}

struct Checked {
  std::vector<double> pauses_ms;  // the longest pause of each session that reconnected
  double worst_steps = 0;         // the largest distance to the single server's mesh, grid steps
};

// Every job ended OK, its last update answered, its final mesh the single server's: within
// `grid_steps` grid steps, its final energy within 1e-6 of the single server's.
Checked check_jobs(const std::vector<std::unique_ptr<Job>>& jobs,
                   const std::map<const Scenario*, Expected>& expected,
                   const std::map<const Scenario*, double>& step, double grid_steps) {
  Checked out;
  for (const auto& j : jobs) {
    const Scenario& s = *j->scenario;
    EXPECT_TRUE(j->status.ok()) << s.name << ": " << client::describe(j->status);
    if (!j->status.ok()) continue;
    if (j->result.frames.empty()) {
      ADD_FAILURE() << s.name << ": no frame";
      continue;
    }
    EXPECT_EQ(j->result.frames.back().frame + 1, static_cast<int>(s.frames.size()))
        << s.name << " " << j->result.session_id << ": the last update was not answered";
    const Eigen::MatrixX3d& X = j->result.final_positions;
    const Expected& e = expected.at(&s);
    if (X.rows() != e.positions.rows()) {
      ADD_FAILURE() << s.name << ": " << X.rows() << " vertices, not " << e.positions.rows();
      continue;
    }
    const double worst = (X - e.positions).rowwise().norm().maxCoeff() / step.at(&s);
    // Both are grid points: a difference of exactly `grid_steps` cells (2.0000000000004 once,
    // from the dequantization's rounding) is within the limit.
    EXPECT_LE(worst, grid_steps * (1 + 1e-9))
        << s.name << " " << j->result.session_id << ": final mesh off the single server's by "
        << worst << " grid steps (" << j->result.reconnections.size() << " reconnections)";
    if (e.energy > 0) {  // an iterative method's
      EXPECT_NEAR(last_energy(j->result) / e.energy, 1.0, 1e-6)
          << s.name << " " << j->result.session_id << ": final energy " << last_energy(j->result)
          << " against the single server's " << e.energy;
    }
    out.worst_steps = std::max(out.worst_steps, worst);
    if (!j->result.reconnections.empty()) out.pauses_ms.push_back(longest_pause(j->result));
  }
  return out;
}

class ClusterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists("/usr/bin/redis-server") ||
        !std::filesystem::exists("/usr/sbin/nginx"))
      GTEST_SKIP() << "redis-server or nginx is not installed (scripts/install-deps.sh)";
    DEFORM_REQUIRE_SHARED("scenarios/knight-dance.json");
    DEFORM_REQUIRE_SHARED("scenarios/armadillo-wave.json");
    auto k = load_scenario(testing::shared_path("scenarios/knight-dance.json"));
    auto a = load_scenario(testing::shared_path("scenarios/armadillo-wave.json"));
    ASSERT_TRUE(k.is_ok() && a.is_ok());
    knight_ = std::move(*k);
    armadillo_ = std::move(*a);
    step_[&knight_] = grid_step(knight_);
    step_[&armadillo_] = grid_step(armadillo_);
  }

  // Open loop at `rate` updates per second, then settling: until the refinement converges for
  // ARAP (at most 15 s, on a machine shared with the other sessions).
  client::ReplayOptions options(double rate, const std::string& method = "laplacian") const {
    client::ReplayOptions o;
    o.method = method;
    o.rate = rate;
    o.settle_s = method == "arap" ? 15.0 : 1.0;
    return o;
  }

  Scenario knight_, armadillo_;
  std::map<const Scenario*, double> step_;
};

TEST_F(ClusterTest, KillingTheBusiestReplicaMidReplayCostsAPauseNotAnEdit) {
  std::map<const Scenario*, Expected> expected;
  expected[&knight_] = single_server(knight_, options(15));
  expected[&armadillo_] = single_server(armadillo_, options(10, "arap"));

  Cluster cluster(3);
  ASSERT_TRUE(cluster.up());
  std::vector<std::unique_ptr<Job>> jobs;
  for (int i = 0; i < 33; ++i) {
    auto j = std::make_unique<Job>();
    const bool big = i % 11 == 0;  // 3 of armadillo-wave (43k vertices), 30 of knight-dance
    j->scenario = big ? &armadillo_ : &knight_;
    j->options = big ? options(10, "arap") : options(15);
    j->options.label = "cluster " + std::to_string(i);
    jobs.push_back(std::move(j));
  }
  std::vector<int> before;
  int killed = 0;
  run_jobs(cluster.balancer(), jobs, [&] {
    ASSERT_TRUE(wait_streaming(jobs, 10, std::chrono::seconds(90)));
    // The replica holding the most sessions; of equals, the one with the most vertices (so
    // that 43k-vertex sessions are among those moved when it can be).
    const auto held = cluster.held();
    for (const auto& h : held) before.push_back(h.first);
    killed = static_cast<int>(std::max_element(held.begin(), held.end()) - held.begin()) + 1;
    ASSERT_EQ(::kill(cluster.pid(killed), SIGKILL), 0);
  });
  const Checked c = check_jobs(jobs, expected, step_, 2.0);

  std::vector<double> big_pauses;
  for (const auto& j : jobs)
    if (j->scenario == &armadillo_ && !j->result.reconnections.empty())
      big_pauses.push_back(longest_pause(j->result));
  const client::LatencySummary pauses = client::summarize(c.pauses_ms);
  const int moved = before[static_cast<std::size_t>(killed - 1)];
  EXPECT_GT(moved, 0);
  EXPECT_EQ(static_cast<int>(c.pauses_ms.size()), moved)
      << "every session of the killed replica reconnected, no other";
  nlohmann::json report = {{"sessions_per_replica_before", before},
                           {"killed_replica", killed},
                           {"sessions_moved", moved},
                           {"pause_ms_p50", pauses.p50},
                           {"pause_ms_p99", pauses.p99},
                           {"pause_ms_max", pauses.max},
                           {"armadillo_pause_ms", big_pauses},
                           {"worst_grid_steps", c.worst_steps}};
  std::printf("failover: %s\n", report.dump().c_str());
}

// The same for ARAP sessions, whose answer is iterated: a session restored on another replica
// from a snapshot (at most 100 ms old, from the rest pose, then the updates its client resends)
// settles on the single server's mesh to the grid.
TEST_F(ClusterTest, AnArapSessionMovedByAFailoverSettlesOnTheSingleServersMesh) {
  std::map<const Scenario*, Expected> expected;
  expected[&armadillo_] = single_server(armadillo_, options(10, "arap"));
  Cluster cluster(3);
  ASSERT_TRUE(cluster.up());
  std::vector<std::unique_ptr<Job>> jobs;
  for (int i = 0; i < 2; ++i) {
    auto j = std::make_unique<Job>();
    j->scenario = &armadillo_;
    j->options = options(10, "arap");
    jobs.push_back(std::move(j));
  }
  run_jobs(cluster.balancer(), jobs, [&] {
    ASSERT_TRUE(wait_streaming(jobs, 20, std::chrono::seconds(60)));
    const auto held = cluster.held();  // the replica with the most vertices holds one at least
    const auto most = std::max_element(
        held.begin(), held.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
    ASSERT_EQ(::kill(cluster.pid(static_cast<int>(most - held.begin()) + 1), SIGKILL), 0);
  });
  const Checked c = check_jobs(jobs, expected, step_, 2.0);
  EXPECT_FALSE(c.pauses_ms.empty()) << "no session was on the killed replica?";
  for (const auto& j : jobs) {
    ASSERT_FALSE(j->result.settle.empty()) << j->result.session_id << ": no refinement frame";
    EXPECT_TRUE(j->result.settle.back().converged) << j->result.session_id;
  }
  const client::LatencySummary pauses = client::summarize(c.pauses_ms);
  std::printf(
      "arap failover: %zu of 2 sessions moved, pause max %.0f ms, final meshes within "
      "%.2f grid steps of the single server's\n",
      c.pauses_ms.size(), pauses.max, c.worst_steps);
}

TEST_F(ClusterTest, ARollingRestartOfEveryReplicaFailsNoCall) {
  std::map<const Scenario*, Expected> expected;
  expected[&knight_] = single_server(knight_, options(5));
  // Open calls get 1 s to finish when a replica drains: three restarts take about 6 s.
  Cluster cluster(3, {"--shutdown-grace", "1"});
  ASSERT_TRUE(cluster.up());
  std::vector<std::unique_ptr<Job>> jobs;
  for (int i = 0; i < 9; ++i) {
    auto j = std::make_unique<Job>();
    j->scenario = &knight_;
    j->options = options(5);  // 18 s of updates: the three restarts fall inside
    jobs.push_back(std::move(j));
  }
  run_jobs(cluster.balancer(), jobs, [&] {
    ASSERT_TRUE(wait_streaming(jobs, 5, std::chrono::seconds(60)));
    for (int k = 1; k <= cluster.replicas(); ++k) cluster.run("restart", {std::to_string(k)});
  });
  const Checked c = check_jobs(jobs, expected, step_, 2.0);
  EXPECT_FALSE(c.pauses_ms.empty()) << "no session was on a restarted replica?";
  const client::LatencySummary pauses = client::summarize(c.pauses_ms);
  std::printf("rolling restart: %zu sessions reconnected, pause p50 %.0f ms, max %.0f ms\n",
              c.pauses_ms.size(), pauses.p50, pauses.max);
}

TEST_F(ClusterTest, ARedisRestartMidRunLosesNothing) {
  std::map<const Scenario*, Expected> expected;
  expected[&knight_] = single_server(knight_, options(15));
  Cluster cluster(3);
  ASSERT_TRUE(cluster.up());
  std::vector<std::unique_ptr<Job>> jobs;
  for (int i = 0; i < 6; ++i) {
    auto j = std::make_unique<Job>();
    j->scenario = &knight_;
    j->options = options(15);
    j->options.keep_session = true;
    jobs.push_back(std::move(j));
  }
  run_jobs(cluster.balancer(), jobs, [&] {
    ASSERT_TRUE(wait_streaming(jobs, 10, std::chrono::seconds(60)));
    cluster.run("restart-redis");  // empty again: no persistence
  });
  const Checked c = check_jobs(jobs, expected, step_, 2.0);
  EXPECT_TRUE(c.pauses_ms.empty()) << "a Redis restart broke a stream";

  // The replicas wrote everything again once Redis was back: a replica killed now still hands
  // its sessions over, at their last update.
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const std::vector<int> held = cluster.sessions_per_replica();
  const int busiest =
      static_cast<int>(std::max_element(held.begin(), held.end()) - held.begin()) + 1;
  ASSERT_EQ(::kill(cluster.pid(busiest), SIGKILL), 0);
  DeformClient c2(to(cluster.balancer()));
  for (const auto& j : jobs) {
    v1::SessionInfo info;
    const grpc::Status s = c2.get_session(j->result.session_id, &info);
    ASSERT_TRUE(s.ok()) << j->result.session_id << ": " << client::describe(s);
    EXPECT_EQ(info.last_sequence(), knight_.frames.size()) << j->result.session_id;
  }
}

}  // namespace
}  // namespace deform
