// The paper's horse -> camel transfer (../shared/meshes/transfer): the correspondence phase from
// the 107 marker pairs, then the gallop poses carried onto the camel. Checks what must hold
// whatever the figures: every camel triangle has a source, the markers' triangles correspond,
// the transferred poses are finite and no triangle collapses, triangles stay oriented as their
// corresponding horse triangles turn them, the markers move the way the horse's do, and the
// camel's deformation gradients follow the horse's much more closely than the rest pose does.
// Prints the figures (correspondence time, ms per pose, flips, gradient residuals). And the
// requirement of issue 17: no camel triangle folds over in any pose, while the camel still
// follows the horse's gradients closely wherever the horse's triangles keep their shape.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "common/timing.h"
#include "io/marker_pairs.h"
#include "io/mesh_io.h"
#include "mesh/triangle_shape.h"
#include "support/test_meshes.h"
#include "transfer/correspondence.h"
#include "transfer/transfer.h"
#include "transfer/triangle_frames.h"

namespace deform {
namespace {

using namespace deform::testing;

const char* kPoses[] = {"horse-01.obj", "horse-04.obj", "horse-07.obj"};

// Solve options that transfer the horse posed as `pose` (kept alive by the caller).
SolveOptions posed(const Eigen::MatrixX3d& pose) {
  SolveOptions o;
  o.drive.kind = Drive::Kind::Pose;
  o.drive.pose = &pose;
  return o;
}

// A horse triangle whose gradient has det below this is squashed: det = (area ratio)^(3/2)
// with the normal vertex at sqrt(area) (triangle_frames.h), so its area shrank below 40%. Where
// the horse itself nearly collapses, the camel's least-squares fit can turn a triangle over.
constexpr double kCompressed = 0.25;
// The share of camel triangles that may turn against their horse triangles' turn (the cofactor
// of the mean gradient applied to the rest normal). Not zero: where the horse squashes a
// triangle that many camel triangles copy (around the head), or where the correspondence maps
// camel triangles onto horse triangles whose rest normals are far off theirs, that turn is an
// unreliable reference, and the camel follows its own surroundings instead (the
// anti-inversion, transfer.h, gives such regions rotations taken from their surroundings,
// which can turn them further from these references). What must be zero is a fold of the
// camel's own surface: HorseCamel.NoCamelTriangleFoldsOver.
constexpr double kFlipAllowance = 0.005;

TriangleMesh load(const std::string& name) {
  auto m = read_mesh_file(shared_path("meshes/transfer/" + name));
  if (!m.is_ok()) ADD_FAILURE() << m.status().to_string();
  return m.is_ok() ? std::get<TriangleMesh>(m.value()) : TriangleMesh{};
}

// horse_camel.cons lists "horse vertex, camel vertex"; returned as the markers' (target =
// camel vertex, source = horse vertex) pairs (ffd/controls.h's order).
std::vector<std::pair<int, int>> load_markers() {
  auto file = read_marker_pairs_file(shared_path("meshes/transfer/horse_camel.cons"));
  if (!file.is_ok()) ADD_FAILURE() << file.status().to_string();
  std::vector<std::pair<int, int>> markers;
  if (file.is_ok())
    for (const auto& [horse, camel] : *file) markers.emplace_back(camel, horse);
  return markers;
}

struct Shared {
  TriangleMesh horse, camel;
  std::vector<std::pair<int, int>> markers;
  TriangleCorrespondence correspondence;
  std::unique_ptr<Model> model;
  std::unique_ptr<Deformer> deformer;
  double correspondence_ms = 0, model_ms = 0, factorize_ms = 0;
};

class HorseCamel : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (shared_path("meshes/transfer/camel_ref.obj").empty()) return;
    s_ = new Shared;
    s_->horse = load("horse_ref.obj");
    s_->camel = load("camel_ref.obj");
    s_->markers = load_markers();
    auto start = Clock::now();
    auto c = marker_correspondence(s_->horse, s_->camel, s_->markers);
    s_->correspondence_ms = ms_since(start);
    if (!c.is_ok()) {
      ADD_FAILURE() << c.status().to_string();
      return;
    }
    s_->correspondence = c.value();
    start = Clock::now();
    auto m = make_transfer_model(s_->camel, s_->horse, std::move(c).value());
    s_->model_ms = ms_since(start);
    if (!m.is_ok()) {
      ADD_FAILURE() << m.status().to_string();
      return;
    }
    s_->model = std::move(m).value();
    start = Clock::now();
    auto d = s_->model->factorize({});
    s_->factorize_ms = ms_since(start);
    if (!d.is_ok()) {
      ADD_FAILURE() << d.status().to_string();
      return;
    }
    s_->deformer = std::move(d).value();
    std::printf("horse %d V / %d F -> camel %d V / %d F, %zu markers\n", s_->horse.vertex_count(),
                s_->horse.face_count(), s_->camel.vertex_count(), s_->camel.face_count(),
                s_->markers.size());
    std::printf(
        "correspondence %.0f ms (deformation %.0f, matching %.0f), model %.0f ms, "
        "factorization %.0f ms, %zu pairs, %d normal fallbacks\n",
        s_->correspondence_ms, s_->correspondence.deformation_ms, s_->correspondence.matching_ms,
        s_->model_ms, s_->factorize_ms, s_->correspondence.pairs.size(),
        s_->correspondence.normal_fallbacks);
    std::printf("closest-point distance per step (of the camel's diagonal %.3f):",
                bounding_box(s_->camel.V).diagonal());
    for (double d2 : s_->correspondence.closest_distance) std::printf(" %.4f", d2);
    std::printf("\n");
  }
  static void TearDownTestSuite() {
    delete s_;
    s_ = nullptr;
  }
  void SetUp() override {
    DEFORM_REQUIRE_SHARED("meshes/transfer/camel_ref.obj");
    ASSERT_TRUE(s_ && s_->deformer) << "the setup failed";
  }
  static Shared* s_;
};
Shared* HorseCamel::s_ = nullptr;

