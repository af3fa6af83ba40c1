#include "deform/arap_elements.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <random>

#include "core/deform/deform_test_util.h"
#include "core/deform/scenario_replay.h"
#include "deform/rotation_fit.h"
#include "laplacian/tet_laplacian.h"
#include "mesh/primitives.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using namespace deform::testing;

// A 3x3x3 tet box with its interior vertices jittered (obtuse dihedral angles; seeded).
TetMesh jittered_box(unsigned seed) {
  TetMesh m = tet_box(3, 3, 3, 1.0, 1.2, 0.9);
  std::mt19937 rng{seed};
  std::uniform_real_distribution<double> u(-0.07, 0.07);
  const Eigen::RowVector3d hi(1.0, 1.2, 0.9);
  for (int v = 0; v < m.vertex_count(); ++v) {
    const Eigen::RowVector3d p = m.V.row(v);
    if ((p.array() > 1e-9).all() && (p.array() < hi.array() - 1e-9).all())
      m.V.row(v) += Eigen::RowVector3d(u(rng), u(rng), u(rng));
  }
  return m;
}

std::vector<int> box_constraints(const TetMesh& m) {
  std::vector<int> c;
  for (int v = 0; v < m.vertex_count(); ++v)
    if (m.V(v, 0) < 1e-9 || m.V(v, 0) > 1 - 1e-9) c.push_back(v);
  return c;
}

// The element ARAP of a tet mesh (the "arap" method's default on volumes).
Rig make_tet_rig(const TetMesh& m, const std::vector<int>& c, const MethodOptions& o = {}) {
  return make_rig("arap", m, o, c);
}

Result<SolveReport> run(Rig& r, const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                        int iterations, double tolerance = 0) {
  SolveOptions o;
  o.max_iterations = iterations;
  o.tolerance = tolerance;
  return r.deformer->solve(targets, X, o, *r.state);
}

// Brute force from the definition in arap_elements.h, rotations by SVD.
double brute_force_tet_energy(const TetMesh& m, const Eigen::MatrixX3d& X) {
  const auto W = *tet_cotan_weights(m.V, m.T);
  double e = 0, norm = 0;
  for (int t = 0; t < m.tet_count(); ++t) {
    Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
    for (int k = 0; k < 6; ++k) {
      const int a = m.T(t, kTetEdges[k][0]), b = m.T(t, kTetEdges[k][1]);
      S += W(t, k) * (X.row(a) - X.row(b)).transpose() * (m.V.row(a) - m.V.row(b));
    }
    const Eigen::Matrix3d R = fit_rotation_svd(S);
    for (int k = 0; k < 6; ++k) {
      const int a = m.T(t, kTetEdges[k][0]), b = m.T(t, kTetEdges[k][1]);
      const Eigen::Vector3d d = (X.row(a) - X.row(b)).transpose(),
                            p = (m.V.row(a) - m.V.row(b)).transpose();
      e += W(t, k) * (d - R * p).squaredNorm();
      norm += W(t, k) * p.squaredNorm();
    }
  }
  return e / norm;
}

TEST(ArapElements, TetEdgeCovarianceIsVolumeTimesIdentity) {
  // sum_e w_e e e^T = V I for any tet (the identity that makes the per-tet energy PSD with
  // negative weights, and a rigid motion its minimizer).
  std::mt19937 rng{21};
  int negative = 0;
  for (int t = 0; t < 500; ++t) {
    const TetMesh tet = testing::random_tet(rng);
    const Eigen::MatrixX3d& V = tet.V;
    const Eigen::MatrixX4i& T = tet.T;
    const auto W = tet_cotan_weights(V, T);
    ASSERT_TRUE(W.is_ok());
    const double vol = std::abs(*tet_volumes(V, T).value().data());
    Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
    for (int k = 0; k < 6; ++k) {
      const Eigen::Vector3d e = (V.row(kTetEdges[k][0]) - V.row(kTetEdges[k][1])).transpose();
      S += (*W)(0, k) * e * e.transpose();
      negative += (*W)(0, k) < 0;
    }
    EXPECT_LT((S - vol * Eigen::Matrix3d::Identity()).norm(), 1e-12 * std::max(1.0, S.norm()))
        << "seed 21, tet " << t;
  }
  EXPECT_GT(negative, 0);
}

