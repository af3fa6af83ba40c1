// Deformation transfer (transfer.h) on generated meshes and the horse (identical connectivity):
// exactness properties (rest pose, rigid motions, similarities, self-transfer of any pose and of
// linear maps), the solution being the minimizer of an independently evaluated energy, handles,
// the correspondence phase on meshes whose answer is known, and the refusals.
#include "transfer/transfer.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "common/timing.h"
#include "core/deform/deform_test_util.h"
#include "deform/method_options.h"
#include "io/mesh_io.h"
#include "mesh/primitives.h"
#include "support/test_meshes.h"
#include "transfer/correspondence.h"
#include "transfer/triangle_frames.h"

namespace deform {
namespace {

using namespace deform::testing;

using Markers = std::vector<std::pair<int, int>>;

Result<std::unique_ptr<Model>> build(const TriangleMesh& target, const TriangleMesh& source,
                                     const Markers* markers = nullptr,
                                     const MethodOptions& options = {}) {
  static const MethodSpec spec = transfer_spec();
  DEFORM_ASSIGN_OR_RETURN(const OptionReader r, OptionReader::create(spec, options));
  ModelInputs in;
  in.source_rest = &source;
  in.markers = markers;
  return spec.prepare(spec, r, Mesh{target}, options, in);
}

// Through the method's spec (prepare), as a session builds it.
Rig rig(const TriangleMesh& target, const TriangleMesh& source, const Markers* markers = nullptr,
        const std::vector<int>& constrained = {}, const MethodOptions& options = {}) {
  return rig_of(build(target, source, markers, options), constrained);
}

// From a given correspondence (make_transfer_model), without handles.
Rig rig_from(const TriangleMesh& target, const TriangleMesh& source, TriangleCorrespondence c) {
  return rig_of(make_transfer_model(target, source, std::move(c)));
}

Result<SolveReport> transfer(const Rig& r, const Eigen::MatrixX3d& pose, Eigen::MatrixX3d& X,
                             const Eigen::MatrixX3d& targets = Eigen::MatrixX3d(0, 3)) {
  SolveOptions o;
  o.drive.kind = Drive::Kind::Pose;
  o.drive.pose = &pose;
  X.setZero(r.deformer->vertex_count(), 3);
  return r.deformer->solve(targets, X, o, *r.state);
}

// A closed bumpy sphere: icosphere(level) with each vertex's radius scaled by a smooth
// function of its direction (coefficients seeded), then stretched per axis.
TriangleMesh blob(int level, unsigned seed, const Eigen::Vector3d& stretch) {
  TriangleMesh m = icosphere(level);
  std::mt19937 rng{seed};
  std::uniform_real_distribution<double> u(-0.15, 0.15);
  const double a = u(rng), b = u(rng), c = u(rng);
  for (Eigen::Index v = 0; v < m.V.rows(); ++v) {
    const Eigen::Vector3d p = m.V.row(v);
    const double r =
        1 + a * std::sin(3 * p.x()) + b * std::cos(2 * p.y() + p.z()) + c * p.x() * p.z();
    m.V.row(v) = (r * p).cwiseProduct(stretch).transpose();
  }
  return m;
}

double diagonal(const Eigen::MatrixX3d& V) {
  return bounding_box(V).diagonal();
}

// max_v |X_v - Y_v - t| for the best translation t (the mean difference).
double error_up_to_translation(const Eigen::MatrixX3d& X, const Eigen::MatrixX3d& Y) {
  const Eigen::MatrixX3d D = X - Y;
  const Eigen::RowVector3d t = D.colwise().mean();
  return (D.rowwise() - t).rowwise().norm().maxCoeff();
}

Eigen::Matrix3d rotation(double angle, Eigen::Vector3d axis) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

// A smooth non-rigid pose of a mesh: a twist about z growing with z, plus a bend.
Eigen::MatrixX3d twisted(const Eigen::MatrixX3d& V) {
  Eigen::MatrixX3d P = V;
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    const Eigen::Vector3d p = V.row(v);
    P.row(v) = (rotation(0.6 * p.z(), Eigen::Vector3d::UnitZ()) * p).transpose();
    P(v, 0) += 0.2 * p.z() * p.z();
  }
  return P;
}

TriangleMesh shared_obj(const std::string& rel) {
  auto m = read_mesh_file(shared_path(rel));
  EXPECT_TRUE(m.is_ok()) << m.status().to_string();
  return m.is_ok() ? std::get<TriangleMesh>(m.value()) : TriangleMesh{};
}

// The paper's energy sum over pairs ||Q_t - S_s||^2 of target positions X for a source pose P,
// with each target triangle's normal vertex at its least-squares optimum (computed here from
// Q_t = [x2 - x1, x3 - x1, w] V^-1: column w minimizes sum_s ||W Vi - S_s||^2, a linear fit
// along the third row r3 of Vi).
double brute_energy(const TriangleMesh& target, const TriangleMesh& source,
                    const std::vector<std::pair<int, int>>& pairs, const Eigen::MatrixX3d& X,
                    const Eigen::MatrixX3d& P) {
  double e = 0;
  for (std::size_t i = 0; i < pairs.size();) {
    const int t = pairs[i].second;
    std::vector<Eigen::Matrix3d> S;
    for (; i < pairs.size() && pairs[i].second == t; ++i) {
      const Eigen::Vector3i f = source.F.row(pairs[i].first);
      S.push_back(
          triangle_frame(P.row(f[0]), P.row(f[1]), P.row(f[2])) *
          triangle_frame(source.V.row(f[0]), source.V.row(f[1]), source.V.row(f[2])).inverse());
    }
    const Eigen::Vector3i g = target.F.row(t);
    const Eigen::Matrix3d Vi =
        triangle_frame(target.V.row(g[0]), target.V.row(g[1]), target.V.row(g[2])).inverse();
    Eigen::Matrix3d W;
    W.col(0) = (X.row(g[1]) - X.row(g[0])).transpose();
    W.col(1) = (X.row(g[2]) - X.row(g[0])).transpose();
    W.col(2).setZero();
    const Eigen::RowVector3d r3 = Vi.row(2);
    Eigen::Vector3d w = Eigen::Vector3d::Zero();
    for (const auto& s : S) w += (s - W * Vi) * r3.transpose();
    W.col(2) = w / (static_cast<double>(S.size()) * r3.squaredNorm());
    for (const auto& s : S) e += (W * Vi - s).squaredNorm();
  }
  return e;
}

TEST(Transfer, SourceRestPoseGivesTheTargetRest) {
  const TriangleMesh source = blob(3, 0, {1, 1, 1}), target = blob(3, 1, {1.4, 0.8, 1.1});
  Rig r = rig(target, source);
  ASSERT_TRUE(r.deformer);
  Eigen::MatrixX3d X;
  auto rep = transfer(r, source.V, X);
  ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
  EXPECT_LT((X - target.V).cwiseAbs().maxCoeff(), 1e-9 * diagonal(target.V));
  EXPECT_LT(rep->energy, 1e-12);  // E expanded as k|Q|^2 - 2<Q, Sigma> + sum |S|^2: rounding of ~3
  EXPECT_EQ(rep->stop_reason, StopReason::Direct);
}

TEST(Transfer, RigidMotionOfTheSourceRotatesTheTarget) {
  const TriangleMesh source = blob(3, 2, {1, 1, 1}), target = blob(3, 3, {0.7, 1.3, 1.0});
  Rig r = rig(target, source);
  ASSERT_TRUE(r.deformer);
  std::mt19937 rng{0};
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::Matrix3d R = rotation(2.5 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)));
    const Eigen::RowVector3d t(u(rng), 5 * u(rng), u(rng));
    const Eigen::MatrixX3d pose = (source.V * R.transpose()).rowwise() + t;
    Eigen::MatrixX3d X;
    auto rep = transfer(r, pose, X);
    ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
    const Eigen::MatrixX3d rotated = target.V * R.transpose();
    EXPECT_LT(error_up_to_translation(X, rotated), 1e-9 * diagonal(target.V)) << "trial " << trial;
    // The centroid rule: the target's centroid moves by the source's mean displacement.
    const Eigen::RowVector3d moved = X.colwise().mean() - target.V.colwise().mean();
    const Eigen::RowVector3d expected = pose.colwise().mean() - source.V.colwise().mean();
    EXPECT_LT((moved - expected).norm(), 1e-9 * diagonal(target.V)) << "trial " << trial;
  }
}

