#include "register/registration.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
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
#include "linalg/worker_pool.h"
#include "mesh/primitives.h"
#include "register/closest_point.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using namespace deform::testing;
using Reg = RegistrationOptions::Regularizer;
using Match = RegistrationOptions::Matching;

const std::vector<std::pair<std::string, Reg>> kRegularizers = {
    {"arap", Reg::Arap},
    {"laplacian", Reg::Laplacian},
    {"tikhonov_initial", Reg::TikhonovInitial},
    {"tikhonov_previous", Reg::TikhonovPrevious}};

// An icosphere pushed into a lopsided, bumpy shape (no symmetry a fit could slide along).
TriangleMesh lumpy(int level) {
  TriangleMesh m = icosphere(level);
  for (Eigen::Index v = 0; v < m.V.rows(); ++v) {
    const Eigen::Vector3d p = m.V.row(v);
    const double r = 1 + 0.25 * std::sin(3 * p.x() + 1) * std::cos(2 * p.y()) + 0.15 * p.z();
    m.V.row(v) = (r * p).transpose();
    m.V(v, 0) *= 1.4;
  }
  return m;
}

// A smooth non-rigid map.
Eigen::MatrixX3d warp(const Eigen::MatrixX3d& V) {
  Eigen::MatrixX3d W(V.rows(), 3);
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    const Eigen::Vector3d p = V.row(v);
    W.row(v) = Eigen::RowVector3d(p.x() + 0.1 * std::sin(2 * p.y()), 1.1 * p.y(),
                                  p.z() + 0.1 * p.x() * p.x());
  }
  return W;
}

RegistrationOptions fixed_weight(Match matching, Reg regularizer, double weight) {
  RegistrationOptions o;
  o.matching = matching;
  o.regularizer = regularizer;
  o.stiffness = o.stiffness_final = weight;
  o.stages = 1;
  o.max_distance = 0;
  o.max_normal_angle = 180;
  return o;
}

struct Fit {
  Eigen::MatrixX3d X;
  std::vector<RegistrationStep> steps;
};

Fit run(const TriangleMesh& mesh, const TriangleMesh& target, const RegistrationOptions& o,
        int iterations, const Registration::Markers* markers = nullptr) {
  Fit r;
  auto X = register_shape(mesh, target, markers, iterations, o, &r.steps);
  EXPECT_TRUE(X.is_ok()) << X.status().to_string();
  if (X.is_ok()) r.X = *X;
  return r;
}

// Mean and largest distance of points to a surface (through the hierarchy, whose answers the
// closest-point tests check against brute force).
std::pair<double, double> surface_distance(const Eigen::MatrixX3d& X, const TriangleBvh& bvh) {
  double sum = 0, worst = 0;
  for (Eigen::Index v = 0; v < X.rows(); ++v) {
    const double d = std::sqrt(bvh.closest(X.row(v).transpose()).distance2);
    sum += d, worst = std::max(worst, d);
  }
  return {sum / X.rows(), worst};
}

// Registering to a rigidly moved copy of itself (pairs i -> i) recovers the motion to 1e-6 of
// the diagonal with every regularizer, through the default kind of schedule (stiff to loose,
// down to 1e-9); the rotation-invariant ones (arap, tikhonov_previous) also at a fixed weight of
// 1, where the others stay biased toward the rest pose's position or differential coordinates.
TEST(Registration, RigidCopyIsRecoveredByEveryRegularizer) {
  const TriangleMesh m = lumpy(2);
  const double diag = bounding_box(m.V).diagonal();
  TriangleMesh target = m;
  target.V = transform(m.V, rotation(40, Eigen::Vector3d(1, 2, 0.5)),
                       Eigen::Vector3d(0.3, -0.2, 0.5) * diag);
  for (const auto& [name, reg] : kRegularizers) {
    RegistrationOptions o = fixed_weight(Match::Pairs, reg, 1);
    o.stiffness_final = 1e-9;
    o.stages = 6;
    o.stage_iterations = 8;
    const Fit scheduled = run(m, target, o, o.stages * o.stage_iterations);
    EXPECT_LT(max_row_distance(scheduled.X, target.V), 1e-6 * diag) << name << " scheduled";
    const Fit fixed = run(m, target, fixed_weight(Match::Pairs, reg, 1), 60);
    const double error = max_row_distance(fixed.X, target.V) / diag;
    if (reg == Reg::Arap || reg == Reg::TikhonovPrevious) {
      EXPECT_LT(error, 1e-6) << name << " at weight 1";
    } else {
      EXPECT_GT(error, 1e-3) << name << " at weight 1 (biased toward the rest pose)";
    }
  }
}

