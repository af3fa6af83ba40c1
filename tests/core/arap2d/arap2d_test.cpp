#include "arap2d/arap2d.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "client/scenario.h"
#include "core/deform/deform_test_util.h"
#include "deform/groups.h"
#include "deform/methods.h"
#include "io/mesh_io.h"
#include "mesh/primitives.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using namespace deform::testing;

Result<SolveReport> solve(Rig& r, const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X) {
  return r.deformer->solve(targets, X, SolveOptions{}, *r.state);
}

// Twice the signed area of triangle f in the xy plane.
double signed_area2(const Eigen::MatrixX3d& X, const Eigen::Vector3i& f) {
  const Eigen::Vector2d a = X.row(f[0]).head<2>(), b = X.row(f[1]).head<2>(),
                        c = X.row(f[2]).head<2>();
  const Eigen::Vector2d u = b - a, w = c - a;
  return u.x() * w.y() - u.y() * w.x();
}

// How far triangle f of X is from a rotated and translated copy of its rest shape P:
// min over R, t of sum_k |x_k - R p_k - t|^2 (2-D Procrustes without scale), divided by the rest
// triangle's sum_k |p_k - centroid|^2.
double rigidity_error(const Eigen::MatrixX3d& P, const Eigen::MatrixX3d& X,
                      const Eigen::Vector3i& f) {
  Eigen::Vector2d cp = Eigen::Vector2d::Zero(), cx = Eigen::Vector2d::Zero();
  for (int k = 0; k < 3; ++k) cp += P.row(f[k]).head<2>(), cx += X.row(f[k]).head<2>();
  cp /= 3, cx /= 3;
  double pp = 0, xx = 0, a = 0, b = 0;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector2d p = P.row(f[k]).head<2>().transpose() - cp;
    const Eigen::Vector2d x = X.row(f[k]).head<2>().transpose() - cx;
    pp += p.squaredNorm(), xx += x.squaredNorm();
    a += p.dot(x), b += p.x() * x.y() - p.y() * x.x();
  }
  return std::max(0.0, pp + xx - 2 * std::hypot(a, b)) / pp;
}

// Every 7th vertex of a grid plus two corners: handles over the whole mesh.
std::vector<int> spread(int n) {
  std::vector<int> c;
  for (int v = 0; v < n; v += 7) c.push_back(v);
  if (c.back() != n - 1) c.push_back(n - 1);
  return c;
}

TriangleMesh jittered_planar_grid() {
  TriangleMesh m = grid(12, 9, 3.0, 2.0);
  std::mt19937 rng{0};
  std::uniform_real_distribution<double> u(-0.06, 0.06);
  for (Eigen::Index v = 0; v < m.V.rows(); ++v) m.V(v, 0) += u(rng), m.V(v, 1) += u(rng);
  m.V.col(2).setConstant(0.75);  // any plane z = const
  return m;
}

TEST(Arap2d, HandlesAtRestGiveTheRestMesh) {
  const TriangleMesh m = jittered_planar_grid();
  const std::vector<int> c = spread(m.vertex_count());
  Rig r = make_rig("arap2d", m, {}, c);
  ASSERT_TRUE(r.deformer);
  Eigen::MatrixX3d X = Eigen::MatrixX3d::Zero(m.vertex_count(), 3);
  auto rep = solve(r, rows(m.V, c), X);
  ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
  EXPECT_LT((X - m.V).cwiseAbs().maxCoeff(), 1e-12);
  ASSERT_EQ(rep->energies.size(), 2u);
  EXPECT_LT(rep->energies[0], 1e-25);
  EXPECT_LT(rep->energies[1], 1e-25);
  EXPECT_EQ(rep->stop_reason, StopReason::Direct);
}

// Handles (every constrained vertex) moved by one in-plane rigid motion move the shape by it.
void expect_rigid_motion_reproduced(const std::string& name, const TriangleMesh& m,
                                    const std::vector<int>& c, const MethodOptions& options = {}) {
  Rig r = make_rig("arap2d", m, options, c);
  ASSERT_TRUE(r.deformer) << name;
  const double diagonal = bounding_box(m.V).diagonal();
  std::mt19937 rng{1};
  std::uniform_real_distribution<double> angle(-170.0, 170.0),
      shift(-diagonal, diagonal);  // degrees
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::Matrix3d R = rotation(angle(rng), Eigen::Vector3d::UnitZ());
    const Eigen::MatrixX3d moved = transform(m.V, R, Eigen::Vector3d(shift(rng), shift(rng), 0.0));
    Eigen::MatrixX3d X = m.V;
    auto rep = solve(r, rows(moved, c), X);
    ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
    EXPECT_LT(max_row_distance(X, moved), 1e-10 * diagonal) << name << " trial " << trial;
    EXPECT_LT(rep->energies[0], 1e-20) << name;
    for (std::size_t k = 1; k < rep->energies.size(); ++k)
      EXPECT_LT(rep->energies[k], 1e-20) << name << " energy " << k;
  }
}

