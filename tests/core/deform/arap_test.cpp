#include "deform/arap.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <filesystem>
#include <random>

#include "common/kernel_isa.h"
#include "core/deform/deform_test_util.h"
#include "core/deform/scenario_replay.h"
#include "deform/rotation_fit.h"
#include "laplacian/cotan_laplacian.h"
#include "mesh/primitives.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using namespace deform::testing;

const char* kEnergies[] = {"spokes_and_rims", "spokes"};

Result<SolveReport> run(Rig& r, const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                        int iterations, double tolerance = 0, int threads = 1) {
  SolveOptions o;
  o.max_iterations = iterations;
  o.tolerance = tolerance;
  o.threads = threads;
  return r.deformer->solve(targets, X, o, *r.state);
}

TEST(Arap, HandlesAtRestGiveTheRestMesh) {
  for (const char* energy : kEnergies) {
    for (const auto* a : good_meshes()) {
      const std::vector<int> c = spread_constraints(a->mesh, 5, 0);
      Rig r = make_rig("arap", a->mesh, {{"energy", energy}}, c);
      ASSERT_TRUE(r.deformer) << a->name;
      Eigen::MatrixX3d X = a->mesh.V;
      auto rep = run(r, rows(a->mesh.V, c), X, 10, 1e-4);
      ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
      EXPECT_LT(max_row_distance(X, a->mesh.V), 1e-10) << a->name << " " << energy;
      EXPECT_LT(std::abs(rep->energy), 1e-12) << a->name << " " << energy;
      EXPECT_TRUE(rep->converged) << a->name << " energies "
                                  << ::testing::PrintToString(rep->energies);
      EXPECT_EQ(rep->stop_reason, StopReason::Converged);
    }
  }
}

TEST(Arap, TranslatingEveryHandleTranslatesTheMesh) {
  const Eigen::Vector3d t(0.3, -1.2, 2.5);
  for (const char* energy : kEnergies) {
    for (const auto* a : good_meshes()) {
      const std::vector<int> c = spread_constraints(a->mesh, 4, 1);
      Rig r = make_rig("arap", a->mesh, {{"energy", energy}}, c);
      ASSERT_TRUE(r.deformer);
      const Eigen::MatrixX3d moved = transform(a->mesh.V, Eigen::Matrix3d::Identity(), t);
      Eigen::MatrixX3d X = a->mesh.V;
      ASSERT_TRUE(run(r, rows(moved, c), X, 1).is_ok());  // one iteration is exact (R = I)
      EXPECT_LT(max_row_distance(X, moved), 1e-10) << a->name << " " << energy;
    }
  }
}

TEST(Arap, RigidMotionOfEveryHandleGivesThatRigidMotion) {
  // Warm start from the rigid pose perturbed by noise (0.5% of the bounding box): ARAP must
  // pull the mesh back onto the rigid motion (its unique minimizer, energy 0).
  std::mt19937 rng{2};
  std::normal_distribution<double> noise;
  int tested = 0;
  for (const char* energy : kEnergies) {
    for (const auto* a : good_meshes()) {
      for (unsigned seed = 0; seed < 2; ++seed) {
        const double degrees = 30.0 + 30.0 * seed;
        const Eigen::Matrix3d Q = rotation(degrees, Eigen::Vector3d(1.0, 2.0, -0.5 + seed));
        const Eigen::Vector3d t(1.0, -2.0, 0.5);
        const std::vector<int> c = spread_constraints(a->mesh, 6, seed);
        Rig r = make_rig("arap", a->mesh, {{"energy", energy}}, c);
        ASSERT_TRUE(r.deformer);
        const Eigen::MatrixX3d rigid = transform(a->mesh.V, Q, t);
        const double diag = bounding_box(a->mesh.V).diagonal();
        Eigen::MatrixX3d X = rigid;
        for (Eigen::Index k = 0; k < X.size(); ++k) X.data()[k] += 0.005 * diag * noise(rng);
        // Tolerance 0: the energy is quadratic in the distance to the minimizer, so an energy
        // test at its rounding level (~1e-16) cannot resolve positions below ~1e-8.
        auto rep = run(r, rows(rigid, c), X, 300, 0);
        ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
        EXPECT_LT(max_row_distance(X, rigid), 1e-9 * diag)
            << a->name << " " << energy << " " << degrees << " degrees, seed 2, iterations "
            << rep->iterations;
        EXPECT_LT(rep->energy, 1e-14) << a->name << " " << energy;  // rounding level
        ++tested;
      }
    }
  }
  EXPECT_GT(tested, 20);
}