// A small rigid motion and closest points on the copy (not the vertex pairs): with every
// regularizer and a schedule from 1 down to 1e-4 the fit lands on the surface (every vertex
// within 1e-4 of the diagonal; arap, which a rigid motion costs nothing, within 1e-5).
TEST(Registration, ClosestPointsFitARigidlyMovedCopy) {
  const TriangleMesh m = lumpy(2);
  const double diag = bounding_box(m.V).diagonal();
  TriangleMesh target = m;
  target.V = transform(m.V, rotation(6, Eigen::Vector3d(0.3, 1, 0.2)),
                       Eigen::Vector3d(0.02, 0.01, -0.015) * diag);
  auto bvh = TriangleBvh::build(target);
  ASSERT_TRUE(bvh.is_ok());
  const auto [mean0, worst0] = surface_distance(m.V, *bvh);
  for (const auto& [name, reg] : kRegularizers) {
    RegistrationOptions o;  // closest points, 5 stages of 4, rejection on
    o.regularizer = reg;
    o.stiffness_final = 1e-4;
    const Fit r = run(m, target, o, 60);
    const auto [mean, worst] = surface_distance(r.X, *bvh);
    std::printf(
        "rigid copy, closest points, %s: mean distance %.2e -> %.2e, max %.2e -> %.2e "
        "(x diag)\n",
        name.c_str(), mean0 / diag, mean / diag, worst0 / diag, worst / diag);
    EXPECT_LT(worst, (reg == Reg::Arap ? 1e-5 : 1e-4) * diag) << name;
  }
}

// Exact pairs with Tikhonov: the closed forms. To the initial positions at weight w, one outer
// iteration gives x = (w x0 + c) / (w + 1); to the previous positions, k iterations give
// x_k = c + (w / (1 + w))^k (x0 - c); with markers only, the marked vertices take
// (w x0 + mu c) / (w + mu) and the others stay.
TEST(Registration, TikhonovWithExactPairsMeetsTheClosedForm) {
  const TriangleMesh m = lumpy(1);
  TriangleMesh target = m;
  target.V = warp(m.V);
  const double w = 0.7;
  const Fit initial = run(m, target, fixed_weight(Match::Pairs, Reg::TikhonovInitial, w), 1);
  EXPECT_LT(max_row_distance(initial.X, (w * m.V + target.V) / (w + 1)), 1e-12);
  const Fit previous = run(m, target, fixed_weight(Match::Pairs, Reg::TikhonovPrevious, w), 5);
  EXPECT_LT(max_row_distance(previous.X, target.V + std::pow(w / (1 + w), 5) * (m.V - target.V)),
            1e-12);

  const Registration::Markers markers = {{0, 5}, {7, 7}, {20, 3}};
  RegistrationOptions o = fixed_weight(Match::Markers, Reg::TikhonovInitial, w);
  o.marker_weight = 2.5;
  const Fit marked = run(m, target, o, 1, &markers);
  Eigen::MatrixX3d expected = m.V;
  for (const auto& [i, j] : markers)
    expected.row(i) = (w * m.V.row(i) + 2.5 * target.V.row(j)) / (w + 2.5);
  EXPECT_LT(max_row_distance(marked.X, expected), 1e-12);
}

