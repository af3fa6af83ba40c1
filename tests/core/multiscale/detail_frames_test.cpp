#include "multiscale/detail_frames.h"

#include <gtest/gtest.h>

#include <random>

#include "core/deform/deform_test_util.h"
#include "linalg/worker_pool.h"
#include "mesh/primitives.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using namespace deform::testing;

// A base for P: every vertex moved by seeded noise of `amount` of the bounding-box diagonal
// (the encoding holds for any base of the same connectivity, smooth or not).
Eigen::MatrixX3d noisy_base(const TriangleMesh& m, double amount, unsigned seed) {
  std::mt19937 rng{seed};
  std::normal_distribution<double> noise;
  const double diag = bounding_box(m.V).diagonal();
  Eigen::MatrixX3d B = m.V;
  for (Eigen::Index k = 0; k < B.size(); ++k) B.data()[k] += amount * diag * noise(rng);
  return B;
}

TEST(DetailFrames, DecodingOnTheRestBaseGivesTheSurfaceBack) {
  for (const auto* a : good_meshes()) {
    const Eigen::MatrixX3d B = noisy_base(a->mesh, 0.02, 1);
    auto enc = encode_details(a->mesh.V, B, a->mesh.F);
    ASSERT_TRUE(enc.is_ok()) << enc.status().to_string();
    EXPECT_EQ(enc->degenerate_at_rest, 0) << a->name;
    Eigen::MatrixX3d X;
    EXPECT_EQ(decode_details(*enc, B, X), 0);
    EXPECT_LT(max_row_distance(X, a->mesh.V), 1e-13 * bounding_box(a->mesh.V).diagonal())
        << a->name << ", seed 1";
  }
}

TEST(DetailFrames, ARigidMotionOfTheBaseMovesTheSurfaceByThatMotion) {
  int tested = 0;
  for (const auto* a : good_meshes()) {
    for (unsigned seed = 0; seed < 3; ++seed) {
      const Eigen::MatrixX3d B = noisy_base(a->mesh, 0.03, seed);
      auto enc = encode_details(a->mesh.V, B, a->mesh.F);
      ASSERT_TRUE(enc.is_ok());
      const Eigen::Matrix3d Q =
          rotation(40.0 + 50.0 * seed, Eigen::Vector3d(1.0, -2.0, 0.5 + seed));
      const Eigen::Vector3d t(3.0, -1.0, 2.0);
      Eigen::MatrixX3d X;
      EXPECT_EQ(decode_details(*enc, transform(B, Q, t), X), 0);
      EXPECT_LT(max_row_distance(X, transform(a->mesh.V, Q, t)),
                1e-12 * bounding_box(a->mesh.V).diagonal())
          << a->name << ", seed " << seed;
      ++tested;
    }
  }
  EXPECT_GT(tested, 10);
}

TEST(DetailFrames, GlobalOffsetsWouldNotRotate) {
  // The negative oracle of the encoding: adding the rest offsets p - b in global coordinates to
  // a rotated base is not the rotated surface, so the local frames are what makes it rigid.
  const TriangleMesh m = icosphere(2);
  const Eigen::MatrixX3d B = noisy_base(m, 0.03, 4);
  const Eigen::Matrix3d Q = rotation(60, Eigen::Vector3d(0, 0, 1));
  const Eigen::MatrixX3d global = transform(B, Q, Eigen::Vector3d::Zero()) + (m.V - B);
  EXPECT_GT(max_row_distance(global, transform(m.V, Q, Eigen::Vector3d::Zero())), 0.01);
}

TEST(DetailFrames, ZeroDetailsDecodeToTheBaseExactly) {
  const TriangleMesh m = torus(12, 8, 2.0, 0.5);
  auto enc = encode_details(m.V, m.V, m.F);
  ASSERT_TRUE(enc.is_ok());
  const Eigen::MatrixX3d moved = noisy_base(m, 0.1, 5);
  Eigen::MatrixX3d X;
  decode_details(*enc, moved, X);
  EXPECT_EQ(X, moved);
}

TEST(DetailFrames, DegenerateFramesKeepTheirGlobalOffset) {
  // Vertex 4 is in no face: no frame at rest, its offset is carried as it is.
  TriangleMesh m = tetrahedron_surface();
  m.V.conservativeResize(5, 3);
  m.V.row(4) << 3, 3, 3;
  Eigen::MatrixX3d B = m.V;
  B.row(4) << 2, 3, 3;
  B(0, 0) += 0.1;
  auto enc = encode_details(m.V, B, m.F);
  ASSERT_TRUE(enc.is_ok());
  EXPECT_EQ(enc->degenerate_at_rest, 1);
  Eigen::MatrixX3d moved = B;
  moved.rowwise() += Eigen::RowVector3d(0, 0, 1);
  Eigen::MatrixX3d X;
  decode_details(*enc, moved, X);
  EXPECT_LT((X.row(4) - Eigen::RowVector3d(3, 3, 4)).norm(), 1e-15);
  // A deformed base that collapses vertex 0's faces to a point: its frame is degenerate there,
  // and it decodes with its rest offset instead of a NaN.
  Eigen::MatrixX3d collapsed = B;
  for (int v = 0; v < 4; ++v) collapsed.row(v) = B.row(1);
  EXPECT_EQ(decode_details(*enc, collapsed, X), 1);  // vertex 0, the only one with a detail
  EXPECT_TRUE(X.allFinite());
  EXPECT_LT((X.row(0) - (collapsed.row(0) + m.V.row(0) - B.row(0))).norm(), 1e-15);
}

TEST(DetailFrames, ThePoolDoesNotChangeTheResult) {
  const TriangleMesh m = icosphere(5);  // 10242 vertices: several blocks
  const Eigen::MatrixX3d B = noisy_base(m, 0.01, 6);
  auto enc = encode_details(m.V, B, m.F);
  ASSERT_TRUE(enc.is_ok());
  const Eigen::MatrixX3d moved = noisy_base(m, 0.05, 7);
  Eigen::MatrixX3d serial, parallel;
  WorkerPool pool(2);
  EXPECT_EQ(decode_details(*enc, moved, serial), decode_details(*enc, moved, parallel, &pool));
  EXPECT_EQ(serial, parallel);
}

TEST(DetailFrames, RejectsBadInputs) {
  const TriangleMesh m = tetrahedron_surface();
  EXPECT_EQ(encode_details(m.V, m.V.topRows(3), m.F).status().code(), ErrorCode::InvalidArgument);
  Eigen::MatrixX3i F = m.F;
  F(1, 2) = 9;
  const auto bad = encode_details(m.V, m.V, F);
  EXPECT_EQ(bad.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(bad.status().message().find("face 1"), std::string::npos) << bad.status().message();
  Eigen::MatrixX3d nan = m.V;
  nan(2, 1) = std::nan("");
  EXPECT_EQ(encode_details(m.V, nan, m.F).status().code(), ErrorCode::InvalidArgument);
}

}  // namespace
}  // namespace deform