TEST(Arap, RigidPoseIsAFixedPoint) {
  // Both energies (spokes with clamped weights): started on an exact rigid motion, one iteration
  // moves nothing and the energy is 0.
  for (const char* energy : kEnergies) {
    for (const auto* a : good_meshes()) {
      const Eigen::MatrixX3d rigid = transform(
          a->mesh.V, rotation(50, Eigen::Vector3d(0.2, 1, 0.3)), Eigen::Vector3d(5, 0, -1));
      const std::vector<int> c = spread_constraints(a->mesh, 7, 3);
      Rig r = make_rig("arap", a->mesh, {{"energy", energy}}, c);
      ASSERT_TRUE(r.deformer);
      Eigen::MatrixX3d X = rigid;
      auto rep = run(r, rows(rigid, c), X, 3);
      ASSERT_TRUE(rep.is_ok());
      EXPECT_LT(max_row_distance(X, rigid), 1e-10 * bounding_box(a->mesh.V).diagonal())
          << a->name << " " << energy;
      for (double e : rep->energies) EXPECT_LT(std::abs(e), 1e-13) << a->name << " " << energy;
    }
  }
}

TEST(Arap, EnergyNeverIncreasesAndHandlesMeetTheirTargets) {
  int runs = 0;
  for (const char* energy : kEnergies) {
    for (const auto* a : good_meshes()) {
      for (unsigned seed = 0; seed < 3; ++seed) {
        std::mt19937 rng{seed};
        std::uniform_real_distribution<double> u(-1, 1);
        const std::vector<int> c = spread_constraints(a->mesh, 5, seed);
        Rig r = make_rig("arap", a->mesh, {{"energy", energy}}, c);
        ASSERT_TRUE(r.deformer);
        // Targets: a rotation of a random half of the handles and a translation of the rest.
        const double diag = bounding_box(a->mesh.V).diagonal();
        Eigen::MatrixX3d targets = rows(a->mesh.V, c);
        const Eigen::Matrix3d Q = rotation(40 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)));
        const Eigen::Vector3d t(u(rng), u(rng), u(rng));
        for (Eigen::Index k = 0; k < targets.rows(); ++k)
          targets.row(k) = (rng() % 2) ? (Q * targets.row(k).transpose()).transpose().eval()
                                       : (targets.row(k) + 0.3 * diag * t.transpose()).eval();
        Eigen::MatrixX3d X = a->mesh.V;
        auto rep = run(r, targets, X, 40);
        ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
        ASSERT_EQ(rep->energies.size(), 40u);
        for (std::size_t k = 1; k < rep->energies.size(); ++k) {
          EXPECT_LE(rep->energies[k], rep->energies[k - 1] * (1 + 1e-12) + 1e-15)
              << a->name << " " << energy << " seed " << seed << " iteration " << k + 1;
        }
        EXPECT_GE(rep->energies.back(), -1e-15);
        EXPECT_EQ(rows(X, c), targets)
            << a->name << " " << energy << ": handles must meet their targets exactly";
        // The reported energy is the definition's, with optimal rotations.
        EXPECT_NEAR(rep->energy,
                    brute_force_energy(a->mesh, X, std::string(energy) == "spokes_and_rims"),
                    1e-10 * std::max(1.0, rep->energy))
            << a->name << " " << energy << " seed " << seed;
        ++runs;
      }
    }
  }
  EXPECT_GT(runs, 30);
}

TEST(Arap, JitteredGridWithNegativeWeightsStaysMonotone) {
  for (unsigned seed = 0; seed < 4; ++seed) {
    const TriangleMesh m = jittered_grid(10, 0.3, seed);
    std::vector<int> c;
    for (int v = 0; v < m.vertex_count(); ++v)
      if (m.V(v, 0) < 1e-9 || m.V(v, 0) > 1 - 1e-9) c.push_back(v);
    for (const char* energy : kEnergies) {
      Rig r = make_rig("arap", m, {{"energy", energy}}, c);
      ASSERT_TRUE(r.deformer);
      Eigen::MatrixX3d targets = rows(m.V, c);
      for (Eigen::Index k = 0; k < targets.rows(); ++k)
        if (targets(k, 0) > 0.5)
          targets.row(k) = Eigen::RowVector3d(0.7, targets(k, 1), 0.5 * targets(k, 1));
      Eigen::MatrixX3d X = m.V;
      auto rep = run(r, targets, X, 30);
      ASSERT_TRUE(rep.is_ok());
      for (std::size_t k = 1; k < rep->energies.size(); ++k)
        EXPECT_LE(rep->energies[k], rep->energies[k - 1] * (1 + 1e-12))
            << energy << " seed " << seed << " iteration " << k;
      EXPECT_NEAR(rep->energy, brute_force_energy(m, X, std::string(energy) == "spokes_and_rims"),
                  1e-10);
    }
  }
}

