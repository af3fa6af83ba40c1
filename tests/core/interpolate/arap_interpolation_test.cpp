#include "interpolate/arap_interpolation.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "core/deform/deform_test_util.h"
#include "core/deform/scenario_replay.h"
#include "deform/method_options.h"
#include "deform/methods.h"
#include "io/mesh_io.h"
#include "linalg/worker_pool.h"
#include "mesh/primitives.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using namespace deform::testing;

constexpr double kPi = 3.14159265358979323846;

// A smooth non-rigid map of space: a twist about z growing with z, a bend and a stretch.
Eigen::MatrixX3d warp(const Eigen::MatrixX3d& V) {
  Eigen::MatrixX3d W(V.rows(), 3);
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    const Eigen::Vector3d p = V.row(v);
    const Eigen::Vector3d q = Eigen::AngleAxisd(0.9 * p.z(), Eigen::Vector3d::UnitZ()) * p;
    W.row(v) = Eigen::RowVector3d(1.2 * q.x() + 0.2 * std::sin(2 * q.y()), q.y(),
                                  q.z() + 0.15 * q.x() * q.x());
  }
  return W;
}

TriangleMesh curved_grid() {
  TriangleMesh m = jittered_grid(10, 0.3, 0);
  for (Eigen::Index v = 0; v < m.V.rows(); ++v)
    m.V(v, 2) = 0.3 * std::sin(3 * m.V(v, 0)) * std::cos(2 * m.V(v, 1));
  return m;
}

struct Frames {
  ArapInterpolation ip;
  InterpolationScratch scratch;
};

Frames precompute(const Mesh& mesh, const Eigen::MatrixX3d& pose1,
                  InterpolationOptions::Anchor anchor = InterpolationOptions::Anchor::Centroid) {
  InterpolationOptions o;
  o.anchor = anchor;
  auto ip = ArapInterpolation::precompute(mesh, pose1, o);
  EXPECT_TRUE(ip.is_ok()) << ip.status().to_string();
  InterpolationScratch s = ip->make_scratch();
  return {std::move(ip).value(), std::move(s)};
}

Eigen::MatrixX3d at(Frames& f, double t, SolveReport* report = nullptr) {
  Eigen::MatrixX3d X;
  auto r = f.ip.shape(t, X, f.scratch);
  EXPECT_TRUE(r.is_ok()) << r.status().to_string();
  if (report && r.is_ok()) *report = *r;
  return X;
}

// Signed volume of tet k (6 x), signed area vector of triangle k (2 x).
double tet_det(const Eigen::MatrixX3d& X, const Eigen::MatrixX4i& T, Eigen::Index k) {
  const Eigen::Vector3d a = X.row(T(k, 0)), b = X.row(T(k, 1)), c = X.row(T(k, 2)),
                        d = X.row(T(k, 3));
  return (b - a).dot((c - a).cross(d - a));
}
Eigen::Vector3d tri_cross(const Eigen::MatrixX3d& X, const Eigen::MatrixX3i& F, Eigen::Index k) {
  const Eigen::Vector3d a = X.row(F(k, 0)), b = X.row(F(k, 1)), c = X.row(F(k, 2));
  return (b - a).cross(c - a);
}
double total_area(const Eigen::MatrixX3d& X, const Eigen::MatrixX3i& F) {
  double s = 0;
  for (Eigen::Index k = 0; k < F.rows(); ++k) s += tri_cross(X, F, k).norm() / 2;
  return s;
}
double total_volume(const Eigen::MatrixX3d& X, const Eigen::MatrixX4i& T) {
  double s = 0;
  for (Eigen::Index k = 0; k < T.rows(); ++k) s += tet_det(X, T, k) / 6;
  return s;
}

const char* anchor_name(InterpolationOptions::Anchor a) {
  return a == InterpolationOptions::Anchor::Centroid ? "centroid" : "vertex";
}

