// `deformctl transfer` and `deformctl interpolate` (client/shape_commands.h): the real binary
// against a real deformd. Transfer carries the horse's gallop poses onto the camel with the
// paper's markers: one file per pose, in order, each with the camel's vertices and no
// degenerate triangle. Interpolate between a mesh and its copy turned by 90 degrees: the end
// files are the two inputs, the middle one the mesh turned by 45 degrees (a rigid motion: edge
// lengths kept). Bad counts and missing files fail with a message.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <vector>

#include "io/mesh_io.h"
#include "mesh/primitives.h"
#include "mesh/triangle_shape.h"
#include "support/process.h"
#include "support/temp_dir.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

TriangleMesh read_triangles(const std::string& path) {
  auto m = read_mesh_file(path);
  EXPECT_TRUE(m.is_ok()) << m.status().to_string();
  if (!m.is_ok() || !std::holds_alternative<TriangleMesh>(*m)) return {};
  return std::get<TriangleMesh>(*m);
}

TEST(DeformctlTransfer, CarriesTheHorsePosesOntoTheCamelOneFileEach) {
  DEFORM_REQUIRE_SHARED("meshes/transfer/camel_ref.obj");
  auto shared = [](const std::string& name) {
    return testing::shared_path("meshes/transfer/" + name);
  };
  testing::Deformd deformd;
  testing::TempDir dir("deformctl-transfer");
  const std::string prefix = dir.path() + "/camel";
  const std::vector<std::string> poses = {"horse-01.obj", "horse-04.obj", "horse-07.obj"};
  std::vector<std::string> cmd = {testing::binary_path("deformctl"),
                                  "--server",
                                  deformd.address(),
                                  "transfer",
                                  "--source-ref",
                                  shared("horse_ref.obj"),
                                  "--target-ref",
                                  shared("camel_ref.obj"),
                                  "--markers",
                                  shared("horse_camel.cons"),
                                  "--out",
                                  prefix};
  for (const std::string& p : poses) cmd.push_back(shared(p));
  std::string output;
  ASSERT_EQ(testing::run_command(cmd, &output), 0) << output;
  EXPECT_NE(output.find("ms per frame"), std::string::npos) << output;
  const TriangleMesh camel = read_triangles(shared("camel_ref.obj"));
  std::vector<Eigen::MatrixX3d> results;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const TriangleMesh X = read_triangles(prefix + "-" + std::to_string(k) + ".obj");
    ASSERT_EQ(X.vertex_count(), camel.vertex_count()) << k;
    ASSERT_EQ(X.F, camel.F) << k;
    int degenerate = 0;
    for (Eigen::Index f = 0; f < X.F.rows(); ++f) {
      const Eigen::Vector3i t = X.F.row(f);
      if (weightless_triangle(X.V.row(t[0]), X.V.row(t[1]), X.V.row(t[2]))) ++degenerate;
    }
    EXPECT_EQ(degenerate, 0) << "pose " << k;
    EXPECT_GT((X.V - camel.V).cwiseAbs().maxCoeff(), 0.05) << "pose " << k << " did not move";
    results.push_back(X.V);
  }
  // In the order given: each file differs from the others (the poses differ).
  EXPECT_GT((results[0] - results[1]).cwiseAbs().maxCoeff(), 0.01);
  EXPECT_GT((results[1] - results[2]).cwiseAbs().maxCoeff(), 0.01);

  // A pose with another vertex count is refused by the client, naming the file.
  cmd.back() = shared("camel_ref.obj");
  EXPECT_NE(testing::run_command(cmd, &output), 0);
  EXPECT_NE(output.find("camel_ref.obj' has 21887 vertices"), std::string::npos) << output;
}

TEST(DeformctlInterpolate, EndsAreTheInputsAndAMiddleOfARigidPairIsRigid) {
  testing::Deformd deformd;
  testing::TempDir dir("deformctl-interpolate");
  // An ellipsoid off the origin, and its copy turned by 90 degrees about the z axis through its
  // vertex centroid.
  TriangleMesh a = icosphere(2);
  a.V = (a.V * Eigen::Vector3d(1.0, 0.6, 0.3).asDiagonal()).rowwise() +
        Eigen::RowVector3d(0.4, -0.2, 0.1);
  const Eigen::RowVector3d c = a.V.colwise().mean();
  auto turned = [&](double angle) {
    const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).matrix();
    Eigen::MatrixX3d V = ((a.V.rowwise() - c) * R.transpose()).rowwise() + c;
    return V;
  };
  TriangleMesh b = a;
  b.V = turned(M_PI / 2);
  const std::string pa = dir.path() + "/a.obj", pb = dir.path() + "/b.obj";
  ASSERT_TRUE(write_mesh_file(Mesh{a}, pa).is_ok());
  ASSERT_TRUE(write_mesh_file(Mesh{b}, pb).is_ok());
  const std::string prefix = dir.path() + "/step";
  std::vector<std::string> cmd = {testing::binary_path("deformctl"),
                                  "--server",
                                  deformd.address(),
                                  "interpolate",
                                  pa,
                                  pb,
                                  "--steps",
                                  "3",
                                  "--quantization",
                                  "1e-8",
                                  "--out",
                                  prefix};
  std::string output;
  ASSERT_EQ(testing::run_command(cmd, &output), 0) << output;
  std::vector<TriangleMesh> steps;
  for (int k = 0; k < 3; ++k)
    steps.push_back(read_triangles(prefix + "-" + std::to_string(k) + ".obj"));
  ASSERT_EQ(steps[0].V.rows(), a.V.rows());
  ASSERT_EQ(steps[2].V.rows(), a.V.rows());
  ASSERT_EQ(steps[1].V.rows(), a.V.rows());
  // The grid step is 1e-8 of the diagonal (about 2.4): at most ~1.2e-8 per coordinate.
  EXPECT_LT((steps[0].V - a.V).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_LT((steps[2].V - b.V).cwiseAbs().maxCoeff(), 1e-7);
  double edge_change = 0;
  for (Eigen::Index f = 0; f < a.F.rows(); ++f) {
    for (int e = 0; e < 3; ++e) {
      const int i = a.F(f, e), j = a.F(f, (e + 1) % 3);
      edge_change = std::max(edge_change, std::abs((steps[1].V.row(i) - steps[1].V.row(j)).norm() -
                                                   (a.V.row(i) - a.V.row(j)).norm()));
    }
  }
  EXPECT_LT(edge_change, 1e-6);
  // The shortest path: the mesh turned by 45 degrees about the same axis.
  EXPECT_LT((steps[1].V - turned(M_PI / 4)).cwiseAbs().maxCoeff(), 1e-6);

  // N counts both ends: fewer than 2 is refused; so is a missing file.
  cmd[7] = "1";
  EXPECT_NE(testing::run_command(cmd, &output), 0);
  EXPECT_NE(output.find("--steps"), std::string::npos) << output;
  cmd[7] = "3";
  cmd[5] = dir.path() + "/missing.obj";
  EXPECT_NE(testing::run_command(cmd, &output), 0);
  EXPECT_NE(output.find("missing.obj"), std::string::npos) << output;
}

}  // namespace
}  // namespace deform