TEST(Transfer, UniformScaleAndRotationCarryOverToADifferentTarget) {
  const TriangleMesh source = blob(2, 4, {1, 1, 1}), target = blob(2, 5, {1.2, 1, 0.6});
  Rig r = rig(target, source);
  ASSERT_TRUE(r.deformer);
  const Eigen::Matrix3d A = 1.7 * rotation(0.8, {1, 2, 3});
  Eigen::MatrixX3d X;
  ASSERT_TRUE(transfer(r, source.V * A.transpose(), X).is_ok());
  EXPECT_LT(error_up_to_translation(X, target.V * A.transpose()), 1e-9 * diagonal(X));
}

TEST(Transfer, SelfTransferReproducesAnyPoseAndAnyLinearMap) {
  const TriangleMesh mesh = blob(3, 6, {1, 1, 2});
  Rig r = rig(mesh, mesh);
  ASSERT_TRUE(r.deformer);
  Eigen::MatrixX3d X;
  const Eigen::MatrixX3d pose = twisted(mesh.V);
  auto rep = transfer(r, pose, X);
  ASSERT_TRUE(rep.is_ok()) << rep.status().to_string();
  EXPECT_LT((X - pose).cwiseAbs().maxCoeff(), 1e-9 * diagonal(pose));
  // Linear precision: a general linear map (shear, anisotropic scale; and one with a
  // reflection) of the source gives that map of the target.
  Eigen::Matrix3d A;
  A << 1.3, 0.4, -0.2, 0.1, 0.7, 0.3, -0.25, 0.2, 1.6;
  for (const Eigen::Matrix3d& L :
       {A, Eigen::Matrix3d(A * Eigen::Vector3d(1, -1, 1).asDiagonal())}) {
    const Eigen::MatrixX3d mapped = mesh.V * L.transpose();
    ASSERT_TRUE(transfer(r, mapped, X).is_ok());
    EXPECT_LT((X - mapped).cwiseAbs().maxCoeff(), 1e-9 * diagonal(mapped))
        << "det " << L.determinant();
  }
}

