// Wavefront OBJ reader: `v` and `f` (and the old `fo`) statements; everything else ignored,
// except that read_mesh_asset also asks where the `v` and `vn` numbers are and which normal
// each face corner names.
#include <array>
#include <climits>
#include <cstdint>
#include <string>
#include <vector>

#include "io/io_detail.h"
#include "io/text_scanner.h"

namespace deform::detail {
namespace {

/// A face that named a vertex not yet defined (OBJ allows forward references); checked once
/// the whole file has been read.
struct ForwardReference {
  std::size_t line;
  std::size_t face;
  std::int64_t index;  // 1-based
};

/// The 0-based normal a face corner token ("v/vt/vn", "v//vn") names, given `defined` normals
/// so far: -1 when it names none or a relative one before the first. Positive indices are
/// checked against the file's count once it is known.
std::int64_t corner_normal(std::string_view t, std::int64_t defined) {
  const std::size_t first = t.find('/');
  if (first == std::string_view::npos) return -1;
  const std::size_t second = t.find('/', first + 1);
  if (second == std::string_view::npos) return -1;
  std::int64_t idx = 0;
  if (!parse_int64(t.substr(second + 1), idx) || idx == 0) return -1;
  if (idx < 0) return -idx > defined ? -1 : defined + idx;
  return idx > INT_MAX ? -1 : idx - 1;
}

}  // namespace

Result<Mesh> read_obj(std::string_view bytes, const ReadLimits& limits, PolygonList* polygons,
                      SourceLayout* layout) {
  const EffectiveLimits lim(limits);
  std::vector<double> xyz;
  std::vector<int> abc;
  std::vector<int> poly;
  std::vector<ForwardReference> forward;
  std::size_t face_statements = 0;

  LineScanner lines(bytes, limits.max_line_length);
  std::string_view line;
  while (lines.next(line)) {
    Tokens tok(line, '#');
    const std::string_view kw = tok.next();
    if (kw.empty()) continue;
    const std::size_t ln = lines.line_number();
    if (kw == "v") {
      const std::size_t vid = xyz.size() / 3;
      if (vid >= lim.max_vertices)
        return resource_exhausted(at_line(ln) +
                                  too_many("vertices", vid + 1, lim.max_vertices, "max_vertices"));
      for (int k = 0; k < 3; ++k) {
        const std::string_view t = tok.next();
        if (t.empty())
          return invalid_argument(at_line(ln) + "vertex " + std::to_string(vid) + " has " +
                                  std::to_string(k) + " coordinates, expected 3");
        NumberError err;
        const double v = parse_double(t, err);
        if (err != NumberError::None) return coordinate_error(ln, vid, err, t, "coordinate");
        xyz.push_back(v);
        if (layout) {
          if (k == 0) layout->v.emplace_back();
          layout->v.back()[k] = range_in(t, bytes);
        }
      }
      // A w coordinate or vertex colours may follow; they are ignored.
    } else if (kw == "f" || kw == "fo") {
      const std::size_t fid = face_statements++;
      const std::int64_t defined = static_cast<std::int64_t>(xyz.size() / 3);
      poly.clear();
      for (std::string_view t = tok.next(); !t.empty(); t = tok.next()) {
        // "12", "12/5", "12/5/7", "12//7": the vertex index is the part before the first '/'.
        const std::size_t slash = t.find('/');
        const std::string_view head = t.substr(0, slash);
        std::int64_t idx = 0;
        if (!parse_int64(head, idx))
          return invalid_argument(at_line(ln) + "face " + std::to_string(fid) +
                                  ": bad vertex reference " + quote(t));
        if (idx == 0)
          return invalid_argument(at_line(ln) + "face " + std::to_string(fid) +
                                  " uses vertex index 0 (OBJ indices start at 1)");
        if (idx < 0) {
          if (-idx > defined)
            return invalid_argument(at_line(ln) + "face " + std::to_string(fid) +
                                    ": relative index " + std::to_string(idx) + " but only " +
                                    std::to_string(defined) + " vertices are defined so far");
          idx = defined + idx + 1;
        } else if (idx > defined) {
          if (idx > static_cast<std::int64_t>(lim.max_vertices))
            return invalid_argument(at_line(ln) + "face " + std::to_string(fid) +
                                    " references vertex " + std::to_string(idx) +
                                    ", beyond the vertex limit " +
                                    std::to_string(lim.max_vertices));
          forward.push_back({ln, fid, idx});
        }
        poly.push_back(static_cast<int>(idx - 1));
        if (layout)
          layout->corner_normals.push_back(
              static_cast<int>(corner_normal(t, static_cast<std::int64_t>(layout->vn.size()))));
      }
      if (poly.size() < 3)
        return invalid_argument(at_line(ln) + "face " + std::to_string(fid) + " has " +
                                std::to_string(poly.size()) + " vertices, at least 3 needed");
      if (abc.size() / 3 + (poly.size() - 2) > lim.max_faces)
        return resource_exhausted(at_line(ln) + too_many("triangles",
                                                         abc.size() / 3 + poly.size() - 2,
                                                         lim.max_faces, "max_faces"));
      if (polygons) add_polygon(*polygons, poly);
      for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
        abc.push_back(poly[0]);
        abc.push_back(poly[k]);
        abc.push_back(poly[k + 1]);
      }
    } else if (layout && kw == "vn") {
      std::array<SourceLayout::Range, 3>& n = layout->vn.emplace_back();
      std::array<SourceLayout::Range, 3> found;
      int count = 0;
      for (std::string_view t = tok.next(); !t.empty() && count < 3; t = tok.next())
        found[count++] = range_in(t, bytes);
      if (count == 3) n = found;  // otherwise left empty: the statement is kept as it is
    }
    // vn (unless asked for), vt, vp, g, o, s, usemtl, mtllib, l, p, curves...: ignored.
  }
  DEFORM_RETURN_IF_ERROR(lines.status());

  const std::int64_t nv = static_cast<std::int64_t>(xyz.size() / 3);
  for (const ForwardReference& r : forward) {
    if (r.index > nv)
      return invalid_argument(at_line(r.line) + "face " + std::to_string(r.face) +
                              " references vertex " + std::to_string(r.index) +
                              " but the file has " + std::to_string(nv) + " vertices");
  }
  DEFORM_RETURN_IF_ERROR(require_vertices(static_cast<std::size_t>(nv)));
  if (layout) {
    const int nn = static_cast<int>(layout->vn.size());
    for (int& n : layout->corner_normals)
      if (n >= nn) n = -1;
  }
  return Mesh(make_triangle_mesh(xyz, abc));
}

}  // namespace deform::detail
