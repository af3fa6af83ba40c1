// End to end: a real deformd process on a free loopback port, scenarios replayed over gRPC
// with Draco frames, checked against the scenario's targets and against an in-process solve.
#include "client/replay.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "client/client.h"
#include "client/scenario.h"
#include "core/deform/scenario_replay.h"
#include "deform/methods.h"
#include "io/mesh_io.h"
#include "mesh/primitives.h"
#include "support/process.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using client::DeformClient;

DeformClient connect(const testing::Deformd& d) {
  client::ConnectOptions o;
  o.address = d.address();
  return DeformClient(o);
}

// The same edit solved in this process with core/ alone: same method, options, iterations per
// frame, warm-started from frame to frame.
Eigen::MatrixX3d solve_in_process(const Scenario& s, const Mesh& mesh, const std::string& method,
                                  int iterations) {
  const MethodSpec* spec = *find_method(method);
  MethodOptions options;
  for (const auto& o : spec->options) options[o.name] = o.default_value;
  auto model = prepare_model(method, mesh, options);
  EXPECT_TRUE(model.is_ok()) << model.status().to_string();
  auto groups = GroupSet::create(s.groups, vertex_count(mesh));
  EXPECT_TRUE(groups.is_ok());
  auto deformer = (*model)->factorize(groups->constrained());
  EXPECT_TRUE(deformer.is_ok()) << deformer.status().to_string();
  const Eigen::MatrixX3d& rest = positions(mesh);
  Eigen::MatrixX3d targets = groups->rest_targets(rest);
  Eigen::MatrixX3d X = rest;
  auto state = (*deformer)->make_state();
  SolveOptions so;
  so.max_iterations = iterations;
  for (int k = 0; k < static_cast<int>(s.frames.size()); ++k) {
    EXPECT_TRUE(apply_frame(s, k, *groups, rest, targets).is_ok());
    auto r = (*deformer)->solve(targets, X, so, *state);
    EXPECT_TRUE(r.is_ok()) << r.status().to_string();
  }
  return X;
}

void check_replay(const std::string& scenario_file, const std::string& method, int iterations) {
  DEFORM_REQUIRE_SHARED(scenario_file);
  auto scenario = load_scenario(testing::shared_path(scenario_file));
  ASSERT_TRUE(scenario.is_ok()) << scenario.status().to_string();
  auto mesh = load_scenario_mesh(*scenario);
  ASSERT_TRUE(mesh.is_ok()) << mesh.status().to_string();

  // Refinement off: the server must run exactly the solves done in process below.
  testing::Deformd deformd({"--refine-delay-ms", "60000"});
  DeformClient c = connect(deformd);
  client::ReplayOptions o;
  o.method = method;
  o.iterations = iterations;
  client::ReplayResult result;
  const grpc::Status s = client::replay(c, *scenario, o, &result);
  ASSERT_TRUE(s.ok()) << client::describe(s) << "\n" << deformd.log();

  // One record per scenario frame, each answering its own update, every checksum right.
  ASSERT_EQ(result.frames.size(), scenario->frames.size());
  for (std::size_t k = 0; k < result.frames.size(); ++k) {
    EXPECT_EQ(result.frames[k].sequence, k + 1);
    EXPECT_TRUE(result.frames[k].checksum_ok) << "frame " << k;
    EXPECT_GT(result.frames[k].latency_ms, 0.0);
  }
  EXPECT_GT(result.bytes_received, 0u);
  EXPECT_GT(result.bits_per_vertex, 0.0);
  EXPECT_LT(result.bits_per_vertex, 96.0);

  // Handle groups sit at their final targets, within the quantization error.
  const Eigen::MatrixX3d& rest = positions(*mesh);
  auto groups = GroupSet::create(scenario->groups, vertex_count(*mesh));
  ASSERT_TRUE(groups.is_ok());
  Eigen::MatrixX3d targets = groups->rest_targets(rest);
  for (int k = 0; k < static_cast<int>(scenario->frames.size()); ++k) {
    ASSERT_TRUE(apply_frame(*scenario, k, *groups, rest, targets).is_ok());
  }
  const auto grid = QuantizationGrid::for_bounds(bounding_box(rest), kDefaultQuantization);
  const double qerr = grid->max_error() * (1 + 1e-9);
  double handle_err = 0;
  for (std::size_t r = 0; r < groups->constrained().size(); ++r) {
    handle_err = std::max(handle_err, (result.final_positions.row(groups->constrained()[r]) -
                                       targets.row(static_cast<Eigen::Index>(r)))
                                          .norm());
  }
  EXPECT_LE(handle_err, qerr);

  // The server's answer equals the same solve done here, up to quantization.
  const Eigen::MatrixX3d X = solve_in_process(*scenario, *mesh, method, iterations);
  const double diff = (X - result.final_positions).rowwise().norm().maxCoeff();
  EXPECT_LE(diff, qerr + 1e-7 * grid->step / kDefaultQuantization)
      << "max vertex difference " << diff;
}

TEST(Replay, KnightDanceArap) {
  check_replay("scenarios/knight-dance.json", "arap", 5);
}

TEST(Replay, KnightDanceLaplacian) {
  check_replay("scenarios/knight-dance.json", "laplacian", 0);
}

