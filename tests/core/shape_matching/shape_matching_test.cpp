// Physics of core/shape_matching, against closed forms and independent fits (Eigen's umeyama):
// rigid motions, one-step goals, momenta, release and settling, free fall, the harmonic case's
// convergence orders, stability, the ground, handles, point clouds, clusters, the modes'
// exactness and the registry entry.
#include "shape_matching/shape_matching.h"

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
#include "deform/method_options.h"
#include "io/mesh_io.h"
#include "mesh/primitives.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using namespace deform::testing;

const char* name(Integrator i) {
  switch (i) {
    case Integrator::ExplicitEuler: return "explicit_euler";
    case Integrator::SymplecticEuler: return "symplectic_euler";
    case Integrator::ImplicitEuler: return "implicit_euler";
    case Integrator::Rk4: return "rk4";
  }
  return "?";
}
const Integrator kAll[] = {Integrator::ExplicitEuler, Integrator::SymplecticEuler,
                           Integrator::ImplicitEuler, Integrator::Rk4};

struct Sim {
  std::unique_ptr<Model> model;
  std::unique_ptr<Deformer> deformer;
  std::unique_ptr<SolveState> state;
  Eigen::MatrixX3d X;
};

Sim make_sim(const Eigen::MatrixX3d& P, const ShapeMatchingOptions& o,
             const std::vector<int>& constrained = {}) {
  Sim s;
  auto model = make_shape_matching_model(P, Eigen::VectorXd::Ones(P.rows()), o);
  EXPECT_TRUE(model.is_ok()) << model.status().to_string();
  if (!model.is_ok()) return s;
  s.model = std::move(model).value();
  auto d = s.model->factorize(constrained);
  EXPECT_TRUE(d.is_ok()) << d.status().to_string();
  if (!d.is_ok()) return s;
  s.deformer = std::move(d).value();
  s.state = s.deformer->make_state();
  s.X = P;
  return s;
}

// Advances by `seconds` (Drive::Time).
Result<SolveReport> advance(Sim& s, const Eigen::MatrixX3d& targets, double seconds) {
  SolveOptions so;
  so.drive.kind = Drive::Kind::Time;
  so.drive.parameter = seconds;
  return s.deformer->solve(targets, s.X, so, *s.state);
}

SimulationView view(const Sim& s) {
  auto v = simulation_state(*s.state);
  EXPECT_TRUE(v.is_ok());
  return v.value();
}

ShapeMatchingOptions undamped(Integrator i, double alpha) {
  ShapeMatchingOptions o;
  o.integrator = i;
  o.alpha = alpha;
  o.damping = 0;
  return o;
}

// The rest points moved by a random displacement of up to `amount` of the diagonal (seeded).
Eigen::MatrixX3d perturbed(const Eigen::MatrixX3d& P, double amount, unsigned seed) {
  std::mt19937 rng{seed};
  std::uniform_real_distribution<double> u(-1, 1);
  const double d = bounding_box(P).diagonal();
  Eigen::MatrixX3d X = P;
  for (Eigen::Index i = 0; i < X.rows(); ++i)
    for (int a = 0; a < 3; ++a) X(i, a) += amount * d * u(rng);
  return X;
}

// The best rigid motion of P onto X (unweighted least squares, Umeyama 1991) applied to P.
Eigen::MatrixX3d rigid_fit(const Eigen::MatrixX3d& P, const Eigen::MatrixX3d& X) {
  const Eigen::Matrix4d T = Eigen::umeyama(P.transpose(), X.transpose(), false);
  return transform(P, T.topLeftCorner<3, 3>(), T.topRightCorner<3, 1>());
}

// The rms distance of X from the best rigid motion of P, relative to the diagonal of P.
double rigidity_error(const Eigen::MatrixX3d& P, const Eigen::MatrixX3d& X) {
  const double d = bounding_box(P).diagonal();
  return std::sqrt((X - rigid_fit(P, X)).rowwise().squaredNorm().mean()) / d;
}

const Eigen::MatrixX3d kNoTargets(0, 3);

// Mechanical energy of the ODE: kinetic + omega^2 / 2 sum m |x - g|^2 (the report's energy is
// that sum over M d^2, M = 1).
double mechanical_energy(const Sim& s, const SolveReport& r, const ShapeMatchingOptions& o,
                         double diagonal) {
  const double h0 = o.time_step / o.substeps;
  return view(s).kinetic_energy + 0.5 * o.alpha / (h0 * h0) * r.energy * diagonal * diagonal;
}

TEST(ShapeMatching, RigidPoseWithUniformVelocityStaysRigidEveryIntegrator) {
  const Eigen::MatrixX3d P = icosphere(2).V;
  const Eigen::Matrix3d Q = rotation(40, {1, 2, 3});
  const Eigen::Vector3d t(0.3, -0.2, 0.5), u(0.7, 0.1, -0.4);
  const Eigen::MatrixX3d X0 = transform(P, Q, t);
  for (Integrator i : kAll) {
    Sim s = make_sim(P, undamped(i, 1.0));
    ASSERT_TRUE(s.deformer);
    const Eigen::MatrixX3d V0 = u.transpose().replicate(P.rows(), 1);
    ASSERT_TRUE(set_simulation_state(*s.state, X0, V0, 0).is_ok());
    // Explicit Euler amplifies any deviation from the goal (rounding included) by sqrt(2) per
    // step at alpha = 1 (shape_matching.h), so it is followed for 12 steps only.
    const int frames = i == Integrator::ExplicitEuler ? 3 : 30;
    double time = 0;
    for (int f = 0; f < frames; ++f) {
      auto r = advance(s, kNoTargets, 1.0 / 60);
      ASSERT_TRUE(r.is_ok()) << name(i) << ": " << r.status().to_string();
      time += 1.0 / 60;
      const Eigen::MatrixX3d expected = X0.rowwise() + (time * u).transpose();
      ASSERT_LT(max_row_distance(s.X, expected), 1e-9) << name(i) << " frame " << f;
    }
    EXPECT_NEAR(view(s).time, time, 1e-12) << name(i);
  }
}