// icosphere(4) (2562 vertices: several parallel blocks) with 9 handles, those above z = 0.3
// moved: a bend that takes many iterations.
struct BentSphere {
  TriangleMesh m = icosphere(4);
  std::vector<int> c = spread_constraints(m, 9, 4);
  Eigen::MatrixX3d targets = rows(m.V, c);
  BentSphere() {
    for (Eigen::Index k = 0; k < targets.rows(); ++k)
      if (targets(k, 2) > 0.3) targets.row(k) += Eigen::RowVector3d(0.4, 0.1, 0.2);
  }
};

TEST(Arap, ResultsDoNotDependOnTheThreadCount) {
  const BentSphere b;
  for (const char* energy : kEnergies) {
    Eigen::MatrixX3d X[3];
    std::vector<double> E[3];
    const int threads[3] = {1, 2, 3};
    for (int k = 0; k < 3; ++k) {
      // Precompute and factorization threads too ("threads" option): 1, 2, all.
      Rig r =
          make_rig("arap", b.m,
                   {{"energy", energy}, {"threads", std::to_string(k == 2 ? 0 : threads[k])}}, b.c);
      X[k] = b.m.V;
      auto rep = run(r, b.targets, X[k], 15, 0, threads[k]);
      ASSERT_TRUE(rep.is_ok());
      E[k] = rep->energies;
    }
    EXPECT_EQ(X[1], X[0]) << energy;
    EXPECT_EQ(X[2], X[0]) << energy;
    EXPECT_EQ(E[1], E[0]) << energy;
  }
}

// Threads of this process (Linux: /proc/self/task).
int thread_count() {
  int n = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator("/proc/self/task")) ++n;
  return n;
}

// A state asked for two threads starts its worker only when the mesh has loops long enough to
// split (parallel_blocks); a small session runs on the caller alone.
TEST(Arap, SmallMeshesStartNoWorkerThread) {
  for (const int level : {2, 4}) {  // 162 vertices (320 faces), 2562 vertices (5120 faces)
    const TriangleMesh m = icosphere(level);
    const std::vector<int> c = spread_constraints(m, 5, 2);
    Rig r = make_rig("arap", m, {{"threads", "1"}}, c);
    Eigen::MatrixX3d X = m.V;
    const int before = thread_count();
    ASSERT_TRUE(run(r, rows(m.V, c), X, 2, 0, 2).is_ok());
    EXPECT_EQ(thread_count() - before, level == 2 ? 0 : 1) << "icosphere(" << level << ")";
  }
}

// The AVX2 + FMA kernels (local step, right-hand side, triangular solves) and the baseline ones
// compute the same iteration up to rounding.
TEST(Arap, KernelInstructionSetsAgree) {
  const KernelIsa detected = kernel_isa();
  if (detected != KernelIsa::Avx2Fma) GTEST_SKIP() << "this CPU runs the baseline kernels only";
  const BentSphere b;
  for (const char* energy : kEnergies) {
    Eigen::MatrixX3d X[2];
    std::vector<double> E[2];
    for (int k = 0; k < 2; ++k) {
      const KernelIsa isa = k == 0 ? KernelIsa::Generic : KernelIsa::Avx2Fma;
      set_kernel_isa(isa);
      ASSERT_EQ(kernel_isa(), isa);
      Rig r = make_rig("arap", b.m, {{"energy", energy}}, b.c);
      X[k] = b.m.V;
      auto rep = run(r, b.targets, X[k], 15, 0, 2);
      ASSERT_TRUE(rep.is_ok());
      E[k] = rep->energies;
    }
    set_kernel_isa(detected);
    EXPECT_LT(max_row_distance(X[0], X[1]), 1e-10) << energy;
    ASSERT_EQ(E[0].size(), E[1].size());
    for (std::size_t k = 0; k < E[0].size(); ++k) EXPECT_NEAR(E[0][k], E[1][k], 1e-11) << energy;
  }
}

