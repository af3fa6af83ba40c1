#include "vgl/vgl.h"

#include <gtest/gtest.h>

#include "core/deform/deform_test_util.h"
#include "io/mesh_io.h"
#include "mesh/primitives.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using namespace deform::testing;

TEST(Vgl, HandlesAtRestGiveTheRestMesh) {
  for (const auto* a : closed_meshes()) {
    if (a->mesh.vertex_count() < 20) continue;  // a graph needs room inside
    const std::vector<int> c = spread_constraints(a->mesh, 7, 0);
    Rig r = make_rig("vgl", a->mesh, {{"lattice_spacing", "0.1"}}, c);
    ASSERT_TRUE(r.deformer) << a->name;
    Eigen::MatrixX3d X = Eigen::MatrixX3d::Zero(a->mesh.vertex_count(), 3);
    auto rep = r.deformer->solve(rows(a->mesh.V, c), X, {}, *r.state);
    ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
    const double diag = bounding_box(a->mesh.V).diagonal();
    EXPECT_LT(max_row_distance(X, a->mesh.V), 1e-9 * diag) << a->name;
    EXPECT_LT(rep->energy, 1e-20) << a->name;
    EXPECT_TRUE(r.deformer->iterative());
  }
}

// A rigid motion of every constrained vertex is reproduced exactly (vgl.h: the first global
// step already uses the motion's rotation), from rest and from a different earlier pose.
TEST(Vgl, RigidMotionOfAllHandlesIsReproduced) {
  std::vector<std::pair<std::string, TriangleMesh>> meshes;
  for (const auto* a : closed_meshes())
    if (a->mesh.vertex_count() >= 20) meshes.emplace_back(a->name, a->mesh);
  for (const std::string rel : {"meshes/knight.off", "meshes/spot.obj"}) {
    if (shared_path(rel).empty()) continue;
    auto m = read_mesh_file(shared_path(rel));
    if (m.is_ok()) meshes.emplace_back(rel, std::get<TriangleMesh>(*m));
  }
  for (const auto& [name, mesh] : meshes) {
    const std::vector<int> c = spread_constraints(mesh, 9, 1);
    for (const char* weights : {"uniform", "inverse_distance"}) {
      Rig r = make_rig("vgl", mesh, {{"edge_weights", weights}, {"lattice_spacing", "0.06"}}, c);
      ASSERT_TRUE(r.deformer) << name;
      const double diag = bounding_box(mesh.V).diagonal();
      Eigen::MatrixX3d X = mesh.V;
      // An unrelated pose first: the rotations carried over must not matter for the rigid one.
      Eigen::MatrixX3d bent = rows(mesh.V, c);
      bent.col(1).array() += 0.2 * diag * (bent.col(0).array() - bent.col(0).mean()) / diag;
      ASSERT_TRUE(r.deformer->solve(bent, X, {}, *r.state).is_ok());
      for (int motion = 0; motion < 3; ++motion) {
        const Eigen::Matrix3d Q = rotation(35.0 + 50 * motion, Eigen::Vector3d(1, 2 - motion, 0.5));
        const Eigen::Vector3d t(0.3 * diag, -0.1 * diag * motion, 2.0 * diag);
        const Eigen::MatrixX3d expected = transform(mesh.V, Q, t);
        auto fresh = r.deformer->make_state();
        SolveOptions one;
        one.max_iterations = 1;
        auto rep = r.deformer->solve(rows(expected, c), X, one, *fresh);
        ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
        EXPECT_LT(max_row_distance(X, expected), 1e-9 * diag) << name << " " << weights;
        EXPECT_LT(rep->energy, 1e-18) << name;
        // The state that solved the bent pose, after a rest solve: exact in one solve too.
        ASSERT_TRUE(r.deformer->solve(rows(mesh.V, c), X, {}, *r.state).is_ok());
        rep = r.deformer->solve(rows(expected, c), X, {}, *r.state);
        ASSERT_TRUE(rep.is_ok());
        EXPECT_LT(max_row_distance(X, expected), 1e-9 * diag) << name << " " << weights;
      }
    }
  }
}