TEST(ShapeMatching, ABodyAtRestStaysAtRest) {
  const Eigen::MatrixX3d P = torus(12, 6, 1.0, 0.3).V;
  for (Integrator i : kAll) {
    for (MatchMode mode : {MatchMode::Rigid, MatchMode::Linear, MatchMode::Quadratic}) {
      for (int clusters : {1, 3}) {
        // The default stiffness: explicit Euler amplifies rounding by (1 + alpha)^(1/2) per step.
        ShapeMatchingOptions o = undamped(i, ShapeMatchingOptions{}.alpha);
        o.mode = mode;
        o.clusters = clusters;
        Sim s = make_sim(P, o);
        ASSERT_TRUE(advance(s, kNoTargets, 0.25).is_ok());
        EXPECT_LT(max_row_distance(s.X, P), 1e-12)
            << name(i) << " mode " << static_cast<int>(mode) << " clusters " << clusters;
        EXPECT_LT(view(s).kinetic_energy, 1e-20) << name(i);
      }
    }
  }
}

// The undamped wobble over 10,000 substeps at the default step and stiffness (alpha 0.1,
// 240 Hz): mechanical energy (kinetic + the goal spring's) relative to its start.
std::vector<double> undamped_energy(Integrator i, int steps) {
  const Eigen::MatrixX3d P = icosphere(1).V;
  ShapeMatchingOptions o = undamped(i, ShapeMatchingOptions{}.alpha);
  Sim s = make_sim(P, o);
  Eigen::MatrixX3d X0 = P;
  X0.col(0) *= 1.1;  // stretched along x
  s.X = X0;
  const double d = bounding_box(P).diagonal();
  const double h0 = o.time_step / o.substeps;
  std::vector<double> e;
  for (int k = 0; k < steps; ++k) {
    auto r = advance(s, kNoTargets, h0);
    if (!r.is_ok()) break;
    e.push_back(mechanical_energy(s, *r, o, d));
  }
  const double e0 = e.empty() ? 1.0 : e.front();
  for (double& x : e) x /= e0;
  return e;
}

// Each integrator's known behaviour on the (nearly linear) stretch mode, omega h = sqrt(alpha):
//  - symplectic Euler conserves a modified energy: the energy oscillates by O(omega h) (here
//    -5% to +31%) without drift (the last thousand steps' range is the first thousand's);
//  - RK4 loses energy by |R(i y)|^2 = 1 - y^6 / 72 per step (y = omega h; R its stability
//    function): (1 - alpha^3 / 72)^10000 = 0.870 after 10,000 steps (measured 0.872);
//  - backward Euler never gains energy and loses it all;
//  - explicit Euler gains 1 + alpha per step (|1 + i y|^2), so it is measured over 200 steps.
TEST(ShapeMatching, UndampedWobbleOverTenThousandDefaultSteps) {
  const double alpha = ShapeMatchingOptions{}.alpha;
  const std::vector<double> se = undamped_energy(Integrator::SymplecticEuler, 10000);
  ASSERT_EQ(se.size(), 10000u);
  const auto [lo0, hi0] = std::minmax_element(se.begin(), se.begin() + 1000);
  const auto [lo1, hi1] = std::minmax_element(se.end() - 1000, se.end());
  EXPECT_GT(*lo0, 0.9);
  EXPECT_LT(*hi0, 1.35);
  EXPECT_NEAR(*lo1, *lo0, 0.01);
  EXPECT_NEAR(*hi1, *hi0, 0.01);

  const std::vector<double> rk = undamped_energy(Integrator::Rk4, 10000);
  ASSERT_EQ(rk.size(), 10000u);
  EXPECT_LT(*std::max_element(rk.begin(), rk.end()), 1 + 1e-9);
  EXPECT_NEAR(rk.back(), std::pow(1 - alpha * alpha * alpha / 72, 9999), 0.01);

  const std::vector<double> ie = undamped_energy(Integrator::ImplicitEuler, 10000);
  ASSERT_EQ(ie.size(), 10000u);
  for (std::size_t k = 1; k < ie.size() && ie[k - 1] > 1e-20; ++k)
    ASSERT_LE(ie[k], ie[k - 1] * (1 + 1e-9)) << "step " << k;
  EXPECT_LT(ie.back(), 1e-20);

  const std::vector<double> ee = undamped_energy(Integrator::ExplicitEuler, 200);
  ASSERT_EQ(ee.size(), 200u);
  EXPECT_NEAR(std::pow(ee[199] / ee[149], 1.0 / 50), 1 + alpha, 0.005);
}

TEST(ShapeMatching, AlphaOneReachesTheRigidGoalInOneSymplecticStep) {
  const Eigen::MatrixX3d P = icosphere(2).V;
  const Eigen::MatrixX3d X0 = transform(perturbed(P, 0.05, 1), rotation(25, {0, 1, 1}), {1, 0, 0});
  Sim s = make_sim(P, undamped(Integrator::SymplecticEuler, 1.0));
  s.X = X0;
  const double h0 = ShapeMatchingOptions{}.time_step / ShapeMatchingOptions{}.substeps;
  auto r = advance(s, kNoTargets, h0);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(r->iterations, 1);
  // x1 = x0 + h v1 = x0 + (g - x0) = g, g the best rigid match of the rest shape to x0.
  EXPECT_LT(max_row_distance(s.X, rigid_fit(P, X0)), 1e-9);
  // And the goal energy is back to ~0 there (an oracle-free consistency check of the report).
  EXPECT_GT(rigidity_error(P, X0), 1e-3);
  EXPECT_LT(rigidity_error(P, s.X), 1e-9);
}

