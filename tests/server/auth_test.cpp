// The bearer token table: exact matches only, and lookups whose time does not depend on how
// much of a guess is right.
#include "server/auth.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <vector>

namespace deform {
namespace {

using server::TokenTable;

TEST(TokenTable, OnlyTheExactTokenNamesItsIdentity) {
  const TokenTable t =
      TokenTable::from_map({{"alice-0123456789abcdef", "alice"}, {"bob-0123456789abcdef", "bob"}});
  ASSERT_NE(t.identity("alice-0123456789abcdef"), nullptr);
  EXPECT_EQ(*t.identity("alice-0123456789abcdef"), "alice");
  ASSERT_NE(t.identity("bob-0123456789abcdef"), nullptr);
  EXPECT_EQ(*t.identity("bob-0123456789abcdef"), "bob");
  for (const std::string& wrong : {
           std::string(""),
           std::string("a"),
           std::string("alice-0123456789abcdeF"),   // last byte differs
           std::string("blice-0123456789abcdef"),   // first byte differs
           std::string("alice-0123456789abcde"),    // a prefix (short)
           std::string("alice-0123456789abcdef0"),  // longer
           std::string("alice-0123456789abcdefalice-0123456789abcdef"),
           std::string("alice-0123456789abcdef\0", 23),
           std::string("alice"),
       }) {
    EXPECT_EQ(t.identity(wrong), nullptr) << "'" << wrong << "' (" << wrong.size() << " bytes)";
  }
  EXPECT_EQ(TokenTable::from_map({}).identity(""), nullptr);
}

// Median time of identity(guess) over `runs` calls, in nanoseconds.
double median_ns(const TokenTable& t, const std::string& guess, int runs) {
  std::vector<double> ns;
  for (int i = 0; i < runs; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::string* id = t.identity(guess);
    const auto t1 = std::chrono::steady_clock::now();
    EXPECT_EQ(id, nullptr);
    ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
  }
  std::nth_element(ns.begin(), ns.begin() + runs / 2, ns.end());
  return ns[runs / 2];
}

// With long tokens the difference is large enough to measure on a busy machine: a byte-by-byte
// comparison (the std::map lookup this replaced) stops at the first differing byte, so a guess
// that matches all but the last byte took ~1000x longer than one wrong in its first byte.
TEST(TokenTable, LookupTimeDoesNotDependOnHowMuchOfTheGuessMatches) {
  const std::string token(1 << 20, 'k');
  const TokenTable t = TokenTable::from_map({{token, "alice"}});
  std::string almost = token;
  almost.back() = 'x';
  std::string wrong_first = token;
  wrong_first.front() = 'x';
  median_ns(t, almost, 3);  // warm up
  const double near = median_ns(t, almost, 15);
  const double far = median_ns(t, wrong_first, 15);
  EXPECT_LT(near, 3 * far) << "all-but-the-last-byte guess " << near
                           << " ns, first-byte-wrong guess " << far << " ns";
  EXPECT_LT(far, 3 * near) << "all-but-the-last-byte guess " << near
                           << " ns, first-byte-wrong guess " << far << " ns";
}

}  // namespace
}  // namespace deform
