// Trivariate Bernstein lattice (core/ffd/lattice): the oracles of Sederberg & Parry's FFD
// (../shared/research/algorithms.md section 7): partition of unity and linear precision (inside
// and outside the box), affine invariance, degree (1,1,1) = trilinear interpolation, linearity
// in each control point, and the box and degree validation.
#include "ffd/lattice.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace deform {
namespace {

using Box = std::array<Eigen::Vector3d, 2>;

const Box kBox = {Eigen::Vector3d(-1.0, 0.5, 2.0), Eigen::Vector3d(3.0, 1.5, 2.5)};

// n points drawn uniformly from the box grown by `grow` times its extent on every side.
Eigen::MatrixX3d random_points(const Box& box, int n, double grow, unsigned seed) {
  std::mt19937 rng{seed};
  std::uniform_real_distribution<double> u(-grow, 1 + grow);
  Eigen::MatrixX3d P(n, 3);
  for (int i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) P(i, a) = box[0][a] + u(rng) * (box[1][a] - box[0][a]);
  }
  return P;
}

double binomial(int n, int k) {
  double b = 1;
  for (int i = 1; i <= k; ++i) b = b * (n - k + i) / i;
  return b;
}

// B_i^n(s) from its closed form.
double bernstein(int n, int i, double s) {
  return binomial(n, i) * std::pow(s, i) * std::pow(1 - s, n - i);
}

Coordinates coordinates(const std::array<int, 3>& degree, const Box& box,
                        const Eigen::MatrixX3d& points, int threads = 0) {
  auto c = lattice_coordinates(degree, box, points, threads);
  EXPECT_TRUE(c.is_ok()) << c.status().to_string();
  return c.is_ok() ? std::move(c).value() : Coordinates{};
}

TEST(Lattice, PointsAreInIndexOrder) {
  const std::array<int, 3> degree{2, 3, 1};
  const Eigen::MatrixX3d P = lattice_points(degree, kBox);
  ASSERT_EQ(P.rows(), 3 * 4 * 2);
  const Eigen::Vector3d extent = kBox[1] - kBox[0];
  for (int k = 0; k <= 1; ++k) {
    for (int j = 0; j <= 3; ++j) {
      for (int i = 0; i <= 2; ++i) {
        const Eigen::Vector3d expected =
            kBox[0] + extent.cwiseProduct(Eigen::Vector3d(i / 2.0, j / 3.0, k / 1.0));
        EXPECT_LT((P.row(i + 3 * (j + 4 * k)).transpose() - expected).norm(), 1e-15)
            << i << " " << j << " " << k;
      }
    }
  }
}

TEST(Lattice, PartitionOfUnityAndLinearPrecisionInsideAndOutsideTheBox) {
  for (const std::array<int, 3>& degree :
       {std::array<int, 3>{1, 1, 1}, {3, 3, 3}, {2, 5, 1}, {8, 8, 8}}) {
    for (double grow : {0.0, 0.5}) {
      const Eigen::MatrixX3d points = random_points(kBox, 500, grow, 7);
      const Coordinates c = coordinates(degree, kBox, points);
      const Eigen::MatrixX3d P = lattice_points(degree, kBox);
      // Rounding grows with the Bernstein values' magnitude, (|s| + |1 - s|)^degree outside.
      const double bound = std::pow(1 + 2 * grow, degree[0] + degree[1] + degree[2]);
      const CoordinateErrors e = coordinate_errors(c.W, points, P, 1.0);
      EXPECT_LT(e.partition_of_unity, 1e-14 * bound) << degree[0] << " grow " << grow;
      EXPECT_LT(e.linear_precision, 1e-14 * bound) << degree[0] << " grow " << grow;
    }
  }
}

