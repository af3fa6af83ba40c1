// Private to core/io: line and token scanning for the text mesh formats, and fast number
// parsing with std::from_chars. Nothing here allocates; every view points into the caller's
// buffer.
#pragma once

#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <system_error>

#include "common/status.h"

namespace deform::detail {

/// Splits a buffer into lines ("\n" or "\r\n" terminated; the last line may lack one) and
/// numbers them from 1. A line longer than `max_line_length` bytes stops the scan with
/// ResourceExhausted; it is found without scanning past max_line_length + 1 bytes.
class LineScanner {
 public:
  /// @param[in] text             the whole buffer
  /// @param[in] max_line_length  longest accepted line in bytes, terminator excluded
  /// @param[in] start            byte offset to start from
  /// @param[in] first_line       number of the line that starts at `start`
  LineScanner(std::string_view text, std::size_t max_line_length, std::size_t start = 0,
              std::size_t first_line = 1)
      : text_(text), max_(max_line_length), pos_(start), next_line_(first_line) {}

  /// Reads the next line into `line` (terminator stripped). Returns false at the end of the
  /// buffer or on an over-long line (then status() says which).
  bool next(std::string_view& line) {
    if (pos_ >= text_.size() || !status_.is_ok()) return false;
    const std::size_t remaining = text_.size() - pos_;
    const std::size_t window = remaining < max_ + 2 ? remaining : max_ + 2;
    const char* begin = text_.data() + pos_;
    const void* nl = std::memchr(begin, '\n', window);
    std::size_t len = nl ? static_cast<std::size_t>(static_cast<const char*>(nl) - begin) : window;
    const std::size_t consumed = nl ? len + 1 : len;
    if (len > 0 && begin[len - 1] == '\r') --len;
    if (len > max_ || (!nl && window < remaining)) {
      status_ = resource_exhausted("line " + std::to_string(next_line_) +
                                   " is longer than the limit of " + std::to_string(max_) +
                                   " bytes (ReadLimits::max_line_length)");
      return false;
    }
    line = std::string_view(begin, len);
    line_start_ = pos_;
    pos_ += consumed;
    current_line_ = next_line_++;
    return true;
  }

  /// Number of the line last returned by next() (0 before the first call).
  std::size_t line_number() const { return current_line_; }
  /// Byte offset where the line last returned by next() starts.
  std::size_t line_offset() const { return line_start_; }
  /// Byte offset of the first byte not yet consumed.
  std::size_t offset() const { return pos_; }
  bool at_end() const { return pos_ >= text_.size(); }
  /// Ok, or ResourceExhausted after an over-long line.
  const Status& status() const { return status_; }

 private:
  std::string_view text_;
  std::size_t max_;
  std::size_t pos_;
  std::size_t next_line_;
  std::size_t current_line_ = 0;
  std::size_t line_start_ = 0;
  Status status_;
};

inline bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v';
}

/// Splits one line into whitespace-separated tokens; `comment` (if not '\0') ends the line.
class Tokens {
 public:
  explicit Tokens(std::string_view line, char comment = '\0') : s_(line), comment_(comment) {}

  /// The next token, or an empty view at the end of the line.
  std::string_view next() {
    while (pos_ < s_.size() && is_space(s_[pos_])) ++pos_;
    if (pos_ >= s_.size() || (comment_ && s_[pos_] == comment_)) {
      pos_ = s_.size();
      return {};
    }
    const std::size_t b = pos_;
    while (pos_ < s_.size() && !is_space(s_[pos_]) && !(comment_ && s_[pos_] == comment_)) ++pos_;
    return s_.substr(b, pos_ - b);
  }
  /// True when no token is left.
  bool done() {
    while (pos_ < s_.size() && is_space(s_[pos_])) ++pos_;
    return pos_ >= s_.size() || (comment_ && s_[pos_] == comment_);
  }

 private:
  std::string_view s_;
  char comment_;
  std::size_t pos_ = 0;
};

/// True when the line holds only whitespace, or starts (after whitespace) with `comment`.
inline bool is_blank(std::string_view line, char comment = '\0') {
  for (char c : line) {
    if (is_space(c)) continue;
    return comment && c == comment;
  }
  return true;
}