TEST(Transfer, TheResultMinimizesThePapersEnergy) {
  const TriangleMesh source = blob(2, 7, {1, 1, 1}), target = blob(2, 8, {1, 1.5, 0.9});
  auto c = identical_correspondence(source, target);
  ASSERT_TRUE(c.is_ok());
  const auto pairs = c->pairs;
  const Rig r = rig_from(target, source, std::move(c).value());
  ASSERT_TRUE(r.deformer);
  const Eigen::MatrixX3d pose = twisted(source.V);
  Eigen::MatrixX3d X;
  auto rep = transfer(r, pose, X);
  ASSERT_TRUE(rep.is_ok());
  const double e = brute_energy(target, source, pairs, X, pose);
  EXPECT_GT(e, 1e-3);  // a pose the target cannot follow exactly
  EXPECT_NEAR(rep->energy, e / static_cast<double>(pairs.size()), 1e-9 * e);
  // Any perturbation of the vertices raises it (E is quadratic with its minimum at X).
  std::mt19937 rng{0};
  std::normal_distribution<double> g(0, 1e-3);
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::MatrixX3d Y = X;
    for (Eigen::Index i = 0; i < Y.size(); ++i) Y.data()[i] += g(rng);
    EXPECT_GT(brute_energy(target, source, pairs, Y, pose), e) << "trial " << trial;
  }
}

