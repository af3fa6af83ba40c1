// MEDIT .mesh (ascii) reader. The format is a stream of keywords and numbers; line breaks carry
// no meaning, but errors still name the line of the offending token.
//   MeshVersionFormatted 1   Dimension 3
//   Vertices n     then n x (x y z ref)
//   Triangles n    then n x (i j k ref)        1-based ids
//   Quadrilaterals n  then n x (i j k l ref)   split into two triangles (i j k), (i k l)
//   Tetrahedra n   then n x (i j k l ref)
//   End
// Other blocks (Edges, Corners, Ridges, RequiredVertices, Normals, ...) are skipped: their
// numbers are read up to the next keyword.
#include <cstdint>
#include <string>
#include <vector>

#include "io/io_detail.h"
#include "io/text_scanner.h"

namespace deform::detail {
namespace {

class TokenStream {
 public:
  TokenStream(std::string_view bytes, std::size_t max_line_length)
      : lines_(bytes, max_line_length), tok_(std::string_view()) {}

  /// The next token, or an empty view at the end of the file (or on an over-long line).
  std::string_view next() {
    for (;;) {
      const std::string_view t = tok_.next();
      if (!t.empty()) {
        line_ = lines_.line_number();
        return t;
      }
      std::string_view line;
      if (!lines_.next(line)) return {};
      tok_ = Tokens(line, '#');
    }
  }
  /// Line of the token last returned (or of the last line read, at the end).
  std::size_t line() const { return line_ ? line_ : lines_.line_number(); }
  std::size_t last_line() const { return lines_.line_number(); }
  std::size_t bytes_left() const { return total_ - lines_.offset(); }
  const Status& status() const { return lines_.status(); }
  void set_total(std::size_t n) { total_ = n; }

 private:
  LineScanner lines_;
  Tokens tok_;
  std::size_t line_ = 0;
  std::size_t total_ = 0;
};

bool is_keyword(std::string_view t) {
  const char c = t.empty() ? '\0' : t[0];
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z');
}

// The reader's state while it walks the blocks: the token stream, what has been read and
// which blocks were seen. Each block's reader starts after its keyword and leaves the stream
// after its last number.
class MeditReader {
 public:
  MeditReader(std::string_view bytes, const ReadLimits& limits)
      : lim_(limits), ts_(bytes, limits.max_line_length) {
    ts_.set_total(bytes.size());
  }

  // The whole file: the first keyword, then block after block up to End.
  Status read() {
    std::string_view t = ts_.next();
    if (t.empty()) {
      DEFORM_RETURN_IF_ERROR(ts_.status());
      return invalid_argument("empty MEDIT file");
    }
    if (t != "MeshVersionFormatted")
      return invalid_argument(at_line(ts_.line()) + "expected MeshVersionFormatted, found " +
                              quote(t) + " (binary .meshb is not supported)");
    while (!t.empty()) {
      if (t == "End") {
        have_end_ = true;
        break;
      }
      DEFORM_RETURN_IF_ERROR(read_block(t));
    }
    DEFORM_RETURN_IF_ERROR(ts_.status());
    if (!have_end_)
      return invalid_argument("file ends at line " + std::to_string(ts_.last_line()) +
                              " without End (truncated?)");
    if (!have_vertices_) return invalid_argument("the file has no Vertices block");
    return require_vertices(nv_);
  }

  // What was read: a TriangleMesh, or a TetMesh when there was a Tetrahedra block.
  Mesh mesh() const {
    TriangleMesh surface = make_triangle_mesh(xyz_, tri_);
    if (!have_tets_) return Mesh(std::move(surface));
    TetMesh m;
    m.V = std::move(surface.V);
    m.F = std::move(surface.F);
    const Eigen::Index nt = static_cast<Eigen::Index>(tet_.size() / 4);
    m.T.resize(nt, 4);
    for (Eigen::Index i = 0; i < nt; ++i)
      for (int k = 0; k < 4; ++k) m.T(i, k) = tet_[4 * static_cast<std::size_t>(i) + k];
    return Mesh(std::move(m));
  }

