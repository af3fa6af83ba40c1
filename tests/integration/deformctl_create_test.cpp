// `deformctl create --strict` against a real deformd: a mesh with a defect the server treats by
// default (a duplicate face) is accepted without the flag, with a warning naming the repair, and
// refused with it (INVALID_ARGUMENT, exit code non-zero).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "support/process.h"
#include "support/temp_dir.h"

namespace deform {
namespace {

TEST(DeformctlCreate, StrictRefusesAMeshTheServerWouldOtherwiseRepair) {
  testing::Deformd deformd;
  testing::TempDir dir("deformctl-strict");
  // A tetrahedron's surface with its first face listed twice.
  const std::string mesh = dir.path() + "/duplicate-face.obj";
  std::ofstream(mesh) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
                         "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\nf 1 3 2\n";
  const std::vector<std::string> create = {testing::binary_path("deformctl"),
                                           "--server",
                                           deformd.address(),
                                           "create",
                                           mesh,
                                           "--group",
                                           "base:fixed:0-1",
                                           "--group",
                                           "tip:handle:3"};
  std::string output;
  ASSERT_EQ(testing::run_command(create, &output), 0) << output;
  EXPECT_NE(output.find("duplicate"), std::string::npos) << output;

  std::vector<std::string> strict = create;
  strict.push_back("--strict");
  EXPECT_NE(testing::run_command(strict, &output), 0) << output;
  EXPECT_NE(output.find("INVALID_ARGUMENT"), std::string::npos) << output;
  EXPECT_NE(output.find("duplicate"), std::string::npos) << output;
}

}  // namespace
}  // namespace deform

namespace deform {
namespace {

// `deformctl shape` against a real deformd: interpolate a tetrahedron's surface halfway to a
// copy turned by 90 degrees about z (about its centroid), written as OBJ: every vertex is the
// rest one turned by 45 degrees (to the OBJ's printed precision); without its drive, the method
// says what it needs and the command fails.
TEST(DeformctlShape, InterpolatesHalfwayToAPose) {
  testing::Deformd deformd;
  testing::TempDir dir("deformctl-shape");
  const double V[4][3] = {{1, 0, -0.25}, {-0.5, 0.8, -0.25}, {-0.5, -0.8, -0.25}, {0, 0, 0.75}};
  auto write = [&](const std::string& path, double angle) {
    std::ofstream f(path);
    f.precision(17);
    for (const auto& v : V) {
      f << "v " << std::cos(angle) * v[0] - std::sin(angle) * v[1] << " "
        << std::sin(angle) * v[0] + std::cos(angle) * v[1] << " " << v[2] << "\n";
    }
    f << "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
  };
  const std::string rest = dir.path() + "/rest.obj", turned = dir.path() + "/turned.obj";
  const std::string out = dir.path() + "/half.obj";
  write(rest, 0);
  write(turned, M_PI / 2);
  const std::vector<std::string> shape = {testing::binary_path("deformctl"),
                                          "--server",
                                          deformd.address(),
                                          "shape",
                                          rest,
                                          "--method",
                                          "interpolate",
                                          "--input",
                                          "pose:" + turned,
                                          "--parameter",
                                          "0.5",
                                          "--out",
                                          out};
  std::string output;
  ASSERT_EQ(testing::run_command(shape, &output), 0) << output;
  std::ifstream in(out);
  std::string tag;
  int k = 0;
  double worst = 0;
  for (double x, y, z; in >> tag;) {
    if (tag != "v") {
      std::getline(in, tag);
      continue;
    }
    in >> x >> y >> z;
    ASSERT_LT(k, 4);
    const double a = M_PI / 4;
    worst = std::max({worst, std::abs(x - (std::cos(a) * V[k][0] - std::sin(a) * V[k][1])),
                      std::abs(y - (std::sin(a) * V[k][0] + std::cos(a) * V[k][1])),
                      std::abs(z - V[k][2])});
    ++k;
  }
  EXPECT_EQ(k, 4);
  EXPECT_LT(worst, 1e-6) << output;

  std::vector<std::string> no_drive(shape.begin(), shape.end() - 4);
  EXPECT_NE(testing::run_command(no_drive, &output), 0) << output;
  EXPECT_NE(output.find("INVALID_ARGUMENT"), std::string::npos) << output;
}

}  // namespace
}  // namespace deform