TEST(Transfer, MatchesThePapersFullSystemWithNormalVertexUnknowns) {
  // The oracle: the paper's least squares as written, min ||A x - c|| over the target's
  // vertices and one normal vertex per target triangle, one row block per pair (so a target
  // triangle with k sources weighs k times), vertex 0 held at rest; solved densely by QR.
  // The model eliminates the normal vertices per triangle and pins the translation otherwise;
  // both agree up to a translation.
  const TriangleMesh source = blob(3, 15, {1, 1, 1}), target = blob(2, 15, {1.2, 0.9, 1});
  Markers markers;  // the coarse target's vertices are the fine source's first ones
  for (int v = 0; v < target.vertex_count(); v += 7) markers.emplace_back(v, v);
  auto c = marker_correspondence(source, target, markers);
  ASSERT_TRUE(c.is_ok()) << c.status().to_string();
  const auto pairs = c->pairs;
  ASSERT_GT(pairs.size(), 2 * static_cast<std::size_t>(target.face_count()));  // several per target
  const Rig r = rig_from(target, source, std::move(c).value());
  ASSERT_TRUE(r.deformer);
  const Eigen::MatrixX3d pose = twisted(source.V);
  Eigen::MatrixX3d X;
  ASSERT_TRUE(transfer(r, pose, X).is_ok());

  const Eigen::Index n = target.vertex_count(), m = target.face_count();
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3 * static_cast<Eigen::Index>(pairs.size()), n + m);
  Eigen::MatrixXd C(A.rows(), 3);
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const auto [s, t] = pairs[p];
    const Eigen::Vector3i fs = source.F.row(s), ft = target.F.row(t);
    const Eigen::Matrix3d S =
        triangle_frame(pose.row(fs[0]), pose.row(fs[1]), pose.row(fs[2])) *
        triangle_frame(source.V.row(fs[0]), source.V.row(fs[1]), source.V.row(fs[2])).inverse();
    const Eigen::Matrix3d Vi =
        triangle_frame(target.V.row(ft[0]), target.V.row(ft[1]), target.V.row(ft[2])).inverse();
    // Q = [x2 - x1, x3 - x1, x4 - x1] Vi: column j of Q is sum_i (x_{i+1} - x1) Vi(i, j).
    const Eigen::Index cols[4] = {ft[0], ft[1], ft[2], n + t};
    for (int j = 0; j < 3; ++j) {
      const Eigen::Index row = 3 * static_cast<Eigen::Index>(p) + j;
      for (int i = 0; i < 3; ++i) {
        A(row, cols[i + 1]) += Vi(i, j);
        A(row, cols[0]) -= Vi(i, j);
      }
      C.row(row) = S.col(j).transpose();  // coordinate r of column j
    }
  }
  // Hold vertex 0 at rest: move its column to the right-hand side.
  C -= A.col(0) * target.V.row(0);
  const Eigen::MatrixXd Y = A.rightCols(n + m - 1).colPivHouseholderQr().solve(C);
  Eigen::MatrixX3d want(n, 3);
  want.row(0) = target.V.row(0);
  want.bottomRows(n - 1) = Y.topRows(n - 1);
  EXPECT_LT(error_up_to_translation(X, want), 1e-9 * diagonal(want));
  EXPECT_GT(error_up_to_translation(want, target.V), 1e-2);  // a pose, not the rest shape
}

TEST(Transfer, HandlesMeetTheirTargetsAndKeepRigidMotionsExact) {
  const TriangleMesh source = blob(3, 9, {1, 1, 1}), target = blob(3, 10, {1.1, 0.9, 1.3});
  const std::vector<int> handles{0, 17, 200, 401};
  Rig r = rig(target, source, nullptr, handles);
  ASSERT_TRUE(r.deformer);
  EXPECT_EQ(r.deformer->constrained(), handles);
  const Eigen::Matrix3d R = rotation(1.1, {0.3, -1, 0.5});
  const Eigen::RowVector3d t(0.5, -2, 1);
  const Eigen::MatrixX3d moved = (target.V * R.transpose()).rowwise() + t;
  Eigen::MatrixX3d T(4, 3), X;
  for (int k = 0; k < 4; ++k) T.row(k) = moved.row(handles[k]);
  ASSERT_TRUE(transfer(r, (source.V * R.transpose()).rowwise() + t, X, T).is_ok());
  EXPECT_LT((X - moved).cwiseAbs().maxCoeff(), 1e-9 * diagonal(X));
  // Handles elsewhere: met exactly, and the rest of the mesh no longer rigid.
  T.row(0) += Eigen::RowVector3d(0.3, 0, 0);
  ASSERT_TRUE(transfer(r, (source.V * R.transpose()).rowwise() + t, X, T).is_ok());
  for (int k = 0; k < 4; ++k) EXPECT_EQ(X.row(handles[k]), T.row(k));
  EXPECT_GT(error_up_to_translation(X, moved), 1e-3);
}

