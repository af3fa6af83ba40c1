#include "deform/anderson.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

namespace deform {
namespace {

// A linear contraction x <- M x + b with spectral radius 0.99: plain iteration needs ~2000
// steps for 1e-9; Anderson acceleration with a window of 5 needs far fewer and reaches the same
// fixed point (the solution of (I - M) x = b, computed independently).
TEST(Anderson, AcceleratesASlowLinearContractionToTheSameFixedPoint) {
  const int n = 30;
  std::mt19937 rng{7};
  std::normal_distribution<double> g;
  Eigen::MatrixXd Q = Eigen::MatrixXd::NullaryExpr(n, n, [&] { return g(rng); });
  Q = Eigen::HouseholderQR<Eigen::MatrixXd>(Q).householderQ();
  Eigen::VectorXd eig = Eigen::VectorXd::LinSpaced(n, 0.0, 0.99);
  const Eigen::MatrixXd M = Q * eig.asDiagonal() * Q.transpose();
  const Eigen::VectorXd b = Eigen::VectorXd::NullaryExpr(n, [&] { return g(rng); });
  const Eigen::VectorXd fixed = (Eigen::MatrixXd::Identity(n, n) - M).lu().solve(b);

  auto iterate = [&](int window) {
    AndersonAcceleration aa(n, window);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n), next(n);
    for (int k = 1; k <= 5000; ++k) {
      const Eigen::VectorXd gx = M * x + b;
      if (window > 0) {
        aa.step(x.data(), gx.data(), next.data());
      } else {
        next = gx;
      }
      x = next;
      if ((x - fixed).norm() <= 1e-9 * fixed.norm()) return k;
    }
    return 5001;
  };
  const int plain = iterate(0), accelerated = iterate(5);
  EXPECT_GT(plain, 1000);
  EXPECT_LT(accelerated, plain / 10) << "plain " << plain;
}

TEST(Anderson, WithoutHistoryOrChangeTheStepIsThePlainOne) {
  AndersonAcceleration aa(3, 4);
  const double x[3] = {1, 2, 3}, g[3] = {1.5, 2, 2};
  double out[3];
  EXPECT_FALSE(aa.step(x, g, out));
  EXPECT_EQ(out[0], 1.5);
  EXPECT_EQ(out[2], 2);
  EXPECT_FALSE(aa.step(x, g, out));  // the same pair again: no difference to extrapolate from
  EXPECT_EQ(out[1], 2);
  aa.reset();
  EXPECT_FALSE(aa.step(g, x, out));
  EXPECT_EQ(out[2], 3);
}

}  // namespace
}  // namespace deform