TEST(ArapElements, TetMeshesTakeEveryOptionDefaultAndRefuseTriangleEnergies) {
  // The server fills in every option's default (energy=auto) before preparing a model: that
  // must work for tetrahedral meshes; an explicit triangle energy must not.
  const TetMesh m = jittered_box(0);
  MethodOptions defaults;
  auto spec = find_method("arap");
  ASSERT_TRUE(spec.is_ok());
  for (const auto& opt : (*spec)->options) defaults[opt.name] = opt.default_value;
  EXPECT_EQ(defaults.at("energy"), "auto");
  EXPECT_TRUE(prepare_model("arap", Mesh{m}, defaults).is_ok());
  for (const char* energy : {"spokes_and_rims", "spokes"}) {
    const auto bad = prepare_model("arap", Mesh{m}, {{"energy", energy}});
    ASSERT_FALSE(bad.is_ok());
    EXPECT_EQ(bad.status().code(), ErrorCode::InvalidArgument);
    EXPECT_NE(bad.status().message().find("tetrahedral meshes use 'elements'"), std::string::npos)
        << bad.status().message();
  }
}

TEST(ArapElements, TetHandlesAtRestAndTranslatedHandles) {
  for (unsigned seed = 0; seed < 3; ++seed) {
    const TetMesh m = jittered_box(seed);
    const std::vector<int> c = box_constraints(m);
    Rig r = make_tet_rig(m, c);
    ASSERT_TRUE(r.deformer);
    Eigen::MatrixX3d X = m.V;
    auto rep = run(r, rows(m.V, c), X, 5, 1e-4);
    ASSERT_TRUE(rep.is_ok());
    EXPECT_LT(max_row_distance(X, m.V), 1e-10) << "seed " << seed;
    EXPECT_LT(std::abs(rep->energy), 1e-12);
    EXPECT_TRUE(rep->converged);
    Rig s = make_tet_rig(m, c);
    const Eigen::MatrixX3d moved =
        transform(m.V, Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.5, -2, 1));
    Eigen::MatrixX3d Y = m.V;
    ASSERT_TRUE(run(s, rows(moved, c), Y, 1).is_ok());
    EXPECT_LT(max_row_distance(Y, moved), 1e-10) << "seed " << seed;
  }
}

TEST(ArapElements, TetRigidMotionMonotoneEnergyAndExactHandles) {
  std::mt19937 rng{5};
  std::normal_distribution<double> g;
  for (unsigned seed = 0; seed < 3; ++seed) {
    const TetMesh m = jittered_box(seed);
    const std::vector<int> c = box_constraints(m);
    // Rigid: warm start from a perturbed rigid pose, no energy test (see arap_test.cpp).
    const Eigen::MatrixX3d rigid = transform(
        m.V, rotation(35 + 10 * seed, Eigen::Vector3d(1, -1, 2)), Eigen::Vector3d(1, 2, 3));
    Rig r = make_tet_rig(m, c);
    Eigen::MatrixX3d X = rigid;
    for (Eigen::Index k = 0; k < X.size(); ++k) X.data()[k] += 0.005 * g(rng);
    auto rep = run(r, rows(rigid, c), X, 300);
    ASSERT_TRUE(rep.is_ok());
    EXPECT_LT(max_row_distance(X, rigid), 1e-9) << "seed " << seed;
    // A real deformation: bend one end up and twist it.
    Rig b = make_tet_rig(m, c);
    Eigen::MatrixX3d targets = rows(m.V, c);
    const Eigen::Matrix3d Q = rotation(40, Eigen::Vector3d(1, 0, 0));
    for (Eigen::Index k = 0; k < targets.rows(); ++k)
      if (targets(k, 0) > 0.5)
        targets.row(k) =
            (Q * targets.row(k).transpose()).transpose() + Eigen::RowVector3d(0, 0, 0.4);
    Eigen::MatrixX3d Y = m.V;
    auto bent = run(b, targets, Y, 40);
    ASSERT_TRUE(bent.is_ok());
    for (std::size_t k = 1; k < bent->energies.size(); ++k)
      EXPECT_LE(bent->energies[k], bent->energies[k - 1] * (1 + 1e-12) + 1e-15)
          << "seed " << seed << " iteration " << k + 1;
    EXPECT_EQ(rows(Y, c), targets);
    EXPECT_NEAR(bent->energy, brute_force_tet_energy(m, Y), 1e-10 * std::max(1.0, bent->energy))
        << "seed " << seed;
    EXPECT_GT(bent->energy, 1e-4);
  }
}