TEST(Transfer, EachComponentFollowsTheSourcesMeanDisplacement) {
  // Two spheres, no handles: each is pinned internally, then translated by the source's mean
  // displacement; a pure translation of the source moves both by it.
  TriangleMesh one = blob(2, 11, {1, 1, 1});
  TriangleMesh two;
  two.V.resize(2 * one.V.rows(), 3);
  two.V << one.V, (one.V.rowwise() + Eigen::RowVector3d(4, 0, 0));
  two.F.resize(2 * one.F.rows(), 3);
  two.F << one.F, (one.F.array() + static_cast<int>(one.V.rows())).matrix();
  Rig r = rig(two, two);
  ASSERT_TRUE(r.deformer);
  const Eigen::RowVector3d t(1, 2, 3);
  Eigen::MatrixX3d X;
  ASSERT_TRUE(transfer(r, two.V.rowwise() + t, X).is_ok());
  EXPECT_LT(((X - two.V).rowwise() - t).cwiseAbs().maxCoeff(), 1e-9 * diagonal(two.V));
}

TEST(Transfer, WeightlessTrianglesTakeNoPart) {
  // A zero-area triangle (its third corner on the first edge) whose third corner is in no
  // other triangle: no frame, no term; that vertex is a component of its own and follows the
  // source's mean displacement, the rest stays exact.
  TriangleMesh m = blob(2, 16, {1, 1, 1});
  const int a = m.F(0, 0), b = m.F(0, 1), extra = m.vertex_count();
  m.V.conservativeResize(extra + 1, 3);
  m.V.row(extra) = 0.5 * (m.V.row(a) + m.V.row(b));
  m.F.conservativeResize(m.F.rows() + 1, 3);
  m.F.row(m.F.rows() - 1) << a, b, extra;
  Rig r = rig(m, m);
  ASSERT_TRUE(r.deformer);
  EXPECT_EQ(r.model->precompute_figures().at("target_triangles_covered"), m.face_count() - 1);
  Eigen::MatrixX3d X;
  ASSERT_TRUE(transfer(r, m.V, X).is_ok());
  EXPECT_LT((X - m.V).cwiseAbs().maxCoeff(), 1e-9 * diagonal(m.V));
  const Eigen::Matrix3d R = rotation(0.7, {0, 1, 1});
  const Eigen::MatrixX3d pose = m.V * R.transpose();
  ASSERT_TRUE(transfer(r, pose, X).is_ok());
  EXPECT_LT(error_up_to_translation(X.topRows(extra), pose.topRows(extra)), 1e-9 * diagonal(m.V));
  const Eigen::RowVector3d shift = pose.colwise().mean() - m.V.colwise().mean();
  EXPECT_LT((X.row(extra) - m.V.row(extra) - shift).norm(), 1e-12);
}

TEST(Transfer, TheCorrespondencePhaseMatchesAMeshToItself) {
  // The source deformed toward itself, with markers at their own positions, stays at rest
  // (every term is zero there), so each triangle's nearest compatible centroid is its own.
  const TriangleMesh mesh = blob(3, 12, {1, 1.2, 0.8});
  Markers markers;
  for (int v = 0; v < mesh.vertex_count(); v += 37) markers.emplace_back(v, v);
  auto c = marker_correspondence(mesh, mesh, markers);
  ASSERT_TRUE(c.is_ok()) << c.status().to_string();
  EXPECT_LT((c->deformed_source - mesh.V).cwiseAbs().maxCoeff(), 1e-9 * diagonal(mesh.V));
  ASSERT_EQ(c->pairs.size(), static_cast<std::size_t>(mesh.face_count()));
  for (std::size_t p = 0; p < c->pairs.size(); ++p) {
    EXPECT_EQ(c->pairs[p].first, c->pairs[p].second) << "pair " << p;
  }
  EXPECT_EQ(c->normal_fallbacks, 0);
}

