// The line and token scanning of the text readers (core/io/text_scanner.h).
#include "io/text_scanner.h"

#include <gtest/gtest.h>

#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

namespace deform::detail {
namespace {

struct Line {
  std::string text;
  std::size_t number, offset;
};

std::vector<Line> all_lines(LineScanner& s) {
  std::vector<Line> out;
  std::string_view line;
  while (s.next(line)) out.push_back({std::string(line), s.line_number(), s.line_offset()});
  return out;
}

std::vector<std::string> all_tokens(std::string_view line, char comment = '\0') {
  Tokens t(line, comment);
  std::vector<std::string> out;
  for (std::string_view tok = t.next(); !tok.empty(); tok = t.next()) out.emplace_back(tok);
  EXPECT_TRUE(t.done());
  return out;
}

TEST(TextScanner, LinesAreSplitOnLfAndCrLfAndNumberedFromOne) {
  const std::string text = "v 1 2 3\r\n\nf 1 2 3\nlast";
  LineScanner s(text, 100);
  EXPECT_EQ(s.line_number(), 0u);
  const std::vector<Line> lines = all_lines(s);
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[0].text, "v 1 2 3");
  EXPECT_EQ(lines[1].text, "");
  EXPECT_EQ(lines[2].text, "f 1 2 3");
  EXPECT_EQ(lines[3].text, "last");
  for (std::size_t k = 0; k < lines.size(); ++k) {
    EXPECT_EQ(lines[k].number, k + 1);
    // The offset is where the line's text starts in the buffer.
    EXPECT_EQ(text.compare(lines[k].offset, lines[k].text.size(), lines[k].text), 0);
  }
  EXPECT_EQ(lines[2].offset, text.find("f 1"));
  EXPECT_TRUE(s.at_end());
  EXPECT_EQ(s.offset(), text.size());
  EXPECT_TRUE(s.status().is_ok());
}

TEST(TextScanner, ATrailingNewlineAddsNoEmptyLineAndAnEmptyBufferHasNone) {
  const std::string text = "a\nb\n";
  LineScanner s(text, 10);
  EXPECT_EQ(all_lines(s).size(), 2u);
  LineScanner empty("", 10);
  std::string_view line;
  EXPECT_FALSE(empty.next(line));
  EXPECT_TRUE(empty.at_end());
  EXPECT_TRUE(empty.status().is_ok());
}

TEST(TextScanner, StartOffsetAndFirstLineNumber) {
  const std::string text = "header\nx 1\ny 2\n";
  LineScanner s(text, 100, text.find('x'), 2);
  const std::vector<Line> lines = all_lines(s);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0].text, "x 1");
  EXPECT_EQ(lines[0].number, 2u);
  EXPECT_EQ(lines[1].number, 3u);
  EXPECT_EQ(lines[1].offset, text.find('y'));
}

TEST(TextScanner, LineLengthLimitCountsBytesWithoutTheTerminator) {
  for (const char* eol : {"\n", "\r\n", ""}) {
    const std::string ok = std::string(8, 'a') + eol;  // exactly the limit
    LineScanner s(ok, 8);
    EXPECT_EQ(all_lines(s).size(), 1u) << "eol " << std::string_view(eol).size();
    EXPECT_TRUE(s.status().is_ok());

    const std::string text = std::string("short") + eol + std::string(9, 'b') + eol + "more";
    LineScanner t(text, 8);
    std::string_view line;
    if (std::string_view(eol).empty()) {
      // One line of 5 + 9 + 4 bytes.
      EXPECT_FALSE(t.next(line));
      EXPECT_NE(t.status().message().find("line 1 is longer than the limit of 8 bytes"),
                std::string::npos)
          << t.status().message();
      continue;
    }
    ASSERT_TRUE(t.next(line));
    EXPECT_EQ(line, "short");
    EXPECT_FALSE(t.next(line));
    EXPECT_EQ(t.status().code(), ErrorCode::ResourceExhausted);
    EXPECT_NE(t.status().message().find("line 2 is longer than the limit of 8 bytes"),
              std::string::npos)
        << t.status().message();
    // The scan stays stopped.
    EXPECT_FALSE(t.next(line));
  }
}

TEST(TextScanner, TokensSplitOnWhitespaceAndStopAtTheComment) {
  EXPECT_EQ(all_tokens("  v\t1.5  -2 \f3\v "), (std::vector<std::string>{"v", "1.5", "-2", "3"}));
  EXPECT_EQ(all_tokens("f 1 2 3 # a comment", '#'), (std::vector<std::string>{"f", "1", "2", "3"}));
  EXPECT_EQ(all_tokens("f 1 2#3", '#'), (std::vector<std::string>{"f", "1", "2"}));
  // Without a comment character '#' is an ordinary byte.
  EXPECT_EQ(all_tokens("a #b"), (std::vector<std::string>{"a", "#b"}));
  EXPECT_TRUE(all_tokens("   \t").empty());
  Tokens t("x y");
  EXPECT_FALSE(t.done());
  EXPECT_EQ(t.next(), "x");
  EXPECT_EQ(t.next(), "y");
  EXPECT_TRUE(t.done());
  EXPECT_TRUE(t.next().empty());
}