TEST(Arap, WarmStartContinuesTheIterationAcrossSolves) {
  const TriangleMesh m = icosphere(3);
  const std::vector<int> c = spread_constraints(m, 8, 5);
  Eigen::MatrixX3d targets = rows(m.V, c);
  targets.col(0) *= 1.4;
  Rig a = make_rig("arap", m, {}, c), b = make_rig("arap", m, {}, c);
  Eigen::MatrixX3d Xa = m.V, Xb = m.V;
  ASSERT_TRUE(run(a, targets, Xa, 20).is_ok());
  ASSERT_TRUE(run(b, targets, Xb, 12).is_ok());
  auto rep = run(b, targets, Xb, 8);
  ASSERT_TRUE(rep.is_ok());
  EXPECT_EQ(Xa, Xb);
  EXPECT_EQ(rep->iterations, 8);
}

TEST(Arap, DeferringTheLastLocalStepGivesExactlyTheSamePositions) {
  // A drag of 6 frames, 1 and 3 iterations per frame: deferred solves finished explicitly
  // (finish_deferred, as the server does while a frame travels), deferred solves finished by
  // the next solve, and plain solves must give bit-identical positions at every frame.
  const TriangleMesh m = icosphere(3);
  const std::vector<int> c = spread_constraints(m, 8, 5);
  for (const char* energy : kEnergies) {
    for (int iterations : {1, 3}) {
      Rig plain = make_rig("arap", m, {{"energy", energy}}, c);
      Rig finished = make_rig("arap", m, {{"energy", energy}}, c);
      Rig lazy = make_rig("arap", m, {{"energy", energy}}, c);
      Eigen::MatrixX3d Xp = m.V, Xf = m.V, Xl = m.V;
      double last_plain_energy = -1;
      for (int frame = 1; frame <= 6; ++frame) {
        Eigen::MatrixX3d targets = rows(m.V, c);
        for (Eigen::Index k = 0; k < targets.rows(); ++k)
          if (targets(k, 2) > 0.3)
            targets.row(k) += Eigen::RowVector3d(0.1 * frame, 0, 0.05 * frame);
        auto p = run(plain, targets, Xp, iterations);
        ASSERT_TRUE(p.is_ok());
        SolveOptions o;
        o.max_iterations = iterations;
        o.tolerance = 0;
        o.threads = 1;
        o.defer_last_local_step = true;
        auto f = finished.deformer->solve(targets, Xf, o, *finished.state);
        auto l = lazy.deformer->solve(targets, Xl, o, *lazy.state);
        ASSERT_TRUE(f.is_ok() && l.is_ok());
        EXPECT_EQ(f->iterations, iterations);
        EXPECT_EQ(Xf, Xp) << energy << " frame " << frame;
        EXPECT_EQ(Xl, Xp) << energy << " frame " << frame;
        // The deferred fit reports the energy the plain solve reported for this frame.
        const double e = finished.deformer->finish_deferred(*finished.state, 1);
        EXPECT_DOUBLE_EQ(e, p->energy) << energy << " frame " << frame;
        EXPECT_LT(finished.deformer->finish_deferred(*finished.state, 1), 0) << "nothing pending";
        // One iteration behind: a deferred report carries the previous iterate's energy.
        if (iterations == 1 && last_plain_energy >= 0) {
          EXPECT_DOUBLE_EQ(l->energy, last_plain_energy);
          EXPECT_DOUBLE_EQ(f->energy, last_plain_energy);
        }
        last_plain_energy = p->energy;
      }
    }
  }
}