TEST(Transfer, MarkersBetweenDifferentConnectivitiesCoverTheTarget) {
  // A coarse blob onto a finer, stretched copy of the same shape (icosphere 2 -> 3: every
  // coarse vertex is a fine vertex too, at the same direction), markers on a few of them.
  const TriangleMesh source = blob(2, 13, {1, 1, 1}), target = blob(3, 13, {1.3, 1, 0.8});
  Markers markers;  // (target vertex, source vertex): icosphere levels share their first vertices
  for (int v = 0; v < source.vertex_count(); v += 9) markers.emplace_back(v, v);
  const auto start = Clock::now();
  Rig r = rig(target, source, &markers);
  ASSERT_TRUE(r.deformer);
  const auto figures = r.model->precompute_figures();
  std::printf("correspondence of %d -> %d triangles: %.1f ms, %g pairs, closest distance %.2e\n",
              source.face_count(), target.face_count(), ms_since(start), figures.at("pairs"),
              figures.at("closest_distance"));
  EXPECT_EQ(figures.at("target_triangles_covered"), target.face_count());
  EXPECT_EQ(figures.at("normal_fallbacks"), 0);
  // Any correspondence keeps the identity and rigid motions exact.
  Eigen::MatrixX3d X;
  ASSERT_TRUE(transfer(r, source.V, X).is_ok());
  EXPECT_LT((X - target.V).cwiseAbs().maxCoeff(), 1e-9 * diagonal(target.V));
  const Eigen::Matrix3d R = rotation(0.9, {1, 1, 0});
  ASSERT_TRUE(transfer(r, source.V * R.transpose(), X).is_ok());
  EXPECT_LT(error_up_to_translation(X, target.V * R.transpose()), 1e-9 * diagonal(target.V));
  // Without the stretch (the same shape at two resolutions), the fine mesh follows the coarse
  // one's twist: close to the same twist of the fine mesh.
  const TriangleMesh same = blob(3, 13, {1, 1, 1});
  Rig s = rig(same, source, &markers);
  ASSERT_TRUE(s.deformer);
  ASSERT_TRUE(transfer(s, twisted(source.V), X).is_ok());
  const Eigen::MatrixX3d want = twisted(same.V);
  const double err = error_up_to_translation(X, want);
  std::printf("twist transferred coarse -> fine: max error %.3f of the diagonal\n",
              err / diagonal(want));
  EXPECT_LT(err, 0.05 * diagonal(want));
}