 private:
  // The block of keyword t; sets t to the keyword after it (empty at the end of the file).
  Status read_block(std::string_view& t) {
    const std::size_t ln = ts_.line();
    if (t == "MeshVersionFormatted") {
      if (have_version_) return invalid_argument(at_line(ln) + "a second MeshVersionFormatted");
      have_version_ = true;
      std::uint64_t version = 0;
      DEFORM_RETURN_IF_ERROR(read_count("MeshVersionFormatted", version));
    } else if (t == "Dimension") {
      std::uint64_t dim = 0;
      DEFORM_RETURN_IF_ERROR(read_count("Dimension", dim));
      if (dim != 3)
        return unimplemented(at_line(ts_.line()) + "Dimension " + std::to_string(dim) +
                             " is not supported (only 3)");
    } else if (t == "Vertices") {
      if (have_vertices_) return invalid_argument(at_line(ln) + "a second Vertices block");
      have_vertices_ = true;
      DEFORM_RETURN_IF_ERROR(read_vertices());
    } else if (t == "Triangles" || t == "Quadrilaterals" || t == "Tetrahedra") {
      DEFORM_RETURN_IF_ERROR(read_elements(std::string(t), ln));
    } else if (t == "Hexahedra" || t == "Prisms" || t == "Pyramids") {
      std::uint64_t n = 0;
      const std::string block(t);
      DEFORM_RETURN_IF_ERROR(read_count(block, n));
      if (n > 0) return unimplemented(at_line(ln) + block + " are not supported (only tetrahedra)");
    } else if (is_keyword(t)) {
      // Edges, Corners, Ridges, RequiredVertices, Normals, NormalAtVertices, ...: skip their
      // numbers up to the next keyword.
      for (t = ts_.next(); !t.empty() && !is_keyword(t); t = ts_.next()) {
      }
      return {};
    } else {
      return invalid_argument(at_line(ln) + "expected a keyword, found " + quote(t));
    }
    t = ts_.next();
    return {};
  }

  // The end of the file where `what` was expected (or the over-long line that ended it).
  Status eof_error(const std::string& what) const {
    if (!ts_.status().is_ok()) return ts_.status();
    return invalid_argument(what + ", file ends at line " + std::to_string(ts_.last_line()));
  }

  // The count after a block's keyword.
  Status read_count(std::string_view block, std::uint64_t& n) {
    const std::string_view t = ts_.next();
    if (t.empty()) return eof_error("expected the " + std::string(block) + " count");
    if (!parse_uint64(t, n))
      return invalid_argument(at_line(ts_.line()) + "expected the " + std::string(block) +
                              " count, found " + quote(t));
    return {};
  }

  // The Vertices block: its count, then x y z ref per vertex.
  Status read_vertices() {
    DEFORM_RETURN_IF_ERROR(read_count("Vertices", nv_));
    if (nv_ > lim_.max_vertices)
      return resource_exhausted(at_line(ts_.line()) +
                                too_many("vertices", nv_, lim_.max_vertices, "max_vertices"));
    reserve_backed(xyz_, nv_, ts_.bytes_left(), 8, 3);  // "0 0 0 0\n"
    for (std::uint64_t i = 0; i < nv_; ++i) {
      for (int k = 0; k < 4; ++k) {
        const std::string_view v = ts_.next();
        if (v.empty())
          return eof_error("expected " + std::to_string(nv_) + " vertices, got " +
                           std::to_string(i));
        if (k == 3) break;  // reference number
        NumberError err;
        const double x = parse_double(v, err);
        if (err == NumberError::NotFinite)
          return invalid_argument(at_line(ts_.line()) + "vertex " + std::to_string(i) +
                                  " has a non-finite coordinate " + quote(v));
        if (err == NumberError::Syntax)
          return invalid_argument(at_line(ts_.line()) + "expected " + std::to_string(nv_) +
                                  " vertices, vertex " + std::to_string(i) + " has " + quote(v) +
                                  " where a coordinate should be");
        xyz_.push_back(x);
      }
    }
    return {};
  }

