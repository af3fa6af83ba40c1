#include "multiscale/multiscale.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include "core/deform/deform_test_util.h"
#include "core/multiscale/detail_change.h"
#include "mesh/primitives.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using namespace deform::testing;

const char* kBases[] = {"laplacian", "lse", "arap"};

Result<SolveReport> run(Rig& r, const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                        int iterations = 0, double tolerance = -1) {
  SolveOptions o;
  o.max_iterations = iterations;
  o.tolerance = tolerance;
  o.threads = 1;
  return r.deformer->solve(targets, X, o, *r.state);
}

TEST(Multiscale, IsListedWithEveryVertexMethodAsBase) {
  auto spec = find_method("multiscale");
  ASSERT_TRUE(spec.is_ok());
  const OptionSpec& base = (*spec)->options.front();
  EXPECT_EQ(base.name, "base");
  // Every vertex-handle surface method listed before it (arap2d too: a planar mesh's base is
  // planar).
  std::vector<std::string> expected;
  for (const MethodSpec& m : method_specs()) {
    if (m.name == "multiscale") break;
    if (m.controls == ControlKind::Vertices && m.surface && m.free_components)
      expected.push_back(m.name);
  }
  EXPECT_EQ(base.choices, expected);
  EXPECT_EQ(std::vector<std::string>(base.choices.begin(), base.choices.begin() + 3),
            (std::vector<std::string>{"laplacian", "arap", "lse"}));
  EXPECT_TRUE((*spec)->free_components);
  for (const char* key : {"scale", "energy", "iterations", "constraints", "weights", "solver"}) {
    EXPECT_TRUE(std::any_of((*spec)->options.begin(), (*spec)->options.end(),
                            [&](const OptionSpec& o) { return o.name == key; }))
        << key;
  }
}

TEST(Multiscale, HandlesAtRestGiveTheRestMesh) {
  for (const char* base : kBases) {
    for (const auto* a : good_meshes()) {
      const std::vector<int> c = spread_constraints(a->mesh, 5, 0);
      Rig r = make_rig("multiscale", a->mesh, {{"base", base}}, c);
      ASSERT_TRUE(r.deformer) << a->name << " " << base;
      Eigen::MatrixX3d X = Eigen::MatrixX3d::Zero(a->mesh.vertex_count(), 3);
      auto rep = run(r, rows(a->mesh.V, c), X);
      ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
      EXPECT_LT(max_row_distance(X, a->mesh.V), 1e-10 * bounding_box(a->mesh.V).diagonal())
          << a->name << " base=" << base;
      EXPECT_EQ(r.deformer->iterative(), std::string(base) == "arap");
    }
  }
}

// Every base the registry lists, each on a mesh it takes (arap2d: a planar grid; the others a
// closed sphere, which vgl needs): creation, factorization, the rest pose and a translation of
// every handle come back, so that a base added to the list cannot be unusable as one.
TEST(Multiscale, EveryListedBaseEditsAMeshItTakes) {
  auto spec = find_method("multiscale");
  ASSERT_TRUE(spec.is_ok());
  const Eigen::Vector3d t(0.4, -1.5, 0.0);  // in the plane z = const, for arap2d
  for (const std::string& base : (*spec)->options.front().choices) {
    auto base_spec = find_method(base);
    ASSERT_TRUE(base_spec.is_ok()) << base;
    const auto& needs = (*base_spec)->mesh_requirements;
    const bool planar = std::find(needs.begin(), needs.end(), "planar") != needs.end();
    const TriangleMesh m = planar ? grid(8, 6, 3.0, 2.0) : icosphere(2);
    const double diagonal = bounding_box(m.V).diagonal();
    const std::vector<int> c = spread_constraints(m, 5, 0);
    Rig r = make_rig("multiscale", m, {{"base", base}}, c);
    ASSERT_TRUE(r.deformer) << "base=" << base;
    Eigen::MatrixX3d X = Eigen::MatrixX3d::Zero(m.vertex_count(), 3);
    auto rest = run(r, rows(m.V, c), X, 50);
    ASSERT_TRUE(rest.is_ok()) << "base=" << base << ": " << rest.status().to_string();
    EXPECT_LT(max_row_distance(X, m.V), 1e-10 * diagonal) << "base=" << base;
    const Eigen::MatrixX3d moved = transform(m.V, Eigen::Matrix3d::Identity(), t);
    auto shifted = run(r, rows(moved, c), X, 50);
    ASSERT_TRUE(shifted.is_ok()) << "base=" << base << ": " << shifted.status().to_string();
    EXPECT_LT(max_row_distance(X, moved), 1e-9 * diagonal) << "base=" << base;
  }
}