TEST(Lattice, CountsThePointsOutsideTheBox) {
  Eigen::MatrixX3d points(3, 3);
  points << 0, 1, 2.25,  // inside
      3, 1.5, 2.5,       // on a corner: inside
      0, 1, 2.6;         // above
  const Coordinates c = coordinates({2, 2, 2}, kBox, points);
  EXPECT_EQ(c.figures.at("points_outside_box"), 1);
}

TEST(Lattice, AffineMapOfTheControlPointsMapsEveryPoint) {
  const std::array<int, 3> degree{3, 2, 4};
  const Eigen::MatrixX3d points = random_points(kBox, 300, 0.1, 3);
  const Coordinates c = coordinates(degree, kBox, points);
  Eigen::Matrix3d A;
  A << 1.2, 0.3, -0.5, 0.1, 0.8, 0.4, -0.2, 0.6, 1.5;
  const Eigen::RowVector3d t(0.7, -2.0, 1.1);
  const Eigen::MatrixX3d P = lattice_points(degree, kBox);
  const Eigen::MatrixX3d moved = (P * A.transpose()).rowwise() + t;
  const Eigen::MatrixX3d expected = (points * A.transpose()).rowwise() + t;
  EXPECT_LT((c.W * moved - expected).cwiseAbs().maxCoeff(), 1e-13);
}

TEST(Lattice, DegreeOneIsTrilinearInterpolation) {
  const Eigen::MatrixX3d points = random_points(kBox, 200, 0.2, 11);
  const Coordinates c = coordinates({1, 1, 1}, kBox, points);
  for (int p = 0; p < points.rows(); ++p) {
    const Eigen::Vector3d s =
        (points.row(p).transpose() - kBox[0]).cwiseQuotient(kBox[1] - kBox[0]);
    for (int corner = 0; corner < 8; ++corner) {
      const int i = corner & 1, j = (corner >> 1) & 1, k = (corner >> 2) & 1;
      const double w = (i ? s.x() : 1 - s.x()) * (j ? s.y() : 1 - s.y()) * (k ? s.z() : 1 - s.z());
      EXPECT_NEAR(c.W(p, corner), w, 1e-14) << "point " << p << " corner " << corner;
    }
  }
}

TEST(Lattice, MovingOneControlPointMovesAPointByItsBernsteinProduct) {
  const std::array<int, 3> degree{3, 4, 2};
  const Eigen::MatrixX3d points = random_points(kBox, 100, 0.0, 5);
  const Coordinates c = coordinates(degree, kBox, points);
  const Eigen::MatrixX3d P = lattice_points(degree, kBox);
  const int i = 1, j = 3, k = 2, id = i + 4 * (j + 5 * k);
  const Eigen::RowVector3d d(0.3, -0.2, 0.5);
  Eigen::MatrixX3d moved = P;
  moved.row(id) += d;
  const Eigen::MatrixX3d delta = c.W * moved - c.W * P;
  for (int p = 0; p < points.rows(); ++p) {
    const Eigen::Vector3d s =
        (points.row(p).transpose() - kBox[0]).cwiseQuotient(kBox[1] - kBox[0]);
    const double b = bernstein(3, i, s.x()) * bernstein(4, j, s.y()) * bernstein(2, k, s.z());
    EXPECT_NEAR(c.W(p, id), b, 1e-15) << "point " << p;
    EXPECT_LT((delta.row(p) - b * d).norm(), 1e-14) << "point " << p;
  }
}

TEST(Lattice, TheSameWeightsWithAnyThreadCount) {
  const Eigen::MatrixX3d points = random_points(kBox, 5000, 0.1, 13);
  const Coordinates one = coordinates({3, 3, 3}, kBox, points, 1);
  const Coordinates four = coordinates({3, 3, 3}, kBox, points, 4);
  EXPECT_EQ(one.W, four.W);
  EXPECT_EQ(one.figures, four.figures);
}