TEST(ArapInterpolation, EndpointsReproduceBothPoses) {
  const TriangleMesh surface = curved_grid();
  const TetMesh volume = tet_box(4, 3, 3, 1.0, 0.8, 0.9);
  const std::vector<std::pair<std::string, Mesh>> meshes = {
      {"curved grid", surface}, {"icosphere", icosphere(2)}, {"tet box", volume}};
  for (const auto& [name, mesh] : meshes) {
    const Eigen::MatrixX3d& P = positions(mesh);
    const Eigen::MatrixX3d Q = warp(P);
    const double diag = bounding_box(P).diagonal();
    for (auto anchor :
         {InterpolationOptions::Anchor::Centroid, InterpolationOptions::Anchor::Vertex}) {
      Frames f = precompute(mesh, Q, anchor);
      SolveReport r0, r1;
      const Eigen::MatrixX3d X0 = at(f, 0, &r0), X1 = at(f, 1, &r1);
      EXPECT_LT(max_row_distance(X0, P), 1e-9 * diag) << name << " " << anchor_name(anchor);
      EXPECT_LT(max_row_distance(X1, Q), 1e-9 * diag) << name << " " << anchor_name(anchor);
      EXPECT_LT(r0.energy, 1e-18) << name;
      EXPECT_LT(r1.energy, 1e-18) << name;
      // In between the fit is not exact (the maps of neighbouring elements disagree).
      SolveReport rh;
      at(f, 0.5, &rh);
      EXPECT_GT(rh.energy, 1e-8) << name;
      EXPECT_EQ(rh.stop_reason, StopReason::Direct);
    }
  }
}

// Pose 1 = a rigid motion of pose 0: every frame is pose 0 rotated by t theta about the motion's
// axis (the shortest way: 240 degrees is -120), translated along the anchor's straight path;
// the oracle is Eigen's AngleAxis. Linear vertex interpolation of the same pair shrinks it.
TEST(ArapInterpolation, RigidPairTurnsByTheFractionOfItsAngle) {
  std::mt19937 rng{0};
  std::normal_distribution<double> g;
  const std::vector<std::pair<std::string, Mesh>> meshes = {
      {"icosphere", icosphere(2)}, {"tet box", tet_box(3, 2, 2, 1.5, 1.0, 0.7)}};
  for (const auto& [name, mesh] : meshes) {
    const Eigen::MatrixX3d& P = positions(mesh);
    const double diag = bounding_box(P).diagonal();
    for (double degrees : {150.0, 240.0}) {
      const Eigen::Vector3d axis = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
      const Eigen::Vector3d shift(g(rng), g(rng), g(rng));
      const Eigen::Matrix3d R = rotation(degrees, axis);
      const Eigen::MatrixX3d Q = transform(P, R, shift);
      const double short_way = degrees <= 180 ? degrees : degrees - 360;
      const std::string label = name + " " + std::to_string(degrees) + " degrees";
      for (auto anchor :
           {InterpolationOptions::Anchor::Centroid, InterpolationOptions::Anchor::Vertex}) {
        Frames f = precompute(mesh, Q, anchor);
        // The reference point whose path is straight: the centroid, or vertex 0.
        const Eigen::Vector3d p0 = anchor == InterpolationOptions::Anchor::Centroid
                                       ? Eigen::Vector3d(P.colwise().mean())
                                       : Eigen::Vector3d(P.row(0));
        const Eigen::Vector3d q0 = R * p0 + shift;
        for (double t : {0.1, 0.37, 0.5, 0.9}) {
          const Eigen::Matrix3d Rt = rotation(t * short_way, axis);
          const Eigen::MatrixX3d expected = transform(P, Rt, (1 - t) * p0 + t * q0 - Rt * p0);
          EXPECT_LT(max_row_distance(at(f, t), expected), 1e-9 * diag)
              << label << " " << anchor_name(anchor) << " t=" << t;
        }
      }
      // Size: kept by the interpolation, lost by linear interpolation.
      Frames f = precompute(mesh, Q);
      const Eigen::MatrixX3d mid = at(f, 0.5), linear = 0.5 * (P + Q);
      if (const auto* tm = std::get_if<TetMesh>(&mesh)) {
        const double v0 = total_volume(P, tm->T);
        EXPECT_NEAR(total_volume(mid, tm->T), v0, 1e-9 * v0) << label;
        EXPECT_LT(total_volume(linear, tm->T), 0.8 * v0) << label;
      } else {
        const auto& F = std::get<TriangleMesh>(mesh).F;
        const double a0 = total_area(P, F);
        EXPECT_NEAR(total_area(mid, F), a0, 1e-9 * a0) << label;
        EXPECT_LT(total_area(linear, F), 0.8 * a0) << label;
      }
    }
  }
}