// Deferring each solve's last local step (deformer.h) changes no later positions.
TEST(Vgl, DeferredLocalStepGivesTheSamePositions) {
  const TriangleMesh& m = find_asset("torus")->mesh;
  const std::vector<int> c = spread_constraints(m, 11, 2);
  Rig r = make_rig("vgl", m, {{"lattice_spacing", "0.05"}}, c);
  ASSERT_TRUE(r.deformer);
  auto deferred = r.deformer->make_state();
  Eigen::MatrixX3d X = m.V, Y = m.V;
  for (int frame = 1; frame <= 4; ++frame) {
    Eigen::MatrixX3d targets = rows(m.V, c);
    for (Eigen::Index k = 0; k < targets.rows(); ++k)
      if (targets(k, 0) > 0) targets(k, 2) += 0.1 * frame * targets(k, 0);
    SolveOptions plain, defer;
    defer.defer_last_local_step = true;
    ASSERT_TRUE(r.deformer->solve(targets, X, plain, *r.state).is_ok());
    auto rep = r.deformer->solve(targets, Y, defer, *deferred);
    ASSERT_TRUE(rep.is_ok());
    EXPECT_EQ(X, Y) << "frame " << frame;
    // Even frames: the pending fit runs now, once; odd frames: the next solve runs it.
    if (frame % 2 == 0) {
      EXPECT_GE(r.deformer->finish_deferred(*deferred, 1), 0);
      EXPECT_LT(r.deformer->finish_deferred(*deferred, 1), 0);  // nothing pending any more
    }
  }
}

// A held pose iterated to its fixed point: plain, and with Anderson acceleration (its residual
// safeguard), both under StopRule::EstimatedExcess on the positions, reach the same positions;
// the accelerated one in fewer iterations, and both stop as converged.
TEST(Vgl, AcceleratedSettleReachesThePlainFixedPoint) {
  const TriangleMesh& m = find_asset("torus")->mesh;
  const std::vector<int> c = spread_constraints(m, 11, 2);
  Rig r = make_rig("vgl", m, {{"lattice_spacing", "0.05"}}, c);
  ASSERT_TRUE(r.deformer);
  const double diag = bounding_box(m.V).diagonal();
  Eigen::MatrixX3d targets = rows(m.V, c);
  for (Eigen::Index k = 0; k < targets.rows(); ++k)
    if (targets(k, 0) > 0) targets(k, 2) += 0.6 * targets(k, 0);
  auto settle = [&](int accelerate, int& iterations) {
    auto state = r.deformer->make_state();
    Eigen::MatrixX3d X = m.V;
    SolveOptions o;
    o.max_iterations = 20000;
    o.tolerance = 1e-10;
    o.stop_rule = StopRule::EstimatedExcess;
    o.accelerate = accelerate;
    auto rep = r.deformer->solve(targets, X, o, *state);
    EXPECT_TRUE(rep.is_ok());
    EXPECT_TRUE(rep.is_ok() && rep->converged);
    iterations = rep.is_ok() ? rep->iterations : 0;
    EXPECT_LT(max_row_distance(rows(X, c), targets), 1e-12 * diag);
    return X;
  };
  int plain_iterations = 0, accelerated_iterations = 0;
  const Eigen::MatrixX3d plain = settle(0, plain_iterations);
  const Eigen::MatrixX3d accelerated = settle(5, accelerated_iterations);
  EXPECT_LT(max_row_distance(plain, accelerated), 1e-6 * diag);
  EXPECT_LT(accelerated_iterations, plain_iterations);
  std::printf("torus settle: %d plain iterations, %d accelerated\n", plain_iterations,
              accelerated_iterations);
}

TEST(Vgl, OpenSurfaceIsRefusedNamingItsBoundaryLoops) {
  auto model = prepare_model("vgl", Mesh{grid(5, 3)}, {});
  ASSERT_FALSE(model.is_ok());
  EXPECT_EQ(model.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(model.status().message().find("boundary loop"), std::string::npos);
  EXPECT_NE(model.status().message().find("16 vertices from vertex 0"), std::string::npos)
      << model.status().message();
  if (!shared_path("meshes/bunny.obj").empty()) {
    // bunny-ears' mesh has holes at its base: refused the same way.
    auto bunny = read_mesh_file(shared_path("meshes/bunny.obj"));
    ASSERT_TRUE(bunny.is_ok());
    auto m = prepare_model("vgl", *bunny, {});
    ASSERT_FALSE(m.is_ok());
    EXPECT_NE(m.status().message().find("boundary loops"), std::string::npos);
  }
}

TEST(Vgl, PrecomputeReportsTheGraph) {
  const TriangleMesh s = icosphere(3);
  auto model = prepare_model("vgl", Mesh{s}, {{"lattice_spacing", "0.08"}});
  ASSERT_TRUE(model.is_ok()) << model.status().to_string();
  const auto f = (*model)->precompute_figures();
  ASSERT_TRUE(f.count("graph_points") && f.count("shell_points") && f.count("lattice_points") &&
              f.count("inner_edges") && f.count("graph_build_ms"));
  EXPECT_EQ(f.at("graph_points"), s.vertex_count() + f.at("shell_points") + f.at("lattice_points"));
  EXPECT_GT(f.at("lattice_points"), 100);
  EXPECT_GT(f.at("inner_edges"), f.at("lattice_points"));
  EXPECT_GE(f.at("graph_build_ms"), 0);
}

}  // namespace
}  // namespace deform
