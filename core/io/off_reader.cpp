// OFF reader: "[ST][C][N]OFF" header (counts on the same line or the next), one vertex per
// line (extra values such as colours or normals ignored), one polygon per line
// ("n i0 ... i(n-1)", colour values after the indices ignored), '#' comments.
#include <cstdint>
#include <string>
#include <vector>

#include "io/io_detail.h"
#include "io/text_scanner.h"

namespace deform::detail {
namespace {

/// Checks an OFF header keyword. Returns an error for 4OFF / nOFF (other dimensions), an
/// empty Status for a plain 3-D OFF, and sets `is_off` to false for anything else.
Status check_keyword(std::string_view kw, bool& is_off) {
  is_off = false;
  if (kw.size() < 3 || kw.substr(kw.size() - 3) != "OFF") return {};
  std::string_view prefix = kw.substr(0, kw.size() - 3);
  if (prefix.substr(0, 2) == "ST") prefix.remove_prefix(2);
  if (!prefix.empty() && prefix[0] == 'C') prefix.remove_prefix(1);
  if (!prefix.empty() && prefix[0] == 'N') prefix.remove_prefix(1);
  if (!prefix.empty() && (prefix[0] == '4' || prefix[0] == 'n'))
    return unimplemented("line 1: " + quote(kw) + " (a dimension other than 3) is not supported");
  is_off = prefix.empty();
  return {};
}

// The header line's keyword, checked; `header` is left after it (counts may follow).
Status read_keyword(LineScanner& lines, std::string_view& line, Tokens& header) {
  const bool found = next_content_line(lines, line, '#');
  DEFORM_RETURN_IF_ERROR(lines.status());
  if (!found) return invalid_argument("empty OFF file: no header");
  header = Tokens(line, '#');
  const std::string_view kw = header.next();
  bool is_off = false;
  DEFORM_RETURN_IF_ERROR(check_keyword(kw, is_off));
  if (!is_off)
    return invalid_argument(at_line(lines.line_number()) + "expected an OFF header, found " +
                            quote(kw));
  return {};
}

// The vertex and face counts: on the header line, or on the next non-comment line; checked
// against the limits.
Status read_counts(LineScanner& lines, Tokens header, const EffectiveLimits& lim, std::uint64_t& nv,
                   std::uint64_t& nf) {
  std::string_view first = header.next();
  if (first == "BINARY")
    return unimplemented(at_line(lines.line_number()) + "binary OFF is not supported");
  Tokens counts_line = header;
  if (first.empty()) {
    std::string_view line;
    const bool found = next_content_line(lines, line, '#');
    DEFORM_RETURN_IF_ERROR(lines.status());
    if (!found)
      return invalid_argument("file ends at line " + std::to_string(lines.line_number()) +
                              " before the vertex and face counts");
    counts_line = Tokens(line, '#');
    first = counts_line.next();
  }
  const std::size_t counts_ln = lines.line_number();
  const std::string_view second = counts_line.next();
  if (!parse_uint64(first, nv) || !parse_uint64(second, nf))
    return invalid_argument(at_line(counts_ln) + "expected vertex and face counts, found " +
                            quote(first) + " " + quote(second));
  if (nv > lim.max_vertices)
    return resource_exhausted(at_line(counts_ln) +
                              too_many("vertices", nv, lim.max_vertices, "max_vertices"));
  if (nf > lim.max_faces)
    return resource_exhausted(at_line(counts_ln) +
                              too_many("faces", nf, lim.max_faces, "max_faces"));
  return require_vertices(nv);
}

// The next record line of a section that declared `expected` records and has read `got`.
Status next_record(LineScanner& lines, std::string_view& line, const char* what,
                   std::uint64_t expected, std::uint64_t got) {
  const bool found = next_content_line(lines, line, '#');
  DEFORM_RETURN_IF_ERROR(lines.status());
  if (!found)
    return invalid_argument("expected " + std::to_string(expected) + " " + what +
                            ", file ends after " + std::to_string(got) + " at line " +
                            std::to_string(lines.line_number()));
  return {};
}

// nv vertex lines, three coordinates each (anything after them ignored), appended to xyz; with
// `layout`, where their tokens are in `bytes`.
Status read_vertices(LineScanner& lines, std::uint64_t nv, std::vector<double>& xyz,
                     std::string_view bytes, SourceLayout* layout) {
  std::string_view line;
  for (std::uint64_t i = 0; i < nv; ++i) {
    DEFORM_RETURN_IF_ERROR(next_record(lines, line, "vertices", nv, i));
    const std::size_t ln = lines.line_number();
    Tokens tok(line, '#');
    for (int k = 0; k < 3; ++k) {
      const std::string_view t = tok.next();
      if (t.empty())
        return invalid_argument(at_line(ln) + "vertex " + std::to_string(i) + " has " +
                                std::to_string(k) + " coordinates, expected 3");
      NumberError err;
      const double v = parse_double(t, err);
      if (err != NumberError::None) return coordinate_error(ln, i, err, t, "coordinate");
      xyz.push_back(v);
      if (layout) {
        if (k == 0) layout->v.emplace_back();
        layout->v.back()[k] = range_in(t, bytes);
      }
    }
  }
  return {};
}

// One polygon line "n i0 ... i(n-1)" of face i into poly (ids checked against nv).
Status read_polygon(std::string_view line, std::size_t ln, std::uint64_t i, std::uint64_t nv,
                    std::vector<int>& poly) {
  Tokens tok(line, '#');
  const std::string_view count_tok = tok.next();
  std::uint64_t n = 0;
  if (!parse_uint64(count_tok, n))
    return invalid_argument(at_line(ln) + "face " + std::to_string(i) +
                            ": expected a vertex count, found " + quote(count_tok));
  if (n < 3)
    return invalid_argument(at_line(ln) + "face " + std::to_string(i) + " has " +
                            std::to_string(n) + " vertices, at least 3 needed");
  if (n > line.size())  // each index needs at least two bytes on the line
    return invalid_argument(at_line(ln) + "face " + std::to_string(i) + " declares " +
                            std::to_string(n) + " vertices but the line is " +
                            std::to_string(line.size()) + " bytes long");
  poly.clear();
  for (std::uint64_t k = 0; k < n; ++k) {
    const std::string_view t = tok.next();
    std::int64_t idx = 0;
    if (t.empty())
      return invalid_argument(at_line(ln) + "face " + std::to_string(i) + " declares " +
                              std::to_string(n) + " vertices but lists " + std::to_string(k));
    if (!parse_int64(t, idx))
      return invalid_argument(at_line(ln) + "face " + std::to_string(i) + ": bad vertex index " +
                              quote(t));
    if (idx < 0 || static_cast<std::uint64_t>(idx) >= nv)
      return invalid_argument(at_line(ln) + "face " + std::to_string(i) + " references vertex " +
                              std::to_string(idx) + " but the file has " + std::to_string(nv) +
                              " vertices");
    poly.push_back(static_cast<int>(idx));
  }
  return {};
}

// nf polygon lines, each split into a fan of triangles appended to abc (and, when `polygons`
// is not null, appended to it as it is).
Status read_faces(LineScanner& lines, std::uint64_t nv, std::uint64_t nf,
                  const EffectiveLimits& lim, std::vector<int>& abc, PolygonList* polygons) {
  std::string_view line;
  std::vector<int> poly;
  for (std::uint64_t i = 0; i < nf; ++i) {
    DEFORM_RETURN_IF_ERROR(next_record(lines, line, "faces", nf, i));
    const std::size_t ln = lines.line_number();
    DEFORM_RETURN_IF_ERROR(read_polygon(line, ln, i, nv, poly));
    const std::uint64_t n = poly.size();
    if (abc.size() / 3 + (n - 2) > lim.max_faces)
      return resource_exhausted(
          at_line(ln) + too_many("triangles", abc.size() / 3 + n - 2, lim.max_faces, "max_faces"));
    if (polygons) add_polygon(*polygons, poly);
    for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
      abc.push_back(poly[0]);
      abc.push_back(poly[k]);
      abc.push_back(poly[k + 1]);
    }
  }
  return {};
}

}  // namespace

Result<Mesh> read_off(std::string_view bytes, const ReadLimits& limits, PolygonList* polygons,
                      SourceLayout* layout) {
  const EffectiveLimits lim(limits);
  LineScanner lines(bytes, limits.max_line_length);
  std::string_view line;
  Tokens header(line, '#');
  DEFORM_RETURN_IF_ERROR(read_keyword(lines, line, header));
  std::uint64_t nv = 0, nf = 0;
  DEFORM_RETURN_IF_ERROR(read_counts(lines, header, lim, nv, nf));

  std::vector<double> xyz;
  std::vector<int> abc;
  const std::size_t remaining = bytes.size() - lines.offset();
  reserve_backed(xyz, nv, remaining, 6, 3);  // "0 0 0\n"
  reserve_backed(abc, nf, remaining, 8, 3);  // "3 0 1 2\n"
  DEFORM_RETURN_IF_ERROR(read_vertices(lines, nv, xyz, bytes, layout));
  DEFORM_RETURN_IF_ERROR(read_faces(lines, nv, nf, lim, abc, polygons));
  // Anything after the last face (edges some writers append, blank lines) is ignored.
  return Mesh(make_triangle_mesh(xyz, abc));
}

}  // namespace deform::detail
