#include "register/closest_point.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "mesh/primitives.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

// closest_on_triangle against a dense sampling of the triangle: no sample is nearer than the
// answer (beyond the sampling's resolution), and the answer is a point of the triangle.
TEST(ClosestPoint, TriangleAnswerBeatsEverySample) {
  std::mt19937 rng{0};
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng)),
        c(u(rng), u(rng), u(rng)), p(2 * u(rng), 2 * u(rng), 2 * u(rng));
    const Eigen::Vector3d l = closest_on_triangle(p, a, b, c);
    EXPECT_GE(l.minCoeff(), 0) << "trial " << trial;
    EXPECT_NEAR(l.sum(), 1, 1e-12) << "trial " << trial;
    const double d = (l[0] * a + l[1] * b + l[2] * c - p).norm();
    constexpr int kSteps = 200;
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i <= kSteps; ++i)
      for (int j = 0; i + j <= kSteps; ++j) {
        const double s = double(i) / kSteps, t = double(j) / kSteps;
        best = std::min(best, ((1 - s - t) * a + s * b + t * c - p).norm());
      }
    EXPECT_LE(d, best + 1e-12) << "trial " << trial;
    // The grid's spacing bounds how much farther its best sample can be.
    const double h = std::max({(b - a).norm(), (c - a).norm(), (c - b).norm()}) / kSteps;
    EXPECT_GE(d, best - h) << "trial " << trial;
  }
}

// The hierarchy gives the brute-force minimum over every triangle, with or without a hint.
TEST(ClosestPoint, HierarchyMatchesBruteForce) {
  const TriangleMesh m = testing::jittered_grid(20, 0.3, 3);
  TriangleMesh bumpy = m;
  for (Eigen::Index v = 0; v < bumpy.V.rows(); ++v)
    bumpy.V(v, 2) = 0.2 * std::sin(5 * bumpy.V(v, 0)) * std::cos(4 * bumpy.V(v, 1));
  for (const TriangleMesh& mesh : {bumpy, icosphere(3)}) {
    auto bvh = TriangleBvh::build(mesh);
    ASSERT_TRUE(bvh.is_ok()) << bvh.status().to_string();
    std::mt19937 rng{1};
    std::uniform_real_distribution<double> u(-1.5, 1.5);
    for (int q = 0; q < 300; ++q) {
      const Eigen::Vector3d p(u(rng), u(rng), u(rng));
      double brute = std::numeric_limits<double>::infinity();
      for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
        const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                              c = mesh.V.row(mesh.F(f, 2));
        const Eigen::Vector3d l = closest_on_triangle(p, a, b, c);
        brute = std::min(brute, (l[0] * a + l[1] * b + l[2] * c - p).squaredNorm());
      }
      const SurfacePoint s = bvh->closest(p);
      EXPECT_EQ(s.distance2, brute) << "query " << q;
      EXPECT_NEAR((s.point - p).squaredNorm(), s.distance2, 1e-12);
      EXPECT_EQ(bvh->closest(p, q % mesh.face_count()).distance2, brute) << "query " << q;
    }
  }
}

TEST(ClosestPoint, RefusesAMeshWithoutTriangles) {
  TriangleMesh m;
  m.V = Eigen::MatrixX3d::Zero(3, 3);
  m.F.resize(0, 3);
  EXPECT_EQ(TriangleBvh::build(m).status().code(), ErrorCode::InvalidArgument);
}

}  // namespace
}  // namespace deform