TEST(Arap2d, RigidMotionOfTheHandlesMovesTheShapeRigidly) {
  const TriangleMesh g = jittered_planar_grid();
  expect_rigid_motion_reproduced("grid", g, {0, g.vertex_count() - 1});
  expect_rigid_motion_reproduced("grid, spread", g, spread(g.vertex_count()));
  expect_rigid_motion_reproduced("grid, 5 refits", g, {0, g.vertex_count() - 1}, {{"refits", "5"}});
  for (const char* rel : {"meshes/woody-2d.obj", "meshes/alligator-2d.obj"}) {
    const std::string path = shared_path(rel);
    if (path.empty()) continue;
    auto mesh = read_mesh_file(path);
    ASSERT_TRUE(mesh.is_ok()) << mesh.status().to_string();
    const TriangleMesh& m = std::get<TriangleMesh>(*mesh);
    expect_rigid_motion_reproduced(rel, m, {0, m.vertex_count() / 2, m.vertex_count() - 1});
  }
}

// A uniform scaling of the handles: step 1 is invariant under similarities (E1 = 0), step 2
// restores the triangles' rest sizes, so it cannot follow (E2 > 0).
TEST(Arap2d, SimilarityIsExactInStepOneOnly) {
  const TriangleMesh m = jittered_planar_grid();
  const std::vector<int> c = {0, 12, m.vertex_count() - 13, m.vertex_count() - 1};  // corners
  Rig r = make_rig("arap2d", m, {}, c);
  ASSERT_TRUE(r.deformer);
  const Eigen::RowVector3d centre(1.5, 1.0, 0.0);
  Eigen::MatrixX3d scaled =
      ((m.V.rowwise() - centre) * 1.5 * rotation(23, Eigen::Vector3d::UnitZ()).transpose());
  scaled = scaled.rowwise() + centre;
  scaled.col(2).setConstant(0.75);
  Eigen::MatrixX3d X = m.V;
  auto rep = solve(r, rows(scaled, c), X);
  ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
  EXPECT_LT(rep->energies[0], 1e-20);
  EXPECT_GT(rep->energies[1], 1e-3);
  EXPECT_EQ(rep->energy, rep->energies[1]);
}