TEST(Lattice, RefusesDegreesOutOfRange) {
  const Eigen::MatrixX3d points = random_points(kBox, 10, 0.0, 1);
  for (const std::array<int, 3>& degree : {std::array<int, 3>{0, 3, 3}, {3, 17, 3}, {3, 3, -1}}) {
    auto c = lattice_coordinates(degree, kBox, points);
    ASSERT_FALSE(c.is_ok());
    EXPECT_EQ(c.status().code(), ErrorCode::InvalidArgument);
    EXPECT_NE(c.status().message().find("degree"), std::string::npos) << c.status().message();
    LatticeSpec spec;
    spec.degree = degree;
    EXPECT_EQ(lattice_box(spec, points).status().code(), ErrorCode::InvalidArgument);
  }
  EXPECT_TRUE(lattice_coordinates({16, 1, 16}, kBox, points).is_ok());
}

TEST(Lattice, BoxOfTheSpecIsValidated) {
  const Eigen::MatrixX3d points = random_points(kBox, 10, 0.0, 1);
  LatticeSpec spec;
  spec.box = kBox;
  auto box = lattice_box(spec, points);
  ASSERT_TRUE(box.is_ok()) << box.status().to_string();
  EXPECT_EQ((*box)[0], kBox[0]);
  EXPECT_EQ((*box)[1], kBox[1]);
  spec.box = Box{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 1)};
  auto flat = lattice_box(spec, points);
  ASSERT_FALSE(flat.is_ok());
  EXPECT_NE(flat.status().message().find("max y"), std::string::npos) << flat.status().message();
  spec.box = Box{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, NAN, 1)};
  EXPECT_EQ(lattice_box(spec, points).status().code(), ErrorCode::InvalidArgument);
  EXPECT_EQ(lattice_coordinates({3, 3, 3}, *spec.box, points).status().code(),
            ErrorCode::InvalidArgument);
  LatticeSpec negative;
  negative.padding = -0.1;
  EXPECT_EQ(lattice_box(negative, points).status().code(), ErrorCode::InvalidArgument);
}

TEST(Lattice, DefaultBoxIsTheBoundingBoxPaddedByAFractionOfItsDiagonal) {
  Eigen::MatrixX3d points(2, 3);
  points << 0, 0, 0, 3, 4, 12;  // diagonal 13
  LatticeSpec spec;
  spec.padding = 0.1;
  auto box = lattice_box(spec, points);
  ASSERT_TRUE(box.is_ok());
  EXPECT_LT(((*box)[0] - Eigen::Vector3d(-1.3, -1.3, -1.3)).norm(), 1e-14);
  EXPECT_LT(((*box)[1] - Eigen::Vector3d(4.3, 5.3, 13.3)).norm(), 1e-14);
}

TEST(Lattice, FlatPointSetsGetABoxOfVolume) {
  Eigen::MatrixX3d planar(3, 3);
  planar << 0, 0, 0, 4, 0, 0, 0, 3, 0;  // z = 0, diagonal 5
  LatticeSpec spec;                     // padding 0.05: 0.25 on every side, z too
  auto box = lattice_box(spec, planar);
  ASSERT_TRUE(box.is_ok());
  EXPECT_NEAR((*box)[0].z(), -0.25, 1e-15);
  EXPECT_NEAR((*box)[1].z(), 0.25, 1e-15);
  EXPECT_NEAR((*box)[1].x(), 4.25, 1e-15);
  spec.padding = 0;  // the flat axis still spans a tenth of the diagonal
  box = lattice_box(spec, planar);
  ASSERT_TRUE(box.is_ok());
  EXPECT_NEAR((*box)[1].z() - (*box)[0].z(), 0.5, 1e-15);
  EXPECT_EQ((*box)[1].x(), 4.0);
  const Eigen::MatrixX3d single = Eigen::RowVector3d(1, 2, 3);
  box = lattice_box(LatticeSpec{}, single);
  ASSERT_TRUE(box.is_ok());
  EXPECT_TRUE(((*box)[1] - (*box)[0]).minCoeff() > 0);
}

}  // namespace
}  // namespace deform