TEST(Multiscale, TranslatingEveryHandleTranslatesTheMesh) {
  const Eigen::Vector3d t(0.4, -1.5, 2.0);
  for (const char* base : kBases) {
    for (const auto* a : good_meshes()) {
      const std::vector<int> c = spread_constraints(a->mesh, 4, 1);
      Rig r = make_rig("multiscale", a->mesh, {{"base", base}}, c);
      ASSERT_TRUE(r.deformer);
      const Eigen::MatrixX3d moved = transform(a->mesh.V, Eigen::Matrix3d::Identity(), t);
      Eigen::MatrixX3d X = a->mesh.V;
      ASSERT_TRUE(run(r, rows(moved, c), X, 1).is_ok());
      EXPECT_LT(max_row_distance(X, moved), 1e-10 * bounding_box(a->mesh.V).diagonal())
          << a->name << " base=" << base;
    }
  }
}

TEST(Multiscale, RigidMotionOfEveryHandleGivesThatRigidMotionWithARigidBase) {
  // The ARAP base converges to the rigid motion of its rest pose; its frames rotate with it
  // and the details follow.
  int tested = 0;
  for (const auto* a : good_meshes()) {
    for (unsigned seed = 0; seed < 2; ++seed) {
      const Eigen::Matrix3d Q =
          rotation(35.0 + 40.0 * seed, Eigen::Vector3d(1.0, 2.0, -0.5 + seed));
      const Eigen::Vector3d t(1.0, -2.0, 0.5);
      const std::vector<int> c = spread_constraints(a->mesh, 6, seed);
      Rig r = make_rig("multiscale", a->mesh, {{"base", "arap"}}, c);
      ASSERT_TRUE(r.deformer);
      const Eigen::MatrixX3d rigid = transform(a->mesh.V, Q, t);
      Eigen::MatrixX3d X = a->mesh.V;
      auto rep = run(r, rows(rigid, c), X, 1000, 0);
      ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
      EXPECT_LT(max_row_distance(X, rigid), 1e-9 * bounding_box(a->mesh.V).diagonal())
          << a->name << ", seed " << seed << ", iterations " << rep->iterations;
      ++tested;
    }
  }
  EXPECT_GT(tested, 8);
}

TEST(Multiscale, ScaleZeroIsTheBaseMethod) {
  for (const char* base : kBases) {
    for (const auto* a : good_meshes()) {
      const std::vector<int> c = spread_constraints(a->mesh, 5, 2);
      Rig ms = make_rig("multiscale", a->mesh, {{"base", base}, {"scale", "0"}}, c);
      Rig plain = make_rig(base, a->mesh, {}, c);
      ASSERT_TRUE(ms.deformer && plain.deformer);
      Eigen::MatrixX3d targets = rows(a->mesh.V, c);
      targets.row(0) += Eigen::RowVector3d(0.2, 0.1, -0.3);
      Eigen::MatrixX3d X = a->mesh.V, Y = a->mesh.V;
      ASSERT_TRUE(run(ms, targets, X, 5).is_ok());
      ASSERT_TRUE(run(plain, targets, Y, 5).is_ok());
      EXPECT_LT(max_row_distance(X, Y), 1e-12 * bounding_box(a->mesh.V).diagonal())
          << a->name << " base=" << base;
    }
  }
}