TEST_F(HorseCamel, EveryCamelTriangleHasASourceAndMarkersCorrespond) {
  const Shared& s = *s_;
  std::vector<char> covered(static_cast<std::size_t>(s.camel.face_count()), 0);
  for (const auto& [src, tgt] : s.correspondence.pairs) covered[static_cast<std::size_t>(tgt)] = 1;
  int uncovered = 0;
  for (int f = 0; f < s.camel.face_count(); ++f) {
    const Eigen::Vector3i t = s.camel.F.row(f);
    if (!covered[static_cast<std::size_t>(f)] &&
        !weightless_triangle(s.camel.V.row(t[0]), s.camel.V.row(t[1]), s.camel.V.row(t[2])))
      ++uncovered;
  }
  EXPECT_EQ(uncovered, 0);
  // The deformed horse meets the camel at every marker (hard constraints).
  for (const auto& [c, h] : s.markers)
    EXPECT_EQ(s.correspondence.deformed_source.row(h), s.camel.V.row(c)) << "marker " << h;
  // A marker's triangles correspond: some pair joins a horse triangle at the horse vertex with
  // a camel triangle at the camel vertex.
  int matched = 0;
  std::vector<int> unmatched;
  for (const auto& [c, h] : s.markers) {
    bool found = false;
    for (const auto& [src, tgt] : s.correspondence.pairs) {
      if ((s.horse.F.row(src).array() == h).any() && (s.camel.F.row(tgt).array() == c).any()) {
        found = true;
        break;
      }
    }
    if (found)
      ++matched;
    else
      unmatched.push_back(h);
  }
  std::printf("markers whose triangles correspond: %d of %zu\n", matched, s.markers.size());
  EXPECT_EQ(matched, static_cast<int>(s.markers.size()));
}

// Per camel triangle, the mean of its sources' gradients from horse pose P.
std::vector<Eigen::Matrix3d> mapped_gradients(const Shared& s, const Eigen::MatrixX3d& P) {
  const Eigen::MatrixXd Q = deformation_gradients(s.horse.V, P, s.horse.F);
  std::vector<Eigen::Matrix3d> sum(static_cast<std::size_t>(s.camel.face_count()),
                                   Eigen::Matrix3d::Zero());
  std::vector<int> count(sum.size(), 0);
  for (const auto& [src, tgt] : s.correspondence.pairs) {
    sum[static_cast<std::size_t>(tgt)] +=
        Eigen::Map<const Eigen::Matrix3d>(Q.row(src).eval().data());
    ++count[static_cast<std::size_t>(tgt)];
  }
  for (std::size_t t = 0; t < sum.size(); ++t)
    if (count[t] > 0) sum[t] /= count[t];
  return sum;
}

