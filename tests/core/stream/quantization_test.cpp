#include "stream/quantization.h"

#include <gtest/gtest.h>

#include <random>
#include <utility>

#include "mesh/primitives.h"

namespace deform {
namespace {

TEST(QuantizationGrid, ErrorIsBoundedByHalfACell) {
  const TriangleMesh m = icosphere(3);
  auto grid = QuantizationGrid::for_bounds(bounding_box(m.V), kDefaultQuantization);
  ASSERT_TRUE(grid.is_ok());
  GridState q;
  EXPECT_EQ(grid->quantize(m.V, q), 0);
  Eigen::MatrixX3d back;
  grid->dequantize(q, back);
  const double max_err = (back - m.V).rowwise().norm().maxCoeff();
  EXPECT_LE(max_err, grid->max_error());
  EXPECT_NEAR(grid->step, bounding_box(m.V).diagonal() / 16384.0, 1e-15);
}

TEST(QuantizationGrid, RejectsBadFractionsAndClampsNonFinite) {
  EXPECT_FALSE(QuantizationGrid::for_bounds({}, 0.0).is_ok());
  EXPECT_FALSE(QuantizationGrid::for_bounds({}, 2.0).is_ok());
  auto grid = QuantizationGrid::for_bounds({}, 0.5);
  ASSERT_TRUE(grid.is_ok());
  Eigen::MatrixX3d X(2, 3);
  X << 0, 0, 0, std::nan(""), 1e300, 0;
  GridState q;
  EXPECT_EQ(grid->quantize(X, q), 2);
}

// The finest grid still spans 2 diagonals each way from the rest box's corner: a mesh moved 0.9
// of a diagonal is not clamped, one moved 3 is. Finer steps are refused with the range (1e-300
// used to be taken, every frame's vertices clamped, and that reported as a diverged solve).
TEST(QuantizationGrid, TheFinestGridSpansTwoDiagonalsAndFinerIsRefused) {
  const TriangleMesh m = icosphere(2);
  const BoundingBox box = bounding_box(m.V);
  for (double bad : {1e-300, 1e-10, QuantizationGrid::kMinFraction / 2, -1.0, std::nan("")}) {
    auto grid = QuantizationGrid::for_bounds(box, bad);
    ASSERT_FALSE(grid.is_ok()) << bad;
    EXPECT_NE(grid.status().message().find("from 2^-27"), std::string::npos)
        << grid.status().message();
  }
  auto finest = QuantizationGrid::for_bounds(box, QuantizationGrid::kMinFraction);
  ASSERT_TRUE(finest.is_ok());
  const Eigen::MatrixX3d far = m.V.rowwise() + Eigen::RowVector3d(0.9 * box.diagonal(), 0, 0);
  GridState q;
  EXPECT_EQ(finest->quantize(far, q), 0);
  EXPECT_GT(finest->quantize(m.V.rowwise() + Eigen::RowVector3d(3.0 * box.diagonal(), 0, 0), q), 0);
}

TEST(StateChecksum, ChangesWithAnySingleValue) {
  GridState a(3000);
  std::mt19937 rng{0};
  for (auto& v : a) v = static_cast<std::int32_t>(rng() % 20000);
  const auto h = state_checksum(a);
  for (std::size_t i : {std::size_t{0}, std::size_t{1}, std::size_t{1500}, std::size_t{2999}}) {
    GridState b = a;
    b[i] += 1;
    EXPECT_NE(state_checksum(b), h) << "index " << i;
  }
  GridState c = a;
  std::swap(c[10], c[11]);
  EXPECT_NE(state_checksum(c), h);
}

}  // namespace
}  // namespace deform