TEST(Multiscale, TheBaseLeavesOutTheFineFeaturesAndKeepsTheHeldVertices) {
  // A bumpy sphere: the icosphere with a radial pattern of wavelength ~0.5 (about 5 edges). Its
  // base at scale 3 (features below ~19 edges left out) loses most of the pattern: its signed
  // mean curvature and its radii spread much less around their means (the smoothing also
  // shrinks the sphere a little: that is in the details too).
  TriangleMesh m = icosphere(4);
  for (int v = 0; v < m.vertex_count(); ++v) {
    const Eigen::Vector3d p = m.V.row(v).transpose();
    m.V.row(v) *= 1.0 + 0.03 * std::sin(12 * p.x()) * std::sin(12 * p.y()) * std::sin(12 * p.z());
  }
  auto A = smoothing_operator(m, 3.0);
  ASSERT_TRUE(A.is_ok()) << A.status().to_string();
  const std::vector<int> held = {0, 100, 2000};
  auto B = smooth_base(*A, m.V, held);
  ASSERT_TRUE(B.is_ok()) << B.status().to_string();
  for (int v : held) EXPECT_EQ(B->row(v), m.V.row(v));
  auto spread = [&](const Eigen::MatrixX3d& X) {
    const std::vector<double> H = signed_mean_curvature(m, X);
    const Eigen::Map<const Eigen::VectorXd> h(H.data(), m.vertex_count());
    const Eigen::VectorXd r = X.rowwise().norm();
    auto deviation = [](const Eigen::VectorXd& x) {
      return std::sqrt((x.array() - x.mean()).square().mean());
    };
    return std::pair{deviation(h), deviation(r)};
  };
  const auto [h_mesh, r_mesh] = spread(m.V);
  const auto [h_base, r_base] = spread(*B);
  EXPECT_LT(h_base, 0.2 * h_mesh);
  EXPECT_LT(r_base, 0.3 * r_mesh);
  // Scale 0 is the identity: the base is the surface.
  auto I = smoothing_operator(m, 0.0);
  ASSERT_TRUE(I.is_ok());
  EXPECT_EQ(*smooth_base(*I, m.V, held), m.V);
}