// At a fixed weight, with closest points and no rejection, the reported total never increases
// over outer iterations, for every regularizer (each step minimizes one energy in the
// correspondences, the rotations and the positions in turn); with tikhonov_previous every
// vertex's distance to the target surface also shrinks, so the mean does. The target has
// another vertex count.
TEST(Registration, TotalNeverIncreasesAtAFixedWeight) {
  const TriangleMesh m = lumpy(2);
  const double diag = bounding_box(m.V).diagonal();
  TriangleMesh target = lumpy(3);
  target.V = transform(warp(target.V), rotation(15, Eigen::Vector3d(0, 1, 1)),
                       Eigen::Vector3d(0.05, 0, 0.03) * diag);
  auto bvh = TriangleBvh::build(target);
  ASSERT_TRUE(bvh.is_ok());
  for (const auto& [name, reg] : kRegularizers) {
    const auto o = fixed_weight(Match::Closest, reg, 0.5);
    auto registration = Registration::precompute(m, target, nullptr, o);
    ASSERT_TRUE(registration.is_ok()) << registration.status().to_string();
    RegistrationState st = registration->make_state();
    Eigen::MatrixX3d X = m.V;
    double previous_total = std::numeric_limits<double>::infinity();
    double previous_distance = surface_distance(X, *bvh).first;
    for (int k = 0; k < 25; ++k) {
      auto s = registration->step(X, st);
      ASSERT_TRUE(s.is_ok()) << s.status().to_string();
      EXPECT_LE(s->total, previous_total * (1 + 1e-12)) << name << " iteration " << k;
      previous_total = s->total;
      const double distance = surface_distance(X, *bvh).first;
      if (reg == Reg::TikhonovPrevious) {
        EXPECT_LE(distance, previous_distance * (1 + 1e-12)) << name << " iteration " << k;
      }
      previous_distance = distance;
    }
    std::printf("%s at weight 0.5: total %.3e after 25 iterations, mean distance %.3e x diag\n",
                name.c_str(), previous_total, previous_distance / diag);
    EXPECT_EQ(st.history.size(), 25u);
  }
}

// One 1-to-4 midpoint split: every edge gets its midpoint, every triangle four.
TriangleMesh midpoint_split(const TriangleMesh& m) {
  TriangleMesh out;
  std::map<std::pair<int, int>, int> mid;
  std::vector<Eigen::RowVector3d> V;
  for (Eigen::Index v = 0; v < m.V.rows(); ++v) V.push_back(m.V.row(v));
  auto midpoint = [&](int a, int b) {
    const auto key = std::make_pair(std::min(a, b), std::max(a, b));
    auto it = mid.find(key);
    if (it != mid.end()) return it->second;
    V.push_back((m.V.row(a) + m.V.row(b)) / 2);
    return mid[key] = static_cast<int>(V.size()) - 1;
  };
  std::vector<Eigen::RowVector3i> F;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const int a = m.F(f, 0), b = m.F(f, 1), c = m.F(f, 2);
    const int ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
    F.push_back({a, ab, ca});
    F.push_back({ab, b, bc});
    F.push_back({ca, bc, c});
    F.push_back({ab, bc, ca});
  }
  out.V.resize(static_cast<Eigen::Index>(V.size()), 3);
  for (std::size_t k = 0; k < V.size(); ++k) out.V.row(static_cast<Eigen::Index>(k)) = V[k];
  out.F.resize(static_cast<Eigen::Index>(F.size()), 3);
  for (std::size_t k = 0; k < F.size(); ++k) out.F.row(static_cast<Eigen::Index>(k)) = F[k];
  return out;
}