TEST(ShapeMatching, LinearMomentumConservedByEveryIntegratorAndMode) {
  const Eigen::MatrixX3d P = torus(12, 6, 1.0, 0.3).V;
  const Eigen::MatrixX3d X0 = perturbed(P, 0.04, 2);
  std::mt19937 rng{3};
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::MatrixX3d V0(P.rows(), 3);
  for (Eigen::Index k = 0; k < V0.size(); ++k) V0.data()[k] = u(rng);
  for (Integrator i : kAll) {
    for (MatchMode mode : {MatchMode::Rigid, MatchMode::Linear, MatchMode::Quadratic}) {
      for (int clusters : {1, 4}) {
        const std::string label = std::string(name(i)) + " mode " +
                                  std::to_string(static_cast<int>(mode)) + " clusters " +
                                  std::to_string(clusters);
        ShapeMatchingOptions o = undamped(i, 0.5);
        o.mode = mode;
        o.clusters = clusters;
        o.cluster_overlap = 1.0;
        Sim s = make_sim(P, o);
        ASSERT_TRUE(s.deformer) << label;
        if (clusters > 1) {  // the clusters do overlap (points in several, weights m / k)
          EXPECT_GT(s.model->precompute_figures().at("cluster_members"), 1.3 * P.rows());
        }
        ASSERT_TRUE(set_simulation_state(*s.state, X0, V0, 0).is_ok());
        const SimulationView v0 = view(s);
        // Explicit Euler grows the wobble by sqrt(1.5) per step at alpha = 0.5: 24 steps only.
        const double T = i == Integrator::ExplicitEuler ? 0.1 : 0.5;
        auto r = advance(s, kNoTargets, T);
        ASSERT_TRUE(r.is_ok()) << label << ": " << r.status().to_string();
        EXPECT_EQ(r->iterations, static_cast<int>(std::lround(T * 240))) << label;
        const SimulationView v1 = view(s);
        EXPECT_LT((v1.momentum - v0.momentum).norm(), 1e-11)
            << label << " momentum " << v0.momentum.transpose() << " -> "
            << v1.momentum.transpose();
        if (i == Integrator::SymplecticEuler && mode == MatchMode::Rigid) {
          EXPECT_LT((v1.angular_momentum - v0.angular_momentum).norm(), 1e-11)
              << label << " angular momentum " << v0.angular_momentum.transpose() << " -> "
              << v1.angular_momentum.transpose();
        }
      }
    }
  }
}

TEST(ShapeMatching, ReleasedBodySettlesToARigidMotionOfItsRestShape) {
  const Eigen::MatrixX3d P = cylinder(10, 6, 0.3, 2.0).V;
  const double d = bounding_box(P).diagonal();
  Eigen::MatrixX3d X0 = P;
  X0.col(2) *= 1.3;  // stretched
  X0 = perturbed(X0, 0.02, 4);
  for (Integrator i : {Integrator::SymplecticEuler, Integrator::ImplicitEuler, Integrator::Rk4}) {
    ShapeMatchingOptions o;
    o.integrator = i;
    o.alpha = 0.1;
    o.damping = 3;
    Sim s = make_sim(P, o);
    s.X = X0;
    std::vector<double> window_max;
    double first = -1;
    for (int f = 0; f < 480; ++f) {  // 8 s
      auto r = s.deformer->solve(kNoTargets, s.X, SolveOptions{}, *s.state);
      ASSERT_TRUE(r.is_ok()) << name(i) << ": " << r.status().to_string();
      const double e = mechanical_energy(s, *r, o, d);
      if (first < 0) first = e;
      if (f % 30 == 0) window_max.push_back(0);
      window_max.back() = std::max(window_max.back(), e);
    }
    // Energy decays: every half second's peak below the previous one (drag dissipates; the
    // integrators' own energy error is a fraction of a peak) until it reaches rounding level,
    // and overall at least as e^-(damping t / 2) (the wobble's rate; rigid motion decays faster).
    for (std::size_t k = 1; k < window_max.size(); ++k) {
      if (window_max[k - 1] < 1e-20 * first) break;
      EXPECT_LT(window_max[k], window_max[k - 1]) << name(i) << " window " << k;
    }
    EXPECT_LT(window_max.back(), 1e-8 * first) << name(i);
    EXPECT_GT(rigidity_error(P, X0), 0.05) << name(i);
    EXPECT_LT(rigidity_error(P, s.X), 1e-5) << name(i);
    EXPECT_LT(view(s).kinetic_energy, 1e-8 * first) << name(i);
  }
}

TEST(ShapeMatching, FreeFallFollowsTheParabolaToEachIntegratorsOrder) {
  const Eigen::MatrixX3d P = cube_surface().V;
  const double g = 9.81, T = 1.0;
  for (Integrator i : kAll) {
    double previous_error = 0;
    for (int substeps : {4, 8, 16}) {
      // A soft body (alpha 0.01): explicit Euler's growth of rounding noise, (1 + alpha)^(n/2),
      // stays below 10^3 over these n <= 960 steps.
      ShapeMatchingOptions o = undamped(i, 0.01);
      o.gravity = g;
      o.substeps = substeps;
      Sim s = make_sim(P, o);
      ASSERT_TRUE(advance(s, kNoTargets, T).is_ok());
      const double h = o.time_step / substeps;
      // The goal force of a translated body vanishes, so every point follows its integrator's
      // discrete solution of y'' = -g from rest: the parabola -g t^2 / 2 exactly for RK4, with
      // the offset -g h t / 2 (the sum h^2 (1 + 2 + ... + n)) for symplectic and backward Euler
      // and +g h t / 2 (the sum to n - 1) for explicit Euler.
      double offset = 0;
      if (i == Integrator::SymplecticEuler || i == Integrator::ImplicitEuler)
        offset = -g * h * T / 2;
      if (i == Integrator::ExplicitEuler) offset = g * h * T / 2;
      const Eigen::MatrixX3d exact = P.rowwise() + Eigen::RowVector3d(0, -g * T * T / 2, 0);
      Eigen::MatrixX3d discrete = exact;
      discrete.col(1).array() += offset;
      EXPECT_LT(max_row_distance(s.X, discrete), 1e-9) << name(i) << " substeps " << substeps;
      const double error = max_row_distance(s.X, exact);
      if (i == Integrator::Rk4) {
        EXPECT_LT(error, 1e-9);
      } else if (previous_error > 0) {
        EXPECT_NEAR(std::log2(previous_error / error), 1.0, 0.05) << name(i);
      }
      previous_error = error;
    }
  }
}