Eigen::Vector3d face_normal(const Eigen::MatrixX3d& X, const Eigen::Vector3i& f) {
  return (X.row(f[1]) - X.row(f[0])).cross(X.row(f[2]) - X.row(f[0])).transpose();
}

// Per triangle of F, the sum of the unit normals at X of the triangles sharing a vertex with it
// (one sharing an edge counts twice), from the lists of triangles at each vertex.
Eigen::Vector3d normals_around(const Eigen::MatrixX3d& X, const Eigen::MatrixX3i& F,
                               const std::vector<std::vector<int>>& at, int f) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k)
    for (int g : at[static_cast<std::size_t>(F(f, k))])
      if (g != f) sum += face_normal(X, F.row(g)).normalized();
  return sum;
}

std::vector<std::vector<int>> triangles_at(const TriangleMesh& m) {
  std::vector<std::vector<int>> at(static_cast<std::size_t>(m.vertex_count()));
  for (int f = 0; f < m.face_count(); ++f)
    for (int k = 0; k < 3; ++k) at[static_cast<std::size_t>(m.F(f, k))].push_back(f);
  return at;
}

// Issue 17's requirement: transferring the horse's gallop poses gives the camel no flipped
// triangle. Flipped = folded over: a triangle whose normal points against the sum of the
// normals of the triangles around it (sharing a vertex), where at rest it agreed with them
// (the camel's rest orientation against its surroundings; all but a few dozen agree). This is
// the camel's own surface, whatever the correspondence and whatever the horse does (the horse
// itself folds a few triangles in poses 01 and 07; none of the camel's may). Without the
// anti-inversion (transfer.h) the least-squares fit folds some in every pose.
// So that an answer that barely moves cannot pass, it also asserts the transfer's quality:
// where every horse triangle of a camel triangle keeps its shape (gradient det >= 0.25 and not
// folded itself), the camel's gradient stays within 20% of the distance between the horse's
// and the identity (the rest pose), on average, and the camel's mean vertex displacement
// (without translation) is at least half the horse's, scaled by the meshes' diagonals.
TEST_F(HorseCamel, NoCamelTriangleFoldsOver) {
  const Shared& s = *s_;
  auto state = s.deformer->make_state();
  const std::vector<std::vector<int>> camel_at = triangles_at(s.camel),
                                      horse_at = triangles_at(s.horse);
  std::vector<char> smooth(static_cast<std::size_t>(s.camel.face_count()), 0);
  int smooth_count = 0;
  for (int f = 0; f < s.camel.face_count(); ++f) {
    const Eigen::Vector3d n0 = face_normal(s.camel.V, s.camel.F.row(f));
    smooth[static_cast<std::size_t>(f)] =
        n0.squaredNorm() > 0 && n0.dot(normals_around(s.camel.V, s.camel.F, camel_at, f)) > 0;
    smooth_count += smooth[static_cast<std::size_t>(f)];
  }
  EXPECT_GE(smooth_count, 0.999 * s.camel.face_count());
  const double camel_diag = bounding_box(s.camel.V).diagonal();
  const double horse_diag = bounding_box(s.horse.V).diagonal();
  for (const char* name : kPoses) {
    const TriangleMesh pose = load(name);
    ASSERT_EQ(pose.F, s.horse.F) << name;
    const SolveOptions o = posed(pose.V);
    Eigen::MatrixX3d X = Eigen::MatrixX3d::Zero(s.camel.vertex_count(), 3);
    auto r = s.deformer->solve(Eigen::MatrixX3d(0, 3), X, o, *state);
    ASSERT_TRUE(r.is_ok()) << name << ": " << r.status().to_string();

    int folded = 0;
    for (int f = 0; f < s.camel.face_count(); ++f)
      if (smooth[static_cast<std::size_t>(f)] &&
          face_normal(X, s.camel.F.row(f)).dot(normals_around(X, s.camel.F, camel_at, f)) < 0)
        ++folded;

    // The horse's well-shaped triangles in this pose, and the camel triangles all of whose
    // horse triangles are.
    const Eigen::MatrixXd Q = deformation_gradients(s.horse.V, pose.V, s.horse.F);
    std::vector<char> shaped(static_cast<std::size_t>(s.horse.face_count()), 0);
    int horse_folded = 0;
    for (int f = 0; f < s.horse.face_count(); ++f) {
      const Eigen::RowVectorXd q = Q.row(f);
      const bool fold = face_normal(pose.V, s.horse.F.row(f))
                                .dot(normals_around(pose.V, s.horse.F, horse_at, f)) < 0 &&
                        face_normal(s.horse.V, s.horse.F.row(f))
                                .dot(normals_around(s.horse.V, s.horse.F, horse_at, f)) > 0;
      horse_folded += fold;
      shaped[static_cast<std::size_t>(f)] =
          !fold && Eigen::Map<const Eigen::Matrix3d>(q.data()).determinant() >= kCompressed;
    }
    std::vector<char> all_shaped(static_cast<std::size_t>(s.camel.face_count()), 1);
    for (const auto& [src, tgt] : s.correspondence.pairs)
      if (!shaped[static_cast<std::size_t>(src)]) all_shaped[static_cast<std::size_t>(tgt)] = 0;
    const std::vector<Eigen::Matrix3d> S = mapped_gradients(s, pose.V);
    double residual = 0, baseline = 0;
    int counted = 0;
    for (int f = 0; f < s.camel.face_count(); ++f) {
      const Eigen::Vector3i t = s.camel.F.row(f);
      if (!all_shaped[static_cast<std::size_t>(f)] ||
          weightless_triangle(s.camel.V.row(t[0]), s.camel.V.row(t[1]), s.camel.V.row(t[2])))
        continue;
      const Eigen::Matrix3d T =
          triangle_frame(X.row(t[0]), X.row(t[1]), X.row(t[2])) *
          triangle_frame(s.camel.V.row(t[0]), s.camel.V.row(t[1]), s.camel.V.row(t[2])).inverse();
      const Eigen::Matrix3d& M = S[static_cast<std::size_t>(f)];
      residual += (T - M).norm();
      baseline += (Eigen::Matrix3d::Identity() - M).norm();
      ++counted;
    }
    auto spread = [](const Eigen::MatrixX3d& D) {
      return (D.rowwise() - D.colwise().mean()).rowwise().norm().mean();
    };
    const double camel_moved = spread(X - s.camel.V) / camel_diag;
    const double horse_moved = spread(pose.V - s.horse.V) / horse_diag;
    std::printf(
        "%s: folded %d of %d (the horse folds %d of its own); %d back-substitutions, %.2f ms; "
        "over the %d camel triangles with well-shaped horse triangles mean |T - S| %.4f "
        "(rest pose %.4f); mean displacement without translation %.4f of the diagonal "
        "(horse %.4f)\n",
        name, folded, smooth_count, horse_folded, r->iterations, r->total_ms, counted,
        residual / counted, baseline / counted, camel_moved, horse_moved);
    EXPECT_EQ(folded, 0) << name;
    EXPECT_GT(counted, 0.9 * s.camel.face_count()) << name;
    EXPECT_LT(residual, 0.2 * baseline) << name;
    EXPECT_GT(camel_moved, 0.5 * horse_moved) << name;
  }
}

