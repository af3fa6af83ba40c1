#include "deform/rotation_fit.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <cmath>
#include <random>

#include "deform/rotation_fit_inline.h"

namespace deform {
namespace {

using RowMatrix3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

Eigen::Matrix3d random_rotation(std::mt19937& rng) {
  std::normal_distribution<double> g;
  Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
  return q.normalized().toRotationMatrix();
}

Eigen::Matrix3d random_matrix(std::mt19937& rng) {
  std::normal_distribution<double> g;
  Eigen::Matrix3d S;
  for (int k = 0; k < 9; ++k) S(k / 3, k % 3) = g(rng);
  return S;
}

void expect_rotation(const Eigen::Matrix3d& R, const std::string& what) {
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-12) << what;
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12) << what;
}

TEST(RotationFit, MatchesPolarSvdOnRandomMatrices) {
  std::mt19937 rng{0};
  int svd_paths = 0;
  double worst = 0;
  for (int t = 0; t < 100000; ++t) {
    const Eigen::Matrix3d S = random_matrix(rng);
    double s[9], r[9];
    Eigen::Map<RowMatrix3>{s} = S;
    if (fit_rotation(s, r) == RotationFitPath::Svd) ++svd_paths;
    const Eigen::Matrix3d R = Eigen::Map<const RowMatrix3>{r};
    const Eigen::Matrix3d Q = fit_rotation_svd(S);
    // The optimum is unique unless sigma_2 + sign(det S) sigma_3 = 0; compare objectives always
    // and matrices when the gap is not tiny.
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(S);
    const Eigen::Vector3d sv = svd.singularValues();
    const double gap = sv[1] + (S.determinant() < 0 ? -sv[2] : sv[2]);
    ASSERT_GE((R.cwiseProduct(S)).sum(), (Q.cwiseProduct(S)).sum() - 1e-12 * sv[0])
        << "seed 0, matrix " << t;
    if (gap > 1e-3 * sv[0]) worst = std::max(worst, (R - Q).norm() * gap / sv[0]);
    if (t % 1000 == 0) expect_rotation(R, "matrix " + std::to_string(t));
  }
  // Eigenvector error ~ eps / relative gap: scaled by the gap it stays at rounding level.
  EXPECT_LT(worst, 1e-12);
  EXPECT_LT(svd_paths, 100) << "the quaternion path should almost never need the fallback";
}

TEST(RotationFit, IsOrthogonalWithUnitDeterminant) {
  std::mt19937 rng{1};
  for (int t = 0; t < 2000; ++t) {
    const Eigen::Matrix3d S = random_matrix(rng) * std::pow(10.0, 5 * ((t % 61) - 30));
    expect_rotation(fit_rotation(S), "seed 1, matrix " + std::to_string(t));
  }
}

TEST(RotationFit, MaximizesTraceAgainstRandomRotations) {
  std::mt19937 rng{2};
  for (int t = 0; t < 200; ++t) {
    const Eigen::Matrix3d S = random_matrix(rng);
    const Eigen::Matrix3d R = fit_rotation(S);
    const double best = R.cwiseProduct(S).sum();
    for (int k = 0; k < 200; ++k) {
      const Eigen::Matrix3d Q = random_rotation(rng);
      ASSERT_LE(Q.cwiseProduct(S).sum(), best + 1e-12) << "seed 2, matrix " << t;
    }
  }
}

TEST(RotationFit, RecoversTheRotationOfARotatedPsdMatrix) {
  std::mt19937 rng{3};
  for (int t = 0; t < 1000; ++t) {
    const Eigen::Matrix3d Q = random_rotation(rng);
    const Eigen::Matrix3d A = random_matrix(rng);
    const Eigen::Matrix3d S = Q * (A * A.transpose() + 0.1 * Eigen::Matrix3d::Identity());
    EXPECT_LT((fit_rotation(S) - Q).norm(), 1e-12) << "seed 3, matrix " << t;
  }
}