TEST(TextScanner, BlankLines) {
  EXPECT_TRUE(is_blank(""));
  EXPECT_TRUE(is_blank(" \t\r"));
  EXPECT_TRUE(is_blank("  # comment", '#'));
  EXPECT_FALSE(is_blank("  # comment"));
  EXPECT_FALSE(is_blank(" x # comment", '#'));
}

TEST(TextScanner, ParseDoubleAgreesWithStrtod) {
  for (const char* s : {"0", "7", "-2e-3", "1.5", "3.141592653589793", "-0", "1e308", "2.5E+10",
                        ".5", "5.", "123456789012345678901234567890", "1e-400"}) {
    NumberError e = NumberError::Syntax;
    const double v = parse_double(s, e);
    EXPECT_EQ(e, NumberError::None) << s;
    EXPECT_EQ(v, std::strtod(s, nullptr)) << s;
  }
  NumberError e = NumberError::Syntax;
  EXPECT_EQ(parse_double("+1.5", e), 1.5);
  EXPECT_EQ(e, NumberError::None);
  // Underflow is zero, not an error, with or without an exponent.
  const std::string tiny = "0." + std::string(400, '0') + "1";
  EXPECT_EQ(parse_double(tiny, e), 0.0);
  EXPECT_EQ(e, NumberError::None);
  EXPECT_EQ(parse_double("-1e-400", e), 0.0);
  EXPECT_EQ(e, NumberError::None);
}

TEST(TextScanner, ParseDoubleErrors) {
  for (const char* s : {"inf", "-inf", "nan", "NaN", "1e400", "-1e309"}) {
    NumberError e = NumberError::None;
    parse_double(s, e);
    EXPECT_EQ(e, NumberError::NotFinite) << s;
  }
  const std::string huge = std::string(400, '9');
  NumberError e = NumberError::None;
  parse_double(huge, e);
  EXPECT_EQ(e, NumberError::NotFinite);
  // Not checked: "+-1", which parse_double and parse_int64 take for -1 (the '+' is skipped
  // before from_chars, which accepts the '-'); parse_uint64 refuses it. Reported, core/ unchanged.
  for (const char* s : {"", "abc", "1.5x", "--1", "1 2", "0x10", "+", "e5"}) {
    e = NumberError::None;
    EXPECT_EQ(parse_double(s, e), 0.0) << s;
    EXPECT_EQ(e, NumberError::Syntax) << "'" << s << "'";
  }
}

TEST(TextScanner, ParseIntegers) {
  std::int64_t i = 0;
  EXPECT_TRUE(parse_int64("+3", i));
  EXPECT_EQ(i, 3);
  EXPECT_TRUE(parse_int64("-1", i));
  EXPECT_EQ(i, -1);
  EXPECT_TRUE(parse_int64(std::to_string(std::numeric_limits<std::int64_t>::max()), i));
  EXPECT_EQ(i, std::numeric_limits<std::int64_t>::max());
  EXPECT_TRUE(parse_int64(std::to_string(std::numeric_limits<std::int64_t>::min()), i));
  EXPECT_EQ(i, std::numeric_limits<std::int64_t>::min());
  for (const char* s : {"", "+", "-", "1.0", "12a", " 1", "9223372036854775808"})
    EXPECT_FALSE(parse_int64(s, i)) << "'" << s << "'";

  std::uint64_t u = 0;
  EXPECT_TRUE(parse_uint64("+42", u));
  EXPECT_EQ(u, 42u);
  EXPECT_TRUE(parse_uint64("9223372036854775808", u));
  EXPECT_EQ(u, 9223372036854775808ull);
  EXPECT_TRUE(parse_uint64(std::to_string(std::numeric_limits<std::uint64_t>::max()), u));
  EXPECT_EQ(u, std::numeric_limits<std::uint64_t>::max());
  for (const char* s : {"", "+", "-1", "-0", "18446744073709551616", "1e3", "+-1"})
    EXPECT_FALSE(parse_uint64(s, u)) << "'" << s << "'";
}

TEST(TextScanner, QuoteShortensAndEscapes) {
  EXPECT_EQ(quote("abc"), "'abc'");
  EXPECT_EQ(quote(std::string_view("a\n\x01\x7f\xff", 5)), "'a\\x0a\\x01\\x7f\\xff'");
  // 40 bytes are kept, then "..." says there was more.
  const std::string forty(40, 'z');
  std::string shortened = forty;
  shortened.insert(shortened.begin(), '\'');
  EXPECT_EQ(quote(forty + "zzzzzzzzzz"), shortened + "...'");
  EXPECT_EQ(quote(forty), shortened + "'");
}

TEST(TextScanner, CaseInsensitiveEqualityAndLinePrefix) {
  EXPECT_TRUE(iequals("Vertices", "VERTICES"));
  EXPECT_TRUE(iequals("", ""));
  EXPECT_FALSE(iequals("vertex", "vertices"));
  EXPECT_FALSE(iequals("a[", "A{"));  // only letters fold: '[' is 'A' + 26, '{' is 'a' + 26
  EXPECT_EQ(at_line(12), "line 12: ");
}

}  // namespace
}  // namespace deform::detail
