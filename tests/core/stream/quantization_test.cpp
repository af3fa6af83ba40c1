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
