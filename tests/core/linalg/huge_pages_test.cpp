#include "linalg/huge_pages.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <numeric>

namespace deform {
namespace {

TEST(LargeVector, ZeroFilledOnBothPathsAndReleasable) {
  for (std::size_t n : {std::size_t{10}, std::size_t{1} << 20}) {  // malloc path, huge-page path
    LargeVector<double> v(n);
    EXPECT_EQ(std::count(v.begin(), v.end(), 0.0), static_cast<std::ptrdiff_t>(n));
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(v.data()) % 64, 0u);
    std::iota(v.begin(), v.end(), 1.0);
    v.resize(2 * n);
    EXPECT_EQ(v[n - 1], static_cast<double>(n));
    EXPECT_EQ(v[2 * n - 1], 0.0);
  }
}

}  // namespace
}  // namespace deform
