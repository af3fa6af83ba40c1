#include "deform/lse.h"

#include <gtest/gtest.h>

#include <Eigen/QR>
#include <Eigen/SVD>
#include <cmath>
#include <iostream>
#include <random>
#include <sstream>

#include "core/deform/deform_test_util.h"
#include "laplacian/adjacency.h"
#include "laplacian/cotan_laplacian.h"
#include "laplacian/uniform_laplacian.h"
#include "mesh/primitives.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using namespace deform::testing;

const char* kWeights[] = {"cotan", "uniform"};

Result<SolveReport> run(Rig& r, const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                        int threads = 1) {
  SolveOptions o;
  o.threads = threads;
  return r.deformer->solve(targets, X, o, *r.state);
}

double scale_of(const TriangleMesh& m) {
  return bounding_box(m.V).diagonal();
}

// ---------------------------------------------------------------------------------------------
// The exact cases: the similarity family (lse.h, "Exactness").

TEST(Lse, HandlesAtRestGiveTheRestMesh) {
  for (const char* w : kWeights) {
    for (const auto* a : good_meshes()) {
      const std::vector<int> c = spread_constraints(a->mesh, 5, 0);
      Rig r = make_rig("lse", a->mesh, {{"weights", w}}, c);
      ASSERT_TRUE(r.deformer) << a->name;
      Eigen::MatrixX3d X = Eigen::MatrixX3d::Zero(a->mesh.vertex_count(), 3);
      auto rep = run(r, rows(a->mesh.V, c), X);
      ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
      EXPECT_LT(max_row_distance(X, a->mesh.V), 1e-10 * scale_of(a->mesh)) << a->name << " " << w;
      EXPECT_LT(rep->energy, 1e-20) << a->name << " " << w;
      EXPECT_EQ(rep->stop_reason, StopReason::Direct);
      EXPECT_EQ(rep->iterations, 1);
      EXPECT_TRUE(rep->converged);
      EXPECT_FALSE(r.deformer->iterative());
    }
  }
}

TEST(Lse, TranslatingEveryHandleTranslatesTheMesh) {
  const Eigen::Vector3d t(-0.7, 0.25, 3.0);
  for (const char* w : kWeights) {
    for (const auto* a : good_meshes()) {
      const std::vector<int> c = spread_constraints(a->mesh, 4, 1);
      Rig r = make_rig("lse", a->mesh, {{"weights", w}}, c);
      ASSERT_TRUE(r.deformer);
      const Eigen::MatrixX3d moved = transform(a->mesh.V, Eigen::Matrix3d::Identity(), t);
      Eigen::MatrixX3d X = a->mesh.V;
      auto rep = run(r, rows(moved, c), X);
      ASSERT_TRUE(rep.is_ok());
      EXPECT_LT(max_row_distance(X, moved), 1e-10 * scale_of(a->mesh)) << a->name << " " << w;
      EXPECT_LT(rep->energy, 1e-20) << a->name << " " << w;
    }
  }
}

TEST(Lse, UniformScalingOfEveryHandleAboutAnyCentreScalesTheMesh) {
  // Only the handles of one cap region are given; the rest follows as s (p - centre) + centre.
  std::mt19937 rng{7};
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (const char* w : kWeights) {
    for (const auto* a : good_meshes()) {
      const std::vector<int> c = spread_constraints(a->mesh, 7, 2);
      Rig r = make_rig("lse", a->mesh, {{"weights", w}}, c);
      ASSERT_TRUE(r.deformer);
      for (double s : {1.7, 0.6}) {
        const Eigen::Vector3d centre(u(rng), u(rng), u(rng));
        const Eigen::MatrixX3d scaled =
            transform(a->mesh.V, s * Eigen::Matrix3d::Identity(), (1.0 - s) * centre);
        Eigen::MatrixX3d X = a->mesh.V;
        auto rep = run(r, rows(scaled, c), X);
        ASSERT_TRUE(rep.is_ok());
        EXPECT_LT(max_row_distance(X, scaled), 1e-9 * scale_of(a->mesh))
            << a->name << " " << w << " s=" << s << " centre " << centre.transpose() << " (seed 7)";
        EXPECT_LT(rep->energy, 1e-18) << a->name << " " << w;
      }
    }
  }
}