// One free point at the centre of six handles (+-x, +-y, +-z) in rigid mode: its goal is the
// centroid (its rest offset q is 0), (x + 6 u t) / 7 with uniform masses when the handles move
// at the velocity u along x, so it is a driven harmonic oscillator
//   x'' = -omega_e^2 (x - u t),  omega_e^2 = (6 / 7) alpha / h0^2,
//   x(t) = u t + a cos(omega_e t) - (u / omega_e) sin(omega_e t)  from x = a, x' = 0.
// The handles moving makes the integrators evaluate them within each step (RK4's stages at
// t + h / 2 and t + h). Returns |x(T) - the closed form| for steps of h0 / refine.
double oscillator_error(Integrator i, int refine, double T, double u) {
  Eigen::MatrixX3d P(7, 3);
  P << 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1;
  ShapeMatchingOptions o = undamped(i, 0.01);
  o.substeps = 1;  // h0 = 1/60 s: omega_e = 5.55 rad/s
  Sim s = make_sim(P, o, {1, 2, 3, 4, 5, 6});
  const double a = 0.2;
  s.X(0, 0) = a;
  const double h = o.time_step / refine;
  const int n = static_cast<int>(std::lround(T / h));
  for (int k = 0; k < n; ++k) {
    Eigen::MatrixX3d targets = P.bottomRows(6);
    targets.col(0).array() += u * (k + 1) * h;
    EXPECT_TRUE(advance(s, targets, h).is_ok());
  }
  const double omega = std::sqrt(6.0 / 7.0 * o.alpha) / o.time_step;
  const double t = n * h;
  EXPECT_LT(std::abs(s.X(0, 1)) + std::abs(s.X(0, 2)), 1e-14);
  return std::abs(s.X(0, 0) - (u * t + a * std::cos(omega * t) - u / omega * std::sin(omega * t)));
}

TEST(ShapeMatching, HarmonicCaseConvergenceOrders) {
  const double T = 1.0;
  struct Case {
    Integrator i;
    int coarse;
    double lo, hi;
  };
  // RK4 on coarser steps: on the fine ones its error meets the rounding floor.
  for (double u : {0.0, 0.5}) {
    for (const Case& c :
         {Case{Integrator::ExplicitEuler, 4, 0.85, 1.15},
          Case{Integrator::SymplecticEuler, 4, 0.85, 1.15},
          Case{Integrator::ImplicitEuler, 4, 0.85, 1.15}, Case{Integrator::Rk4, 1, 3.7, 4.3}}) {
      const double e1 = oscillator_error(c.i, c.coarse, T, u);
      const double e2 = oscillator_error(c.i, 2 * c.coarse, T, u);
      const double e3 = oscillator_error(c.i, 4 * c.coarse, T, u);
      const double order1 = std::log2(e1 / e2), order2 = std::log2(e2 / e3);
      const std::string label = std::string(name(c.i)) + " handle speed " + std::to_string(u);
      EXPECT_GT(order2, c.lo) << label << " errors " << e1 << " " << e2 << " " << e3;
      EXPECT_LT(order2, c.hi) << label << " errors " << e1 << " " << e2 << " " << e3;
      EXPECT_GT(order1, c.lo - 0.2) << label;
      RecordProperty(std::string(name(c.i)) + (u > 0 ? "_driven" : "") + "_order",
                     std::to_string(order2));
    }
  }
}

TEST(ShapeMatching, ExplicitEulerGrowsTheStiffWobbleImplicitEulerDampsIt) {
  const Eigen::MatrixX3d P = icosphere(1).V;
  const Eigen::MatrixX3d X0 = perturbed(P, 0.02, 5);
  double start = 0;
  std::vector<double> last(4, 0), peak(4, 0);
  for (Integrator i : kAll) {
    ShapeMatchingOptions o = undamped(i, 1.0);
    o.substeps = 1;  // large steps: h = 1/60 s, alpha = 1
    Sim s = make_sim(P, o);
    s.X = X0;
    bool diverged = false;
    for (int f = 0; f < 60 && !diverged; ++f) {
      auto r = s.deformer->solve(kNoTargets, s.X, SolveOptions{}, *s.state);
      if (!r.is_ok()) {
        EXPECT_EQ(i, Integrator::ExplicitEuler) << r.status().to_string();
        EXPECT_EQ(r.status().code(), ErrorCode::NumericalFailure);
        diverged = true;
        break;
      }
      const double e = r->energy + view(s).kinetic_energy * o.time_step * o.time_step /
                                       (bounding_box(P).diagonal() * bounding_box(P).diagonal());
      if (f == 0) start = std::max(start, e);
      last[static_cast<int>(i)] = e;
      peak[static_cast<int>(i)] = std::max(peak[static_cast<int>(i)], e);
    }
    if (diverged) last[static_cast<int>(i)] = INFINITY;
  }
  const int ee = static_cast<int>(Integrator::ExplicitEuler);
  const int se = static_cast<int>(Integrator::SymplecticEuler);
  const int ie = static_cast<int>(Integrator::ImplicitEuler);
  const int rk = static_cast<int>(Integrator::Rk4);
  // Explicit Euler: each mode grows by sqrt(2) per step at alpha = 1.
  EXPECT_GT(last[ee], 1e6 * start);
  // Backward Euler: unconditionally stable and dissipative.
  EXPECT_LT(last[ie], 1e-3 * start);
  // Symplectic Euler and RK4 (omega h = 1, inside both stability regions): bounded.
  EXPECT_LT(peak[se], 20 * start);
  EXPECT_LT(peak[rk], 20 * start);
}

TEST(ShapeMatching, ABodyFallsOntoTheGroundAndComesToRestOnIt) {
  const Eigen::MatrixX3d P = icosphere(2).V;  // radius 1, lowest y = -1
  for (Integrator i : {Integrator::SymplecticEuler, Integrator::ImplicitEuler, Integrator::Rk4}) {
    ShapeMatchingOptions o;
    o.integrator = i;
    o.damping = 2;
    o.gravity = 9.81;
    o.ground_y = -3.0;  // a fall of 2
    Sim s = make_sim(P, o);
    bool touched = false;
    for (int f = 0; f < 600; ++f) {  // 10 s
      ASSERT_TRUE(s.deformer->solve(kNoTargets, s.X, SolveOptions{}, *s.state).is_ok());
      const double low = s.X.col(1).minCoeff();
      ASSERT_GE(low, -3.0) << name(i) << " frame " << f;  // never below
      touched = touched || low == -3.0;
    }
    EXPECT_TRUE(touched) << name(i);
    EXPECT_EQ(s.X.col(1).minCoeff(), -3.0) << name(i);
    // At rest (it hit the ground with a kinetic energy of g * 2 = 19.6 per unit mass), the
    // centre about one radius above the ground: the few points in contact carry the weight,
    // so the ball flattens a little there (a few percent of its radius).
    EXPECT_LT(view(s).kinetic_energy, 1e-6) << name(i);
    EXPECT_NEAR(s.X.col(1).mean(), -2.0, 0.15) << name(i);
    EXPECT_LT(rigidity_error(P, s.X), 0.01) << name(i);
  }
}

