// deformctl's rough edges, as a user running it from a shell or a script meets them, against a
// real deformd: global options after the subcommand and in its help, output names refused before
// any call, negative rates and iterations refused likewise, an unreachable server named while it
// is retried, load progress without carriage returns in a pipe, replay --rate and its report, and
// `edit ID` moving a handle group of an existing session.
#include <gtest/gtest.h>

#include <algorithm>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "io/mesh_io.h"
#include "mesh/primitives.h"
#include "support/process.h"
#include "support/temp_dir.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

std::string deformctl() {
  return testing::binary_path("deformctl");
}

// The session id `deformctl create` prints: its stdout line of 16 hex digits (the figures it
// prints on stderr come in the same combined output). Empty when there is none.
std::string session_id_of(const std::string& output) {
  std::istringstream lines(output);
  for (std::string l; std::getline(lines, l);)
    if (l.size() == 16 && l.find_first_not_of("0123456789abcdef") == std::string::npos) return l;
  return "";
}

TEST(DeformctlCli, GlobalOptionsGoBeforeOrAfterTheSubcommandAndAreInItsHelp) {
  testing::Deformd deformd;
  std::string output;
  EXPECT_EQ(testing::run_command({deformctl(), "health", "--server", deformd.address()}, &output),
            0)
      << output;
  EXPECT_EQ(testing::run_command({deformctl(), "--server", deformd.address(), "health"}, &output),
            0)
      << output;
  EXPECT_EQ(testing::run_command({deformctl(), "replay", "--help"}, &output), 0) << output;
  EXPECT_NE(output.find("Global options"), std::string::npos) << output;
  EXPECT_NE(output.find("--server"), std::string::npos) << output;
  EXPECT_NE(output.find("DEFORM_SERVER"), std::string::npos) << output;
}

TEST(DeformctlCli, ServerAddressFromTheEnvironment) {
  testing::Deformd deformd;
  ::setenv("DEFORM_SERVER", deformd.address().c_str(), 1);
  std::string output;
  const int code = testing::run_command({deformctl(), "info"}, &output);
  ::unsetenv("DEFORM_SERVER");
  EXPECT_EQ(code, 0) << output;
  EXPECT_NE(output.find("address:     " + deformd.address()), std::string::npos) << output;
}

TEST(DeformctlCli, DeformRefusesAnUnknownOutputExtensionBeforeAnyCall) {
  DEFORM_REQUIRE_SHARED("scenarios/knight-dance.json");
  testing::TempDir dir("deformctl-out");
  const std::string out = dir.path() + "/k.txt";
  std::string output;
  // No server listens there: the refusal must come before any connection attempt.
  const int code =
      testing::run_command({deformctl(), "--server", "127.0.0.1:1", "--timeout", "2", "deform",
                            testing::shared_path("scenarios/knight-dance.json"), "--out", out},
                           &output);
  EXPECT_NE(code, 0) << output;
  EXPECT_NE(output.find("cannot tell the mesh format of '" + out + "'"), std::string::npos)
      << output;
  EXPECT_FALSE(std::filesystem::exists(out));
}

// deformctl `args` against a port where nothing listens, without retrying: its output, after
// checking that it failed and never called the server.
std::string refused_offline(const std::vector<std::string>& args) {
  std::vector<std::string> argv{deformctl(), "--server", "127.0.0.1:1", "--retry-for", "0"};
  argv.insert(argv.end(), args.begin(), args.end());
  std::string output;
  EXPECT_NE(testing::run_command(argv, &output), 0) << output;
  EXPECT_EQ(output.find("UNAVAILABLE"), std::string::npos) << "it called the server: " << output;
  return output;
}

