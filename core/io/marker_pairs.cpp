#include "io/marker_pairs.h"

#include <cstdint>
#include <fstream>
#include <sstream>

#include "io/text_scanner.h"

namespace deform {
namespace {

using detail::at_line;

// Splits "a, b" / "a b" / "a,b" into its tokens.
std::vector<std::string_view> fields(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (detail::is_space(line[i]) || line[i] == ',')) ++i;
    const std::size_t b = i;
    while (i < line.size() && !detail::is_space(line[i]) && line[i] != ',') ++i;
    if (i > b) out.push_back(line.substr(b, i - b));
  }
  return out;
}

bool parse_id(std::string_view tok, int& out) {
  std::uint64_t v = 0;
  if (!detail::parse_uint64(tok, v) || v > 0x7fffffffu) return false;
  out = static_cast<int>(v);
  return true;
}

}  // namespace

Result<std::vector<std::pair<int, int>>> parse_marker_pairs(std::string_view text) {
  detail::LineScanner lines(text, 4096);
  std::string_view line;
  if (!detail::next_content_line(lines, line, '#')) {
    DEFORM_RETURN_IF_ERROR(lines.status());
    return invalid_argument("marker pairs: empty; the first line is the number of pairs");
  }
  const std::vector<std::string_view> head = fields(line);
  int count = 0;
  if (head.size() != 1 || !parse_id(head[0], count)) {
    return invalid_argument("marker pairs: " + at_line(lines.line_number()) +
                            "the first line must be the number of pairs, got " +
                            detail::quote(line));
  }
  std::vector<std::pair<int, int>> out;
  out.reserve(static_cast<std::size_t>(std::min(count, 1 << 20)));
  while (detail::next_content_line(lines, line, '#')) {
    const std::vector<std::string_view> f = fields(line);
    int a = 0, b = 0;
    if (f.size() != 2 || !parse_id(f[0], a) || !parse_id(f[1], b)) {
      return invalid_argument("marker pairs: " + at_line(lines.line_number()) +
                              "expected two vertex ids 'a, b', got " + detail::quote(line));
    }
    if (static_cast<int>(out.size()) == count) {
      return invalid_argument("marker pairs: " + at_line(lines.line_number()) +
                              "more pairs than the count " + std::to_string(count));
    }
    out.emplace_back(a, b);
  }
  DEFORM_RETURN_IF_ERROR(lines.status());
  if (static_cast<int>(out.size()) != count) {
    return invalid_argument("marker pairs: the first line says " + std::to_string(count) +
                            " pairs, the file has " + std::to_string(out.size()));
  }
  return out;
}

Result<std::vector<std::pair<int, int>>> read_marker_pairs_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return not_found("cannot open marker file '" + path + "'");
  std::ostringstream text;
  text << in.rdbuf();
  Result<std::vector<std::pair<int, int>>> r = parse_marker_pairs(text.str());
  if (!r.is_ok()) return r.status().with_context(path);
  return r;
}

}  // namespace deform