// One element: the least squares are exact, so with the centroid anchor the corners are the
// centroid's path plus A(t) applied to the rest corners about the centroid, with A(t) built
// here from Eigen's SVD (the polar factors) and AngleAxis (the angle in [0, pi]).
TEST(ArapInterpolation, SingleElementMatchesTheClosedForm) {
  std::mt19937 rng{1};
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 20; ++trial) {
    const bool tet = trial % 2 == 1;
    const int c = tet ? 4 : 3;
    Eigen::MatrixX3d P(c, 3), Q(c, 3);
    for (int k = 0; k < c; ++k)
      for (int a = 0; a < 3; ++a) P(k, a) = u(rng);
    Eigen::Matrix3d B;
    do {
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) B(a, b) = (a == b ? 1.0 : 0.0) + 0.6 * u(rng);
    } while (B.determinant() < 0.2);
    const Eigen::Matrix3d turn = rotation(170 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)));
    for (int k = 0; k < c; ++k) Q.row(k) = (turn * B * P.row(k).transpose()).transpose();
    Q.rowwise() += Eigen::RowVector3d(u(rng), u(rng), u(rng));

    // The element's map A: edges (and, for a triangle, Sumner's scaled normal) of Q over P's.
    auto frame = [&](const Eigen::MatrixX3d& V) {
      Eigen::Matrix3d E;
      for (int k = 1; k < c; ++k) E.col(k - 1) = (V.row(k) - V.row(0)).transpose();
      if (!tet) {
        const Eigen::Vector3d n = E.col(0).cross(E.col(1));
        E.col(2) = n / std::sqrt(n.norm());
      }
      return E;
    };
    const Eigen::Matrix3d A = frame(Q) * frame(P).inverse();
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(A, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
    ASSERT_GT(R.determinant(), 0);
    const Eigen::Matrix3d S =
        svd.matrixV() * svd.singularValues().asDiagonal() * svd.matrixV().transpose();
    const Eigen::AngleAxisd aa(R);

    Mesh mesh;
    if (tet) {
      TetMesh m;
      m.V = P;
      m.T.resize(1, 4);
      m.T << 0, 1, 2, 3;
      mesh = m;
    } else {
      TriangleMesh m;
      m.V = P;
      m.F.resize(1, 3);
      m.F << 0, 1, 2;
      mesh = m;
    }
    Frames f = precompute(mesh, Q);
    const Eigen::RowVector3d c0 = P.colwise().mean(), c1 = Q.colwise().mean();
    for (double t : {0.25, 0.5, 0.75, 1.5}) {
      const Eigen::Matrix3d At = Eigen::AngleAxisd(t * aa.angle(), aa.axis()).toRotationMatrix() *
                                 ((1 - t) * Eigen::Matrix3d::Identity() + t * S);
      Eigen::MatrixX3d expected(c, 3);
      for (int k = 0; k < c; ++k)
        expected.row(k) = (1 - t) * c0 + t * c1 + (At * (P.row(k) - c0).transpose()).transpose();
      EXPECT_LT(max_row_distance(at(f, t), expected), 1e-12)
          << (tet ? "tet" : "triangle") << " trial " << trial << " t=" << t;
    }
  }
}