/// Reads lines until one that is not blank (is_blank with `comment`) into `line`. Returns false
/// at the end of the buffer or on an over-long line (then lines.status() says which).
inline bool next_content_line(LineScanner& lines, std::string_view& line, char comment = '\0') {
  while (lines.next(line)) {
    if (!is_blank(line, comment)) return true;
  }
  return false;
}

enum class NumberError { None, Syntax, NotFinite };

/// Parses a whole token as a double ("+1.5", "-2e-3", "7"). Sets `error` to NotFinite for
/// inf, nan and values out of range of double, to Syntax for anything else that is not a
/// number.
inline double parse_double(std::string_view tok, NumberError& error) {
  const char* b = tok.data();
  const char* e = b + tok.size();
  if (b != e && *b == '+') ++b;
  double v = 0.0;
  const auto r = std::from_chars(b, e, v);
  if (r.ec == std::errc::result_out_of_range && r.ptr == e) {
    // Underflow ("1e-400", "0.000...1") is a harmless zero; overflow is not finite.
    bool underflow = false;
    const char* p = b;
    if (p != e && *p == '-') ++p;
    const char* exp = p;
    while (exp != e && *exp != 'e' && *exp != 'E') ++exp;
    if (exp != e) {
      underflow = exp + 1 != e && exp[1] == '-';
    } else {
      underflow = true;  // no exponent: out of range only if tiny, since max double has 309 digits
      for (const char* q = p; q != e && *q != '.'; ++q) underflow = underflow && *q == '0';
    }
    error = underflow ? NumberError::None : NumberError::NotFinite;
    return 0.0;
  }
  if (r.ec != std::errc() || r.ptr != e || tok.empty()) {
    error = NumberError::Syntax;
    return 0.0;
  }
  if (!std::isfinite(v)) {
    error = NumberError::NotFinite;
    return v;
  }
  error = NumberError::None;
  return v;
}

/// Parses a whole token as a signed 64-bit integer ("+3", "-1", "42"). Returns false on
/// anything else (including overflow).
inline bool parse_int64(std::string_view tok, std::int64_t& out) {
  const char* b = tok.data();
  const char* e = b + tok.size();
  if (b != e && *b == '+') ++b;
  const auto r = std::from_chars(b, e, out);
  return r.ec == std::errc() && r.ptr == e && b != e;
}

/// Parses a whole token as an unsigned 64-bit integer (an optional '+', then digits).
inline bool parse_uint64(std::string_view tok, std::uint64_t& out) {
  const char* b = tok.data();
  const char* e = b + tok.size();
  if (b != e && *b == '+') ++b;
  if (b == e || *b == '-') return false;
  const auto r = std::from_chars(b, e, out);
  return r.ec == std::errc() && r.ptr == e;
}

/// A token quoted for an error message, shortened to 40 bytes and with control bytes escaped.
inline std::string quote(std::string_view tok) {
  std::string out = "'";
  const std::size_t n = tok.size() < 40 ? tok.size() : 40;
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char c = static_cast<unsigned char>(tok[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      static const char* hex = "0123456789abcdef";
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  if (tok.size() > n) out += "...";
  out += "'";
  return out;
}

/// Case-insensitive ASCII equality.
inline bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    char x = a[i], y = b[i];
    if (x >= 'A' && x <= 'Z') x = static_cast<char>(x - 'A' + 'a');
    if (y >= 'A' && y <= 'Z') y = static_cast<char>(y - 'A' + 'a');
    if (x != y) return false;
  }
  return true;
}

/// "line 12: " prefix for text-format errors.
inline std::string at_line(std::size_t line) {
  return "line " + std::to_string(line) + ": ";
}

/// The error for a vertex coordinate token that parse_double rejected (`err` not None), as
/// every text reader words it: "line <ln>: vertex <i> has a non-finite coordinate '<t>'", or
/// "line <ln>: vertex <i>: <what> '<t>' is not a number" (what: "coordinate", "x value", ...).
inline Status coordinate_error(std::size_t ln, std::uint64_t vertex, NumberError err,
                               std::string_view tok, std::string_view what) {
  if (err == NumberError::NotFinite)
    return invalid_argument(at_line(ln) + "vertex " + std::to_string(vertex) +
                            " has a non-finite coordinate " + quote(tok));
  return invalid_argument(at_line(ln) + "vertex " + std::to_string(vertex) + ": " +
                          std::string(what) + " " + quote(tok) + " is not a number");
}

}  // namespace deform::detail