TEST(RotationFit, ReflectionsGiveTheBestProperRotation) {
  // det S < 0: the polar factor is a reflection; the best rotation flips the axis of the
  // smallest singular value.
  std::mt19937 rng{4};
  for (int t = 0; t < 1000; ++t) {
    const Eigen::Matrix3d U = random_rotation(rng), V = random_rotation(rng);
    const Eigen::Vector3d s(3.0, 2.0, 0.5 + 0.4 * (t % 3));
    const Eigen::Matrix3d S =
        U * s.asDiagonal() * Eigen::Vector3d(1, 1, -1).asDiagonal() * V.transpose();
    ASSERT_LT(S.determinant(), 0);
    const Eigen::Matrix3d R = fit_rotation(S);
    expect_rotation(R, "reflection " + std::to_string(t));
    EXPECT_LT((R - U * V.transpose()).norm(), 1e-12) << "seed 4, matrix " << t;
    EXPECT_NEAR(R.cwiseProduct(S).sum(), s[0] + s[1] - s[2], 1e-12);
  }
  // A pure reflection: diag(1, 1, -1) -> identity is optimal (trace 1).
  const Eigen::Matrix3d M = Eigen::Vector3d(1, 1, -1).asDiagonal();
  EXPECT_NEAR(fit_rotation(M).cwiseProduct(M).sum(), 1.0, 1e-14);
  expect_rotation(fit_rotation(M), "diag(1,1,-1)");
}

TEST(RotationFit, RankDeficientPlanarOneRings) {
  // A planar one-ring: S = Q * (sum w e e^T) with every e in a plane -> rank 2. The rotation is
  // still unique and must be recovered.
  std::mt19937 rng{5};
  std::uniform_real_distribution<double> u(-1, 1);
  for (int t = 0; t < 1000; ++t) {
    const Eigen::Matrix3d Q = random_rotation(rng);
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (int k = 0; k < 6; ++k) {
      const Eigen::Vector3d e(u(rng), u(rng), 0.0);
      C += (0.5 + u(rng) * 0.4) * e * e.transpose();
    }
    const Eigen::Matrix3d S = Q * C;
    const Eigen::Matrix3d R = fit_rotation(S);
    expect_rotation(R, "planar " + std::to_string(t));
    EXPECT_LT((R - Q).norm(), 1e-10) << "seed 5, matrix " << t;
  }
  // Rank 1: every rotation about the axis is optimal; the result must still be a rotation that
  // attains the optimum.
  const Eigen::Vector3d a(1, 2, 3), b(-1, 0, 2);
  const Eigen::Matrix3d S = a * b.transpose();
  const Eigen::Matrix3d R = fit_rotation(S);
  expect_rotation(R, "rank 1");
  EXPECT_NEAR(R.cwiseProduct(S).sum(), a.norm() * b.norm(), 1e-12);
  // Zero: identity.
  EXPECT_EQ(fit_rotation(Eigen::Matrix3d::Zero()), Eigen::Matrix3d::Identity());
}

// The four-lane fit of the ARAP local step against four scalar refits: every kind of matrix the
// scalar path handles (general, reflections, planar rank 2, rank 1 and zero, which take the SVD
// or identity fallbacks; extreme scales, which the four-lane fit leaves to the scalar path, and
// scales near that limit, which it fits unscaled) mixed within one group, cold and warm starts.
TEST(RotationFit, FourLaneFitMatchesTheScalarOne) {
  std::mt19937 rng{7};
  std::uniform_real_distribution<double> u(-1, 1);
  std::uniform_int_distribution<int> kind(0, 6);
  int fallbacks = 0;
  double worst_r = 0, worst_t = 0, worst_rank1 = 0;
  for (int t = 0; t < 20000; ++t) {
    double S[36], R4[36], R1[36], t4[4], t1[4];
    int kinds[4];
    for (int l = 0; l < 4; ++l) {
      Eigen::Matrix3d M;
      const int k = kinds[l] = kind(rng);
      if (k <= 1) {
        M = random_matrix(rng) * std::pow(10.0, 6 * u(rng));  // any scale
      } else if (k == 6) {
        // |S| from 1e-150 to 1e150: the four-lane limit (||S||^2 = 2^+-300) is near 1e+-45.
        M = random_matrix(rng) *
            std::pow(10.0, u(rng) > 0 ? 30 + 120 * (u(rng) + 1) / 2 : -30 - 120 * (u(rng) + 1) / 2);
      } else if (k == 2) {
        M = random_matrix(rng);
        if (M.determinant() > 0) M.col(0) = -M.col(0);
      } else if (k == 3) {
        Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
        for (int e = 0; e < 6; ++e) {
          const Eigen::Vector3d v(u(rng), u(rng), 0.0);
          C += v * v.transpose();
        }
        M = random_rotation(rng) * C;
      } else if (k == 4) {
        M = Eigen::Vector3d(u(rng), u(rng), u(rng)) * Eigen::RowVector3d(u(rng), u(rng), u(rng));
        ++fallbacks;
      } else {
        M = Eigen::Matrix3d::Zero();
        ++fallbacks;
      }
      Eigen::Map<RowMatrix3>{S + 9 * l} = M;
      // Warm start: a random rotation, or one close to the optimum (as in a converging ARAP).
      const Eigen::Matrix3d start =
          t % 2 == 0 ? random_rotation(rng)
                     : Eigen::Matrix3d(fit_rotation_svd(M) *
                                       Eigen::AngleAxisd(1e-3 * u(rng), Eigen::Vector3d::UnitZ()));
      Eigen::Map<RowMatrix3>{R4 + 9 * l} = start;
    }
    std::copy(R4, R4 + 36, R1);
    rotation_detail::refit4(S, R4, t4);
    for (int l = 0; l < 4; ++l) t1[l] = refit_rotation(S + 9 * l, R1 + 9 * l);
    for (int l = 0; l < 4; ++l) {
      const Eigen::Matrix3d a = Eigen::Map<const RowMatrix3>{R4 + 9 * l};
      const Eigen::Matrix3d b = Eigen::Map<const RowMatrix3>{R1 + 9 * l};
      const double scale = Eigen::Map<const RowMatrix3>{S + 9 * l}.norm();
      expect_rotation(a, "lane " + std::to_string(l) + " of group " + std::to_string(t));
      const double dt = std::abs(t4[l] - t1[l]) / std::max(scale, 1e-300);
      if (kinds[l] == 4) {
        // Rank 1: every rotation about one axis is optimal, so the two may pick different ones;
        // both must attain the optimum (Newton converges only linearly on the double root).
        worst_rank1 = std::max(worst_rank1, dt);
        EXPECT_NEAR(t4[l], Eigen::Map<const RowMatrix3>{S + 9 * l}.jacobiSvd().singularValues()[0],
                    1e-12 * scale);
        continue;
      }
      worst_r = std::max(worst_r, (a - b).norm());
      worst_t = std::max(worst_t, dt);
    }
  }
  EXPECT_GT(fallbacks, 1000);
  EXPECT_LT(worst_r, 1e-12);
  EXPECT_LT(worst_t, 1e-14);
  EXPECT_LT(worst_rank1, 1e-12);
}