// An accelerated refinement in chunks (as deformd's: accelerate, each chunk's last local step
// deferred and finished while its frame travels, or by the next chunk) iterates exactly as
// the undeferred one: the deferred step is that iteration's accelerated step, its pair kept in
// the history. (A deferred chunk returns its last global step's positions, before that step's
// acceleration; the iterates after it are the same.) (When it was a plain fit with its pair
// dropped, armadillo-wave's settle took 32 iterations to reach +1.1% of the converged energy
// instead of 24 to +1.0%.)
TEST(Arap, DeferringInAcceleratedChunksGivesTheUndeferredIterates) {
  const TriangleMesh m = icosphere(3);
  const std::vector<int> c = spread_constraints(m, 8, 5);
  Eigen::MatrixX3d targets = rows(m.V, c);
  for (Eigen::Index k = 0; k < targets.rows(); ++k)
    if (targets(k, 2) > 0.3) targets.row(k) += Eigen::RowVector3d(0.6, 0, 0.3);
  Rig plain = make_rig("arap", m, {}, c);
  Rig finished = make_rig("arap", m, {}, c);
  Rig lazy = make_rig("arap", m, {}, c);
  Eigen::MatrixX3d Xp = m.V, Xf = m.V, Xl = m.V;
  // The drag's solve first (not accelerated), then 6 accelerated chunks of 4 iterations.
  for (Rig* r : {&plain, &finished, &lazy}) {
    Eigen::MatrixX3d& X = r == &plain ? Xp : r == &finished ? Xf : Xl;
    ASSERT_TRUE(run(*r, targets, X, 1).is_ok());
  }
  SolveOptions o;
  o.max_iterations = 4;
  o.tolerance = 0;
  o.threads = 1;
  o.accelerate = 5;
  SolveOptions deferred = o;
  deferred.defer_last_local_step = true;
  int accelerated_differs = 0;
  for (int chunk = 1; chunk <= 6; ++chunk) {
    auto p = plain.deformer->solve(targets, Xp, o, *plain.state);
    auto f = finished.deformer->solve(targets, Xf, deferred, *finished.state);
    auto l = lazy.deformer->solve(targets, Xl, deferred, *lazy.state);
    ASSERT_TRUE(p.is_ok() && f.is_ok() && l.is_ok());
    // The iterations before the deferred one report the same energies.
    ASSERT_EQ(f->energies.size(), 3u);
    ASSERT_EQ(l->energies.size(), 3u);
    for (std::size_t k = 0; k < 3; ++k) {
      EXPECT_EQ(f->energies[k], p->energies[k]) << "chunk " << chunk << " iteration " << k;
      EXPECT_EQ(l->energies[k], p->energies[k]) << "chunk " << chunk << " iteration " << k;
    }
    EXPECT_DOUBLE_EQ(finished.deformer->finish_deferred(*finished.state, 1), p->energy);
    accelerated_differs += p->energies.size() > 1;
  }
  // A last chunk undeferred: the same positions.
  ASSERT_TRUE(finished.deformer->solve(targets, Xf, o, *finished.state).is_ok());
  ASSERT_TRUE(lazy.deformer->solve(targets, Xl, o, *lazy.state).is_ok());
  ASSERT_TRUE(plain.deformer->solve(targets, Xp, o, *plain.state).is_ok());
  EXPECT_EQ(Xf, Xp);
  EXPECT_EQ(Xl, Xp);
  // The chunks did accelerate (the plain iteration would reach other positions).
  Rig unaccelerated = make_rig("arap", m, {}, c);
  Eigen::MatrixX3d Xu = m.V;
  ASSERT_TRUE(run(unaccelerated, targets, Xu, 1).is_ok());
  ASSERT_TRUE(run(unaccelerated, targets, Xu, 28).is_ok());
  EXPECT_GT(max_row_distance(Xu, Xp), 1e-9);
  EXPECT_GT(accelerated_differs, 0);
}

TEST(Arap, IterationControlsAndCancellation) {
  const TriangleMesh m = icosphere(2);
  const std::vector<int> c = spread_constraints(m, 6, 6);
  Eigen::MatrixX3d targets = rows(m.V, c);
  targets.col(1) *= 0.5;
  Rig r = make_rig("arap", m, {{"iterations", "7"}, {"tolerance", "0"}}, c);
  Eigen::MatrixX3d X = m.V;
  auto rep = r.deformer->solve(targets, X, SolveOptions{}, *r.state);
  ASSERT_TRUE(rep.is_ok());
  EXPECT_EQ(rep->iterations, 7);
  EXPECT_EQ(rep->stop_reason, StopReason::MaxIterations);
  EXPECT_FALSE(rep->converged);
  EXPECT_TRUE(r.deformer->iterative());

  SolveOptions o;
  o.max_iterations = 50;
  int polls = 0;
  o.should_stop = [&polls] { return ++polls == 3; };
  rep = r.deformer->solve(targets, X, o, *r.state);
  ASSERT_TRUE(rep.is_ok());
  EXPECT_EQ(rep->stop_reason, StopReason::Cancelled);
  EXPECT_EQ(rep->iterations, 3);
  EXPECT_EQ(rows(X, c), targets);

  o = {};
  o.max_iterations = 1000;
  o.tolerance = 1e-3;
  rep = r.deformer->solve(targets, X, o, *r.state);
  ASSERT_TRUE(rep.is_ok());
  EXPECT_EQ(rep->stop_reason, StopReason::Converged);
  EXPECT_LT(rep->iterations, 1000);
  const auto& e = rep->energies;
  ASSERT_GE(e.size(), 2u);
  EXPECT_LE(std::abs(e[e.size() - 2] - e.back()), 1e-3 * e[e.size() - 2]);
}

