#include "register/closest_point.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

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

// The nearest squared distance from p to the mesh's triangles, one by one.
double brute_force_distance2(const TriangleMesh& mesh, const Eigen::Vector3d& p) {
  double brute = std::numeric_limits<double>::infinity();
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    const Eigen::Vector3d l = closest_on_triangle(p, a, b, c);
    brute = std::min(brute, (l[0] * a + l[1] * b + l[2] * c - p).squaredNorm());
  }
  return brute;
}

// A query's answer is the brute-force minimum (distances to 1e-12) and consistent: its point
// is on its face at its barycentric coordinates, at its distance from p.
void expect_exact(const TriangleMesh& mesh, const Eigen::Vector3d& p, const SurfacePoint& s,
                  double brute2, const std::string& what) {
  ASSERT_GE(s.face, 0) << what;
  EXPECT_NEAR(std::sqrt(s.distance2), std::sqrt(brute2), 1e-12) << what;
  EXPECT_NEAR((s.point - p).norm(), std::sqrt(s.distance2), 1e-12) << what;
  const Eigen::Vector3d on = s.barycentric[0] * mesh.V.row(mesh.F(s.face, 0)).transpose() +
                             s.barycentric[1] * mesh.V.row(mesh.F(s.face, 1)).transpose() +
                             s.barycentric[2] * mesh.V.row(mesh.F(s.face, 2)).transpose();
  EXPECT_NEAR((on - s.point).norm(), 0, 1e-12) << what;
  EXPECT_GE(s.barycentric.minCoeff(), 0) << what;
  EXPECT_NEAR(s.barycentric.sum(), 1, 1e-12) << what;
}

// The meshes of the properties below: a bumpy jittered grid (a boundary), a sphere, a torus,
// and a soup of random triangles (intersecting, some degenerate: a repeated corner, collinear
// corners).
std::vector<TriangleMesh> query_meshes() {
  TriangleMesh bumpy = testing::jittered_grid(20, 0.3, 3);
  for (Eigen::Index v = 0; v < bumpy.V.rows(); ++v)
    bumpy.V(v, 2) = 0.2 * std::sin(5 * bumpy.V(v, 0)) * std::cos(4 * bumpy.V(v, 1));
  TriangleMesh soup;
  std::mt19937 rng{7};
  std::uniform_real_distribution<double> u(-1, 1);
  constexpr int kSoup = 150;
  soup.V.resize(3 * kSoup, 3);
  soup.F.resize(kSoup, 3);
  for (int f = 0; f < kSoup; ++f) {
    const Eigen::RowVector3d c(u(rng), u(rng), u(rng));
    for (int k = 0; k < 3; ++k)
      soup.V.row(3 * f + k) = c + 0.3 * Eigen::RowVector3d(u(rng), u(rng), u(rng));
    soup.F.row(f) << 3 * f, 3 * f + 1, 3 * f + 2;
  }
  soup.V.row(3) = soup.V.row(4);                          // a repeated corner
  soup.V.row(8) = 0.5 * (soup.V.row(6) + soup.V.row(7));  // collinear corners
  return {bumpy, icosphere(3), torus(24, 12, 0.8, 0.3), soup};
}

// The hierarchy gives the brute-force minimum over every triangle, with or without a hint.
TEST(ClosestPoint, HierarchyMatchesBruteForce) {
  for (const TriangleMesh& mesh : query_meshes()) {
    auto bvh = TriangleBvh::build(mesh);
    ASSERT_TRUE(bvh.is_ok()) << bvh.status().to_string();
    std::mt19937 rng{1};
    std::uniform_real_distribution<double> u(-1.5, 1.5);
    for (int q = 0; q < 300; ++q) {
      const Eigen::Vector3d p(u(rng), u(rng), u(rng));
      const double brute = brute_force_distance2(mesh, p);
      const std::string what = "query " + std::to_string(q);
      expect_exact(mesh, p, bvh->closest(p), brute, what);
      expect_exact(mesh, p, bvh->closest(p, q % mesh.face_count()), brute, what + ", hinted");
    }
  }
}

// Property: points that move between queries (random walks with steps from 1e-6 to 0.3 of the
// mesh's size, some starting on the surface, each with its own ClosestTrack) get the
// brute-force answer at every step, through certificates that hold (small steps) and searches
// (large ones and the first query); so do plain and hinted queries of the same points.
TEST(ClosestPoint, TrackedQueriesMatchBruteForce) {
  for (const TriangleMesh& mesh : query_meshes()) {
    auto bvh = TriangleBvh::build(mesh);
    ASSERT_TRUE(bvh.is_ok()) << bvh.status().to_string();
    std::mt19937 rng{2};
    std::uniform_real_distribution<double> u(-1, 1);
    std::uniform_int_distribution<int> face(0, mesh.face_count() - 1);
    for (int walk = 0; walk < 40; ++walk) {
      Eigen::Vector3d p(1.5 * u(rng), 1.5 * u(rng), 1.5 * u(rng));
      if (walk % 2 == 0) {  // on the surface: a random point of a random triangle
        const int f = face(rng);
        double s = 0.5 * (u(rng) + 1), t = 0.5 * (u(rng) + 1);
        if (s + t > 1) s = 1 - s, t = 1 - t;
        p = (1 - s - t) * mesh.V.row(mesh.F(f, 0)).transpose() +
            s * mesh.V.row(mesh.F(f, 1)).transpose() + t * mesh.V.row(mesh.F(f, 2)).transpose();
      }
      ClosestTrack track;
      for (int step = 0; step < 30; ++step) {
        const double brute = brute_force_distance2(mesh, p);
        const std::string what = "walk " + std::to_string(walk) + " step " + std::to_string(step);
        expect_exact(mesh, p, bvh->closest(p, track), brute, what + ", tracked");
        EXPECT_GE(track.last, 0) << what;
        expect_exact(mesh, p, bvh->closest(p, face(rng)), brute, what + ", hinted");
        const double size = std::pow(10.0, -6 + 5.5 * (0.5 * (u(rng) + 1)));
        p += size * Eigen::Vector3d(u(rng), u(rng), u(rng));
      }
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