// An element whose orientation flips between the poses (a mirrored tet) is counted, has no
// proper polar rotation to follow (S gets a negative eigenvalue), and still ends at pose 1.
TEST(ArapInterpolation, FlippedElementIsCountedAndStillReachesPose1) {
  TetMesh tet;
  tet.V.resize(4, 3);
  tet.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  tet.T.resize(1, 4);
  tet.T << 0, 1, 2, 3;
  Eigen::MatrixX3d Q = tet.V;
  Q.col(2) *= -1;  // mirrored through z = 0
  Frames f = precompute(tet, Q);
  EXPECT_EQ(f.ip.figures().at("elements_flipped"), 1);
  EXPECT_LT(max_row_distance(at(f, 1), Q), 1e-12);
  EXPECT_LT(max_row_distance(at(f, 0), tet.V), 1e-12);
  // Half-way the mirrored direction has shrunk to nothing: the element is flat.
  const Eigen::MatrixX3d mid = at(f, 0.5);
  EXPECT_NEAR(tet_det(mid, tet.T, 0), 0, 1e-12);
}

// A bar bent into an arc of `degrees` (its centre line keeps its length; cross sections stay
// normal to it), as #V x 3 positions; the bar runs along x over [0, L], centred on y = 0.
Eigen::MatrixX3d bend(const Eigen::MatrixX3d& V, double L, double degrees) {
  const double beta = degrees * kPi / 180, rho = L / beta;
  Eigen::MatrixX3d W = V;
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    const double th = V(v, 0) / rho, r = rho - V(v, 1);
    W(v, 0) = r * std::sin(th);
    W(v, 1) = rho - r * std::cos(th);
  }
  return W;
}

struct BendFigures {
  double min_ratio = 1e300;                 // smallest element size at t over its rest size
  double min_total = 1e300, max_total = 0;  // total area / volume over t, relative to rest
  double max_reversal = 0;                  // the largest step against the endpoints' trend
};

// Frames t = 0, 0.05, ..., 1 of `shapes(t)`: element sizes (signed) and totals.
template <class Shapes>
BendFigures measure(const Mesh& mesh, Shapes shapes) {
  BendFigures b;
  const Eigen::MatrixX3d& P = positions(mesh);
  std::vector<double> totals;
  for (int k = 0; k <= 20; ++k) {
    const Eigen::MatrixX3d X = shapes(k / 20.0);
    double total = 0, rest_total = 0;
    if (const auto* tm = std::get_if<TetMesh>(&mesh)) {
      for (Eigen::Index e = 0; e < tm->T.rows(); ++e) {
        const double r = tet_det(P, tm->T, e);
        b.min_ratio = std::min(b.min_ratio, tet_det(X, tm->T, e) / r);
      }
      total = total_volume(X, tm->T), rest_total = total_volume(P, tm->T);
    } else {
      // Planar strips: signed areas about +z, so a flip shows as a negative ratio.
      const auto& F = std::get<TriangleMesh>(mesh).F;
      for (Eigen::Index e = 0; e < F.rows(); ++e)
        b.min_ratio = std::min(b.min_ratio, tri_cross(X, F, e).z() / tri_cross(P, F, e).z());
      total = total_area(X, F), rest_total = total_area(P, F);
    }
    totals.push_back(total / rest_total);
  }
  const double trend = totals.back() - totals.front();
  for (std::size_t k = 1; k < totals.size(); ++k) {
    const double step = totals[k] - totals[k - 1];
    b.max_reversal = std::max(b.max_reversal, trend >= 0 ? -step : step);
  }
  b.min_total = *std::min_element(totals.begin(), totals.end());
  b.max_total = *std::max_element(totals.begin(), totals.end());
  return b;
}