// A solve's report stays bounded whatever the iteration count: the first kEnergyHistory - 1
// energies, then the newest, which is the reported final energy.
TEST(Arap, TheEnergyHistoryIsBounded) {
  const TriangleMesh m = icosphere(1);
  const std::vector<int> c = spread_constraints(m, 4, 2);
  Eigen::MatrixX3d targets = rows(m.V, c);
  targets.col(0) *= 1.5;
  const int n = static_cast<int>(3 * kEnergyHistory);
  for (const char* energy : {"spokes_and_rims", "elements"}) {
    Rig r = make_rig("arap", m, {{"energy", energy}}, c);
    ASSERT_TRUE(r.deformer);
    Eigen::MatrixX3d X = m.V;
    auto rep = run(r, targets, X, n);
    ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
    EXPECT_EQ(rep->iterations, n) << energy;
    EXPECT_EQ(rep->energies.size(), kEnergyHistory) << energy;
    EXPECT_EQ(rep->energies.back(), rep->energy) << energy;
    EXPECT_LE(rep->energy, rep->energies[kEnergyHistory - 2] * (1 + 1e-12) + 1e-15) << energy;
  }
}

TEST(Arap, DeformsMeshesWithDegenerateFaces) {
  for (const char* energy : {"spokes_and_rims", "spokes", "elements"})
    expect_finite_on_degenerate_faces("arap", {{"energy", energy}});
}

TEST(Arap, ConstraintSetsAreCheckedBeforeFactorizing) {
  // Two disjoint spheres; constraining only the first leaves the second undetermined.
  TriangleMesh a = icosphere(1), b = icosphere(1);
  TriangleMesh m;
  m.V.resize(a.V.rows() * 2, 3);
  m.V << a.V, (b.V.rowwise() + Eigen::RowVector3d(3, 0, 0));
  m.F.resize(a.F.rows() * 2, 3);
  m.F << a.F, (b.F.array() + static_cast<int>(a.V.rows())).matrix();
  for (const char* energy : kEnergies) {
    auto model =
        prepare_model("arap", Mesh{m}, {{"energy", energy}, {"free_components", "refuse"}});
    ASSERT_TRUE(model.is_ok());
    auto d = (*model)->factorize({0, 3});
    ASSERT_FALSE(d.is_ok());
    EXPECT_EQ(d.status().code(), ErrorCode::FailedPrecondition);
    EXPECT_NE(d.status().message().find("42 vertices starting at vertex 42"), std::string::npos)
        << d.status().message();
    EXPECT_EQ((*model)->factorize({}).status().code(), ErrorCode::InvalidArgument);
    std::vector<int> all(static_cast<std::size_t>(m.vertex_count()));
    for (int v = 0; v < m.vertex_count(); ++v) all[static_cast<std::size_t>(v)] = v;
    EXPECT_EQ((*model)->factorize(all).status().code(), ErrorCode::InvalidArgument);
    EXPECT_EQ((*model)->factorize({5, 3}).status().code(), ErrorCode::InvalidArgument);
    EXPECT_TRUE((*model)->factorize({0, 50}).is_ok());
  }
}