// A single point is a free particle (its goal is itself): the contact rule alone decides.
TEST(ShapeMatching, RestitutionOfAParticle) {
  const Eigen::MatrixX3d P = Eigen::RowVector3d(0, 1, 0);
  for (double e : {0.0, 1.0}) {
    ShapeMatchingOptions o;
    o.damping = 0;
    o.gravity = 9.81;
    o.ground_y = 0.0;
    o.restitution = e;
    o.substeps = 16;
    Sim s = make_sim(P, o);
    double after_contact = 0;  // the highest point after the first contact
    bool touched = false;
    for (int f = 0; f < 60; ++f) {  // 1 s: the fall from 1 takes 0.45 s
      ASSERT_TRUE(s.deformer->solve(kNoTargets, s.X, SolveOptions{}, *s.state).is_ok());
      ASSERT_GE(s.X(0, 1), 0.0);
      // Contact: on the ground at the frame's end, or moving up (it bounced within the frame).
      touched = touched || s.X(0, 1) == 0.0 || (*view(s).V)(0, 1) > 0;
      if (touched) after_contact = std::max(after_contact, s.X(0, 1));
    }
    ASSERT_TRUE(touched);
    if (e == 0) {
      EXPECT_EQ(after_contact, 0.0);  // stays on the ground
    } else {
      EXPECT_GT(after_contact, 0.9);  // back up to ~ its height (the step's projection error)
      EXPECT_LE(after_contact, 1.0 + 1e-12);
    }
  }
}

TEST(ShapeMatching, GroundFrictionStopsSliding) {
  const Eigen::MatrixX3d P = cube_surface().V;  // lowest y = 0
  double slid[2];
  for (int k = 0; k < 2; ++k) {
    ShapeMatchingOptions o;
    o.alpha = 0.5;
    o.damping = 0;
    o.gravity = 9.81;
    o.ground_y = 0.0;
    o.friction = k == 0 ? 0.0 : 1.0;
    Sim s = make_sim(P, o);
    ASSERT_TRUE(
        set_simulation_state(
            *s.state, P, Eigen::MatrixX3d(Eigen::RowVector3d(1, 0, 0).replicate(P.rows(), 1)), 0)
            .is_ok());
    ASSERT_TRUE(advance(s, kNoTargets, 1.0).is_ok());
    slid[k] = s.X.col(0).mean() - P.col(0).mean();
  }
  EXPECT_NEAR(slid[0], 1.0, 0.05);  // frictionless: 1 m/s for 1 s
  EXPECT_LT(slid[1], 0.3);          // mu g = 9.81 m/s^2 stops 1 m/s within ~0.05 m
}

TEST(ShapeMatching, KinematicHandlesMeetTheirTargetsExactly) {
  const Eigen::MatrixX3d P = icosphere(2).V;
  const std::vector<int> handles{0, 5, 17, 40};
  for (Integrator i : kAll) {
    ShapeMatchingOptions o;
    o.integrator = i;
    o.gravity = 9.81;
    Sim s = make_sim(P, o, handles);
    Eigen::MatrixX3d targets = transform(rows(P, handles), rotation(30, {0, 0, 1}), {0.5, 0, 0});
    for (int f = 0; f < 20; ++f) {
      targets.col(0).array() += 0.01;
      auto r = s.deformer->solve(targets, s.X, SolveOptions{}, *s.state);
      ASSERT_TRUE(r.is_ok()) << r.status().to_string();
      for (std::size_t k = 0; k < handles.size(); ++k)
        EXPECT_EQ(s.X.row(handles[k]), targets.row(static_cast<Eigen::Index>(k))) << name(i);
    }
    // The rest of the body followed (it is pulled toward the handles' match).
    EXPECT_GT(s.X.col(0).mean() - P.col(0).mean(), 0.1) << name(i);
  }
}

TEST(ShapeMatching, PinnedHandlesHoldABodyAgainstGravity) {
  const Eigen::MatrixX3d P = icosphere(2).V;
  std::vector<int> top;
  for (Eigen::Index v = 0; v < P.rows(); ++v)
    if (P(v, 1) > 0.8) top.push_back(static_cast<int>(v));
  ShapeMatchingOptions o;
  o.gravity = 9.81;
  o.damping = 5;
  Sim s = make_sim(P, o, top);
  ASSERT_TRUE(advance(s, rows(P, top), 3.0).is_ok());
  for (int v : top) EXPECT_EQ(s.X.row(v), P.row(v));
  // It hangs: sags a little (g / omega^2 ~ 1.7 mm at alpha 0.1, 240 Hz), without falling.
  const double sag = P.col(1).mean() - s.X.col(1).mean();
  EXPECT_GT(sag, 0);
  EXPECT_LT(sag, 0.05);
}

TEST(ShapeMatching, QuadraticModeReproducesAQuadraticDeformationExactly) {
  const Eigen::MatrixX3d P = perturbed(icosphere(2).V, 0.02, 6);  // no special symmetry
  Eigen::MatrixX3d X0 = P;
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const double x = P(i, 0), y = P(i, 1), z = P(i, 2);
    X0(i, 0) += 0.2 * y * y - 0.1 * x * z + 0.05 * x;
    X0(i, 1) += 0.15 * x * x + 0.1 * y * z;
    X0(i, 2) += -0.1 * z * z + 0.2 * x * y - 0.1 * y;
  }
  X0 = transform(X0, rotation(35, {1, 1, 0}), {0, 1, 0});
  for (MatchMode mode : {MatchMode::Quadratic, MatchMode::Rigid}) {
    ShapeMatchingOptions o = undamped(Integrator::SymplecticEuler, 1.0);
    o.mode = mode;
    o.beta = 1;
    Sim s = make_sim(P, o);
    s.X = X0;
    auto r = s.deformer->solve(kNoTargets, s.X, SolveOptions{}, *s.state);
    ASSERT_TRUE(r.is_ok());
    if (mode == MatchMode::Quadratic) {
      EXPECT_LT(max_row_distance(s.X, X0), 1e-9);  // the goal is X0 itself: nothing moves
      EXPECT_LT(r->energy, 1e-20);
    } else {
      EXPECT_GT(max_row_distance(s.X, X0), 1e-2);  // a rigid goal cannot hold it
    }
  }
}