// Bending a bar by 90 to 180 degrees (a planar strip: in its plane; a tet bar of 16 x 2 x 2
// cubes: about z): every frame keeps each element above 0.75 of its rest size and the total
// area (volume) within 1% of the rest (measured: strip 0.1%, bar 0.64% at 180 degrees; the
// smallest element 0.80 of its size), monotone between the poses up to 1e-4 per step; linear
// vertex interpolation loses much of it (half the area at 180 degrees, where the bar's middle
// collapses: elements of size 0).
TEST(ArapInterpolation, BentBarKeepsItsSizeWhereLinearInterpolationCollapses) {
  const TriangleMesh strip = grid(40, 4, 8.0, 1.0);
  TriangleMesh centred = strip;
  centred.V.col(1).array() -= 0.5;
  TetMesh bar = tet_box(16, 2, 2, 8.0, 1.0, 1.0);
  bar.V.col(1).array() -= 0.5;
  const std::vector<std::pair<std::string, Mesh>> meshes = {{"strip", centred}, {"bar", bar}};
  for (const auto& [name, mesh] : meshes) {
    const Eigen::MatrixX3d& P = positions(mesh);
    for (double degrees : {90.0, 135.0, 180.0}) {
      const Eigen::MatrixX3d Q = bend(P, 8.0, degrees);
      Frames f = precompute(mesh, Q);
      const BendFigures arap = measure(mesh, [&](double t) { return at(f, t); });
      const BendFigures linear =
          measure(mesh, [&](double t) { return ((1 - t) * P + t * Q).eval(); });
      const std::string label = name + " " + std::to_string(degrees) + " degrees";
      std::printf(
          "%s: element size ratio min %.3f (linear %.3f); total %.4f..%.4f (linear "
          "%.4f..%.4f)\n",
          label.c_str(), arap.min_ratio, linear.min_ratio, arap.min_total, arap.max_total,
          linear.min_total, linear.max_total);
      EXPECT_GT(arap.min_ratio, 0.75) << label;
      EXPECT_GT(arap.min_total, 0.99) << label;
      EXPECT_LT(arap.max_total, 1.01) << label;
      EXPECT_LT(arap.max_reversal, 1e-4) << label;
      EXPECT_LT(linear.min_total, 0.95) << label;
      EXPECT_LT(linear.min_ratio, arap.min_ratio) << label;
    }
  }
}

// A strip bent by 240 degrees: the far end's elements turn past pi, and the continuity rule
// has them go the long way with their neighbours (a shortest path per element would turn them
// by -120 degrees and tear the strip). Every frame keeps its triangles positive, and the shape
// moves continuously: a step of 1e-4 in t moves no vertex more than the fastest speed seen over
// steps of 0.01 allows (times 1.5).
TEST(ArapInterpolation, RotationsPastPiStayContinuous) {
  TriangleMesh strip = grid(48, 4, 8.0, 1.0);
  strip.V.col(1).array() -= 0.5;
  const Eigen::MatrixX3d Q = bend(strip.V, 8.0, 240);
  Frames f = precompute(strip, Q);
  const auto figures = f.ip.figures();
  EXPECT_GT(figures.at("elements_long_way"), 0);
  EXPECT_NEAR(figures.at("max_angle_degrees"), 240, 5);
  for (double phi : f.ip.rotation_angles()) EXPECT_LT(phi, 250 * kPi / 180);

  double speed = 0;  // the fastest vertex over steps of 0.01
  Eigen::MatrixX3d prev = at(f, 0);
  for (int k = 1; k <= 100; ++k) {
    const Eigen::MatrixX3d X = at(f, k / 100.0);
    speed = std::max(speed, max_row_distance(X, prev) / 0.01);
    for (Eigen::Index e = 0; e < strip.F.rows(); ++e)
      ASSERT_GT(tri_cross(X, strip.F, e).z(), 0) << "triangle " << e << " at t=" << k / 100.0;
    prev = X;
  }
  for (double t : {0.0, 0.3, 0.5, 0.77, 0.99}) {
    const double jump = max_row_distance(at(f, t + 1e-4), at(f, t));
    EXPECT_LE(jump, 1.5 * speed * 1e-4) << "t=" << t;
  }
}

