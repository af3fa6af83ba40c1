// The measurement on a large bend (label "slow": two replays of the 43k armadillo,
// ~15 s): enclosed volume and folded triangles of vgl against Laplacian surface editing (lse,
// which rotates details too) and plain Laplacian editing (laplacian, which does not).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdio>

#include "core/deform/scenario_replay.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using namespace deform::testing;

// Signed enclosed volume, (1/6) sum_f a . (b x c).
double volume(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F) {
  double v6 = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    v6 += V.row(F(f, 0)).dot(V.row(F(f, 1)).cross(V.row(F(f, 2))));
  return v6 / 6;
}

// Folded triangles: those whose normal points against the summed area-normals of the other
// faces at their three corners (a local fold of the surface), counting only faces that are not
// folded at rest.
int folded_triangles(const Eigen::MatrixX3d& rest, const Eigen::MatrixX3d& X,
                     const Eigen::MatrixX3i& F) {
  auto normals = [&](const Eigen::MatrixX3d& V) {
    Eigen::MatrixX3d Nf(F.rows(), 3), Nv = Eigen::MatrixX3d::Zero(V.rows(), 3);
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
      Nf.row(f) = (b - a).cross(c - a).transpose();
      for (int k = 0; k < 3; ++k) Nv.row(F(f, k)) += Nf.row(f);
    }
    std::vector<char> folded(static_cast<std::size_t>(F.rows()));
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      Eigen::RowVector3d around = -3 * Nf.row(f);
      for (int k = 0; k < 3; ++k) around += Nv.row(F(f, k));
      folded[static_cast<std::size_t>(f)] = Nf.row(f).dot(around) < 0;
    }
    return folded;
  };
  const auto at_rest = normals(rest), now = normals(X);
  int count = 0;
  for (std::size_t f = 0; f < now.size(); ++f) count += now[f] && !at_rest[f];
  return count;
}

struct Measured {
  double volume_change = 0;  // final / rest enclosed volume - 1
  int folds = 0;
};

Measured replay_measure(const std::string& method) {
  const Replay r = replay_scenario("scenarios/armadillo-wave.json", method, {}, 0, -1);
  EXPECT_TRUE(r.error.empty()) << method << ": " << r.error;
  if (!r.error.empty()) return {};
  Measured m;
  m.volume_change = volume(r.X, r.mesh.F) / volume(r.mesh.V, r.mesh.F) - 1;
  m.folds = folded_triangles(r.mesh.V, r.X, r.mesh.F);
  std::printf("armadillo-wave %-9s volume change %+.3f%%, folded triangles %d (%.1f s)\n",
              method.c_str(), 100 * m.volume_change, m.folds, r.seconds);
  ::testing::Test::RecordProperty("volume_change_" + method, std::to_string(m.volume_change));
  ::testing::Test::RecordProperty("folded_" + method, m.folds);
  return m;
}

// Default options of each method. vgl changes the volume far less than lse and folds nothing.
// Plain Laplacian editing is measured and printed, not compared: it leaves the details
// unrotated, so the raised arm is sheared, and a shear keeps volume (it changes it less than
// vgl here, but folds triangles).
TEST(VglSlow, ArmadilloWaveKeepsVolumeAndFoldsNothing) {
  DEFORM_REQUIRE_SHARED("scenarios/armadillo-wave.json");
  const Measured vgl = replay_measure("vgl");
  const Measured lse = replay_measure("lse");
  const Measured lap = replay_measure("laplacian");
  EXPECT_LT(std::abs(vgl.volume_change), std::abs(lse.volume_change));
  EXPECT_LT(std::abs(vgl.volume_change), 0.05);
  EXPECT_EQ(vgl.folds, 0);
  EXPECT_GT(lse.folds, 0);  // the comparison is on a bend that does fold a surface method
  (void)lap;
}

}  // namespace
}  // namespace deform