TEST(Replay, ArmadilloWaveArap) {
  check_replay("scenarios/armadillo-wave.json", "arap", 1);
}

// Held after the last update, the stream refines: every settle frame is a refinement of the
// last targets, arrives later than the one before, and has an energy no higher (each ARAP
// iteration is a pair of exact block minimizations); the refinement ends converged.
TEST(Replay, SettleRecordsRefinementFramesUntilConverged) {
  DEFORM_REQUIRE_SHARED("scenarios/knight-dance.json");
  auto scenario = load_scenario(testing::shared_path("scenarios/knight-dance.json"));
  ASSERT_TRUE(scenario.is_ok()) << scenario.status().to_string();
  testing::Deformd deformd({"--refine-delay-ms", "20"});
  DeformClient c = connect(deformd);
  client::ReplayOptions o;
  o.method = "arap";
  o.iterations = 1;
  o.settle_s = 3;
  client::ReplayResult result;
  const grpc::Status s = client::replay(c, *scenario, o, &result);
  ASSERT_TRUE(s.ok()) << client::describe(s) << "\n" << deformd.log();
  ASSERT_EQ(result.frames.size(), scenario->frames.size());
  ASSERT_FALSE(result.settle.empty());
  double t = result.frames.back().latency_ms, e = result.frames.back().energy;
  for (std::size_t k = 0; k < result.settle.size(); ++k) {
    const client::SettleRecord& r = result.settle[k];
    EXPECT_TRUE(r.refinement) << "settle frame " << k;
    EXPECT_GT(r.t_ms, t) << "settle frame " << k;
    EXPECT_LE(r.energy, e * (1 + 1e-12)) << "settle frame " << k;
    EXPECT_GT(r.iterations, 0);
    t = r.t_ms, e = r.energy;
  }
  EXPECT_LE(t, 3000.0);
  EXPECT_TRUE(result.settle.back().converged);
  const client::SettleSummary sum = client::summarize_settle(result);
  EXPECT_EQ(sum.final_energy, result.settle.back().energy);
  EXPECT_LE(sum.energy_at_1s, sum.energy_at_250ms);
  EXPECT_EQ(sum.refinement_frames, static_cast<int>(result.settle.size()));
  EXPECT_GT(sum.last_refinement_ms, 0.0);
}

// Replays a scenario driven by control points with its default method (or `method`) and returns
// the final mesh; `result` keeps the rest.
Eigen::MatrixX3d replay_controls(const Scenario& scenario, const std::string& method,
                                 client::ReplayResult* result) {
  testing::Deformd deformd;
  DeformClient c = connect(deformd);
  client::ReplayOptions o;
  o.method = method;
  const grpc::Status s = client::replay(c, scenario, o, result);
  EXPECT_TRUE(s.ok()) << client::describe(s) << "\n" << deformd.log();
  EXPECT_EQ(result->frames.size(), scenario.frames.size());
  for (const auto& f : result->frames) EXPECT_TRUE(f.checksum_ok) << "frame " << f.frame;
  return result->final_positions;
}

double grid_error(const Mesh& mesh) {
  return QuantizationGrid::for_bounds(bounding_box(positions(mesh)), kDefaultQuantization)
             ->max_error() *
         (1 + 1e-9);
}

TEST(Replay, ArmadilloCageBendAgreesWithIndependentMeanValueCoordinates) {
  // ../shared/reference: the last frame computed by another code (numpy, Ju et al.'s
  // pseudo-code); mean value coordinates are unique, so the answers agree to rounding, and the
  // frames to the quantization grid.
  DEFORM_REQUIRE_SHARED("scenarios/armadillo-cage-bend.json");
  DEFORM_REQUIRE_SHARED("reference/armadillo-cage-bend.mvc.f64");
  auto scenario = load_scenario(testing::shared_path("scenarios/armadillo-cage-bend.json"));
  ASSERT_TRUE(scenario.is_ok()) << scenario.status().to_string();
  auto mesh = load_scenario_mesh(*scenario);
  ASSERT_TRUE(mesh.is_ok());
  client::ReplayResult result;
  const Eigen::MatrixX3d X = replay_controls(*scenario, "", &result);
  EXPECT_EQ(result.created.method(), "mvc");
  EXPECT_EQ(result.created.controls().point_count(), 98u);
  const Eigen::MatrixX3d R =
      testing::read_reference("reference/armadillo-cage-bend.mvc.f64", vertex_count(*mesh));
  const double diag = bounding_box(positions(*mesh)).diagonal();
  const double diff = (X - R).rowwise().norm().maxCoeff();
  EXPECT_LE(diff, grid_error(*mesh) + 1e-9 * diag) << "max vertex difference " << diff;
  EXPECT_GT((R - positions(*mesh)).rowwise().norm().maxCoeff(), 0.05 * diag);  // it bends
}

