// PointGrid against a brute-force scan (the independent oracle): the nearest accepted point,
// ties to the smaller id, for queries inside and outside the points' box, clustered, planar
// and repeated point sets.
#include "transfer/point_grid.h"

#include <gtest/gtest.h>

#include <limits>
#include <random>
#include <string>

namespace deform {
namespace {

int brute_nearest(const Eigen::MatrixX3d& P, const Eigen::Vector3d& q,
                  const std::function<bool(int)>& accept) {
  int best = -1;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    if (accept && !accept(static_cast<int>(i))) continue;
    const double d2 = (P.row(i).transpose() - q).squaredNorm();
    if (d2 < best_d2) best = static_cast<int>(i), best_d2 = d2;
  }
  return best;
}

void expect_matches_brute_force(const Eigen::MatrixX3d& P, const std::string& what, unsigned seed) {
  const PointGrid grid(P);
  std::mt19937 rng{seed};
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  std::uniform_int_distribution<int> mod(1, 7);
  for (int q = 0; q < 300; ++q) {
    const Eigen::Vector3d x(u(rng), u(rng), u(rng));
    const int m = mod(rng);
    const auto accept = [m](int id) { return id % m == 0; };
    EXPECT_EQ(grid.nearest(x), brute_nearest(P, x, {}))
        << what << " seed " << seed << " query " << q;
    double d2 = -1;
    const int got = grid.nearest(x, accept, &d2);
    const int want = brute_nearest(P, x, accept);
    ASSERT_EQ(got, want) << what << " seed " << seed << " query " << q << " filter %" << m;
    EXPECT_DOUBLE_EQ(d2, (P.row(want).transpose() - x).squaredNorm()) << what;
  }
}

TEST(PointGrid, MatchesBruteForceOnUniformPoints) {
  std::mt19937 rng{0};
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::MatrixX3d P(2000, 3);
  for (Eigen::Index i = 0; i < P.rows(); ++i) P.row(i) << u(rng), u(rng), u(rng);
  expect_matches_brute_force(P, "uniform", 1);
}

TEST(PointGrid, MatchesBruteForceOnClusteredAndPlanarPoints) {
  std::mt19937 rng{0};
  std::normal_distribution<double> g(0, 0.01);
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::MatrixX3d clustered(1000, 3), planar(800, 3);
  for (Eigen::Index i = 0; i < clustered.rows(); ++i) {
    const double cx = i % 2 ? 0.9 : -0.9;  // two tight clusters far apart
    clustered.row(i) << cx + g(rng), g(rng), g(rng);
  }
  for (Eigen::Index i = 0; i < planar.rows(); ++i) planar.row(i) << u(rng), u(rng), 0.25;
  expect_matches_brute_force(clustered, "clustered", 2);
  expect_matches_brute_force(planar, "planar", 3);
}

TEST(PointGrid, RepeatedPointsGoToTheSmallestId) {
  Eigen::MatrixX3d P(50, 3);
  for (Eigen::Index i = 0; i < P.rows(); ++i) P.row(i) << (i % 5), 0, 0;  // 5 positions, 10 each
  const PointGrid grid(P);
  for (int x = 0; x < 5; ++x) {
    EXPECT_EQ(grid.nearest(Eigen::Vector3d(x + 0.1, 0.2, 0)), x);
    EXPECT_EQ(grid.nearest(Eigen::Vector3d(x, 0, 0), [](int id) { return id >= 20; }), 20 + x);
  }
  expect_matches_brute_force(P, "repeated", 4);
}

TEST(PointGrid, EmptySetsAndRefusedPointsFindNothing) {
  const PointGrid empty{Eigen::MatrixX3d(0, 3)};
  EXPECT_EQ(empty.nearest(Eigen::Vector3d::Zero()), -1);
  Eigen::MatrixX3d one(1, 3);
  one << 1, 2, 3;
  const PointGrid single(one);
  EXPECT_EQ(single.nearest(Eigen::Vector3d(100, -50, 7)), 0);
  EXPECT_EQ(single.nearest(Eigen::Vector3d::Zero(), [](int) { return false; }), -1);
}

}  // namespace
}  // namespace deform