TEST(ShapeMatching, LinearModeReproducesAVolumePreservingLinearMap) {
  const Eigen::MatrixX3d P = perturbed(icosphere(2).V, 0.02, 7);
  Eigen::Matrix3d A;
  A << 1.2, 0.3, 0.0, 0.0, 1.0, 0.1, 0.0, 0.0, 1.0 / 1.2;  // det 1
  const Eigen::MatrixX3d X0 = transform(P, A, {0.1, 0.2, 0.3});
  ShapeMatchingOptions o = undamped(Integrator::SymplecticEuler, 1.0);
  o.mode = MatchMode::Linear;
  o.beta = 1;
  Sim s = make_sim(P, o);
  s.X = X0;
  // Every substep (a deviation would return after multiples of 6 steps at alpha = 1).
  for (int k = 0; k < 7; ++k) {
    ASSERT_TRUE(advance(s, kNoTargets, o.time_step / o.substeps).is_ok());
    EXPECT_LT(max_row_distance(s.X, X0), 1e-9) << "substep " << k;
  }
}

// The linear goal is divided by cbrt(det A): a uniformly scaled body is pulled back to its
// rest volume (a goal that kept the fitted scale would hold it scaled).
TEST(ShapeMatching, LinearModeRestoresTheVolume) {
  const Eigen::MatrixX3d P = perturbed(icosphere(2).V, 0.02, 9);
  ShapeMatchingOptions o;
  o.mode = MatchMode::Linear;
  o.beta = 1;
  o.damping = 5;
  Sim s = make_sim(P, o);
  s.X = 1.2 * P;
  ASSERT_GT(rigidity_error(P, s.X), 0.05);
  ASSERT_TRUE(advance(s, kNoTargets, 4.0).is_ok());
  EXPECT_LT(rigidity_error(P, s.X), 1e-4);
}

// A planar cluster does not span the normal direction: A_qq is singular, and its null space
// is filled with the rotation, so an in-plane area-preserving stretch (det 1 in the plane) is
// still a volume-preserving A and is reproduced exactly.
TEST(ShapeMatching, LinearModeOnAPlanarGridUsesTheRotationAcrossThePlane) {
  const Eigen::MatrixX3d P = grid(8, 6, 2.0, 1.5).V;  // z = 0
  Eigen::Matrix3d A = Eigen::Matrix3d::Identity();
  A(0, 0) = 1.25, A(1, 1) = 0.8, A(0, 1) = 0.2;  // in-plane, det 1
  const Eigen::MatrixX3d X0 = transform(P, rotation(30, {1, 0, 1}) * A, {0, 0.5, 0});
  ShapeMatchingOptions o = undamped(Integrator::SymplecticEuler, 1.0);
  o.mode = MatchMode::Linear;
  o.beta = 1;
  Sim s = make_sim(P, o);
  s.X = X0;
  const double h0 = o.time_step / o.substeps;
  // Checked after every substep: at alpha = 1 a deviation would oscillate with a period of
  // exactly 6 symplectic steps (eigenvalues e^(+-i pi / 3)), back at X0 after multiples of 6.
  for (int k = 0; k < 7; ++k) {
    ASSERT_TRUE(advance(s, kNoTargets, h0).is_ok());
    EXPECT_LT(max_row_distance(s.X, X0), 1e-9) << "substep " << k;
  }
  // And a rigid motion of it stays rigid in every mode.
  for (MatchMode mode : {MatchMode::Rigid, MatchMode::Linear, MatchMode::Quadratic}) {
    o.mode = mode;
    Sim r = make_sim(P, o);
    r.X = transform(P, rotation(70, {0, 1, 1}), {1, 2, 3});
    const Eigen::MatrixX3d start = r.X;
    for (int k = 0; k < 7; ++k) {
      ASSERT_TRUE(advance(r, kNoTargets, h0).is_ok());
      EXPECT_LT(max_row_distance(r.X, start), 1e-9) << static_cast<int>(mode) << " substep " << k;
    }
  }
}

TEST(ShapeMatching, PointCloudThroughTheRegistryEntry) {
  const MethodSpec spec = shape_matching_spec();
  EXPECT_EQ(spec.drives, (std::vector<std::string>{"targets", "time"}));
  EXPECT_FALSE(spec.iterative);
  EXPECT_TRUE(spec.surface && spec.volume);
  TriangleMesh cloud;
  cloud.V = perturbed(icosphere(2).V, 0.01, 8);  // no faces
  const MethodOptions options{{"gravity", "9.81"}, {"integrator", "rk4"}, {"damping", "0"}};
  auto r = OptionReader::create(spec, options);
  ASSERT_TRUE(r.is_ok());
  auto model = spec.prepare(spec, *r, Mesh{cloud}, options, {});
  ASSERT_TRUE(model.is_ok()) << model.status().to_string();
  EXPECT_EQ((*model)->method(), "shape_matching");
  auto d = (*model)->factorize({});
  ASSERT_TRUE(d.is_ok());
  auto st = (*d)->make_state();
  Eigen::MatrixX3d X = cloud.V;
  auto rep = (*d)->solve(kNoTargets, X, SolveOptions{}, *st);  // one frame, drive None
  ASSERT_TRUE(rep.is_ok());
  EXPECT_EQ(rep->iterations, 4);
  const double t = 1.0 / 60;
  EXPECT_NEAR(simulation_state(*st)->time, 0.0166666666666667, 1e-15);
  // rk4 (the enum's last choice) integrates the free fall exactly.
  EXPECT_LT(max_row_distance(X, cloud.V.rowwise() + Eigen::RowVector3d(0, -9.81 * t * t / 2, 0)),
            1e-12);

  // Area masses need faces; a bad option value is refused by name.
  const MethodOptions area{{"masses", "area"}};
  auto ra = OptionReader::create(spec, area);
  auto ma = spec.prepare(spec, *ra, Mesh{cloud}, area, {});
  ASSERT_FALSE(ma.is_ok());
  EXPECT_EQ(ma.status().code(), ErrorCode::InvalidArgument);
  const MethodOptions bad{{"alpha", "0"}};
  auto rb = OptionReader::create(spec, bad);
  auto mb = spec.prepare(spec, *rb, Mesh{cloud}, bad, {});
  ASSERT_FALSE(mb.is_ok());
  EXPECT_NE(mb.status().message().find("alpha"), std::string::npos);
}