TEST(Transfer, IdenticalConnectivityHorse) {
  DEFORM_REQUIRE_SHARED("meshes/transfer/horse_ref.obj");
  const TriangleMesh ref = shared_obj("meshes/transfer/horse_ref.obj");
  const TriangleMesh pose = shared_obj("meshes/transfer/horse-04.obj");
  // The horse in pose 04 as the target (same triangles, other geometry): the reference pose
  // gives it back, a rigid motion rotates it.
  const auto start = Clock::now();
  Rig r = rig(pose, ref);
  ASSERT_TRUE(r.deformer);
  std::printf("horse model + factorization: %.1f ms\n", ms_since(start));
  Eigen::MatrixX3d X;
  ASSERT_TRUE(transfer(r, ref.V, X).is_ok());
  EXPECT_LT((X - pose.V).cwiseAbs().maxCoeff(), 1e-9 * diagonal(pose.V));
  const Eigen::Matrix3d R = rotation(2.0, {0.2, 1, -0.4});
  ASSERT_TRUE(transfer(r, ref.V * R.transpose(), X).is_ok());
  EXPECT_LT(error_up_to_translation(X, pose.V * R.transpose()), 1e-9 * diagonal(pose.V));
  // Self-transfer: the horse onto itself reproduces pose 04 exactly.
  Rig self = rig(ref, ref);
  ASSERT_TRUE(self.deformer);
  auto rep = transfer(self, pose.V, X);
  ASSERT_TRUE(rep.is_ok());
  EXPECT_LT((X - pose.V).cwiseAbs().maxCoeff(), 1e-9 * diagonal(pose.V));
  std::printf("horse self-transfer: %.2f ms per pose (%.2f back-substitution)\n", rep->total_ms,
              rep->global_ms);
  EXPECT_EQ(rep->iterations, 1);
  // Poses 01 and 07 fold a few of the horse's own triangles over: copied exactly, those folds
  // are the source's, so the anti-inversion leaves them (one back-substitution, exact).
  for (const char* name : {"meshes/transfer/horse-01.obj", "meshes/transfer/horse-07.obj"}) {
    const TriangleMesh p = shared_obj(name);
    auto r2 = transfer(self, p.V, X);
    ASSERT_TRUE(r2.is_ok()) << name;
    EXPECT_LT((X - p.V).cwiseAbs().maxCoeff(), 1e-9 * diagonal(p.V)) << name;
    EXPECT_EQ(r2->iterations, 1) << name;
  }
}

TEST(Transfer, Refusals) {
  const TriangleMesh source = blob(2, 14, {1, 1, 1}), other = blob(3, 14, {1, 1, 1});
  // No source, or different triangles without markers.
  {
    static const MethodSpec spec = transfer_spec();
    const OptionReader r = OptionReader::create(spec, {}).value();
    auto m = spec.prepare(spec, r, Mesh{source}, {}, ModelInputs{});
    ASSERT_FALSE(m.is_ok());
    EXPECT_NE(m.status().to_string().find("source_rest"), std::string::npos);
  }
  auto m = build(other, source);
  ASSERT_FALSE(m.is_ok());
  EXPECT_EQ(m.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(m.status().to_string().find("markers"), std::string::npos);
  const Markers bad{{0, 0}, {5, source.vertex_count()}};
  m = build(other, source, &bad);
  ASSERT_FALSE(m.is_ok());
  EXPECT_NE(m.status().to_string().find("marker 1"), std::string::npos) << m.status().to_string();
  const Markers twice{{0, 3}, {5, 3}};
  m = build(other, source, &twice);
  ASSERT_FALSE(m.is_ok());
  EXPECT_NE(m.status().to_string().find("already marked"), std::string::npos);
  m = build(source, source, nullptr, {{"correspondence", "markers"}});
  ASSERT_FALSE(m.is_ok());
  m = build(source, source, nullptr, {{"closest_steps", "-1"}});
  ASSERT_FALSE(m.is_ok());

  // Constraint sets: empty accepted, unsorted or out of range refused; solves need a pose of
  // the source's size.
  Rig r = rig(source, source);
  ASSERT_TRUE(r.deformer);
  EXPECT_FALSE(r.model->factorize({3, 1}).is_ok());
  EXPECT_FALSE(r.model->factorize({source.vertex_count()}).is_ok());
  Eigen::MatrixX3d X = Eigen::MatrixX3d::Zero(source.vertex_count(), 3);
  auto rep = r.deformer->solve(Eigen::MatrixX3d(0, 3), X, SolveOptions{}, *r.state);
  ASSERT_FALSE(rep.is_ok());
  EXPECT_NE(rep.status().to_string().find("pose"), std::string::npos);
  const Eigen::MatrixX3d short_pose = source.V.topRows(10);
  rep = transfer(r, short_pose, X);
  ASSERT_FALSE(rep.is_ok());
  Eigen::MatrixX3d nan_pose = source.V;
  nan_pose(7, 1) = std::nan("");
  rep = transfer(r, nan_pose, X);
  ASSERT_FALSE(rep.is_ok());
  EXPECT_NE(rep.status().to_string().find("vertex 7"), std::string::npos);
}

}  // namespace
}  // namespace deform