TEST(Replay, KnightLatticeTwistAgreesWithTheBernsteinFormula) {
  // The lattice's map written out here: x = sum_ijk B_i(s) B_j(t) B_k(u) P_ijk.
  DEFORM_REQUIRE_SHARED("scenarios/knight-lattice-twist.json");
  auto scenario = load_scenario(testing::shared_path("scenarios/knight-lattice-twist.json"));
  ASSERT_TRUE(scenario.is_ok()) << scenario.status().to_string();
  auto mesh = load_scenario_mesh(*scenario);
  ASSERT_TRUE(mesh.is_ok());
  const auto& [lo, hi] = *scenario->controls.lattice.box;
  const auto degree = scenario->controls.lattice.degree;
  const int nx = degree[0] + 1, ny = degree[1] + 1, nz = degree[2] + 1;
  Eigen::MatrixX3d points(nx * ny * nz, 3);
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const Eigen::Vector3d f(double(i) / degree[0], double(j) / degree[1],
                                double(k) / degree[2]);
        points.row(i + nx * (j + ny * k)) = (lo + (hi - lo).cwiseProduct(f)).transpose();
      }
  auto final_points = final_control_positions(*scenario, points);
  ASSERT_TRUE(final_points.is_ok()) << final_points.status().to_string();
  const Eigen::MatrixX3d& P = *final_points;
  auto bernstein = [](int n, int i, double x) {
    double c = 1;
    for (int m = 1; m <= i; ++m) c = c * (n - i + m) / m;
    return c * std::pow(x, i) * std::pow(1 - x, n - i);
  };
  const Eigen::MatrixX3d& rest = positions(*mesh);
  Eigen::MatrixX3d want = Eigen::MatrixX3d::Zero(rest.rows(), 3);
  for (Eigen::Index v = 0; v < rest.rows(); ++v) {
    const Eigen::Vector3d stu = (rest.row(v).transpose() - lo).cwiseQuotient(hi - lo);
    for (int k = 0; k < nz; ++k)
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i)
          want.row(v) += bernstein(degree[0], i, stu(0)) * bernstein(degree[1], j, stu(1)) *
                         bernstein(degree[2], k, stu(2)) * P.row(i + nx * (j + ny * k));
  }
  client::ReplayResult result;
  const Eigen::MatrixX3d X = replay_controls(*scenario, "", &result);
  EXPECT_EQ(result.created.method(), "lattice");
  const double diag = bounding_box(rest).diagonal();
  EXPECT_LE((X - want).rowwise().norm().maxCoeff(), grid_error(*mesh) + 1e-9 * diag);
  EXPECT_GT((want - rest).rowwise().norm().maxCoeff(), 0.05 * diag);  // it twists
}

TEST(Replay, Woody2dCageBendWithEveryCoordinateType) {
  // A planar polygon cage: every cage method takes it; the mesh stays in its plane and, where
  // the cage does not move (the left side), near its rest positions.
  DEFORM_REQUIRE_SHARED("scenarios/woody-2d-cage-bend.json");
  auto scenario = load_scenario(testing::shared_path("scenarios/woody-2d-cage-bend.json"));
  ASSERT_TRUE(scenario.is_ok()) << scenario.status().to_string();
  auto mesh = load_scenario_mesh(*scenario);
  ASSERT_TRUE(mesh.is_ok());
  const Eigen::MatrixX3d& rest = positions(*mesh);
  const double diag = bounding_box(rest).diagonal();
  for (const char* method : {"mvc", "harmonic", "wachspress", "barycentric"}) {
    client::ReplayResult result;
    const Eigen::MatrixX3d X = replay_controls(*scenario, method, &result);
    ASSERT_EQ(X.rows(), rest.rows()) << method;
    EXPECT_LE(X.col(2).cwiseAbs().maxCoeff(), grid_error(*mesh)) << method;
    EXPECT_GT((X - rest).rowwise().norm().maxCoeff(), 0.05 * diag) << method;
  }
}

