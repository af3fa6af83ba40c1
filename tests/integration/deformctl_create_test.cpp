// `deformctl create --strict` against a real deformd: a mesh with a defect the server treats by
// default (a duplicate face) is accepted without the flag, with a warning naming the repair, and
// refused with it (INVALID_ARGUMENT, exit code non-zero).
#include <gtest/gtest.h>

#include <fstream>
#include <string>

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