TEST_F(HorseCamel, GallopPosesTransferToTheCamel) {
  const Shared& s = *s_;
  auto state = s.deformer->make_state();
  const double diag = bounding_box(s.camel.V).diagonal();
  {
    // Whatever the correspondence, the horse's reference pose gives the camel's.
    const SolveOptions o = posed(s.horse.V);
    Eigen::MatrixX3d X = Eigen::MatrixX3d::Zero(s.camel.vertex_count(), 3);
    ASSERT_TRUE(s.deformer->solve(Eigen::MatrixX3d(0, 3), X, o, *state).is_ok());
    EXPECT_LT((X - s.camel.V).cwiseAbs().maxCoeff(), 1e-9 * diag);
  }
  for (const char* name : kPoses) {
    const TriangleMesh pose = load(name);
    ASSERT_EQ(pose.F, s.horse.F) << name;
    const SolveOptions o = posed(pose.V);
    Eigen::MatrixX3d X = Eigen::MatrixX3d::Zero(s.camel.vertex_count(), 3);
    std::vector<double> ms;
    SolveReport last;
    for (int rep = 0; rep < 5; ++rep) {
      auto r = s.deformer->solve(Eigen::MatrixX3d(0, 3), X, o, *state);
      ASSERT_TRUE(r.is_ok()) << name << ": " << r.status().to_string();
      ms.push_back(r->total_ms);
      last = *r;
    }
    std::sort(ms.begin(), ms.end());
    ASSERT_TRUE(X.allFinite()) << name;

    // Collapsed triangles (weightless now, not at rest), and flips: against the rest normal,
    // and against the turn the corresponding horse triangles make (the cofactor of their mean
    // gradient applied to the rest normal).
    const std::vector<Eigen::Matrix3d> S = mapped_gradients(s, pose.V);
    int collapsed = 0, flipped_rest = 0, flipped_source = 0, flipped_compressed = 0, counted = 0;
    double residual = 0, baseline = 0;
    for (int f = 0; f < s.camel.face_count(); ++f) {
      const Eigen::Vector3i t = s.camel.F.row(f);
      if (weightless_triangle(s.camel.V.row(t[0]), s.camel.V.row(t[1]), s.camel.V.row(t[2])))
        continue;
      if (weightless_triangle(X.row(t[0]), X.row(t[1]), X.row(t[2]))) ++collapsed;
      const Eigen::Vector3d n0 = face_normal(s.camel.V, t), n = face_normal(X, t);
      if (n.dot(n0) < 0) ++flipped_rest;
      const Eigen::Matrix3d& M = S[static_cast<std::size_t>(f)];
      const Eigen::Matrix3d cof = M.determinant() * M.inverse().transpose();
      if (n.dot(cof * n0) < 0) {
        ++flipped_source;
        if (M.determinant() < kCompressed) ++flipped_compressed;
      }
      // Gradient reproduction: the camel's own gradient (normal vertex from its posed normal).
      const Eigen::Matrix3d T =
          triangle_frame(X.row(t[0]), X.row(t[1]), X.row(t[2])) *
          triangle_frame(s.camel.V.row(t[0]), s.camel.V.row(t[1]), s.camel.V.row(t[2])).inverse();
      residual += (T - M).norm();
      baseline += (Eigen::Matrix3d::Identity() - M).norm();
      ++counted;
    }
    residual /= counted;
    baseline /= counted;
    int horse_flipped = 0, horse_compressed = 0;
    const Eigen::MatrixXd Q = deformation_gradients(s.horse.V, pose.V, s.horse.F);
    for (int f = 0; f < s.horse.face_count(); ++f) {
      const Eigen::Vector3i t = s.horse.F.row(f);
      if (face_normal(pose.V, t).dot(face_normal(s.horse.V, t)) < 0) ++horse_flipped;
      if (Eigen::Map<const Eigen::Matrix3d>(Q.row(f).eval().data()).determinant() < kCompressed)
        ++horse_compressed;
    }

    // Marker motion: the camel's displacement at a marker against the horse's, both without
    // their mean displacement, where the horse moves by more than 2% of the camel's diagonal.
    const Eigen::RowVector3d horse_mean = (pose.V - s.horse.V).colwise().mean();
    const Eigen::RowVector3d camel_mean = (X - s.camel.V).colwise().mean();
    int moving = 0, agreeing = 0;
    double cos_sum = 0;
    for (const auto& [c, h] : s.markers) {
      const Eigen::RowVector3d dh = pose.V.row(h) - s.horse.V.row(h) - horse_mean;
      const Eigen::RowVector3d dc = X.row(c) - s.camel.V.row(c) - camel_mean;
      if (dh.norm() < 0.02 * diag) continue;
      ++moving;
      const double cosine = dh.dot(dc) / (dh.norm() * dc.norm() + 1e-300);
      cos_sum += cosine;
      if (cosine > 0.5) ++agreeing;
    }
    std::printf(
        "%s: %.2f / %.2f ms per pose (min / median of 5; back-substitution %.2f), "
        "energy %.4f, collapsed %d, flipped vs rest %d (horse itself %d), flipped vs "
        "the horse's turn %d of %d (%d where the horse compresses to det < %.2f, as %d "
        "horse triangles do); mean |T - S| %.4f (rest pose %.4f); markers moving %d, "
        "agreeing (cos > 0.5) %d, mean cos %.3f\n",
        name, ms.front(), ms[ms.size() / 2], last.global_ms, last.energy, collapsed, flipped_rest,
        horse_flipped, flipped_source, counted, flipped_compressed, kCompressed, horse_compressed,
        residual, baseline, moving, agreeing, moving ? cos_sum / moving : 0.0);
    EXPECT_EQ(collapsed, 0) << name;
    EXPECT_LT(flipped_source, kFlipAllowance * counted) << name;
    EXPECT_LT(residual, 0.5 * baseline) << name;
    EXPECT_GT(moving, 5) << name;
    EXPECT_GE(agreeing, 0.8 * moving) << name;
  }
}

}  // namespace
}  // namespace deform