TEST(DeformctlCli, NegativeOrNonFiniteRatesFramesAndIterationsAreRefusedBeforeAnyCall) {
  DEFORM_REQUIRE_SHARED("scenarios/knight-dance.json");
  const std::string scenario = testing::shared_path("scenarios/knight-dance.json");
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"replay", scenario, "--rate", "-3"},
        std::vector<std::string>{"replay", scenario, "--iterations", "-2"},
        std::vector<std::string>{"load", scenario, "--rate", "-1", "--duration", "1"},
        std::vector<std::string>{"deform", scenario, "--iterations", "100001"},
        std::vector<std::string>{"deform", scenario, "--frame", "-2"},
        std::vector<std::string>{"replay", scenario, "--rate", "nan"},
        std::vector<std::string>{"load", scenario, "--warmup", "-5"}}) {
    const std::string output = refused_offline(args);
    const bool refused = output.find("not in range") != std::string::npos ||
                         output.find("a finite number is needed") != std::string::npos;
    EXPECT_TRUE(refused) << args[2] << " " << args[3] << ": " << output;
  }
}

// Output files are checked when the command line is read: a missing directory, or a directory
// given as the file, was found only after the replay, the simulation or the session's build.
TEST(DeformctlCli, OutputsThatCannotBeWrittenAreRefusedBeforeAnyCall) {
  DEFORM_REQUIRE_SHARED("scenarios/knight-dance.json");
  const std::string scenario = testing::shared_path("scenarios/knight-dance.json");
  testing::TempDir dir("deformctl-outputs");
  const std::string missing = dir.path() + "/no-such-dir/x.obj";
  const std::string knight = testing::shared_path("meshes/knight.off");
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"replay", scenario, "--out", missing},
        std::vector<std::string>{"replay", scenario, "--report", dir.path()},
        std::vector<std::string>{"simulate", scenario, "--out", missing},
        std::vector<std::string>{"load", scenario, "--report", missing},
        std::vector<std::string>{"demo", "--out", missing},
        std::vector<std::string>{"transfer", "--source-ref", knight, "--target-ref", knight, knight,
                                 "--out", dir.path() + "/no-such-dir/pose"}}) {
    const std::string output = refused_offline(args);
    const bool named = output.find("does not exist") != std::string::npos ||
                       output.find("it is a directory") != std::string::npos;
    EXPECT_TRUE(named) << args[0] << ": " << output;
  }
}

// Nothing listens at port 1: a command says why it waits before retrying, once, and not when
// told not to retry.
TEST(DeformctlCli, AnUnreachableServerIsNamedWhileItIsRetried) {
  std::string output;
  EXPECT_NE(testing::run_command(
                {deformctl(), "--server", "127.0.0.1:1", "--retry-for", "1", "info"}, &output),
            0);
  EXPECT_NE(output.find("deformctl: 127.0.0.1:1: UNAVAILABLE"), std::string::npos) << output;
  EXPECT_NE(output.find("retrying for up to 1 s"), std::string::npos) << output;
  const std::size_t first = output.find("retrying for up to");
  EXPECT_EQ(output.find("retrying for up to", first + 1), std::string::npos) << output;
  EXPECT_NE(output.find("error: UNAVAILABLE"), std::string::npos) << output;

  EXPECT_NE(testing::run_command(
                {deformctl(), "--server", "127.0.0.1:1", "--retry-for", "0", "info"}, &output),
            0);
  EXPECT_EQ(output.find("retrying"), std::string::npos) << output;
  EXPECT_NE(output.find("error: UNAVAILABLE"), std::string::npos) << output;
}

TEST(DeformctlCli, LoadProgressIsPlainLinesInAPipe) {
  DEFORM_REQUIRE_SHARED("scenarios/knight-dance.json");
  testing::Deformd deformd;
  std::string output;
  const int code = testing::run_command(
      {deformctl(), "load", testing::shared_path("scenarios/knight-dance.json"), "--server",
       deformd.address(), "--sessions", "1", "--duration", "2.2", "--warmup", "0"},
      &output);
  EXPECT_EQ(code, 0) << output;
  EXPECT_NE(output.find("] "), std::string::npos) << "no progress line:\n" << output;
  EXPECT_EQ(output.find('\r'), std::string::npos) << output;
}

