// The `.cons` marker-pair reader (io/marker_pairs.h): pairs in file order with either
// separator, and refusals naming the line.
#include "io/marker_pairs.h"

#include <gtest/gtest.h>

#include "support/test_meshes.h"

namespace deform {
namespace {

using Pairs = std::vector<std::pair<int, int>>;

TEST(MarkerPairs, ReadsPairsInFileOrderWithCommasOrSpaces) {
  auto r = parse_marker_pairs("3\n750, 3386\n524 3737\r\n\n# a comment\n1409,3060");
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(*r, (Pairs{{750, 3386}, {524, 3737}, {1409, 3060}}));
  auto none = parse_marker_pairs("0\n");
  ASSERT_TRUE(none.is_ok());
  EXPECT_TRUE(none->empty());
}

TEST(MarkerPairs, RefusesBadCountsAndLinesNamingTheLine) {
  auto expect_invalid = [](std::string_view text, const std::string& needle) {
    auto r = parse_marker_pairs(text);
    ASSERT_FALSE(r.is_ok()) << text;
    EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument);
    EXPECT_NE(r.status().message().find(needle), std::string::npos) << r.status().to_string();
  };
  expect_invalid("", "empty");
  expect_invalid("two\n1, 2\n", "number of pairs");
  expect_invalid("2\n1, 2\n", "says 2 pairs, the file has 1");
  expect_invalid("1\n1, 2\n3, 4\n", "line 3: more pairs");
  expect_invalid("1\n1, -2\n", "line 2");
  expect_invalid("1\n1, 2, 3\n", "line 2");
  expect_invalid("1\n1\n", "line 2");
  expect_invalid("1\n1, 99999999999\n", "line 2");
}

TEST(MarkerPairs, ReadsTheHorseCamelFile) {
  DEFORM_REQUIRE_SHARED("meshes/transfer/horse_camel.cons");
  auto r = read_marker_pairs_file(testing::shared_path("meshes/transfer/horse_camel.cons"));
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  ASSERT_EQ(r->size(), 107u);
  EXPECT_EQ(r->front(), (std::pair<int, int>{750, 3386}));
  auto missing = read_marker_pairs_file("/nonexistent/markers.cons");
  EXPECT_EQ(missing.status().code(), ErrorCode::NotFound);
}

}  // namespace
}  // namespace deform