TEST(Lse, SmallRotationOfEveryHandleIsReproducedToSecondOrder) {
  // A cylinder held at both ends, both ends rotated by theta about an oblique axis through the
  // origin: the linearized similarities are exact to first order, so the error to the rotated
  // mesh must shrink like theta^2 (slope 2 between theta, theta/2, theta/4).
  const TriangleMesh m = cylinder(16, 12, 0.5, 2.0);
  std::vector<int> c;
  for (int v = 0; v < m.vertex_count(); ++v)
    if (m.V(v, 2) < 0.3 || m.V(v, 2) > 1.7) c.push_back(v);
  for (const char* w : kWeights) {
    Rig r = make_rig("lse", m, {{"weights", w}}, c);
    ASSERT_TRUE(r.deformer);
    double err[3];
    const double deg[3] = {8.0, 4.0, 2.0};
    for (int k = 0; k < 3; ++k) {
      const Eigen::MatrixX3d rotated = transform(
          m.V, rotation(deg[k], Eigen::Vector3d(1.0, -0.5, 2.0)), Eigen::Vector3d::Zero());
      Eigen::MatrixX3d X = m.V;
      ASSERT_TRUE(run(r, rows(rotated, c), X).is_ok());
      err[k] = max_row_distance(X, rotated);
    }
    for (int k = 0; k < 2; ++k) {
      const double slope = std::log2(err[k] / err[k + 1]);
      EXPECT_NEAR(slope, 2.0, 0.15) << w << ": max error " << err[k] << " at " << deg[k]
                                    << " degrees, " << err[k + 1] << " at " << deg[k + 1];
    }
    EXPECT_GT(err[2], 0);
    EXPECT_LT(err[0], 0.05) << w;  // and small in absolute terms (bbox diagonal ~2.2)
  }
}

// ---------------------------------------------------------------------------------------------
// An independent construction: the paper's 7-unknown least squares per vertex (its matrix A_i,
// solved by dense QR, not the closed form of lse.cpp), the dense 3n x 3n matrix M, and the
// constrained least-squares problem min ||M x|| solved by QR on the unconstrained columns (no
// normal equations).

struct DenseLse {
  Eigen::MatrixXd M;  // 3n x 3n, unknown 3v + a
};

DenseLse dense_lse(const TriangleMesh& m, bool cotan) {
  const int n = m.vertex_count();
  const VertexAdjacency g = vertex_adjacency(n, m.F);
  const Eigen::MatrixXd L =
      cotan ? Eigen::MatrixXd(*cotan_laplacian(m)) : Eigen::MatrixXd(umbrella_operator(g));
  const Eigen::MatrixXd delta = L * m.V;
  DenseLse out;
  out.M = Eigen::MatrixXd::Zero(3 * n, 3 * n);
  for (int i = 0; i < n; ++i) {
    std::vector<int> ring{i};
    for (int p = g.offsets[i]; p < g.offsets[i + 1]; ++p) ring.push_back(g.neighbors[p]);
    const int k = static_cast<int>(ring.size());
    // Rows of A_i for ring vertex j, unknowns (s, h1, h2, h3, tx, ty, tz) (the paper's eq. 5).
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3 * k, 7);
    for (int r = 0; r < k; ++r) {
      const Eigen::Vector3d v = m.V.row(ring[r]).transpose();
      A.row(3 * r + 0) << v.x(), 0, v.z(), -v.y(), 1, 0, 0;
      A.row(3 * r + 1) << v.y(), -v.z(), 0, v.x(), 0, 1, 0;
      A.row(3 * r + 2) << v.z(), v.y(), -v.x(), 0, 0, 0, 1;
    }
    // (A^T A)^{-1} A^T: the parameters as a linear function of the ring's deformed coordinates.
    const Eigen::MatrixXd P =
        A.colPivHouseholderQr().solve(Eigen::MatrixXd::Identity(3 * k, 3 * k));
    const Eigen::Vector3d d = delta.row(i).transpose();
    Eigen::Matrix<double, 3, 4> D;  // T delta = D (s, h1, h2, h3)
    D << d.x(), 0, d.z(), -d.y(), d.y(), -d.z(), 0, d.x(), d.z(), d.y(), -d.x(), 0;
    const Eigen::MatrixXd G = D * P.topRows(4);  // 3 x 3k
    for (int j = 0; j < n; ++j)
      for (int a = 0; a < 3; ++a) out.M(3 * i + a, 3 * j + a) += L(i, j);
    for (int r = 0; r < k; ++r) out.M.block(3 * i, 3 * ring[r], 3, 3) -= G.block(0, 3 * r, 3, 3);
  }
  return out;
}