  // A Triangles, Quadrilaterals (each split into two triangles) or Tetrahedra block at line ln.
  Status read_elements(const std::string& block, std::size_t ln) {
    const bool is_tet = block == "Tetrahedra";
    const bool is_quad = block == "Quadrilaterals";
    if (!have_vertices_)
      return invalid_argument(at_line(ln) + block + " before the Vertices block");
    std::uint64_t n = 0;
    DEFORM_RETURN_IF_ERROR(read_count(block, n));
    const std::uint64_t elements = is_quad ? 2 * n : n;
    const std::size_t have = is_tet ? tet_.size() / 4 : tri_.size() / 3;
    const std::size_t limit = is_tet ? lim_.max_tets : lim_.max_faces;
    if (n > limit || have + elements > limit)
      return resource_exhausted(at_line(ts_.line()) + too_many(is_tet ? "tetrahedra" : "triangles",
                                                               have + elements, limit,
                                                               is_tet ? "max_tets" : "max_faces"));
    const int k = is_tet || is_quad ? 4 : 3;
    if (is_tet) {
      have_tets_ = true;
      reserve_backed(tet_, tet_.size() / 4 + n, ts_.bytes_left(), 10, 4);
    } else {
      reserve_backed(tri_, tri_.size() / 3 + elements, ts_.bytes_left(), 8, 3);
    }
    const char* what = is_tet ? "tetrahedron" : is_quad ? "quadrilateral" : "triangle";
    const char* plural = is_tet ? "tetrahedra" : is_quad ? "quadrilaterals" : "triangles";
    for (std::uint64_t i = 0; i < n; ++i) {
      int ids[4] = {0, 0, 0, 0};
      DEFORM_RETURN_IF_ERROR(read_ids(plural, what, n, i, k, ids));
      if (is_tet) {
        tet_.insert(tet_.end(), ids, ids + 4);
      } else if (is_quad) {
        tri_.insert(tri_.end(), {ids[0], ids[1], ids[2], ids[0], ids[2], ids[3]});
      } else {
        tri_.insert(tri_.end(), ids, ids + 3);
      }
    }
    return {};
  }

  // Reads `k` 1-based ids and a reference number for element `i` of `block`.
  Status read_ids(const char* block, const char* what, std::uint64_t count, std::uint64_t i, int k,
                  int* out) {
    std::size_t first_line = 0;
    for (int j = 0; j <= k; ++j) {
      const std::string_view t = ts_.next();
      if (j == 0) first_line = ts_.line();
      if (t.empty() || is_keyword(t))
        return t.empty() ? eof_error("expected " + std::to_string(count) + " " + block + ", got " +
                                     std::to_string(i))
                         : invalid_argument(at_line(ts_.line()) + "expected " +
                                            std::to_string(count) + " " + block + ", found " +
                                            quote(t) + " after " + std::to_string(i));
      std::int64_t id = 0;
      if (!parse_int64(t, id))
        return invalid_argument(at_line(ts_.line()) + what + " " + std::to_string(i) +
                                ": bad value " + quote(t));
      if (j == k) break;  // the reference number: any integer
      if (id < 1 || static_cast<std::uint64_t>(id) > nv_)
        return invalid_argument(at_line(first_line) + what + " " + std::to_string(i) +
                                " references vertex " + std::to_string(id) +
                                " (1-based) but the file has " + std::to_string(nv_) + " vertices");
      out[j] = static_cast<int>(id - 1);
    }
    return {};
  }

  const EffectiveLimits lim_;
  TokenStream ts_;
  std::vector<double> xyz_;
  std::vector<int> tri_;
  std::vector<int> tet_;
  bool have_vertices_ = false, have_tets_ = false, have_end_ = false, have_version_ = false;
  std::uint64_t nv_ = 0;
};

}  // namespace

Result<Mesh> read_medit(std::string_view bytes, const ReadLimits& limits) {
  MeditReader reader(bytes, limits);
  DEFORM_RETURN_IF_ERROR(reader.read());
  return reader.mesh();
}

}  // namespace deform::detail