// Refits are ARAP's local/global iteration on step 2's energy: the fit minimizes E2 over the
// rotations for fixed positions, the solve over the positions for fixed rotations, so every
// refit's E2 is at most the one before; the first pass is the paper's result exactly.
TEST(Arap2d, RefitsLowerTheSecondStepsEnergyAtEveryPass) {
  const TriangleMesh m = jittered_planar_grid();
  const std::vector<int> c = {0, 12, m.vertex_count() - 13, m.vertex_count() - 1};  // corners
  Eigen::MatrixX3d targets = rows(m.V, c);
  // Bend: the right corners turned by 80 degrees about the grid's right edge's midpoint.
  const Eigen::Matrix3d R = rotation(80, Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d pivot(3.0, 1.0, 0.75);
  for (int k : {1, 3})
    targets.row(k) = (R * (targets.row(k).transpose() - pivot) + pivot).transpose();
  Rig paper = make_rig("arap2d", m, {}, c);
  Rig refit = make_rig("arap2d", m, {{"refits", "20"}}, c);
  ASSERT_TRUE(paper.deformer && refit.deformer);
  Eigen::MatrixX3d X = m.V, Y = m.V;
  auto a = solve(paper, targets, X);
  auto b = solve(refit, targets, Y);
  ASSERT_TRUE(a.is_ok() && b.is_ok());
  ASSERT_EQ(b->energies.size(), 22u);
  EXPECT_EQ(b->iterations, 21);
  EXPECT_EQ(b->energies[0], a->energies[0]);
  EXPECT_EQ(b->energies[1], a->energies[1]);
  for (std::size_t k = 2; k < b->energies.size(); ++k)
    EXPECT_LE(b->energies[k], b->energies[k - 1] * (1 + 1e-12)) << "refit " << k - 1;
  std::cout << "80-degree bend: E2 " << a->energy << " after the two steps, " << b->energy
            << " after 20 refits\n";
  EXPECT_LT(b->energy, 0.9 * a->energy);
  EXPECT_EQ(b->energy, b->energies.back());
  // The handles still meet their targets exactly.
  for (std::size_t k = 0; k < c.size(); ++k)
    EXPECT_EQ(Y.row(c[k]), targets.row(static_cast<Eigen::Index>(k)));
}

TEST(Arap2d, NonPlanarMeshIsRefused) {
  for (const TriangleMesh& m : {cube_surface(), [] {
                                  TriangleMesh g = grid(4, 4);
                                  g.V(7, 2) = 1e-6;  // one vertex off the plane
                                  return g;
                                }()}) {
    auto model = prepare_model("arap2d", m, {});
    ASSERT_FALSE(model.is_ok());
    EXPECT_EQ(model.status().code(), ErrorCode::InvalidArgument);
    EXPECT_NE(model.status().message().find("planar"), std::string::npos)
        << model.status().message();
  }
}

TEST(Arap2d, TargetOffThePlaneIsRefused) {
  const TriangleMesh m = jittered_planar_grid();
  const std::vector<int> c = spread(m.vertex_count());
  Rig r = make_rig("arap2d", m, {}, c);
  ASSERT_TRUE(r.deformer);
  Eigen::MatrixX3d targets = rows(m.V, c);
  targets(1, 2) += 0.1;
  Eigen::MatrixX3d X = m.V;
  auto rep = solve(r, targets, X);
  ASSERT_FALSE(rep.is_ok());
  EXPECT_EQ(rep.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(rep.status().message().find("vertex " + std::to_string(c[1])), std::string::npos)
      << rep.status().message();
}

// A piece with no constrained vertex follows the rest (free_components=follow, the default):
// a rigid motion of the other piece's handles moves both rigidly.
TEST(Arap2d, FreeComponentFollowsARigidMotion) {
  const TriangleMesh a = grid(4, 4);
  TriangleMesh m;
  m.V.resize(2 * a.V.rows(), 3);
  m.V << a.V, a.V.rowwise() + Eigen::RowVector3d(1.5, 0.2, 0.0);
  m.F.resize(2 * a.F.rows(), 3);
  m.F << a.F, a.F.array() + static_cast<int>(a.V.rows());
  const std::vector<int> c = {0, a.vertex_count() - 1};  // opposite corners of the first piece
  Rig r = make_rig("arap2d", m, {}, c);
  ASSERT_TRUE(r.deformer);
  const Eigen::MatrixX3d moved =
      transform(m.V, rotation(35, Eigen::Vector3d::UnitZ()), Eigen::Vector3d(0.3, -0.7, 0.0));
  Eigen::MatrixX3d X = m.V;
  auto rep = solve(r, rows(moved, c), X);
  ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
  EXPECT_LT(max_row_distance(X, moved), 1e-10);
}

TEST(Arap2d, OneConstrainedVertexPerComponentIsRefused) {
  const TriangleMesh m = jittered_planar_grid();
  auto model = prepare_model("arap2d", m, {});
  ASSERT_TRUE(model.is_ok());
  auto d = (*model)->factorize({5});
  ASSERT_FALSE(d.is_ok());
  EXPECT_EQ(d.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(d.status().message().find("at least 2"), std::string::npos) << d.status().message();
}

// Triangle-by-triangle comparison of arap2d (with `options`) and the plain (cotangent, hard)
// Laplacian over the scenario woody-2d-drag: flips over every frame, and at the last frame each
// triangle's distance to a rotated copy of its rest shape (rigidity_error), and where the
// triangles that arap2d leaves less rigid than the Laplacian lie.
struct WoodyFigures {
  int triangles = 0;
  int closer = 0;  // arap2d strictly closer than the Laplacian
  int ties = 0;    // equal (triangles whose three vertices are constrained: both exact)
  double mean = 0, lap_mean = 0, worst = 0, lap_worst = 0;
  int flips = 0, lap_flips = 0;  // triangle-frames turned over
  // The less rigid triangles (neither closer nor equal): with a vertex within 8 rings of the
  // hand, else within 8 rings of the feet, else elsewhere.
  int near_hand = 0, near_feet = 0, elsewhere = 0;
};

// Rings (edge hops) from the nearest vertex of `seeds` to every vertex.
std::vector<int> rings_from(const TriangleMesh& m, const std::vector<int>& seeds) {
  std::vector<std::vector<int>> adj(static_cast<std::size_t>(m.vertex_count()));
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    for (int a = 0; a < 3; ++a) {
      adj[m.F(f, a)].push_back(m.F(f, (a + 1) % 3));
      adj[m.F(f, (a + 1) % 3)].push_back(m.F(f, a));
    }
  std::vector<int> d(adj.size(), -1), queue = seeds;
  for (int v : seeds) d[v] = 0;
  for (std::size_t i = 0; i < queue.size(); ++i) {
    for (int u : adj[queue[i]]) {
      if (d[u] >= 0) continue;
      d[u] = d[queue[i]] + 1;
      queue.push_back(u);
    }
  }
  return d;
}

// `hand_turn_deg`: 0 replays the scenario as recorded (the hand only translated); otherwise the
// hand also turns about its rest centroid, by that angle at the last frame (linearly in the
// frame index), on top of the scenario's translation.
void replay_woody(const MethodOptions& options, WoodyFigures& w, double hand_turn_deg = 0) {
  DEFORM_REQUIRE_SHARED("scenarios/woody-2d-drag.json");
  auto sc = load_scenario(shared_path("scenarios/woody-2d-drag.json"));
  ASSERT_TRUE(sc.is_ok()) << sc.status().to_string();
  auto mesh = load_scenario_mesh(*sc);
  ASSERT_TRUE(mesh.is_ok()) << mesh.status().to_string();
  const TriangleMesh& m = std::get<TriangleMesh>(*mesh);
  auto groups = GroupSet::create(sc->groups, m.vertex_count());
  ASSERT_TRUE(groups.is_ok()) << groups.status().to_string();
  const int hand = groups->find("hand"), feet = groups->find("feet");
  ASSERT_TRUE(hand >= 0 && feet >= 0);
  const std::vector<int>& hand_vertices = groups->groups()[hand].vertices;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (int v : hand_vertices) c += m.V.row(v).transpose();
  c /= static_cast<double>(hand_vertices.size());
  Rig arap = make_rig("arap2d", m, options, groups->constrained());
  Rig lap = make_rig("laplacian", m, {}, groups->constrained());
  ASSERT_TRUE(arap.deformer && lap.deformer);
  Eigen::MatrixX3d targets = groups->rest_targets(m.V);
  Eigen::MatrixX3d X = m.V, Y = m.V;
  const int frames = static_cast<int>(sc->frames.size());
  for (int k = 0; k < frames; ++k) {
    ASSERT_TRUE(apply_frame(*sc, k, *groups, m.V, targets).is_ok());
    if (hand_turn_deg != 0) {
      // The scenario's hand map is a translation t (checked): x -> R (x - c) + c + t.
      const Eigen::Vector3d t =
          targets.row(groups->rows(hand)[0]).transpose() - m.V.row(hand_vertices[0]).transpose();
      for (std::size_t i = 0; i < hand_vertices.size(); ++i) {
        const Eigen::Vector3d moved =
            targets.row(groups->rows(hand)[i]).transpose() - m.V.row(hand_vertices[i]).transpose();
        ASSERT_LT((moved - t).norm(), 1e-9) << "frame " << k << ": the hand is not translated";
      }
      const double a = hand_turn_deg * M_PI / 180 * k / std::max(1, frames - 1);
      Affine A = Affine::Zero();
      A.leftCols<3>() = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      A.col(3) = c + t - A.leftCols<3>() * c;
      ASSERT_TRUE(groups->set_affine(hand, A, m.V, targets).is_ok());
    }
    auto rep = solve(arap, targets, X);
    ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
    ASSERT_TRUE(solve(lap, targets, Y).is_ok());
    for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
      const double rest = signed_area2(m.V, m.F.row(f));
      w.flips += signed_area2(X, m.F.row(f)) * rest <= 0;
      w.lap_flips += signed_area2(Y, m.F.row(f)) * rest <= 0;
    }
  }
  const std::vector<int> from_hand = rings_from(m, hand_vertices);
  const std::vector<int> from_feet = rings_from(m, groups->groups()[feet].vertices);
  auto within = [&m](const std::vector<int>& d, Eigen::Index f) {
    for (int a = 0; a < 3; ++a)
      if (d[m.F(f, a)] >= 0 && d[m.F(f, a)] <= 8) return true;
    return false;
  };
  w.triangles = static_cast<int>(m.F.rows());
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const double e = rigidity_error(m.V, X, m.F.row(f));
    const double el = rigidity_error(m.V, Y, m.F.row(f));
    w.closer += e < el;
    w.ties += e == el;
    if (e > el) {
      if (within(from_hand, f)) {
        ++w.near_hand;
      } else if (within(from_feet, f)) {
        ++w.near_feet;
      } else {
        ++w.elsewhere;
      }
    }
    w.mean += e / w.triangles, w.lap_mean += el / w.triangles;
    w.worst = std::max(w.worst, e), w.lap_worst = std::max(w.lap_worst, el);
  }
  std::cout << "woody-2d-drag, last frame, refits "
            << (options.empty() ? "0" : options.at("refits")) << ", hand turned " << hand_turn_deg
            << " deg: arap2d closer to a rotation than laplacian on " << w.closer << " of "
            << w.triangles << " triangles (" << w.ties << " equal; of the less rigid, "
            << w.near_hand << " within 8 rings of the hand, " << w.near_feet << " of the feet, "
            << w.elsewhere << " elsewhere); mean error " << w.mean << " vs " << w.lap_mean
            << ", max " << w.worst << " vs " << w.lap_worst << "; flipped triangle-frames "
            << w.flips << " vs " << w.lap_flips << "\n";
}

// arap2d flips no triangle in any frame, and at the last frame its triangles are closer to
// rotated copies of their rest shapes: on average, at the worst triangle, and for most
// triangles. Not for every one: the hand is only translated and the feet are fixed, so both
// keep their rest orientation, which the Laplacian (details never rotate) matches almost exactly
// next to them, while arap2d rotates the arm and legs and the triangles between those and the
// hard-constrained, unrotated vertices shear (measured: 957 of 1267 closer, 40 equal; the worst
// of the others, next to hand vertex 42, 0.49 against 0.004). The minimum of the rigidity energy
// itself (100 refits: ARAP's local/global iteration converged) does not change that: it is
// closer on more triangles and on average, and concentrates the shear at the wrist and the
// shoulder. Of the 270 less rigid triangles, 114 lie within 8 rings of the hand, 132 of the feet.
TEST(Arap2d, WoodyDragStaysRigidAndUnflipped) {
  WoodyFigures paper, converged;
  replay_woody({}, paper);
  if (::testing::Test::IsSkipped() || HasFatalFailure()) return;
  replay_woody({{"refits", "100"}}, converged);
  if (HasFatalFailure()) return;
  EXPECT_EQ(paper.flips, 0);
  EXPECT_LT(paper.mean, paper.lap_mean);
  EXPECT_LT(paper.worst, paper.lap_worst);
  EXPECT_GT(2 * paper.closer, paper.triangles);
  EXPECT_EQ(converged.flips, 0);
  EXPECT_LT(converged.mean, paper.mean);
  EXPECT_GT(converged.closer, paper.closer);
}

// The same drag with the hand turning as it rises (45 degrees at the last frame, about its own
// centroid), as a hand held by a raised arm would: arap2d is closer to rigid than the Laplacian
// on more triangles than with the hand only translated, and most of those it still leaves less
// rigid are next to the fixed feet, which arap2d's leaning legs shear and the Laplacian keeps
// almost exactly at rest (measured: 994 of 1267 closer, 40 equal; of the 233 others 51 within 8
// rings of the hand, 179 of the feet, 3 elsewhere). So no turn of the hand gives "every triangle
// closer" on this scenario: the fixed feet would have to turn too.
TEST(Arap2d, WoodyDragWithATurningHandLeavesOnlyTheConstrainedNeighbourhoodsLessRigid) {
  WoodyFigures still, turned;
  replay_woody({}, still);
  if (::testing::Test::IsSkipped() || HasFatalFailure()) return;
  replay_woody({}, turned, 45);
  if (HasFatalFailure()) return;
  EXPECT_EQ(turned.flips, 0);
  EXPECT_LT(turned.mean, turned.lap_mean);
  EXPECT_LT(turned.worst, turned.lap_worst);
  EXPECT_GT(turned.closer, still.closer);
  EXPECT_LT(turned.near_hand, still.near_hand);
  const int less_rigid = turned.triangles - turned.closer - turned.ties;
  EXPECT_LT(20 * turned.elsewhere, less_rigid)
      << "more than 5% of the less rigid triangles lie away from the hand and the feet";
}

}  // namespace
}  // namespace deform