// Triangles whose normal turned by more than 120 degrees from an edge neighbour's: folds.
int folds(const Eigen::MatrixX3d& X, const Eigen::MatrixX3i& F) {
  std::map<std::pair<int, int>, std::vector<Eigen::Index>> edges;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      edges[{std::min(a, b), std::max(a, b)}].push_back(f);
    }
  int n = 0;
  for (const auto& [e, fs] : edges) {
    if (fs.size() != 2) continue;
    const Eigen::Vector3d n0 = tri_cross(X, F, fs[0]).normalized(),
                          n1 = tri_cross(X, F, fs[1]).normalized();
    n += n0.dot(n1) < -0.5;
  }
  return n;
}

// A real pair: the knight (shared mesh) and its last knight-dance frame deformed by the
// project's surface ARAP. Along t no triangle folds over or collapses more than the endpoints'
// do. Reports ms per frame.
TEST(ArapInterpolation, KnightDanceInterpolatesWithoutFolds) {
  DEFORM_REQUIRE_SHARED("scenarios/knight-dance.json");
  const Replay rep = replay_scenario("scenarios/knight-dance.json", "arap", {}, 20, 1e-6);
  ASSERT_TRUE(rep.error.empty()) << rep.error;
  const TriangleMesh& m = rep.mesh;
  Frames f = precompute(m, rep.X);
  const double diag = bounding_box(m.V).diagonal();
  EXPECT_LT(max_row_distance(at(f, 0), m.V), 1e-9 * diag);
  EXPECT_LT(max_row_distance(at(f, 1), rep.X), 1e-9 * diag);
  const int end_folds = std::max(folds(m.V, m.F), folds(rep.X, m.F));
  double min_ratio = 1e300, ms = 0;
  for (int k = 0; k <= 20; ++k) {
    SolveReport r;
    const Eigen::MatrixX3d X = at(f, k / 20.0, &r);
    ms += r.total_ms;
    EXPECT_LE(folds(X, m.F), end_folds) << "t=" << k / 20.0;
    for (Eigen::Index e = 0; e < m.F.rows(); ++e)
      min_ratio = std::min(min_ratio, tri_cross(X, m.F, e).norm() / tri_cross(m.V, m.F, e).norm());
  }
  std::printf(
      "knight-dance: %d vertices, min triangle area ratio over t %.3f, %.3f ms/frame, "
      "max angle %.1f degrees\n",
      m.vertex_count(), min_ratio, ms / 21, f.ip.figures().at("max_angle_degrees"));
  EXPECT_GT(min_ratio, 0.2);
}

// Two poses of woody-2d 90 degrees apart: its woody-2d-drag pose (the project's arap2d, the
// right hand dragged up) turned by 90 degrees in its plane. Linear vertex interpolation shrinks
// the triangles to about half their area half-way, and further where the drag adds to the turn
// (measured: 0.25 of the rest area at the worst); the interpolation keeps every triangle above
// 0.5 of its rest area (measured 0.82). Reports the smallest area ratio over t for both.
TEST(ArapInterpolation, WoodyQuarterTurnKeepsItsTriangles) {
  DEFORM_REQUIRE_SHARED("scenarios/woody-2d-drag.json");
  const Replay rep = replay_scenario("scenarios/woody-2d-drag.json", "arap2d", {}, 1, 0);
  ASSERT_TRUE(rep.error.empty()) << rep.error;
  const TriangleMesh& m = rep.mesh;
  const Eigen::Vector3d c = m.V.colwise().mean();
  const Eigen::Matrix3d quarter = rotation(90, Eigen::Vector3d::UnitZ());
  const Eigen::MatrixX3d Q = transform(rep.X, quarter, c - quarter * c);
  Frames f = precompute(m, Q);
  double arap = 1e300, linear = 1e300;
  for (int k = 0; k <= 20; ++k) {
    const double t = k / 20.0;
    const Eigen::MatrixX3d X = at(f, t), L = (1 - t) * m.V + t * Q;
    for (Eigen::Index e = 0; e < m.F.rows(); ++e) {
      const double rest = tri_cross(m.V, m.F, e).z();
      arap = std::min(arap, tri_cross(X, m.F, e).z() / rest);
      linear = std::min(linear, tri_cross(L, m.F, e).z() / rest);
    }
  }
  std::printf("woody-2d quarter turn: min triangle area ratio over t %.3f (linear %.3f)\n", arap,
              linear);
  EXPECT_GT(arap, 0.5);
  EXPECT_LT(linear, 0.55);
}