TEST(ShapeMatching, AreaMassesOfTetMeshesSumToOne) {
  const TetMesh box = tet_box(3, 2, 2, 3.0, 1.0, 1.0);
  auto m = shape_matching_masses(Mesh{box}, MassModel::Area);
  ASSERT_TRUE(m.is_ok()) << m.status().to_string();
  EXPECT_NEAR(m->sum(), 1.0, 1e-14);
  EXPECT_GT(m->minCoeff(), 0);
}

// The angle (degrees) between the best rotations of the rest points of `a` and of `b` onto X.
double relative_angle(const Eigen::MatrixX3d& P, const Eigen::MatrixX3d& X,
                      const std::vector<int>& a, const std::vector<int>& b) {
  auto rot = [&](const std::vector<int>& ids) {
    const Eigen::MatrixX3d Pa = rows(P, ids), Xa = rows(X, ids);
    return Eigen::Matrix3d(
        Eigen::umeyama(Pa.transpose(), Xa.transpose(), false).topLeftCorner<3, 3>());
  };
  const Eigen::Matrix3d R = rot(a).transpose() * rot(b);
  return Eigen::AngleAxisd(R).angle() * 180.0 / 3.14159265358979323846;
}

TEST(ShapeMatching, TwoClustersLetABarBendAtItsJoint) {
  // A bar along x, [0, 4] x [0, 0.4] x [0, 0.4], its x <= 0.25 end pinned, under gravity.
  std::vector<Eigen::RowVector3d> pts;
  for (int i = 0; i <= 20; ++i)
    for (int j = 0; j <= 2; ++j)
      for (int k = 0; k <= 2; ++k) pts.emplace_back(0.2 * i, 0.2 * j, 0.2 * k);
  Eigen::MatrixX3d P(static_cast<Eigen::Index>(pts.size()), 3);
  std::vector<int> pinned, left, right;
  for (std::size_t v = 0; v < pts.size(); ++v) {
    P.row(static_cast<Eigen::Index>(v)) = pts[v];
    if (pts[v].x() <= 0.25) pinned.push_back(static_cast<int>(v));
    if (pts[v].x() < 1.9) left.push_back(static_cast<int>(v));
    if (pts[v].x() > 2.1) right.push_back(static_cast<int>(v));
  }
  double angle[2], tip[2];
  for (int c = 0; c < 2; ++c) {
    ShapeMatchingOptions o;
    o.alpha = 0.01;
    o.damping = 4;
    o.gravity = 9.81;
    o.clusters = c + 1;
    o.integrator = Integrator::ImplicitEuler;
    Sim s = make_sim(P, o, pinned);
    auto r = advance(s, rows(P, pinned), 4.0);
    ASSERT_TRUE(r.is_ok()) << r.status().to_string();
    EXPECT_EQ(s.model->precompute_figures().at("clusters"), c + 1);
    angle[c] = relative_angle(P, s.X, left, right);
    tip[c] = P.col(1).maxCoeff() - s.X.bottomRows(9).col(1).mean();  // the last slice
  }
  EXPECT_GT(angle[1], 2 * angle[0] + 1.0) << angle[0] << " vs " << angle[1];
  EXPECT_GT(tip[1], tip[0]);
}

TEST(ShapeMatching, RefusesBadInputs) {
  const Eigen::MatrixX3d P = cube_surface().V;
  Sim s = make_sim(P, ShapeMatchingOptions{}, {2});
  Eigen::MatrixX3d X = P;
  EXPECT_EQ(s.deformer->solve(kNoTargets, X, {}, *s.state).status().code(),
            ErrorCode::InvalidArgument);  // one target row missing
  SolveOptions so;
  so.drive.kind = Drive::Kind::Time;
  so.drive.parameter = -1;
  EXPECT_EQ(s.deformer->solve(rows(P, {2}), X, so, *s.state).status().code(),
            ErrorCode::InvalidArgument);
  Sim other = make_sim(P, ShapeMatchingOptions{}, {2});
  EXPECT_EQ(s.deformer->solve(rows(P, {2}), X, {}, *other.state).status().code(),
            ErrorCode::InvalidArgument);  // a state of another deformer
  EXPECT_FALSE(s.model->factorize({3, 3}).is_ok());
  EXPECT_FALSE(s.model->factorize({8}).is_ok());
  EXPECT_FALSE(make_shape_matching_model(P, Eigen::VectorXd::Zero(P.rows()), {}).is_ok());
  ShapeMatchingOptions bad;
  bad.beta = 2;
  EXPECT_FALSE(make_shape_matching_model(P, Eigen::VectorXd::Ones(P.rows()), bad).is_ok());
}

TEST(ShapeMatching, ZeroTimePlacesHandlesAndStepsNothing) {
  const Eigen::MatrixX3d P = cube_surface().V;
  Sim s = make_sim(P, ShapeMatchingOptions{}, {0});
  const Eigen::MatrixX3d target = Eigen::RowVector3d(2, 2, 2);
  auto r = advance(s, target, 0.0);
  ASSERT_TRUE(r.is_ok());
  EXPECT_EQ(r->iterations, 0);
  EXPECT_EQ(s.X.row(0), target.row(0));
  EXPECT_EQ(s.X.bottomRows(7), P.bottomRows(7));
}