// A held-out pair of different meshes: the knight (shared mesh, 502 vertices) and its last
// knight-dance pose (the project's surface ARAP), split 1-to-4 and smoothed by two umbrella
// steps, so that the target has another vertex count and no vertex of the knight on it. The
// registration (closest points, arap, the default schedule and rejection) brings the mean
// distance to the target surface down to under a fifth of where it started and the knight's
// vertices toward where the dance moved them (measured: 3.4e-2 -> 1.4e-3 of the diagonal, and
// 9.3e-2 -> 6.5e-2 to the danced vertices; 3.2e-2 with 51 markers). Reports both distances.
TEST(Registration, KnightToItsDancedSmoothedPose) {
  DEFORM_REQUIRE_SHARED("scenarios/knight-dance.json");
  const Replay rep = replay_scenario("scenarios/knight-dance.json", "arap", {}, 20, 1e-6);
  ASSERT_TRUE(rep.error.empty()) << rep.error;
  const TriangleMesh& knight = rep.mesh;
  const double diag = bounding_box(knight.V).diagonal();
  TriangleMesh danced = knight;
  danced.V = rep.X;
  TriangleMesh target = midpoint_split(danced);
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<Eigen::RowVector3d> sum(static_cast<std::size_t>(target.V.rows()),
                                        Eigen::RowVector3d::Zero());
    std::vector<int> count(sum.size(), 0);
    for (Eigen::Index f = 0; f < target.F.rows(); ++f)
      for (int k = 0; k < 3; ++k) {
        const int a = target.F(f, k), b = target.F(f, (k + 1) % 3);
        sum[a] += target.V.row(b), ++count[a];
        sum[b] += target.V.row(a), ++count[b];
      }
    Eigen::MatrixX3d next = target.V;
    for (Eigen::Index v = 0; v < target.V.rows(); ++v)
      next.row(v) = 0.5 * target.V.row(v) + 0.5 * sum[v] / count[v];
    target.V = next;
  }
  auto bvh = TriangleBvh::build(target);
  ASSERT_TRUE(bvh.is_ok());
  const Fit r = run(knight, target, RegistrationOptions{}, 30);
  const double before = surface_distance(knight.V, *bvh).first / diag;
  const double after = surface_distance(r.X, *bvh).first / diag;
  const double moved_before = (knight.V - rep.X).rowwise().norm().mean() / diag;
  const double moved_after = (r.X - rep.X).rowwise().norm().mean() / diag;
  std::printf(
      "knight -> danced, split (%d vertices) and smoothed: mean distance to the target "
      "%.2e -> %.2e x diag; mean distance to the danced vertices %.2e -> %.2e; %.2f "
      "ms per outer iteration\n",
      target.vertex_count(), before, after, moved_before, moved_after,
      r.steps.empty() ? 0.0 : r.steps.back().ms);
  EXPECT_LT(after, before / 5);
  EXPECT_LT(moved_after, moved_before);

  // With every 10th knight vertex marked to its own (split and smoothed) copy in the target
  // (the split keeps the original vertices first), the fit follows the dance more closely.
  Registration::Markers markers;
  for (int v = 0; v < knight.vertex_count(); v += 10) markers.emplace_back(v, v);
  const Fit marked = run(knight, target, RegistrationOptions{}, 30, &markers);
  const double marked_after = surface_distance(marked.X, *bvh).first / diag;
  const double marked_moved = (marked.X - rep.X).rowwise().norm().mean() / diag;
  std::printf(
      "with %zu markers: mean distance to the target %.2e, to the danced vertices %.2e "
      "x diag\n",
      markers.size(), marked_after, marked_moved);
  EXPECT_LT(marked_after, before / 5);
  EXPECT_LT(marked_moved, moved_after);
}

// The parallel loops (closest points, rotations, the energy in blocks) give the same
// positions and energies with two threads as with one, bit for bit (10242 vertices: enough
// blocks to use the pool).
TEST(Registration, ThreadsGiveTheSameResult) {
  const TriangleMesh m = lumpy(5);
  TriangleMesh target = lumpy(4);
  target.V = warp(target.V);
  RegistrationOptions o;
  o.stages = 2;
  o.stage_iterations = 2;
  auto reg = Registration::precompute(m, target, nullptr, o);
  ASSERT_TRUE(reg.is_ok()) << reg.status().to_string();
  WorkerPool pool(2);
  RegistrationState one = reg->make_state(), two = reg->make_state();
  Eigen::MatrixX3d X1 = m.V, X2 = m.V;
  for (int k = 0; k < 4; ++k) {
    auto a = reg->step(X1, one), b = reg->step(X2, two, &pool);
    ASSERT_TRUE(a.is_ok() && b.is_ok());
    EXPECT_EQ(a->total, b->total) << "iteration " << k;
    EXPECT_EQ(a->rejected, b->rejected) << "iteration " << k;
    EXPECT_EQ((X1 - X2).cwiseAbs().maxCoeff(), 0) << "iteration " << k;
  }
}

// Point to plane converges on a translated copy too (the plane distance is what it fits).
TEST(Registration, PointToPlaneFitsATranslatedCopy) {
  const TriangleMesh m = lumpy(2);
  const double diag = bounding_box(m.V).diagonal();
  TriangleMesh target = m;
  target.V.rowwise() += Eigen::RowVector3d(0.02, -0.01, 0.01) * diag;
  auto bvh = TriangleBvh::build(target);
  ASSERT_TRUE(bvh.is_ok());
  RegistrationOptions o;
  o.point_to_plane = true;
  o.stiffness_final = 1e-4;
  const Fit r = run(m, target, o, 40);
  const double after = surface_distance(r.X, *bvh).first / diag;
  EXPECT_LT(after, 1e-4);
  EXPECT_LT(r.steps.back().total, r.steps.front().total);
}