// A converged ARAP iteration warm-starts every fit at its optimum: the bound t then equals
// lambda_max up to rounding, on either side (P(t) of either sign). Both fits must take the warm
// path there and return the optimum, not fall back to the SVD or lose accuracy.
TEST(RotationFit, WarmStartAtTheOptimumStaysExact) {
  std::mt19937 rng{7};
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double worst_r = 0, worst_t = 0;
  int svd_paths = 0;
  for (int t = 0; t < 20000; ++t) {
    double S[36], R4[36], t4[4];
    Eigen::Matrix3d best[4];
    for (int l = 0; l < 4; ++l) {
      const Eigen::Matrix3d M = random_matrix(rng) * std::pow(10.0, 4 * u(rng));
      Eigen::Map<RowMatrix3>{S + 9 * l} = M;
      best[l] = fit_rotation_svd(M);
      // The optimum itself, or one rounding step of the bound off it.
      Eigen::Map<RowMatrix3>{R4 + 9 * l} = best[l];
      double r[9], lower = best[l].cwiseProduct(M).sum();
      if (t % 3 == 1) lower = std::nextafter(lower, 2 * lower);
      if (t % 3 == 2) lower = std::nextafter(lower, 0.0);
      if (rotation_detail::fit(S + 9 * l, r, lower) == RotationFitPath::Svd) ++svd_paths;
      worst_r =
          std::max(worst_r, (Eigen::Matrix3d(Eigen::Map<const RowMatrix3>{r}) - best[l]).norm());
    }
    rotation_detail::refit4(S, R4, t4);
    for (int l = 0; l < 4; ++l) {
      const Eigen::Matrix3d M = Eigen::Map<const RowMatrix3>{S + 9 * l};
      const Eigen::Matrix3d a = Eigen::Map<const RowMatrix3>{R4 + 9 * l};
      expect_rotation(a, "lane " + std::to_string(l) + " of group " + std::to_string(t));
      worst_r = std::max(worst_r, (a - best[l]).norm());
      worst_t = std::max(worst_t, std::abs(t4[l] - best[l].cwiseProduct(M).sum()) / M.norm());
    }
  }
  EXPECT_LT(svd_paths, 10);
  // Random matrices have well separated singular values except rarely: a loose matrix bound.
  EXPECT_LT(worst_r, 1e-8);
  EXPECT_LT(worst_t, 1e-14);
}

}  // namespace
}  // namespace deform