TEST(ShapeMatching, CancelledBetweenSubsteps) {
  const Eigen::MatrixX3d P = cube_surface().V;
  ShapeMatchingOptions o;
  o.gravity = 9.81;
  Sim s = make_sim(P, o, {0});
  SolveOptions so;
  so.drive.kind = Drive::Kind::Time;
  so.drive.parameter = 1.0;  // 240 substeps
  int polls = 0;
  so.should_stop = [&polls] { return ++polls == 3; };
  const Eigen::MatrixX3d target = Eigen::RowVector3d(1, 0, 0);
  auto r = s.deformer->solve(target, s.X, so, *s.state);
  ASSERT_TRUE(r.is_ok());
  EXPECT_EQ(r->stop_reason, StopReason::Cancelled);
  EXPECT_EQ(r->iterations, 3);  // polled before substeps 2, 3 and 4: stopped before the 4th
  EXPECT_NEAR(view(s).time, 3.0 / 240, 1e-15);
  // The handle stands where 3/240 of the interval put it (linear from its rest position).
  EXPECT_LT((s.X.row(0) - Eigen::RowVector3d(3.0 / 240, 0, 0)).norm(), 1e-15);
}

TEST(ShapeMatching, KnightSwingsAfterADragAndSettles) {
  DEFORM_REQUIRE_SHARED("meshes/knight.off");
  auto mesh = read_mesh_file(shared_path("meshes/knight.off"));
  ASSERT_TRUE(mesh.is_ok()) << mesh.status().to_string();
  const Eigen::MatrixX3d P = positions(*mesh);
  const BoundingBox box = bounding_box(P);
  const double d = box.diagonal();
  std::vector<int> handle;  // the top 5% in y
  for (Eigen::Index v = 0; v < P.rows(); ++v)
    if (P(v, 1) > box.max.y() - 0.05 * (box.max.y() - box.min.y()))
      handle.push_back(static_cast<int>(v));
  ASSERT_GE(handle.size(), 3u);
  const MethodSpec spec = shape_matching_spec();
  const MethodOptions options{{"masses", "area"}, {"damping", "2"}};
  auto r = OptionReader::create(spec, options);
  auto model = spec.prepare(spec, *r, *mesh, options, {});
  ASSERT_TRUE(model.is_ok()) << model.status().to_string();
  auto deformer = (*model)->factorize(handle);
  ASSERT_TRUE(deformer.is_ok());
  auto state = (*deformer)->make_state();
  Eigen::MatrixX3d X = P;
  const Eigen::MatrixX3d rest_targets = rows(P, handle);
  // Drag the handle by 0.3 diagonals along x over 0.5 s, then hold it for 4.5 s.
  double peak_kinetic = 0, lag = 0;
  for (int f = 0; f < 300; ++f) {
    const double shift = 0.3 * d * std::min(1.0, (f + 1) / 30.0);
    const Eigen::MatrixX3d targets = rest_targets.rowwise() + Eigen::RowVector3d(shift, 0, 0);
    auto rep = (*deformer)->solve(targets, X, SolveOptions{}, *state);
    ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
    ASSERT_TRUE(X.allFinite());
    const SimulationView v = simulation_state(*state).value();
    peak_kinetic = std::max(peak_kinetic, v.kinetic_energy);
    if (f == 29) lag = shift - (X.col(0).mean() - P.col(0).mean());  // end of the drag
  }
  // It swung: the body lagged behind the handle and moved, then came to rest following it.
  EXPECT_GT(lag, 0.01 * d);
  const SimulationView v = simulation_state(*state).value();
  EXPECT_LT(v.kinetic_energy, 1e-4 * peak_kinetic);
  EXPECT_NEAR(X.col(0).mean() - P.col(0).mean(), 0.3 * d, 0.02 * d);
  EXPECT_LT(rigidity_error(P, X), 0.01);
}

// The shared scenarios' drags, one scenario frame per simulated frame (1/60 s) and the last
// held until 10 s: every frame finite, the handles on their targets, the body within reach of
// them, and the motion dying down once the drive stops.
TEST(ShapeMatching, ScenarioDragsRunTenSimulatedSeconds) {
  const std::vector<std::string> present =
      present_shared({"scenarios/knight-dance.json", "scenarios/bunny-tet-push.json"});
  for (const std::string& path : present) {
    auto sc = load_scenario(shared_path(path));
    ASSERT_TRUE(sc.is_ok()) << sc.status().to_string();
    auto mesh = load_scenario_mesh(*sc);
    ASSERT_TRUE(mesh.is_ok()) << mesh.status().to_string();
    const Eigen::MatrixX3d& P = positions(*mesh);
    const double d = bounding_box(P).diagonal();
    auto groups = GroupSet::create(sc->groups, vertex_count(*mesh));
    ASSERT_TRUE(groups.is_ok()) << groups.status().to_string();
    const MethodSpec spec = shape_matching_spec();
    const MethodOptions options{{"masses", "area"}, {"clusters", "4"}};
    auto reader = OptionReader::create(spec, options);
    auto model = spec.prepare(spec, *reader, *mesh, options, {});
    ASSERT_TRUE(model.is_ok()) << sc->name << ": " << model.status().to_string();
    auto deformer = (*model)->factorize(groups->constrained());
    ASSERT_TRUE(deformer.is_ok());
    auto state = (*deformer)->make_state();
    Eigen::MatrixX3d X = P, targets = groups->rest_targets(P);
    const int frames = static_cast<int>(sc->frames.size());
    double driven_peak = 0, held_last = 0;
    for (int f = 0; f < 600; ++f) {
      if (f < frames) {
        ASSERT_TRUE(apply_frame(*sc, f, *groups, P, targets).is_ok());
      }
      auto r = (*deformer)->solve(targets, X, SolveOptions{}, *state);
      ASSERT_TRUE(r.is_ok()) << sc->name << " frame " << f << ": " << r.status().to_string();
      ASSERT_TRUE(X.allFinite()) << sc->name << " frame " << f;
      const std::vector<int>& c = (*deformer)->constrained();
      for (std::size_t k = 0; k < c.size(); ++k)
        ASSERT_EQ(X.row(c[k]), targets.row(static_cast<Eigen::Index>(k))) << sc->name;
      ASSERT_LT(max_row_distance(X, P), 2 * d) << sc->name << " frame " << f;
      const double ke = simulation_state(*state)->kinetic_energy;
      if (f < frames) driven_peak = std::max(driven_peak, ke);
      held_last = ke;
    }
    EXPECT_GT(driven_peak, 0) << sc->name;
    EXPECT_LT(held_last, 1e-2 * driven_peak) << sc->name;
  }
}

}  // namespace
}  // namespace deform