TEST(DeformctlCli, ReplayRateAndAReportOfMeasuredFpsAndEffectiveIterations) {
  DEFORM_REQUIRE_SHARED("scenarios/knight-dance.json");
  testing::Deformd deformd;
  testing::TempDir dir("deformctl-replay");
  for (const char* flag : {"--rate", "--fps"}) {
    const std::string report = dir.path() + "/report.json";
    std::string output;
    const int code = testing::run_command(
        {deformctl(), "replay", testing::shared_path("scenarios/knight-dance.json"), "--server",
         deformd.address(), flag, "200", "--iterations", "3", "--report", report, "--quiet"},
        &output);
    ASSERT_EQ(code, 0) << flag << "\n" << output;
    std::ifstream in(report);
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_EQ(j["mode"], "open_loop");
    EXPECT_EQ(j["rate"].get<double>(), 200.0);
    EXPECT_GT(j["fps"].get<double>(), 10.0) << "fps is measured";
    EXPECT_EQ(j["fps"].get<double>(), j["frames_per_s"].get<double>());
    EXPECT_EQ(j["options"]["iterations"], "3") << j["options"].dump();
    EXPECT_EQ(j["iterations_per_frame"], 3);
  }
}

// A bar: the bottom ring fixed, the top ring a handle group; `edit ID --group top --translate`
// moves exactly the top to its target, and an unknown group is the server's NOT_FOUND.
TEST(DeformctlCli, EditMovesAHandleGroupOfAnExistingSession) {
  testing::Deformd deformd;
  testing::TempDir dir("deformctl-edit");
  const TriangleMesh bar = cylinder(12, 10, 0.2, 1.0);
  const std::string mesh = dir.path() + "/bar.obj";
  ASSERT_TRUE(write_mesh_file(Mesh(bar), mesh).is_ok());
  std::string base, top;
  std::vector<int> top_ids, base_ids;
  for (int v = 0; v < bar.vertex_count(); ++v) {
    if (bar.V(v, 2) < 0.01) base_ids.push_back(v);
    if (bar.V(v, 2) > 0.99) top_ids.push_back(v);
  }
  auto join = [](const std::vector<int>& ids) {
    std::ostringstream out;
    for (std::size_t i = 0; i < ids.size(); ++i) out << (i ? "," : "") << ids[i];
    return out.str();
  };
  base = join(base_ids);
  top = join(top_ids);
  std::string output;
  ASSERT_EQ(testing::run_command({deformctl(), "--server", deformd.address(), "create", mesh,
                                  "--group", "base:fixed:" + base, "--group", "top:handle:" + top},
                                 &output),
            0)
      << output;
  const std::string id = session_id_of(output);
  ASSERT_FALSE(id.empty()) << output;

  const std::string out = dir.path() + "/moved.obj";
  ASSERT_EQ(testing::run_command({deformctl(), "edit", id, "--server", deformd.address(), "--group",
                                  "top", "--translate", "0.3,0,0.1", "--out", out, "--mesh", mesh},
                                 &output),
            0)
      << output;
  EXPECT_NE(output.find("checksum"), std::string::npos) << output;
  auto moved = read_mesh_file(out);
  ASSERT_TRUE(moved.is_ok()) << moved.status().to_string();
  const Eigen::MatrixX3d& X = positions(*moved);
  ASSERT_EQ(X.rows(), bar.V.rows());
  const double tol = 1e-3;  // frames are quantized to 1/16384 of the diagonal
  for (int v : top_ids) {
    EXPECT_NEAR(X(v, 0), bar.V(v, 0) + 0.3, tol) << "vertex " << v;
    EXPECT_NEAR(X(v, 1), bar.V(v, 1), tol) << "vertex " << v;
    EXPECT_NEAR(X(v, 2), bar.V(v, 2) + 0.1, tol) << "vertex " << v;
  }
  for (int v : base_ids) EXPECT_LT((X.row(v) - bar.V.row(v)).norm(), tol) << "vertex " << v;

  EXPECT_NE(testing::run_command({deformctl(), "edit", id, "--server", deformd.address(), "--group",
                                  "nope", "--translate", "0,0,1"},
                                 &output),
            0);
  EXPECT_NE(output.find("NOT_FOUND"), std::string::npos) << output;
  EXPECT_NE(output.find("'nope'"), std::string::npos) << output;
}