TEST(Deformctl, ReplayWritesReportAndMeshAndFailsWithStatusNames) {
  DEFORM_REQUIRE_SHARED("scenarios/knight-dance.json");
  testing::Deformd deformd;
  const std::string dir = testing::temp_dir("deformctl");
  const std::string report = dir + "/report.json", out = dir + "/out.ply";
  std::string output;
  int code = testing::run_command(
      {testing::binary_path("deformctl"), "--server", deformd.address(), "replay",
       testing::shared_path("scenarios/knight-dance.json"), "--method", "arap", "--iterations", "2",
       "--report", report, "--out", out},
      &output);
  ASSERT_EQ(code, 0) << output;
  std::ifstream in(report);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["frames"].size(), 90u);
  for (const char* key : {"latency_ms", "bytes", "solve_ms", "encode_ms", "iterations", "energy"}) {
    EXPECT_TRUE(j["frames"][0].contains(key)) << key;
  }
  for (const char* key : {"p50", "p90", "p99", "max"})
    EXPECT_TRUE(j["latency_ms"].contains(key)) << key;
  EXPECT_GT(j["bits_per_vertex"].get<double>(), 0.0);
  auto written = read_mesh_file(out);
  ASSERT_TRUE(written.is_ok()) << written.status().to_string();
  EXPECT_EQ(vertex_count(*written), 502);

  // --settle: the settle array and summary in the report, and the summary line.
  code = testing::run_command(
      {testing::binary_path("deformctl"), "--server", deformd.address(), "replay",
       testing::shared_path("scenarios/knight-dance.json"), "--method", "arap", "--iterations", "1",
       "--settle", "0.5", "--reference-energy", "0.01", "--report", report},
      &output);
  ASSERT_EQ(code, 0) << output;
  EXPECT_NE(output.find("settle 0.50 s: energy +250 ms"), std::string::npos) << output;
  std::ifstream settled(report);
  const nlohmann::json js = nlohmann::json::parse(settled);
  ASSERT_TRUE(js.contains("settle"));
  for (const char* key :
       {"energy_at_250ms", "energy_at_1s", "excess_at_250ms", "last_refinement_ms"})
    EXPECT_TRUE(js["settle_summary"].contains(key)) << key;

  code = testing::run_command(
      {testing::binary_path("deformctl"), "--server", deformd.address(), "replay",
       testing::shared_path("scenarios/knight-dance.json"), "--method", "nonsense"},
      &output);
  EXPECT_NE(code, 0);
  EXPECT_NE(output.find("NOT_FOUND"), std::string::npos) << output;

  code = testing::run_command(
      {testing::binary_path("deformctl"), "--server", deformd.address(), "close", "nope"}, &output);
  EXPECT_NE(code, 0);
  EXPECT_NE(output.find("NOT_FOUND"), std::string::npos) << output;

  code = testing::run_command(
      {testing::binary_path("deformctl"), "--server", deformd.address(), "health"}, &output);
  EXPECT_EQ(code, 0) << output;
  EXPECT_NE(output.find("SERVING"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(Deformctl, DemoRunsWithoutAnyFile) {
  testing::Deformd deformd;
  const std::string dir = testing::temp_dir("deformctl-demo");
  std::string output;
  const int code =
      testing::run_command({testing::binary_path("deformctl"), "--server", deformd.address(),
                            "demo", "--frames", "20", "--out", dir + "/demo.obj"},
                           &output);
  ASSERT_EQ(code, 0) << output;
  EXPECT_NE(output.find("streamed 20 frames"), std::string::npos) << output;
  auto mesh = read_mesh_file(dir + "/demo.obj");
  ASSERT_TRUE(mesh.is_ok());
  std::filesystem::remove_all(dir);
}

TEST(Deformd, ShutsDownCleanlyOnSigtermAndSigint) {
  for (int sig : {SIGTERM, SIGINT}) {
    testing::Deformd deformd;
    DeformClient c = connect(deformd);
    bool serving = false;
    ASSERT_TRUE(c.health("", &serving).ok());
    deformd.process().signal(sig);
    EXPECT_EQ(deformd.process().wait(std::chrono::seconds(15)), 0) << deformd.log();
    EXPECT_NE(deformd.log().find("shutting down"), std::string::npos);
  }
}

}  // namespace
}  // namespace deform

