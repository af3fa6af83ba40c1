// `deformctl simulate` against a real deformd: knight-dance's drag played on a shape_matching
// session with RK4, recorded for two seconds of wall time: the server stepped by itself (about
// 60 frames per second of simulated time, no frame asked for), the report says so frame by
// frame, and the written mesh is the dragged knight (finite, its handles moved).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "io/mesh_io.h"
#include "support/process.h"
#include "support/temp_dir.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

TEST(DeformctlSimulate, PlaysAScenarioDragOnASessionThatStepsByItself) {
  const std::string scenario = testing::shared_path("scenarios/knight-dance.json");
  if (!std::ifstream(scenario)) GTEST_SKIP() << "no shared scenarios";
  testing::Deformd deformd;
  testing::TempDir dir("deformctl-simulate");
  const std::string report = dir.path() + "/report.json", out = dir.path() + "/knight.obj";
  const std::vector<std::string> cmd = {testing::binary_path("deformctl"),
                                        "--server",
                                        deformd.address(),
                                        "simulate",
                                        scenario,
                                        "--duration",
                                        "2",
                                        "--integrator",
                                        "rk4",
                                        "--report",
                                        report,
                                        "--out",
                                        out};
  std::string output;
  ASSERT_EQ(testing::run_command(cmd, &output), 0) << output;
  EXPECT_NE(output.find("simulated in"), std::string::npos) << output;

  std::ifstream rf(report);
  ASSERT_TRUE(rf) << output;
  const nlohmann::json r = nlohmann::json::parse(rf);
  EXPECT_EQ(r["method"], "shape_matching");
  EXPECT_EQ(r["options"]["integrator"], "rk4");
  // Every 1/60 s of simulated time is integrated, in real time: what was not integrated on its
  // own is counted late (merged into a later step) or dropped (the clock fell behind).
  const double simulated = r["simulated_s"], wall = r["wall_s"];
  const double dropped = r["frames_dropped"];
  EXPECT_NEAR(simulated + dropped / 60, wall, 0.15) << r.dump();
  const auto& frames = r["frames"];
  ASSERT_GE(frames.size(), 30u) << "the session did not stream frames by itself";
  double previous = -1;
  int stepped = 0;
  for (const auto& f : frames) {
    EXPECT_GE(f["simulated_s"].get<double>(), previous);
    previous = f["simulated_s"];
    stepped += f["simulated_frames"].get<int>();
  }
  EXPECT_NEAR(stepped / 60.0, previous, 1e-9);  // the frames account for every step
  EXPECT_GT(r["update_latency_ms"]["p50"].get<double>(), 0);

  auto mesh = read_mesh_file(out);
  ASSERT_TRUE(mesh.is_ok()) << mesh.status().to_string();
  auto rest = read_mesh_file(testing::shared_path("meshes/knight.off"));
  ASSERT_TRUE(rest.is_ok());
  const Eigen::MatrixX3d& X = positions(*mesh);
  ASSERT_EQ(X.rows(), positions(*rest).rows());
  EXPECT_TRUE(X.allFinite());
  EXPECT_GT((X - positions(*rest)).cwiseAbs().maxCoeff(), 1e-3) << "the drag moved nothing";
}

TEST(DeformctlSimulate, RefusesAMethodThatIsNotSimulated) {
  const std::string scenario = testing::shared_path("scenarios/knight-dance.json");
  if (!std::ifstream(scenario)) GTEST_SKIP() << "no shared scenarios";
  testing::Deformd deformd;
  std::string output;
  EXPECT_NE(testing::run_command({testing::binary_path("deformctl"), "--server", deformd.address(),
                                  "simulate", scenario, "--method", "arap", "--duration", "0.5"},
                                 &output),
            0);
  EXPECT_NE(output.find("INVALID_ARGUMENT"), std::string::npos) << output;
}

}  // namespace
}  // namespace deform