TEST(Arap, RejectsBadSolveInputs) {
  const TriangleMesh m = icosphere(1);
  const std::vector<int> c = {0, 5, 9};
  Rig r = make_rig("arap", m, {}, c);
  Eigen::MatrixX3d X = m.V;
  EXPECT_EQ(run(r, Eigen::MatrixX3d::Zero(2, 3), X, 1).status().code(), ErrorCode::InvalidArgument);
  Eigen::MatrixX3d t = rows(m.V, c);
  t(1, 2) = std::numeric_limits<double>::infinity();
  const auto bad = run(r, t, X, 1);
  EXPECT_EQ(bad.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(bad.status().message().find("vertex 5"), std::string::npos) << bad.status().message();
  Eigen::MatrixX3d short_x = m.V.topRows(3);
  EXPECT_EQ(run(r, rows(m.V, c), short_x, 1).status().code(), ErrorCode::InvalidArgument);
  Rig other = make_rig("arap", m, {}, c);
  EXPECT_EQ(r.deformer->solve(rows(m.V, c), X, {}, *other.state).status().code(),
            ErrorCode::InvalidArgument);
}

// A hard edit for the convergence tests: knight-dance's last frame (when ../shared is there)
// and an icosphere whose handles are half turned 90 degrees, half stretched.
struct Edit {
  std::string name;
  TriangleMesh mesh;
  std::vector<int> constrained;
  Eigen::MatrixX3d targets;
};

std::vector<Edit> hard_edits() {
  std::vector<Edit> out;
  Edit sphere{"icosphere(3)", icosphere(3), {}, {}};
  sphere.constrained = spread_constraints(sphere.mesh, 12, 3);
  sphere.targets = rows(sphere.mesh.V, sphere.constrained);
  const Eigen::Matrix3d Q = rotation(90, Eigen::Vector3d(1, 0.3, 0));
  for (Eigen::Index k = 0; k < sphere.targets.rows(); ++k) {
    if (sphere.targets(k, 1) > 0) {
      sphere.targets.row(k) = (Q * sphere.targets.row(k).transpose()).transpose().eval();
    } else {
      sphere.targets(k, 2) *= 1.5;
    }
  }
  out.push_back(std::move(sphere));
  const std::string knight = shared_path("scenarios/knight-dance.json");
  if (knight.empty() || !std::filesystem::exists(knight)) return out;
  auto sc = load_scenario(knight);
  auto mesh = sc.is_ok() ? load_scenario_mesh(*sc) : Result<Mesh>(sc.status());
  if (!mesh.is_ok() || !std::holds_alternative<TriangleMesh>(*mesh)) return out;
  Edit e{"knight-dance", std::get<TriangleMesh>(*mesh), {}, {}};
  auto groups = GroupSet::create(sc->groups, e.mesh.vertex_count());
  if (!groups.is_ok()) return out;
  e.constrained = groups->constrained();
  e.targets = groups->rest_targets(e.mesh.V);
  for (int k = 0; k < static_cast<int>(sc->frames.size()); ++k)
    EXPECT_TRUE(apply_frame(*sc, k, *groups, e.mesh.V, e.targets).is_ok());
  out.push_back(std::move(e));
  return out;
}

// Solves from rest in chunks of `chunk` iterations, deferring each chunk's last local step as
// the server does, until converged (at the energy's rounding level) or `budget` iterations;
// returns every iteration's energy in order.
std::vector<double> solve_in_chunks(Rig& r, const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                                    int accelerate, int chunk, int budget) {
  std::vector<double> energies;
  SolveOptions o;
  o.max_iterations = chunk;
  o.tolerance = 1e-15;
  o.threads = 1;
  o.accelerate = accelerate;
  o.defer_last_local_step = true;
  for (int done = 0; done < budget;) {
    auto rep = r.deformer->solve(targets, X, o, *r.state);
    EXPECT_TRUE(rep.is_ok()) << rep.status().to_string();
    if (!rep.is_ok()) break;
    energies.insert(energies.end(), rep->energies.begin(), rep->energies.end());
    done += rep->iterations;
    if (rep->converged) break;
  }
  r.deformer->finish_deferred(*r.state, 1);
  return energies;
}

TEST(Arap, AcceleratedIterationReachesThePlainConvergedPositionsWithAMonotoneEnergy) {
  for (const Edit& e : hard_edits()) {
    Rig plain = make_rig("arap", e.mesh, {}, e.constrained);
    Rig fast = make_rig("arap", e.mesh, {}, e.constrained);
    ASSERT_TRUE(plain.deformer && fast.deformer) << e.name;
    Eigen::MatrixX3d Xp = e.mesh.V, Xa = e.mesh.V;
    const std::vector<double> ep = solve_in_chunks(plain, e.targets, Xp, 0, 100, 40000);
    const std::vector<double> ea = solve_in_chunks(fast, e.targets, Xa, 5, 8, 40000);
    ASSERT_FALSE(ea.empty());
    for (std::size_t k = 1; k < ea.size(); ++k) {
      ASSERT_LE(ea[k], ea[k - 1] * (1 + 1e-12) + 1e-15) << e.name << " iteration " << k + 1;
    }
    const double rms = rms_over_diagonal(Xa, Xp, e.mesh.V);
    std::cout << "[ anderson ] " << e.name << ": plain " << ep.size() << " iterations to "
              << ep.back() << ", accelerated " << ea.size() << " to " << ea.back() << ", rms/diag "
              << rms << "\n";
    EXPECT_LT(rms, 1e-4) << e.name;
    EXPECT_LE(ea.back(), ep.back() * (1 + 1e-6)) << e.name;
    EXPECT_LT(ea.size(), ep.size() / 2) << e.name << ": acceleration should converge faster";
    EXPECT_EQ(rows(Xa, e.constrained), e.targets) << e.name;
  }
}

// The estimated-excess rule keeps iterating where the relative-change rule stops early: at the
// same tolerance, it stops closer to the converged energy, within a few times the tolerance.
TEST(Arap, EstimatedExcessStopsCloserToTheMinimumThanRelativeChange) {
  for (const Edit& e : hard_edits()) {
    Rig ref = make_rig("arap", e.mesh, {}, e.constrained);
    Eigen::MatrixX3d X = e.mesh.V;
    const double converged = solve_in_chunks(ref, e.targets, X, 0, 100, 40000).back();
    double excess[2];
    for (StopRule rule : {StopRule::RelativeChange, StopRule::EstimatedExcess}) {
      Rig r = make_rig("arap", e.mesh, {}, e.constrained);
      Eigen::MatrixX3d Y = e.mesh.V;
      SolveOptions o;
      o.max_iterations = 40000;
      o.tolerance = 1e-4;
      o.threads = 1;
      o.stop_rule = rule;
      auto rep = r.deformer->solve(e.targets, Y, o, *r.state);
      ASSERT_TRUE(rep.is_ok());
      EXPECT_TRUE(rep->converged) << e.name;
      excess[static_cast<int>(rule)] = rep->energy / converged - 1;
    }
    std::cout << "[ stop     ] " << e.name << ": excess at tolerance 1e-4, relative change "
              << excess[0] << ", estimated excess " << excess[1] << "\n";
    EXPECT_LE(excess[1], excess[0]) << e.name;
    EXPECT_LE(excess[1], 1e-3) << e.name;
  }
}

// SolveOptions::move_tolerance promises that no vertex has more than the tolerance still to
// travel: checked by travelling, 4000 further plain iterations from where the rule stopped
// (accelerated chunks of 8 with deferred local steps, as deformd refines). The energy rule at
// a tolerance that looks tight stops where vertices still have far to go.
TEST(Arap, TheMoveRuleStopsWhereNoVertexHasFarToGo) {
  for (const Edit& e : hard_edits()) {
    const double diagonal = bounding_box(e.mesh.V).diagonal();
    const double tolerance = 1e-5 * diagonal;
    Rig r = make_rig("arap", e.mesh, {}, e.constrained);
    Eigen::MatrixX3d X = e.mesh.V;
    SolveOptions o;
    o.max_iterations = 8;
    o.threads = 1;
    o.accelerate = 5;
    o.defer_last_local_step = true;
    o.move_tolerance = tolerance;
    int iterations = 0;
    bool converged = false;
    while (!converged && iterations < 40000) {
      auto rep = r.deformer->solve(e.targets, X, o, *r.state);
      ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
      iterations += rep->iterations;
      converged = rep->converged;
    }
    ASSERT_TRUE(converged) << e.name;
    Eigen::MatrixX3d Y = X;
    SolveOptions further;
    further.max_iterations = 4000;
    further.tolerance = 0;
    further.threads = 1;
    ASSERT_TRUE(r.deformer->solve(e.targets, Y, further, *r.state).is_ok());
    const double left = (Y - X).rowwise().norm().maxCoeff();
    std::cout << "[ moves    ] " << e.name << ": stopped after " << iterations
              << " iterations, 4000 more moved a vertex " << left / diagonal << " diagonals\n";
    EXPECT_LE(left, 3 * tolerance) << e.name;
  }
}

TEST(Arap, ReportsMemory) {
  const TriangleMesh m = icosphere(3);
  Rig r = make_rig("arap", m, {}, spread_constraints(m, 10, 0));
  EXPECT_GT(r.model->memory_bytes(), static_cast<std::size_t>(m.vertex_count()) * 50);
  EXPECT_GT(r.deformer->memory_bytes(), r.model->memory_bytes());
}

}  // namespace
}  // namespace deform