TEST(Lse, MatchesTheDenseLeastSquaresSolutionOfThePaperFormulation) {
  struct Case {
    std::string name;
    TriangleMesh mesh;
  };
  TriangleMesh bent = jittered_grid(6, 0.3, 2);
  for (int v = 0; v < bent.vertex_count(); ++v) bent.V(v, 2) = 0.2 * std::sin(3.0 * bent.V(v, 0));
  const Case cases[] = {{"icosphere(1)", icosphere(1)},
                        {"jittered_grid(6) bent", bent},
                        {"torus(10,6)", torus(10, 6, 1.0, 0.4)}};
  for (const Case& cs : cases) {
    for (const char* w : kWeights) {
      const TriangleMesh& m = cs.mesh;
      const std::vector<int> c = spread_constraints(m, 4, 3);
      Rig r = make_rig("lse", m, {{"weights", w}}, c);
      ASSERT_TRUE(r.deformer);
      Eigen::MatrixX3d targets = rows(m.V, c);
      for (Eigen::Index k = 0; k < targets.rows(); ++k) {
        const double z = targets(k, 2);
        targets.row(k) = (rotation(50.0 * z, Eigen::Vector3d(1, 1, 0)) * targets.row(k).transpose())
                             .transpose() +
                         Eigen::RowVector3d(0.1, 0.0, 0.3 * z);
      }
      Eigen::MatrixX3d X = m.V;
      auto rep = run(r, targets, X);
      ASSERT_TRUE(rep.is_ok());
      EXPECT_EQ(rows(X, c), targets);

      const DenseLse dl = dense_lse(m, std::string(w) == "cotan");
      const int n = m.vertex_count();
      std::vector<char> is_c(n, 0);
      for (int v : c) is_c[v] = 1;
      std::vector<int> uc;
      for (int v = 0; v < n; ++v)
        if (!is_c[v]) uc.push_back(v);
      Eigen::MatrixXd Mu(3 * n, 3 * uc.size());
      Eigen::VectorXd rhs = Eigen::VectorXd::Zero(3 * n);
      for (std::size_t k = 0; k < uc.size(); ++k)
        Mu.middleCols(3 * k, 3) = dl.M.middleCols(3 * uc[k], 3);
      for (std::size_t k = 0; k < c.size(); ++k)
        rhs -= dl.M.middleCols(3 * c[k], 3) * targets.row(k).transpose();
      const Eigen::VectorXd xu = Mu.colPivHouseholderQr().solve(rhs);
      Eigen::MatrixX3d Xd = X;
      for (std::size_t k = 0; k < uc.size(); ++k) Xd.row(uc[k]) = xu.segment(3 * k, 3).transpose();
      EXPECT_LT(max_row_distance(X, Xd), 1e-9 * scale_of(m)) << cs.name << " " << w;
      Eigen::VectorXd x(3 * n);
      for (int v = 0; v < n; ++v) x.segment(3 * v, 3) = X.row(v).transpose();
      const Eigen::MatrixXd L = std::string(w) == "cotan"
                                    ? Eigen::MatrixXd(*cotan_laplacian(m))
                                    : Eigen::MatrixXd(umbrella_operator(vertex_adjacency(n, m.F)));
      const double energy = (dl.M * x).squaredNorm() / (L * m.V).squaredNorm();
      EXPECT_NEAR(rep->energy, energy, 1e-10 * energy) << cs.name << " " << w;
      EXPECT_GT(rep->energy, 1e-4) << cs.name << " " << w << ": the edit should cost something";
    }
  }
}

// ---------------------------------------------------------------------------------------------
// The point of the method: rotating handles rotate the details (Laplacian editing shears them).