TEST(Multiscale, OptionsAreCheckedAgainstTheBase) {
  const TriangleMesh m = icosphere(1);
  auto wrong = prepare_model("multiscale", m, {{"base", "laplacian"}, {"energy", "spokes"}});
  ASSERT_EQ(wrong.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(wrong.status().message().find("'energy'"), std::string::npos);
  EXPECT_NE(wrong.status().message().find("base=laplacian"), std::string::npos)
      << wrong.status().message();
  // The listed default of an option the base does not take is accepted (clients send them all).
  EXPECT_TRUE(prepare_model("multiscale", m, {{"base", "laplacian"}, {"energy", "auto"}}).is_ok());
  auto bad_value = prepare_model("multiscale", m, {{"base", "arap"}, {"iterations", "0"}});
  ASSERT_EQ(bad_value.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(bad_value.status().message().find("iterations"), std::string::npos);
  EXPECT_EQ(prepare_model("multiscale", m, {{"scale", "-1"}}).status().code(),
            ErrorCode::InvalidArgument);
  EXPECT_EQ(prepare_model("multiscale", m, {{"base", "mvc"}}).status().code(),
            ErrorCode::InvalidArgument);
  EXPECT_TRUE(prepare_model("multiscale", m, {{"base", "arap"}, {"iterations", "3"}}).is_ok());
  auto model = prepare_model("multiscale", m, {});
  ASSERT_TRUE(model.is_ok());
  EXPECT_EQ((*model)->factorize({}).status().code(), ErrorCode::InvalidArgument);
}

// arap2d, a base for planar meshes only: its options are checked on the mesh itself (a
// tetrahedron, the probe of the other bases, is not planar), a mesh off a plane is refused at
// creation, and on a planar mesh the rest pose and in-plane rigid motions come back exactly.
TEST(Multiscale, APlanarBaseEditsAPlanarMesh) {
  TriangleMesh m = jittered_grid(12, 0.3, 0);
  m.V.col(2).setConstant(0.75);  // any plane z = const
  const double diagonal = bounding_box(m.V).diagonal();
  const std::vector<int> c = spread_constraints(m, 6, 0);
  for (const char* refits : {"0", "4"}) {
    Rig r = make_rig("multiscale", m, {{"base", "arap2d"}, {"refits", refits}}, c);
    ASSERT_TRUE(r.deformer) << "refits " << refits;
    Eigen::MatrixX3d X = Eigen::MatrixX3d::Zero(m.vertex_count(), 3);
    ASSERT_TRUE(run(r, rows(m.V, c), X).is_ok());
    EXPECT_LT(max_row_distance(X, m.V), 1e-12 * diagonal) << "refits " << refits;
    const Eigen::MatrixX3d rigid =
        transform(m.V, rotation(50, Eigen::Vector3d::UnitZ()), Eigen::Vector3d(0.4, -1.1, 0.0));
    auto rep = run(r, rows(rigid, c), X);
    ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
    EXPECT_LT(max_row_distance(X, rigid), 1e-9 * diagonal) << "refits " << refits;
  }
  auto bad = prepare_model("multiscale", m, {{"base", "arap2d"}, {"refits", "-1"}});
  ASSERT_EQ(bad.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(bad.status().message().find("refits"), std::string::npos) << bad.status().message();
  auto curved = prepare_model("multiscale", icosphere(1), {{"base", "arap2d"}});
  ASSERT_EQ(curved.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(curved.status().message().find("base=arap2d: arap2d deforms planar meshes"),
            std::string::npos)
      << curved.status().message();
}

TEST(Multiscale, DeformsMeshesWithDegenerateFaces) {
  expect_finite_on_degenerate_faces("multiscale");
}

TEST(Multiscale, PassesIterationControlsToTheBase) {
  const TriangleMesh m = icosphere(2);
  const std::vector<int> c = spread_constraints(m, 7, 3);
  Rig r = make_rig("multiscale", m, {{"base", "arap"}}, c);
  ASSERT_TRUE(r.deformer);
  Eigen::MatrixX3d targets = rows(m.V, c);
  targets.row(0) += Eigen::RowVector3d(0.3, 0, 0);
  Eigen::MatrixX3d X = m.V;
  auto rep = run(r, targets, X, 3, 0);
  ASSERT_TRUE(rep.is_ok());
  EXPECT_EQ(rep->iterations, 3);
  EXPECT_EQ(rep->stop_reason, StopReason::MaxIterations);
  for (std::size_t k = 1; k < rep->energies.size(); ++k)
    EXPECT_LE(rep->energies[k], rep->energies[k - 1] * (1 + 1e-12));
  // Warm start across solves: the base continues where it stopped.
  auto again = run(r, targets, X, 3, 0);
  ASSERT_TRUE(again.is_ok());
  EXPECT_LE(again->energies.front(), rep->energies.back() * (1 + 1e-12));
}

// Default options (scale 1), and with an ARAP base. Larger scales lose here (printed, not
// asserted): at scale 4, 95% of the figure comes from 1% of the vertices, the mouth's crease.
TEST(Multiscale, KeepsDetailBetterThanLaplacianEditingOnCamelheadNod) {
  expect_keeps_detail_better("scenarios/camelhead-nod.json", {});
  expect_keeps_detail_better("scenarios/camelhead-nod.json", {{"base", "arap"}});
  print_detail_change("scenarios/camelhead-nod.json", {{"scale", "2"}});
  print_detail_change("scenarios/camelhead-nod.json", {{"scale", "4"}});
}

}  // namespace
}  // namespace deform