// A real tet mesh: octopus-tet bent by the project's element ARAP (its lowest tenth fixed, its
// highest tenth turned by 70 degrees about the vertical axis and lifted); no tet inverts along t.
TEST(ArapInterpolation, OctopusTetsStayPositive) {
  DEFORM_REQUIRE_SHARED("meshes/octopus-tet.mesh");
  auto read = read_mesh_file(shared_path("meshes/octopus-tet.mesh"));
  ASSERT_TRUE(read.is_ok()) << read.status().to_string();
  const TetMesh& tm = std::get<TetMesh>(*read);
  const Eigen::MatrixX3d& P = tm.V;
  const double lo = P.col(2).minCoeff(), hi = P.col(2).maxCoeff(), h = hi - lo;
  std::vector<int> handles;
  for (int v = 0; v < tm.vertex_count(); ++v)
    if (P(v, 2) < lo + 0.1 * h || P(v, 2) > hi - 0.1 * h) handles.push_back(v);
  Rig rig = make_rig("arap", *read, {{"energy", "elements"}}, handles);
  ASSERT_TRUE(rig.deformer);
  const Eigen::Vector3d top_centre = P.colwise().mean();
  const Eigen::Matrix3d turn = rotation(70, Eigen::Vector3d::UnitZ());
  Eigen::MatrixX3d targets = rows(P, handles);
  for (Eigen::Index k = 0; k < targets.rows(); ++k) {
    if (targets(k, 2) < lo + 0.1 * h) continue;
    const Eigen::Vector3d p = targets.row(k);
    targets.row(k) =
        (turn * (p - top_centre) + top_centre + Eigen::Vector3d(0.1 * h, 0, 0.1 * h)).transpose();
  }
  Eigen::MatrixX3d Q = P;
  SolveOptions so;
  so.max_iterations = 50;
  ASSERT_TRUE(rig.deformer->solve(targets, Q, so, *rig.state).is_ok());
  for (Eigen::Index e = 0; e < tm.T.rows(); ++e)
    ASSERT_GT(tet_det(Q, tm.T, e) * tet_det(P, tm.T, e), 0) << "pose 1 inverts tet " << e;
  Frames f = precompute(*read, Q);
  double min_ratio = 1e300;
  for (int k = 0; k <= 20; ++k) {
    const Eigen::MatrixX3d X = at(f, k / 20.0);
    for (Eigen::Index e = 0; e < tm.T.rows(); ++e)
      min_ratio = std::min(min_ratio, tet_det(X, tm.T, e) / tet_det(P, tm.T, e));
  }
  std::printf("octopus-tet: min tet volume ratio over t %.3f\n", min_ratio);
  EXPECT_GT(min_ratio, 0);
}

// Two threads give what one gives, bit for bit (10368 tets: enough blocks to use the pool).
TEST(ArapInterpolation, ThreadsGiveTheSameShape) {
  const TetMesh box = tet_box(12, 12, 12);
  Frames f = precompute(box, warp(box.V));
  InterpolationScratch other = f.ip.make_scratch();
  WorkerPool pool(2);
  for (double t : {0.3, 0.8}) {
    Eigen::MatrixX3d one, two;
    auto a = f.ip.shape(t, one, f.scratch);
    auto b = f.ip.shape(t, two, other, &pool);
    ASSERT_TRUE(a.is_ok() && b.is_ok());
    EXPECT_EQ((one - two).cwiseAbs().maxCoeff(), 0) << "t=" << t;
    EXPECT_EQ(a->energy, b->energy) << "t=" << t;
  }
}