// A bar with surface detail: a cylinder whose radius ripples around and along it.
TriangleMesh ribbed_bar() {
  TriangleMesh m = cylinder(24, 48, 0.5, 6.0);
  for (int v = 0; v < m.vertex_count(); ++v) {
    const double a = std::atan2(m.V(v, 1), m.V(v, 0)), z = m.V(v, 2);
    const double f = 1.0 + 0.12 * std::sin(6.0 * a) * std::cos(4.0 * z);
    m.V(v, 0) *= f;
    m.V(v, 1) *= f;
  }
  return m;
}

// Shape measures of a deformed mesh X against the rest mesh.
struct Distortion {
  double arap = 0;         // normalized spokes-and-rims ARAP energy (brute_force_energy)
  double similarity = 0;   // mean over vertices of the residual of the best similarity (rotation
                           // and uniform scale) fit of the closed 1-ring, relative to its size:
                           // min_{R,s} sum |x_j - xc - s R (p_j - pc)|^2 / sum |x_j - xc|^2
  double conformal = 0;    // mean over faces of sigma_1 / sigma_2 - 1 of the deformation gradient
  double edge_length = 0;  // rms of |x_j - x_i| / |p_j - p_i| - 1 over the edges
};

Distortion distortion(const TriangleMesh& m, const Eigen::MatrixX3d& X) {
  Distortion out;
  out.arap = brute_force_energy(m, X, true);
  const VertexAdjacency g = vertex_adjacency(m.vertex_count(), m.F);
  double edges = 0, e2 = 0;
  for (int i = 0; i < m.vertex_count(); ++i) {
    std::vector<int> ring{i};
    for (int p = g.offsets[i]; p < g.offsets[i + 1]; ++p) {
      const int j = g.neighbors[p];
      ring.push_back(j);
      const double ratio = (X.row(j) - X.row(i)).norm() / (m.V.row(j) - m.V.row(i)).norm();
      e2 += (ratio - 1) * (ratio - 1);
      edges += 1;
    }
    Eigen::Vector3d pc = Eigen::Vector3d::Zero(), xc = Eigen::Vector3d::Zero();
    for (int j : ring) pc += m.V.row(j).transpose(), xc += X.row(j).transpose();
    pc /= ring.size(), xc /= ring.size();
    Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
    double pp = 0, xx = 0;
    for (int j : ring) {
      S += (X.row(j).transpose() - xc) * (m.V.row(j).transpose() - pc).transpose();
      pp += (m.V.row(j).transpose() - pc).squaredNorm();
      xx += (X.row(j).transpose() - xc).squaredNorm();
    }
    const double t = (fit_rotation_svd(S).transpose() * S).trace();  // optimal s = t / pp
    out.similarity += (xx - t * t / pp) / xx;
  }
  out.similarity /= m.vertex_count();
  out.edge_length = std::sqrt(e2 / edges);
  for (int f = 0; f < m.face_count(); ++f) {
    const Eigen::Vector3d p0 = m.V.row(m.F(f, 0)), e1 = m.V.row(m.F(f, 1)).transpose() - p0,
                          e2f = m.V.row(m.F(f, 2)).transpose() - p0;
    const Eigen::Vector3d u = e1.normalized(), w = e1.cross(e2f).cross(e1).normalized();
    Eigen::Matrix2d P;
    P << e1.dot(u), e2f.dot(u), e1.dot(w), e2f.dot(w);
    Eigen::Matrix<double, 3, 2> E;
    E.col(0) = (X.row(m.F(f, 1)) - X.row(m.F(f, 0))).transpose();
    E.col(1) = (X.row(m.F(f, 2)) - X.row(m.F(f, 0))).transpose();
    const Eigen::Matrix<double, 3, 2> J = E * P.inverse();
    const Eigen::Vector2d sv = Eigen::JacobiSVD<Eigen::Matrix<double, 3, 2>>(J).singularValues();
    out.conformal += sv[0] / sv[1] - 1;
  }
  out.conformal /= m.face_count();
  return out;
}

std::string describe(const Distortion& d) {
  std::ostringstream s;
  s << "ARAP energy " << d.arap << ", 1-ring similarity-fit residual " << d.similarity
    << ", conformal distortion " << d.conformal << ", edge-length rms " << d.edge_length;
  return s.str();
}