// `edit ID --scenario`: a scenario's frames streamed to a session created with its groups; every
// update is answered and every frame's checksum matches.
TEST(DeformctlCli, EditPlaysAScenarioOnAnExistingSession) {
  DEFORM_REQUIRE_SHARED("scenarios/knight-dance.json");
  testing::Deformd deformd;
  const std::string scenario = testing::shared_path("scenarios/knight-dance.json");
  std::string output;
  ASSERT_EQ(
      testing::run_command({deformctl(), "--server", deformd.address(), "create",
                            testing::shared_path("meshes/knight.off"), "--groups-from", scenario},
                           &output),
      0)
      << output;
  const std::string id = session_id_of(output);
  ASSERT_FALSE(id.empty()) << output;
  ASSERT_EQ(testing::run_command(
                {deformctl(), "--server", deformd.address(), "edit", id, "--scenario", scenario},
                &output),
            0)
      << output;
  EXPECT_NE(output.find("90 updates answered"), std::string::npos) << output;
  EXPECT_NE(output.find("0 checksum mismatches"), std::string::npos) << output;
}

// knight-dance.json with its mesh made absolute and `edit` applied, written to `path`.
void write_knight_scenario(const std::string& path,
                           const std::function<void(nlohmann::json&)>& edit) {
  std::ifstream in(testing::shared_path("scenarios/knight-dance.json"));
  nlohmann::json doc = nlohmann::json::parse(in, nullptr, true, /*ignore_comments=*/true);
  doc["mesh"] = testing::shared_path("meshes/knight.off");
  edit(doc);
  std::ofstream(path) << doc.dump();
}

// A scenario's `vertices` check is checked (it was skipped: a 502-vertex mesh replayed under a
// scenario declaring 100, and --groups-from put a scenario's groups on another mesh), and a
// scenario without frames is refused by everything that plays frames (replay and edit exited 0
// with nothing sent; deform blamed a --frame -1 nobody passed). No session is left behind.
TEST(DeformctlCli, AScenarioIsCheckedAgainstItsMeshAndItsFrames) {
  DEFORM_REQUIRE_SHARED("scenarios/knight-dance.json");
  testing::Deformd deformd;
  testing::TempDir dir("deformctl-scenario");
  const std::string wrong_count = dir.path() + "/wrong-count.json";
  const std::string text_count = dir.path() + "/text-count.json";
  const std::string no_frames = dir.path() + "/no-frames.json";
  write_knight_scenario(wrong_count, [](nlohmann::json& d) { d["vertices"] = 100; });
  write_knight_scenario(text_count, [](nlohmann::json& d) { d["vertices"] = "502"; });
  write_knight_scenario(no_frames,
                        [](nlohmann::json& d) { d["frames"] = nlohmann::json::array(); });
  auto run = [&](std::vector<std::string> args) {
    std::vector<std::string> argv{deformctl(), "--server", deformd.address()};
    argv.insert(argv.end(), args.begin(), args.end());
    std::string output;
    EXPECT_NE(testing::run_command(argv, &output), 0) << output;
    return output;
  };
  const std::string declares = "declares 100 vertices but its mesh ";
  std::string out = run({"replay", wrong_count});
  EXPECT_NE(out.find(declares), std::string::npos) << out;
  EXPECT_NE(out.find("has 502"), std::string::npos) << out;
  out = run({"load", wrong_count, "--sessions", "2", "--duration", "1"});
  EXPECT_NE(out.find(declares), std::string::npos) << out;
  out = run({"create", testing::shared_path("meshes/knight.off"), "--groups-from", wrong_count});
  EXPECT_NE(out.find("--groups-from: scenario 'knight-dance' " + declares), std::string::npos)
      << out;
  out = run({"replay", text_count});
  EXPECT_NE(out.find("'vertices' must be the mesh's vertex count"), std::string::npos) << out;
  for (const char* command : {"replay", "deform"}) {
    out = run({command, no_frames});
    EXPECT_NE(out.find("scenario 'knight-dance' has no frames"), std::string::npos)
        << command << ": " << out;
  }
  std::string output;
  ASSERT_EQ(testing::run_command({deformctl(), "--server", deformd.address(), "sessions"}, &output),
            0);
  EXPECT_EQ(output.find("knight"), std::string::npos) << "a session was left behind:\n" << output;
}