// The registry entry: its spec, refusals, and one solve per outer iteration.
TEST(Registration, MethodSpecAndModel) {
  const MethodSpec spec = register_spec();
  EXPECT_EQ(spec.name, "register");
  EXPECT_EQ(spec.drives, std::vector<std::string>{"parameter"});
  EXPECT_EQ(spec.inputs, std::vector<std::string>{"target"});
  EXPECT_EQ(spec.optional_inputs, std::vector<std::string>{"markers"});
  const TriangleMesh m = lumpy(1);
  TriangleMesh target = m;
  target.V = warp(m.V);
  auto prepare = [&](const MethodOptions& options, const ModelInputs& inputs) {
    auto r = OptionReader::create(spec, options);
    EXPECT_TRUE(r.is_ok()) << r.status().to_string();
    return spec.prepare(spec, *r, Mesh{m}, options, inputs);
  };
  EXPECT_EQ(prepare({}, ModelInputs{}).status().code(), ErrorCode::InvalidArgument);
  const TriangleMesh other = icosphere(2);
  ModelInputs bad;
  bad.target = &other;
  EXPECT_EQ(prepare({{"matching", "pairs"}}, bad).status().code(), ErrorCode::InvalidArgument);
  const std::vector<std::pair<int, int>> out_of_range = {{0, 100000}};
  bad.markers = &out_of_range;
  EXPECT_EQ(prepare({}, bad).status().code(), ErrorCode::InvalidArgument);
  ModelInputs no_markers;
  no_markers.target = &target;
  EXPECT_EQ(prepare({{"matching", "markers"}}, no_markers).status().code(),
            ErrorCode::InvalidArgument);
  EXPECT_EQ(prepare({{"stiffness", "0"}}, no_markers).status().code(), ErrorCode::InvalidArgument);

  ModelInputs in;
  in.target = &target;
  auto model = prepare({{"regularizer", "tikhonov_previous"},
                        {"matching", "pairs"},
                        {"stages", "1"},
                        {"stiffness", "1"}},
                       in);
  ASSERT_TRUE(model.is_ok()) << model.status().to_string();
  EXPECT_EQ((*model)->factorize({3}).status().code(), ErrorCode::InvalidArgument);
  auto deformer = (*model)->factorize({});
  ASSERT_TRUE(deformer.is_ok());
  auto state = (*deformer)->make_state();
  Eigen::MatrixX3d X = m.V, none(0, 3);
  SolveOptions so;
  EXPECT_EQ((*deformer)->solve(none, X, so, *state).status().code(), ErrorCode::InvalidArgument);
  so.drive.kind = Drive::Kind::Parameter;
  so.drive.parameter = 1.5;
  EXPECT_EQ((*deformer)->solve(none, X, so, *state).status().code(), ErrorCode::InvalidArgument);
  so.drive.parameter = 1;
  for (int frame = 1; frame <= 3; ++frame) {
    auto r = (*deformer)->solve(none, X, so, *state);
    ASSERT_TRUE(r.is_ok()) << r.status().to_string();
    EXPECT_EQ(r->iterations, 1);
    ASSERT_EQ(r->energies.size(), 4u);
    EXPECT_EQ(r->energies.back(), r->energy);
    EXPECT_EQ(registration_history(*state).size(), static_cast<std::size_t>(frame));
    // x_k = c + (1/2)^k (x0 - c) at weight 1.
    EXPECT_LT(max_row_distance(X, target.V + std::pow(0.5, frame) * (m.V - target.V)), 1e-12);
  }
  so.drive.parameter = 200;
  auto r = (*deformer)->solve(none, X, so, *state);
  ASSERT_TRUE(r.is_ok());
  EXPECT_TRUE(r->converged);
  EXPECT_EQ(r->stop_reason, StopReason::Converged);
  EXPECT_LT(r->iterations, 200);
}

}  // namespace
}  // namespace deform