TEST(ArapElements, TriangleElementsRestRigidAndMonotone) {
  for (const auto* a : good_meshes()) {
    const std::vector<int> c = spread_constraints(a->mesh, 5, 7);
    Rig r = make_rig("arap", a->mesh, {{"energy", "elements"}}, c);
    ASSERT_TRUE(r.deformer) << a->name;
    Eigen::MatrixX3d X = a->mesh.V;
    SolveOptions o;
    o.max_iterations = 3;
    auto rep = r.deformer->solve(rows(a->mesh.V, c), X, o, *r.state);
    ASSERT_TRUE(rep.is_ok());
    EXPECT_LT(max_row_distance(X, a->mesh.V), 1e-10) << a->name;
    const Eigen::MatrixX3d rigid =
        transform(a->mesh.V, rotation(45, Eigen::Vector3d(0.3, 1, 0.2)), Eigen::Vector3d(-1, 0, 2));
    Rig s = make_rig("arap", a->mesh, {{"energy", "elements"}}, c);
    Eigen::MatrixX3d Y = rigid;
    o.max_iterations = 2;
    o.tolerance = 0;
    ASSERT_TRUE(s.deformer->solve(rows(rigid, c), Y, o, *s.state).is_ok());
    EXPECT_LT(max_row_distance(Y, rigid), 1e-10 * bounding_box(a->mesh.V).diagonal())
        << a->name << ": rigid pose moved";
    Eigen::MatrixX3d targets = rows(a->mesh.V, c);
    targets.col(1) *= 1.5;
    Eigen::MatrixX3d Z = a->mesh.V;
    o.max_iterations = 30;
    auto def = s.deformer->solve(targets, Z, o, *s.state);
    ASSERT_TRUE(def.is_ok());
    for (std::size_t k = 1; k < def->energies.size(); ++k)
      EXPECT_LE(def->energies[k], def->energies[k - 1] * (1 + 1e-12) + 1e-15) << a->name;
  }
}

TEST(ArapElements, RefusesDegenerateTetsAndUnconstrainedComponents) {
  TetMesh m = tet_box(2, 1, 1);
  const auto model = prepare_model("arap", Mesh{m}, {});
  ASSERT_TRUE(model.is_ok());
  EXPECT_EQ((*model)->factorize({}).status().code(), ErrorCode::InvalidArgument);
  m.V.row(m.T(0, 1)) = m.V.row(m.T(0, 0));
  const auto bad = prepare_model("arap", Mesh{m}, {});
  EXPECT_EQ(bad.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(bad.status().message().find("tetrahedron"), std::string::npos)
      << bad.status().message();
}

TEST(ArapElements, BunnyTetPushScenario) {
  DEFORM_REQUIRE_SHARED("scenarios/bunny-tet-push.json");
  auto sc = load_scenario(shared_path("scenarios/bunny-tet-push.json"));
  ASSERT_TRUE(sc.is_ok()) << sc.status().to_string();
  auto mesh = load_scenario_mesh(*sc);
  ASSERT_TRUE(mesh.is_ok()) << mesh.status().to_string();
  const TetMesh& m = std::get<TetMesh>(*mesh);
  auto groups = GroupSet::create(sc->groups, m.vertex_count());
  ASSERT_TRUE(groups.is_ok());
  auto model = prepare_model("arap", *mesh, {});
  ASSERT_TRUE(model.is_ok()) << model.status().to_string();
  auto d = (*model)->factorize(groups->constrained());
  ASSERT_TRUE(d.is_ok()) << d.status().to_string();
  auto st = (*d)->make_state();
  Eigen::MatrixX3d targets = groups->rest_targets(m.V), X = m.V;
  SolveOptions o;
  o.max_iterations = 10;
  double last = 0;
  for (int k = 0; k < static_cast<int>(sc->frames.size()); ++k) {
    ASSERT_TRUE(apply_frame(*sc, k, *groups, m.V, targets).is_ok());
    auto rep = (*d)->solve(targets, X, o, *st);
    ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
    last = rep->energy;
  }
  EXPECT_EQ(rows(X, groups->constrained()), targets);
  EXPECT_GT(last, 0);
  EXPECT_LT(last, 0.2);
  // No tet inverted by a moderate push.
  int inverted = 0;
  for (int t = 0; t < m.tet_count(); ++t) {
    const Eigen::RowVector3d a = X.row(m.T(t, 0));
    const Eigen::Vector3d e1 = (X.row(m.T(t, 1)) - a).transpose(),
                          e2 = (X.row(m.T(t, 2)) - a).transpose(),
                          e3 = (X.row(m.T(t, 3)) - a).transpose();
    const Eigen::Vector3d r1 = (m.V.row(m.T(t, 1)) - m.V.row(m.T(t, 0))).transpose(),
                          r2 = (m.V.row(m.T(t, 2)) - m.V.row(m.T(t, 0))).transpose(),
                          r3 = (m.V.row(m.T(t, 3)) - m.V.row(m.T(t, 0))).transpose();
    inverted += (e1.dot(e2.cross(e3)) > 0) != (r1.dot(r2.cross(r3)) > 0);
  }
  std::cout << "[ bunny    ] last energy " << last << ", inverted tets " << inverted << " of "
            << m.tet_count() << "\n";
  // ARAP does not prevent inversion (research notes, section 5); a moderate push keeps it rare.
  EXPECT_LT(inverted, m.tet_count() / 100);
}

}  // namespace
}  // namespace deform
