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

// Replays armadillo-wave with default options (one iteration per frame for the iterative
// methods); `settle` > 0 then iterates on with the handles held, as deformd's refinement does
// after the last update (its defaults: StopRule::EstimatedExcess at 1e-5, Anderson window
// `accelerate`).
Measured replay_measure(const std::string& method, int settle = 0, int accelerate = 0) {
  Settle s;
  s.max_iterations = settle;
  s.accelerate = accelerate;
  const Replay r = replay_scenario("scenarios/armadillo-wave.json", method, {}, 0, -1, s);
  EXPECT_TRUE(r.error.empty()) << method << ": " << r.error;
  if (!r.error.empty()) return {};
  Measured m;
  m.volume_change = volume(r.X, r.mesh.F) / volume(r.mesh.V, r.mesh.F) - 1;
  m.folds = folded_triangles(r.mesh.V, r.X, r.mesh.F);
  const std::string name =
      method + (settle > 0 ? "_settled" : "") + (accelerate > 0 ? "_anderson" : "");
  std::printf(
      "armadillo-wave %-13s volume change %+.3f%%, folded triangles %d (%.1f s; settle: %d "
      "iterations%s)\n",
      name.c_str(), 100 * m.volume_change, m.folds, r.seconds, r.settle_iterations,
      settle > 0 ? (r.settled ? ", converged" : ", not converged") : "");
  if (settle > 0) {
    EXPECT_TRUE(r.settled) << name;
  }
  ::testing::Test::RecordProperty("volume_change_" + name, std::to_string(m.volume_change));
  ::testing::Test::RecordProperty("folded_" + name, m.folds);
  return m;
}

// Default options of each method. vgl's answer (settled: its fixed point once the handles
// are held) changes the volume less than plain Laplacian editing and far less than lse, and
// folds nothing. Dragged at one iteration per frame its rotations lag behind the bend, and the
// last frame's volume is further off (printed, bounded loosely) until it settles.
TEST(VglSlow, ArmadilloWaveKeepsVolumeAndFoldsNothing) {
  DEFORM_REQUIRE_SHARED("scenarios/armadillo-wave.json");
  const Measured vgl = replay_measure("vgl");
  const Measured settled = replay_measure("vgl", 5000);
  const Measured anderson = replay_measure("vgl", 5000, 5);
  const Measured lse = replay_measure("lse");
  const Measured lap = replay_measure("laplacian");
  EXPECT_LT(std::abs(settled.volume_change), std::abs(lap.volume_change));
  EXPECT_LT(std::abs(vgl.volume_change), std::abs(lse.volume_change));
  EXPECT_LT(std::abs(vgl.volume_change), 0.05);
  EXPECT_EQ(vgl.folds, 0);
  EXPECT_EQ(settled.folds, 0);
  // The accelerated settle reaches the same fixed point (to the stopping rule's 1e-5).
  EXPECT_NEAR(anderson.volume_change, settled.volume_change, 1e-3);
  EXPECT_EQ(anderson.folds, 0);
  EXPECT_GT(lse.folds, 0);  // the comparison is on a bend that does fold a surface method
}

}  // namespace
}  // namespace deform