namespace deform {
namespace {

TEST(Deformctl, LoadTesterReportsLatencyThroughputAndNoErrors) {
  DEFORM_REQUIRE_SHARED("scenarios/knight-dance.json");
  testing::Deformd deformd;
  const std::string dir = testing::temp_dir("deformctl-load");
  const std::string report = dir + "/load.json";
  for (const char* rate : {"0", "30"}) {
    std::string output;
    const int code = testing::run_command(
        {testing::binary_path("deformctl"), "--server", deformd.address(), "load",
         testing::shared_path("scenarios/knight-dance.json"), "--sessions", "4", "--duration", "2",
         "--warmup", "0.5", "--rate", rate, "--iterations", "2", "--report", report, "--quiet"},
        &output);
    ASSERT_EQ(code, 0) << output;
    std::ifstream in(report);
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_EQ(j["sessions"], 4);
    EXPECT_EQ(j["errors"], 0) << j.dump(2);
    EXPECT_EQ(j["checksum_failures"], 0);
    EXPECT_GT(j["frames_per_s"].get<double>(), 10.0);
    EXPECT_GT(j["updates_answered"].get<double>(), 10.0);
    EXPECT_GT(j["latency_ms"]["p99"].get<double>(), 0.0);
    EXPECT_GE(j["latency_ms"]["p99"].get<double>(), j["latency_ms"]["p50"].get<double>());
    EXPECT_GT(j["bits_per_vertex"].get<double>(), 0.0);
    EXPECT_TRUE(j.contains("client_cpu_percent"));
    if (std::string(rate) == "30") {
      // Open loop at 30 updates/s for 2 s per session: about 60 each were sent.
      EXPECT_NEAR(j["updates_sent"].get<double>() / 4, 75.0, 20.0);
    }
  }
  std::filesystem::remove_all(dir);
}

TEST(Deformctl, EveryToolTakesScenariosDrivenByControlPoints) {
  // deform (one shot), load and replay --controls-out on a lattice and a cage scenario: each
  // uploads the controls itself; the one-shot answer equals the streamed one to the grid.
  DEFORM_REQUIRE_SHARED("scenarios/knight-lattice-twist.json");
  DEFORM_REQUIRE_SHARED("scenarios/woody-2d-cage-bend.json");
  testing::Deformd deformd;
  const std::string dir = testing::temp_dir("deformctl-controls");
  for (const char* name : {"knight-lattice-twist", "woody-2d-cage-bend"}) {
    SCOPED_TRACE(name);
    const std::string scenario = testing::shared_path(std::string("scenarios/") + name + ".json");
    const std::string ctl = testing::binary_path("deformctl");
    std::string output;
    ASSERT_EQ(testing::run_command({ctl, "--server", deformd.address(), "deform", scenario, "--out",
                                    dir + "/deform.obj"},
                                   &output),
              0)
        << output;
    ASSERT_EQ(testing::run_command(
                  {ctl, "--server", deformd.address(), "replay", scenario, "--quiet", "--out",
                   dir + "/replay.obj", "--controls-out", dir + "/controls.obj"},
                  &output),
              0)
        << output;
    auto one_shot = read_mesh_file(dir + "/deform.obj");
    auto streamed = read_mesh_file(dir + "/replay.obj");
    auto controls = read_mesh_file(dir + "/controls.obj");
    ASSERT_TRUE(one_shot.is_ok() && streamed.is_ok() && controls.is_ok());
    auto s = load_scenario(scenario);
    auto mesh = load_scenario_mesh(*s);
    ASSERT_TRUE(mesh.is_ok());
    // OBJ text keeps 9 significant digits; the streamed frame is on the grid.
    const double tol = grid_error(*mesh) + 1e-8 * bounding_box(positions(*mesh)).diagonal();
    EXPECT_LE((positions(*one_shot) - positions(*streamed)).rowwise().norm().maxCoeff(), tol);
    EXPECT_EQ(vertex_count(*controls), s->controls.points);
    ASSERT_EQ(testing::run_command(
                  {ctl, "--server", deformd.address(), "load", scenario, "--sessions", "2",
                   "--duration", "1", "--warmup", "0.2", "--quiet", "--report", dir + "/load.json"},
                  &output),
              0)
        << output;
    std::ifstream in(dir + "/load.json");
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_EQ(j["errors"], 0) << j.dump(2);
    EXPECT_EQ(j["checksum_failures"], 0);
    EXPECT_EQ(j["method"], s->default_method());
    EXPECT_GT(j["updates_answered"].get<double>(), 10.0);
  }
  std::filesystem::remove_all(dir);
}

TEST(Deformd, AClientKilledMidStreamLeavesNoStreamBehind) {
  DEFORM_REQUIRE_SHARED("scenarios/knight-dance.json");
  testing::Deformd deformd;
  const std::string dir = testing::temp_dir("deformctl-killed");
  // A load tester with 4 streaming sessions, killed with SIGKILL in the middle of its run: it
  // closes nothing, and its sockets just drop.
  testing::ChildProcess load(
      {testing::binary_path("deformctl"), "--server", deformd.address(), "load",
       testing::shared_path("scenarios/knight-dance.json"), "--sessions", "4", "--duration", "60",
       "--warmup", "0", "--iterations", "2", "--quiet"},
      dir + "/load.log");
  DeformClient c = connect(deformd);
  auto editing = [&] {
    v1::ListSessionsResponse listed;
    EXPECT_TRUE(c.list_sessions(&listed).ok());
    int n = 0;
    for (const auto& info : listed.sessions())
      if (info.state() == v1::SessionInfo::STATE_EDITING && info.frames_sent() > 0) ++n;
    return n;
  };
  const auto start = std::chrono::steady_clock::now();
  while (editing() < 4 && std::chrono::steady_clock::now() - start < std::chrono::seconds(30))
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_EQ(editing(), 4) << "the load tester did not start streaming";
  load.signal(SIGKILL);
  EXPECT_EQ(load.wait(std::chrono::seconds(10)), 128 + SIGKILL);
  // The server sees the streams end and detaches them; the sessions stay (nothing acknowledged
  // is lost) and can be attached again.
  const auto killed = std::chrono::steady_clock::now();
  while (editing() > 0 && std::chrono::steady_clock::now() - killed < std::chrono::seconds(20))
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(editing(), 0) << "streams of a killed client are still attached";
  v1::ListSessionsResponse listed;
  ASSERT_TRUE(c.list_sessions(&listed).ok());
  EXPECT_EQ(listed.sessions_size(), 4);
  bool serving = false;
  ASSERT_TRUE(c.health("", &serving).ok());
  EXPECT_TRUE(serving);
  std::filesystem::remove_all(dir);
}

TEST(Deformd, ServesPrometheusMetrics) {
  testing::Deformd deformd({"--metrics-address", "127.0.0.1:0"});
  const std::string dir = testing::temp_dir("deformd-metrics");
  std::string output;
  ASSERT_EQ(testing::run_command({testing::binary_path("deformctl"), "--server", deformd.address(),
                                  "demo", "--frames", "10", "--out", dir + "/demo.obj"},
                                 &output),
            0)
      << output;
  // One rejected call, to be counted.
  EXPECT_NE(testing::run_command(
                {testing::binary_path("deformctl"), "--server", deformd.address(), "close", "nope"},
                &output),
            0);
  ASSERT_EQ(testing::run_command({testing::binary_path("deformctl"), "--server", deformd.address(),
                                  "metrics", "--raw"},
                                 &output),
            0)
      << output;
  for (const char* name :
       {"deform_solve_seconds_bucket", "deform_encode_seconds_bucket",
        "deform_queue_seconds_bucket", "deform_update_to_frame_seconds_bucket",
        "deform_frames_total", "deform_frame_bytes_total", "deform_handle_updates_dropped_total",
        "deform_sessions{state=\"ready\"}", "deform_rejected_requests_total"}) {
    EXPECT_NE(output.find(name), std::string::npos) << name << " missing in\n"
                                                    << output.substr(0, 2000);
  }
  EXPECT_NE(output.find("deform_handle_updates_total 10"), std::string::npos);
  EXPECT_NE(output.find("deform_rejected_requests_total{code=\"NOT_FOUND\"} 1"), std::string::npos);
  ASSERT_EQ(
      testing::run_command(
          {testing::binary_path("deformctl"), "--server", deformd.address(), "metrics"}, &output),
      0);
  EXPECT_NE(output.find("deform_solve_seconds"), std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace deform

namespace deform {
namespace {

// Resident set size of a process, in bytes (from /proc).
std::size_t rss_bytes(int pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/statm");
  std::size_t pages = 0, resident = 0;
  in >> pages >> resident;
  return resident * static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
}

TEST(Deformd, ASlowReaderKeepsServerMemoryFlat) {
#ifdef DEFORM_SANITIZED
  GTEST_SKIP() << "memory figures mean nothing under a sanitizer (shadow memory, quarantine)";
#endif
  DEFORM_REQUIRE_SHARED("scenarios/armadillo-wave.json");
  auto scenario = load_scenario(testing::shared_path("scenarios/armadillo-wave.json"));
  ASSERT_TRUE(scenario.is_ok());
  testing::Deformd deformd;
  DeformClient c = connect(deformd);
  client::MeshUpload upload;
  ASSERT_TRUE(client::load_upload(scenario->mesh_path, &upload).ok());
  v1::CreateSessionHeader h;
  h.set_method("laplacian");
  for (auto& g : client::scenario_groups(*scenario)) *h.add_groups() = std::move(g);
  v1::CreateSessionResponse created;
  ASSERT_TRUE(c.create_session(upload, h, &created).ok());
  v1::Attach a;
  a.set_session_id(created.session_id());
  std::unique_ptr<client::EditClient> edit;
  ASSERT_TRUE(client::EditClient::open(c, a, &edit).ok());

  // Warm up, then measure: updates as fast as the client can send, frames read at 10 per second.
  auto run = [&](int seconds) {
    std::atomic<bool> stop{false};
    std::thread reader([&] {
      client::ReceivedFrame f;
      while (!stop && edit->read(&f)) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    });
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
    for (std::uint64_t seq = 1; std::chrono::steady_clock::now() < end; ++seq) {
      v1::HandleUpdate u =
          client::scenario_update(*scenario, static_cast<int>(seq % scenario->frames.size()));
      u.set_sequence(seq);
      ASSERT_TRUE(edit->send(u));
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    stop = true;
    reader.join();
  };
  run(2);
  const std::size_t before = rss_bytes(deformd.process().pid());
  run(6);
  const std::size_t after = rss_bytes(deformd.process().pid());
  v1::SessionInfo info;
  ASSERT_TRUE(c.get_session(created.session_id(), &info).ok());
  std::printf("slow reader (6 s at 10 frames/s): RSS %.1f -> %.1f MiB, %llu updates dropped\n",
              before / 1048576.0, after / 1048576.0,
              static_cast<unsigned long long>(info.updates_dropped()));
  EXPECT_GT(info.updates_dropped(), 1000u) << "updates were not coalesced";
  // Frames are 43k-vertex deltas of ~30-200 KB: buffering even a second of them would show.
  EXPECT_LT(static_cast<double>(after) - static_cast<double>(before), 8.0 * (1 << 20))
      << "RSS grew from " << before / (1 << 20) << " MiB to " << after / (1 << 20) << " MiB";
  edit->cancel();
}

}  // namespace
}  // namespace deform

namespace deform {
namespace {

bool wait_serving(DeformClient& c, std::chrono::seconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    bool serving = false;
    if (c.health("", &serving).ok() && serving) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

// A replay whose server is killed (SIGKILL) and restarted from its --data-dir mid-stream: the
// client reconnects on its own, resends the updates the restored session lacks, and ends with
// the answer of an uninterrupted run. Laplacian editing: its answer is a function of the
// targets alone, so "the same answer" is exact (ARAP's depends on the path that led to it).
TEST(Deformd, AReplayRidesThroughAKilledAndRestartedServer) {
  DEFORM_REQUIRE_SHARED("scenarios/knight-dance.json");
  auto scenario = load_scenario(testing::shared_path("scenarios/knight-dance.json"));
  ASSERT_TRUE(scenario.is_ok());
  client::ReplayOptions options;
  options.method = "laplacian";
  // 1.5 s of updates, about 12 per snapshot interval (200 ms, below): at the kill the restored
  // session lacks some of them whenever it comes.
  options.rate = 60;
  options.settle_s = 1.0;

  Eigen::MatrixX3d expected;
  {
    testing::Deformd plain;
    DeformClient c = connect(plain);
    client::ReplayResult r;
    ASSERT_TRUE(client::replay(c, *scenario, options, &r).ok());
    expected = r.final_positions;
  }

  int port = 0;
  {
    testing::Deformd probe;  // a free port, given back when it stops
    port = probe.port();
  }
  const std::string dir = testing::temp_dir("deformd-restarted");
  const std::vector<std::string> argv = {testing::binary_path("deformd"),
                                         "--address",
                                         "127.0.0.1:" + std::to_string(port),
                                         "--metrics-address",
                                         "",
                                         "--data-dir",
                                         dir,
                                         "--snapshot-interval-ms",
                                         "200"};
  auto server = std::make_unique<testing::ChildProcess>(argv, dir + "/deformd.log");
  client::ConnectOptions o;
  o.address = "127.0.0.1:" + std::to_string(port);
  DeformClient c(o);
  ASSERT_TRUE(wait_serving(c, std::chrono::seconds(10)));

  std::atomic<int> done{0};
  client::ReplayResult result;
  grpc::Status status;
  std::thread replaying([&] {
    status = client::replay(c, *scenario, options, &result, [&](int k, int) { done = k; });
  });
  while (done < 30) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  server->signal(SIGKILL);
  EXPECT_EQ(server->wait(std::chrono::seconds(5)), 128 + SIGKILL);
  const int at_kill = done;
  server = std::make_unique<testing::ChildProcess>(argv, dir + "/deformd.log");
  replaying.join();

  ASSERT_TRUE(status.ok()) << client::describe(status);
  ASSERT_EQ(result.reconnections.size(), 1u);
  const client::Reconnection& r = result.reconnections[0];
  EXPECT_EQ(r.cause.error_code(), grpc::StatusCode::UNAVAILABLE) << client::describe(r.cause);
  // The restored session is at most a snapshot interval behind what the client had seen; the
  // client sent it everything after that.
  EXPECT_GE(r.resumed_sequence, 1u);
  EXPECT_LE(r.resumed_sequence, static_cast<std::uint64_t>(at_kill) + 1);
  EXPECT_GT(r.updates_resent, 0);
  EXPECT_EQ(result.frames.back().frame + 1, static_cast<int>(scenario->frames.size()));
  auto mesh = load_scenario_mesh(*scenario);
  ASSERT_TRUE(mesh.is_ok());
  const Eigen::MatrixX3d& rest = positions(*mesh);
  const double step = (rest.colwise().maxCoeff() - rest.colwise().minCoeff()).norm() / 16384.0;
  ASSERT_EQ(result.final_positions.rows(), expected.rows());
  EXPECT_LE((result.final_positions - expected).rowwise().norm().maxCoeff(), step);
  std::filesystem::remove_all(dir);
}

TEST(Deformd, SessionsSurviveKill9AndACorruptSnapshotIsDataLoss) {
  DEFORM_REQUIRE_SHARED("scenarios/knight-dance.json");
  auto scenario = load_scenario(testing::shared_path("scenarios/knight-dance.json"));
  ASSERT_TRUE(scenario.is_ok());
  const std::string dir = testing::temp_dir("deformd-data");
  const int edited_frames = 20;
  std::string edited, untouched, corrupted;
  client::MeshUpload upload;
  ASSERT_TRUE(client::load_upload(scenario->mesh_path, &upload).ok());
  {
    testing::Deformd deformd({"--data-dir", dir, "--snapshot-interval-ms", "50"});
    DeformClient c = connect(deformd);
    ASSERT_TRUE(wait_serving(c, std::chrono::seconds(10)));
    v1::CreateSessionHeader h;
    h.set_method("arap");
    h.set_label("edited");
    for (auto& g : client::scenario_groups(*scenario)) *h.add_groups() = std::move(g);
    v1::CreateSessionResponse r;
    ASSERT_TRUE(c.create_session(upload, h, &r).ok());
    edited = r.session_id();
    h.set_label("untouched");
    h.set_method("laplacian");
    ASSERT_TRUE(c.create_session(upload, h, &r).ok());
    untouched = r.session_id();
    h.set_label("corrupted");
    ASSERT_TRUE(c.create_session(upload, h, &r).ok());
    corrupted = r.session_id();

    v1::Attach a;
    a.set_session_id(edited);
    std::unique_ptr<client::EditClient> edit;
    ASSERT_TRUE(client::EditClient::open(c, a, &edit).ok());
    client::ReceivedFrame f;
    for (int k = 0; k < edited_frames; ++k) {
      ASSERT_TRUE(edit->send(client::scenario_update(*scenario, k)));
      do {
        ASSERT_TRUE(edit->read(&f));
      } while (f.frame.sequence() < static_cast<std::uint64_t>(k + 1));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(400));  // past the snapshot interval
    deformd.process().signal(SIGKILL);
    EXPECT_EQ(deformd.process().wait(std::chrono::seconds(5)), 128 + SIGKILL);
  }
  {
    // Flip a byte in the middle of one session's mesh snapshot.
    std::fstream file(dir + "/" + corrupted + ".mesh",
                      std::ios::in | std::ios::out | std::ios::binary);
    ASSERT_TRUE(file.good());
    file.seekg(0, std::ios::end);
    const auto size = static_cast<std::streamoff>(file.tellg());
    file.seekp(size / 2);
    file.put('\x5a');
  }

  testing::Deformd deformd({"--data-dir", dir});
  DeformClient c = connect(deformd);
  ASSERT_TRUE(wait_serving(c, std::chrono::seconds(30))) << deformd.log();
  v1::SessionInfo info;
  ASSERT_TRUE(c.get_session(edited, &info).ok());
  EXPECT_EQ(info.last_sequence(), static_cast<std::uint64_t>(edited_frames));
  EXPECT_EQ(info.label(), "edited");
  EXPECT_EQ(info.groups_size(), 3);
  EXPECT_EQ(info.state(), v1::SessionInfo::STATE_FACTORIZED);
  ASSERT_TRUE(c.get_session(untouched, &info).ok());
  const grpc::Status broken = c.get_session(corrupted, &info);
  EXPECT_EQ(broken.error_code(), grpc::StatusCode::DATA_LOSS) << client::describe(broken);
  EXPECT_NE(broken.error_message().find("checksum"), std::string::npos) << broken.error_message();

  // The edit resumes where it was: the first frame puts the handles at frame 20's targets.
  v1::Attach a;
  a.set_session_id(edited);
  std::unique_ptr<client::EditClient> edit;
  ASSERT_TRUE(client::EditClient::open(c, a, &edit).ok());
  EXPECT_EQ(edit->attached().last_sequence(), static_cast<std::uint64_t>(edited_frames));
  client::ReceivedFrame f;
  ASSERT_TRUE(edit->read(&f));
  EXPECT_EQ(f.frame.sequence(), static_cast<std::uint64_t>(edited_frames));
  auto mesh = load_scenario_mesh(*scenario);
  ASSERT_TRUE(mesh.is_ok());
  auto groups = GroupSet::create(scenario->groups, vertex_count(*mesh));
  Eigen::MatrixX3d targets = groups->rest_targets(positions(*mesh));
  for (int k = 0; k < edited_frames; ++k)
    ASSERT_TRUE(apply_frame(*scenario, k, *groups, positions(*mesh), targets).is_ok());
  const Eigen::MatrixX3d X = edit->positions();
  double err = 0;
  for (std::size_t r = 0; r < groups->constrained().size(); ++r)
    err = std::max(
        err, (X.row(groups->constrained()[r]) - targets.row(static_cast<Eigen::Index>(r))).norm());
  EXPECT_LE(err, edit->grid().max_error() * (1 + 1e-9));
  ASSERT_TRUE(edit->send(client::scenario_update(*scenario, edited_frames)));
  do {
    ASSERT_TRUE(edit->read(&f));
  } while (f.frame.sequence() < static_cast<std::uint64_t>(edited_frames + 1));
  EXPECT_TRUE(f.checksum_ok);
  EXPECT_TRUE(edit->finish().ok());
  // A session closed now is gone for good.
  ASSERT_TRUE(c.close_session(untouched).ok());
  EXPECT_FALSE(std::filesystem::exists(dir + "/" + untouched + ".mesh"));
  std::filesystem::remove_all(dir);
}

TEST(Deformd, FiveThousandIdleSessionsFitInBoundedMemory) {
#ifdef DEFORM_SANITIZED
  GTEST_SKIP() << "memory figures mean nothing under a sanitizer (shadow memory, quarantine)";
#endif
  testing::Deformd deformd({"--max-sessions", "6000"});
  DeformClient c = connect(deformd);
  const TriangleMesh m = cube_surface();
  const client::MeshUpload upload = client::upload_from_mesh(m);
  v1::CreateSessionHeader h;
  h.set_method("arap");
  v1::VertexGroup* fixed = h.add_groups();
  fixed->set_name("corner");
  fixed->set_role(v1::VertexGroup::ROLE_FIXED);
  fixed->add_vertices(0);
  v1::VertexGroup* handle = h.add_groups();
  handle->set_name("tip");
  handle->set_role(v1::VertexGroup::ROLE_HANDLE);
  handle->add_vertices(7);
  const std::size_t before = rss_bytes(deformd.process().pid());
  const int n = 5000;
  for (int i = 0; i < n; ++i) {
    v1::CreateSessionResponse r;
    const grpc::Status s = c.create_session(upload, h, &r);
    ASSERT_TRUE(s.ok()) << "session " << i << ": " << client::describe(s);
  }
  const std::size_t after = rss_bytes(deformd.process().pid());
  v1::ListSessionsResponse listed;
  ASSERT_TRUE(c.list_sessions(&listed).ok());
  EXPECT_EQ(listed.sessions_size(), n);
  const double per_session = (static_cast<double>(after) - static_cast<double>(before)) / n;
  std::printf("5000 idle sessions: RSS %.1f -> %.1f MiB, %.1f KiB per session\n",
              before / 1048576.0, after / 1048576.0, per_session / 1024.0);
  EXPECT_LT(per_session, 32.0 * 1024)
      << "each idle 8-vertex session costs " << per_session << " bytes";
  bool serving = false;
  ASSERT_TRUE(c.health("", &serving).ok());
  EXPECT_TRUE(serving);
}

}  // namespace
}  // namespace deform