TEST(Lse, RotatedHandleBendsTheBarKeepingItsDetailFarBetterThanLaplacianEditing) {
  // The bar (6 long, radius 0.5, ripples of 12% of the radius) stands on its bottom (z < 0.3,
  // fixed); its top (z > 5.7) is the handle: turned by 60 or 90 degrees about y and moved to
  // where a circular arc of the bar's length with that end angle ends, i.e. the pose of a bent
  // bar. Laplacian editing keeps delta in the global frame: the cross-sections near the handle
  // do not turn, so they shear (and the ripples with them); LSE turns them with the handle. The
  // result is measured by distortion() (ARAP energy, similarity fit of every 1-ring, conformal
  // distortion of every face); LSE must be clearly better on each.
  //
  // Not asserted (LSE's own limitation, lse.h): edge lengths (LSE lets the details scale), and
  // twists: turning the handle about the bar's own axis by 60-90 degrees distorts LSE's result
  // more than Laplacian editing's (measured: ARAP energy 0.018 / 0.056 against 0.009 / 0.021).
  const TriangleMesh m = ribbed_bar();
  std::vector<int> c;
  for (int v = 0; v < m.vertex_count(); ++v)
    if (m.V(v, 2) < 0.3 || m.V(v, 2) > 5.7) c.push_back(v);
  const double length = 6.0;
  const Eigen::Vector3d top(0, 0, length);
  for (const char* w : kWeights) {
    Rig lse = make_rig("lse", m, {{"weights", w}}, c);
    Rig lap = make_rig("laplacian", m, {{"weights", w}}, c);
    ASSERT_TRUE(lse.deformer && lap.deformer);
    for (double degrees : {60.0, 90.0}) {
      const double theta = degrees * 3.14159265358979323846 / 180.0, radius = length / theta;
      const Eigen::Vector3d end(radius * (1 - std::cos(theta)), 0, radius * std::sin(theta));
      const Eigen::Matrix3d Q = rotation(degrees, Eigen::Vector3d(0, 1, 0));
      Eigen::MatrixX3d targets = rows(m.V, c);
      for (Eigen::Index k = 0; k < targets.rows(); ++k)
        if (targets(k, 2) > length / 2)
          targets.row(k) = (Q * (targets.row(k).transpose() - top) + end).transpose();
      Eigen::MatrixX3d Xs = m.V, Xl = m.V;
      ASSERT_TRUE(run(lse, targets, Xs).is_ok());
      ASSERT_TRUE(run(lap, targets, Xl).is_ok());
      const Distortion ds = distortion(m, Xs), dl = distortion(m, Xl);
      std::ostringstream msg;
      msg << w << " weights, handle turned by " << degrees
          << " degrees:\n  LSE:       " << describe(ds) << "\n  Laplacian: " << describe(dl);
      const bool cotan = std::string(w) == "cotan";
      EXPECT_LT(ds.arap, (cotan ? 0.5 : 0.7) * dl.arap) << msg.str();
      EXPECT_LT(ds.similarity, 0.5 * dl.similarity) << msg.str();
      EXPECT_LT(ds.conformal, 0.6 * dl.conformal) << msg.str();
      std::cout << "[ figures  ] " << msg.str() << "\n";
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Errors and plumbing.

TriangleMesh two_spheres() {
  const TriangleMesh a = icosphere(1);
  TriangleMesh m;
  m.V.resize(2 * a.vertex_count(), 3);
  m.F.resize(2 * a.face_count(), 3);
  m.V << a.V, (a.V.rowwise() + Eigen::RowVector3d(3, 0, 0));
  m.F << a.F, (a.F.array() + a.vertex_count()).matrix();
  return m;
}

TEST(Lse, ComponentWithoutConstraintIsRefusedNamingIt) {
  const TriangleMesh m = two_spheres();
  auto model = prepare_model("lse", Mesh{m}, {{"free_components", "refuse"}});
  ASSERT_TRUE(model.is_ok()) << model.status().to_string();
  const auto s = (*model)->factorize({0, 5, 9, 17}).status();  // first sphere only
  EXPECT_EQ(s.code(), ErrorCode::FailedPrecondition);
  EXPECT_NE(s.message().find("1 connected component has"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("42 vertices starting at vertex 42"), std::string::npos)
      << s.message();
  EXPECT_TRUE((*model)->factorize({0, 5, 9, 17, 42, 50, 60}).is_ok());
}

TEST(Lse, TooFewOrCollinearConstraintsAreRefused) {
  // One or two constrained vertices, or collinear ones, leave a (linearized) rotation free.
  const TriangleMesh g = grid(4, 4);  // 25 vertices, row-major: vertex 5 r + c at (c, r) / 4
  auto model = prepare_model("lse", Mesh{g}, {});
  ASSERT_TRUE(model.is_ok());
  for (const std::vector<int>& c :
       {std::vector<int>{3}, std::vector<int>{0, 24}, std::vector<int>{0, 1, 2, 3, 4},
        std::vector<int>{0, 6, 12, 18}}) {
    const auto s = (*model)->factorize(c).status();
    EXPECT_EQ(s.code(), ErrorCode::InvalidArgument) << ::testing::PrintToString(c);
    EXPECT_NE(s.message().find("non-collinear"), std::string::npos) << s.message();
  }
  EXPECT_TRUE((*model)->factorize({0, 4, 20}).is_ok());
  // Empty, unsorted and out-of-range sets get the common errors.
  EXPECT_EQ((*model)->factorize({}).status().code(), ErrorCode::InvalidArgument);
  EXPECT_EQ((*model)->factorize({4, 0, 20}).status().code(), ErrorCode::InvalidArgument);
  EXPECT_EQ((*model)->factorize({0, 4, 25}).status().code(), ErrorCode::InvalidArgument);
}

TEST(Lse, DeformsMeshesWithDegenerateFaces) {
  expect_finite_on_degenerate_faces("lse");
  expect_finite_on_degenerate_faces("lse", {{"weights", "uniform"}});
}

TEST(Lse, SolveChecksItsInputsAndIsIndependentOfThreadsAndBackend) {
  const TriangleMesh m = icosphere(3);
  const std::vector<int> c = spread_constraints(m, 13, 4);
  Eigen::MatrixX3d targets = rows(m.V, c);
  for (Eigen::Index k = 0; k < targets.rows(); ++k)
    if (targets(k, 2) > 0.3) targets.row(k) += Eigen::RowVector3d(0.3, -0.2, 0.4);
  Rig r = make_rig("lse", m, {}, c);
  ASSERT_TRUE(r.deformer);
  Eigen::MatrixX3d X1 = m.V, X2 = m.V;
  ASSERT_TRUE(run(r, targets, X1, 1).is_ok());
  ASSERT_TRUE(run(r, targets, X2, 2).is_ok());
  EXPECT_EQ(X1, X2) << "the 2-thread back-substitution must give the same bits";
  for (const char* backend : {"cholmod", "eigen"}) {
    for (const char* ordering : {"amd", "metis"}) {
      if (std::string(backend) == "eigen" && std::string(ordering) == "metis") continue;
      Rig b = make_rig("lse", m, {{"solver", backend}, {"ordering", ordering}}, c);
      ASSERT_TRUE(b.deformer);
      Eigen::MatrixX3d Xb = m.V;
      ASSERT_TRUE(run(b, targets, Xb).is_ok());
      EXPECT_LT(max_row_distance(Xb, X1), 1e-10) << backend << "/" << ordering;
    }
  }
  Eigen::MatrixX3d bad = targets;
  bad(1, 2) = std::nan("");
  auto s = run(r, bad, X1).status();
  EXPECT_EQ(s.code(), ErrorCode::InvalidArgument);
  EXPECT_NE(s.message().find("target 1"), std::string::npos) << s.message();
  EXPECT_EQ(run(r, targets.topRows(3), X1).status().code(), ErrorCode::InvalidArgument);
  Eigen::MatrixX3d short_x = m.V.topRows(10);
  EXPECT_EQ(run(r, targets, short_x).status().code(), ErrorCode::InvalidArgument);
  Rig other = make_rig("lse", m, {}, c);
  EXPECT_EQ(r.deformer->solve(targets, X1, {}, *other.state).status().code(),
            ErrorCode::InvalidArgument);
  EXPECT_EQ(r.model->method(), "lse");
  EXPECT_GT(r.deformer->memory_bytes(), r.model->memory_bytes());
}

}  // namespace
}  // namespace deform