// The sessions deformctl lists on `deformd`: its output lines after the header.
int listed_sessions(const testing::Deformd& deformd) {
  std::string output;
  EXPECT_EQ(testing::run_command({deformctl(), "--server", deformd.address(), "sessions"}, &output),
            0)
      << output;
  return static_cast<int>(std::count(output.begin(), output.end(), '\n')) - 1;
}

// Ctrl-C and SIGTERM close the sessions a run opened (they used to stay on the server until its
// idle timeout, 24 h by default), and end it with 128 + the signal; a session a run was asked
// to keep stays.
TEST(DeformctlCli, AnInterruptedRunClosesItsSessionsUnlessAskedToKeepThem) {
  DEFORM_REQUIRE_SHARED("scenarios/knight-dance.json");
  testing::Deformd deformd;
  testing::TempDir dir("deformctl-interrupt");
  const std::string scenario = testing::shared_path("scenarios/knight-dance.json");
  struct Case {
    std::vector<std::string> args;
    int sig;
    int left;  // sessions left on the server
  };
  for (const Case& c :
       {Case{{"replay", scenario, "--rate", "2"}, SIGINT, 0},
        Case{{"load", scenario, "--sessions", "3", "--rate", "2", "--duration", "60"}, SIGTERM, 0},
        Case{{"replay", scenario, "--rate", "2", "--keep"}, SIGINT, 1}}) {
    const int before = listed_sessions(deformd);
    std::vector<std::string> argv{deformctl(), "--server", deformd.address()};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    const std::string log = dir.path() + "/" + c.args[0] + std::to_string(c.sig) + ".log";
    testing::ChildProcess run(argv, log);
    const int want = c.args[0] == "load" ? 3 : 1;
    const auto start = std::chrono::steady_clock::now();
    while (listed_sessions(deformd) < before + want &&
           std::chrono::steady_clock::now() - start < std::chrono::seconds(30)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ASSERT_EQ(listed_sessions(deformd), before + want) << c.args[0] << ": never started";
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // streaming now
    run.signal(c.sig);
    EXPECT_EQ(run.wait(std::chrono::seconds(20)), 128 + c.sig) << c.args[0];
    EXPECT_EQ(listed_sessions(deformd), before + c.left) << c.args[0];
    std::ifstream in(log);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (c.left == 0) {
      EXPECT_NE(text.find("closing " + std::to_string(want)), std::string::npos) << text;
    }
  }
}

// A run that ends normally keeps a session it was asked to keep, whichever command made it (the
// end-of-run cleanup closed interpolate --keep's).
TEST(DeformctlCli, ACompletedRunKeepsTheSessionItWasAskedToKeep) {
  DEFORM_REQUIRE_SHARED("meshes/transfer/horse_ref.obj");
  testing::Deformd deformd;
  testing::TempDir dir("deformctl-keep");
  const std::string a = testing::shared_path("meshes/transfer/horse_ref.obj");
  const std::string b = testing::shared_path("meshes/transfer/horse-04.obj");
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"interpolate", a, b, "--steps", "2", "--keep", "--out",
                                 dir.path() + "/i"},
        std::vector<std::string>{"transfer", "--source-ref", a, "--target-ref", a, b, "--keep",
                                 "--out", dir.path() + "/t"},
        std::vector<std::string>{"replay", testing::shared_path("scenarios/knight-dance.json"),
                                 "--keep"}}) {
    const int before = listed_sessions(deformd);
    std::vector<std::string> argv{deformctl(), "--server", deformd.address()};
    argv.insert(argv.end(), args.begin(), args.end());
    std::string output;
    ASSERT_EQ(testing::run_command(argv, &output), 0) << output;
    EXPECT_EQ(listed_sessions(deformd), before + 1) << args[0] << " closed its kept session";
  }
}

}  // namespace
}  // namespace deform