// The registry entry: its spec, its Model's refusals and a solve driven by t.
TEST(ArapInterpolation, MethodSpecAndModel) {
  const MethodSpec spec = interpolate_spec();
  EXPECT_EQ(spec.name, "interpolate");
  EXPECT_EQ(spec.drives, std::vector<std::string>{"parameter"});
  EXPECT_EQ(spec.inputs, std::vector<std::string>{"pose"});
  EXPECT_TRUE(spec.surface);
  EXPECT_TRUE(spec.volume);

  const TriangleMesh m = icosphere(1);
  TriangleMesh pose = m;
  pose.V = warp(m.V);
  auto prepare = [&](const MethodOptions& options, const ModelInputs& inputs) {
    auto r = OptionReader::create(spec, options);
    EXPECT_TRUE(r.is_ok());
    return spec.prepare(spec, *r, Mesh{m}, options, inputs);
  };
  ModelInputs none;
  EXPECT_EQ(prepare({}, none).status().code(), ErrorCode::InvalidArgument);
  TriangleMesh short_pose = pose;
  short_pose.V.conservativeResize(m.vertex_count() - 1, 3);
  short_pose.F.resize(0, 3);
  ModelInputs bad;
  bad.pose = &short_pose;
  EXPECT_EQ(prepare({}, bad).status().code(), ErrorCode::InvalidArgument);
  TriangleMesh other_faces = pose;
  std::swap(other_faces.F(3, 0), other_faces.F(3, 1));
  bad.pose = &other_faces;
  EXPECT_EQ(prepare({}, bad).status().code(), ErrorCode::InvalidArgument);

  ModelInputs in;
  in.pose = &pose;
  auto model = prepare({{"anchor", "vertex"}}, in);
  ASSERT_TRUE(model.is_ok()) << model.status().to_string();
  EXPECT_EQ((*model)->factorize({0}).status().code(), ErrorCode::InvalidArgument);
  auto deformer = (*model)->factorize({});
  ASSERT_TRUE(deformer.is_ok()) << deformer.status().to_string();
  auto state = (*deformer)->make_state();
  Eigen::MatrixX3d X = m.V, none_targets(0, 3);
  SolveOptions so;
  EXPECT_EQ((*deformer)->solve(none_targets, X, so, *state).status().code(),
            ErrorCode::InvalidArgument);
  so.drive.kind = Drive::Kind::Parameter;
  so.drive.parameter = 1;
  auto r = (*deformer)->solve(none_targets, X, so, *state);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_LT(max_row_distance(X, pose.V), 1e-9);
  so.drive.parameter = std::nan("");
  EXPECT_EQ((*deformer)->solve(none_targets, X, so, *state).status().code(),
            ErrorCode::InvalidArgument);
  EXPECT_GT((*model)->precompute_figures().count("max_angle_degrees"), 0u);
}

// The one-off function gives what the stateful object gives.
TEST(ArapInterpolation, OneOffMatchesTheStatefulPath) {
  const TetMesh bar = tet_box(3, 2, 2);
  const Eigen::MatrixX3d Q = warp(bar.V);
  auto shapes = interpolate_shapes(bar, Q, {0.2, 0.6});
  ASSERT_TRUE(shapes.is_ok()) << shapes.status().to_string();
  Frames f = precompute(bar, Q);
  EXPECT_EQ(((*shapes)[0] - at(f, 0.2)).cwiseAbs().maxCoeff(), 0);
  EXPECT_EQ(((*shapes)[1] - at(f, 0.6)).cwiseAbs().maxCoeff(), 0);
}

}  // namespace
}  // namespace deform
