// PLY reader: ascii, binary_little_endian and binary_big_endian bodies; any element and
// property order; vertex x/y/z of any scalar type; face `vertex_indices` (or `vertex_index`)
// lists of any integer type; every other element and property skipped.
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "io/io_detail.h"
#include "io/text_scanner.h"

namespace deform::detail {
namespace {

enum class Type : std::uint8_t { Int8, Uint8, Int16, Uint16, Int32, Uint32, Float32, Float64 };

bool type_from_name(std::string_view n, Type& t) {
  struct Entry {
    const char* name;
    Type type;
  };
  static const Entry kTypes[] = {
      {"char", Type::Int8},       {"int8", Type::Int8},       {"uchar", Type::Uint8},
      {"uint8", Type::Uint8},     {"short", Type::Int16},     {"int16", Type::Int16},
      {"ushort", Type::Uint16},   {"uint16", Type::Uint16},   {"int", Type::Int32},
      {"int32", Type::Int32},     {"uint", Type::Uint32},     {"uint32", Type::Uint32},
      {"float", Type::Float32},   {"float32", Type::Float32}, {"double", Type::Float64},
      {"float64", Type::Float64},
  };
  for (const Entry& e : kTypes) {
    if (n == e.name) {
      t = e.type;
      return true;
    }
  }
  return false;
}

std::size_t type_size(Type t) {
  switch (t) {
    case Type::Int8:
    case Type::Uint8: return 1;
    case Type::Int16:
    case Type::Uint16: return 2;
    case Type::Int32:
    case Type::Uint32:
    case Type::Float32: return 4;
    case Type::Float64: return 8;
  }
  return 1;
}

bool is_float(Type t) {
  return t == Type::Float32 || t == Type::Float64;
}

enum class Role : std::uint8_t { Skip, X, Y, Z, Indices };

struct Property {
  std::string name;
  Type type = Type::Float32;
  bool is_list = false;
  Type count_type = Type::Uint8;
  Role role = Role::Skip;
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::size_t line = 0;  // header line that declares it
  std::vector<Property> props;
  bool fixed_size() const {
    for (const Property& p : props)
      if (p.is_list) return false;
    return true;
  }
  std::size_t min_record_bytes() const {  // binary: lists count at least their count field
    std::size_t s = 0;
    for (const Property& p : props) s += p.is_list ? type_size(p.count_type) : type_size(p.type);
    return s;
  }
};

enum class Format { Ascii, BinaryLittle, BinaryBig };

struct Header {
  Format format = Format::Ascii;
  std::vector<Element> elements;
  std::size_t data_offset = 0;  // first byte after end_header's line
  std::size_t data_line = 0;    // number of the first line after end_header
};

Status parse_header(std::string_view bytes, const ReadLimits& limits, Header& h) {
  LineScanner lines(bytes, limits.max_line_length);
  std::string_view line;
  if (!lines.next(line)) {
    DEFORM_RETURN_IF_ERROR(lines.status());
    return invalid_argument("empty PLY file");
  }
  {
    Tokens t(line);
    if (t.next() != "ply" || !t.done())
      return invalid_argument("line 1: not a PLY file (the first line is not 'ply')");
  }
  bool have_format = false;
  while (true) {
    if (!lines.next(line)) {
      DEFORM_RETURN_IF_ERROR(lines.status());
      return invalid_argument("file ends at line " + std::to_string(lines.line_number()) +
                              " before end_header");
    }
    const std::size_t ln = lines.line_number();
    Tokens tok(line);
    const std::string_view kw = tok.next();
    if (kw.empty() || kw == "comment" || kw == "obj_info") continue;
    if (kw == "end_header") break;
    if (kw == "format") {
      const std::string_view f = tok.next();
      if (f == "ascii") {
        h.format = Format::Ascii;
      } else if (f == "binary_little_endian") {
        h.format = Format::BinaryLittle;
      } else if (f == "binary_big_endian") {
        h.format = Format::BinaryBig;
      } else {
        return invalid_argument(at_line(ln) + "unknown PLY format " + quote(f));
      }
      const std::string_view version = tok.next();
      if (version != "1.0" && version != "1")
        return invalid_argument(at_line(ln) + "unsupported PLY version " + quote(version));
      have_format = true;
    } else if (kw == "element") {
      Element e;
      e.name = std::string(tok.next());
      const std::string_view count = tok.next();
      if (e.name.empty() || !parse_uint64(count, e.count))
        return invalid_argument(at_line(ln) + "expected 'element <name> <count>', found " +
                                quote(line));
      e.line = ln;
      for (const Element& other : h.elements)
        if (other.name == e.name && (e.name == "vertex" || e.name == "face"))
          return invalid_argument(at_line(ln) + "a second '" + e.name + "' element");
      h.elements.push_back(std::move(e));
    } else if (kw == "property") {
      if (h.elements.empty()) return invalid_argument(at_line(ln) + "property before any element");
      Property p;
      std::string_view type = tok.next();
      if (type == "list") {
        p.is_list = true;
        const std::string_view ct = tok.next();
        if (!type_from_name(ct, p.count_type))
          return invalid_argument(at_line(ln) + "unknown property type " + quote(ct) +
                                  " for a list count");
        if (is_float(p.count_type))
          return invalid_argument(at_line(ln) + "list count type " + quote(ct) +
                                  " is not an integer type");
        type = tok.next();
      }
      const std::string_view name = tok.next();
      if (!type_from_name(type, p.type))
        return invalid_argument(at_line(ln) + "unknown property type " + quote(type) +
                                (name.empty() ? std::string() : " for property " + quote(name)));
      if (name.empty()) return invalid_argument(at_line(ln) + "property without a name");
      p.name = std::string(name);
      h.elements.back().props.push_back(std::move(p));
    } else {
      return invalid_argument(at_line(ln) + "unknown header keyword " + quote(kw));
    }
  }
  if (!have_format) return invalid_argument("the PLY header has no format line");
  h.data_offset = lines.offset();
  h.data_line = lines.line_number() + 1;
  return {};
}

/// Assigns roles: x/y/z in "vertex", the index list in "face". Errors name the header line.
Status assign_roles(Header& h, const EffectiveLimits& lim, Element*& vertex, Element*& face) {
  vertex = nullptr;
  face = nullptr;
  for (Element& e : h.elements) {
    if (e.name == "vertex") {
      vertex = &e;
      for (const char* axis : {"x", "y", "z"}) {
        Property* found = nullptr;
        for (Property& p : e.props)
          if (p.name == axis && !found) found = &p;
        if (!found)
          return invalid_argument(at_line(e.line) + "element vertex has no property " + axis);
        if (found->is_list)
          return invalid_argument(at_line(e.line) + "vertex property " + axis + " is a list");
        found->role = axis[0] == 'x' ? Role::X : axis[0] == 'y' ? Role::Y : Role::Z;
      }
      if (e.count > lim.max_vertices)
        return resource_exhausted(at_line(e.line) + "element vertex declares " +
                                  too_many("vertices", e.count, lim.max_vertices, "max_vertices"));
    } else if (e.name == "face") {
      face = &e;
      Property* found = nullptr;
      for (Property& p : e.props)
        if ((p.name == "vertex_indices" || p.name == "vertex_index") && !found) found = &p;
      if (!found)
        return invalid_argument(at_line(e.line) +
                                "element face has no vertex_indices (or vertex_index) property");
      if (!found->is_list)
        return invalid_argument(at_line(e.line) + "face property " + found->name +
                                " is not a list");
      if (is_float(found->type))
        return unimplemented(at_line(e.line) +
                             "face indices of a floating-point type are not "
                             "supported");
      found->role = Role::Indices;
      if (e.count > lim.max_faces)
        return resource_exhausted(at_line(e.line) + "element face declares " +
                                  too_many("faces", e.count, lim.max_faces, "max_faces"));
    }
  }
  if (!vertex) return invalid_argument("the PLY header declares no vertex element");
  // Connectivity in another element (e.g. "tristrips") would be silently lost: refuse it.
  for (const Element& e : h.elements) {
    if (&e == face || e.count == 0) continue;
    for (const Property& p : e.props)
      if (p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index"))
        return unimplemented(at_line(e.line) + "element " + quote(e.name) + " holds " + p.name +
                             "; only the 'face' element is read");
  }
  return {};
}

/// Where parsed data goes. Vertices and triangles are written straight into the Eigen
/// matrices when their number is known and backed by the file's size (binary, fixed-size
/// vertex records; faces until the first polygon that is not a triangle), else collected in
/// vectors.
struct Sink {
  std::uint64_t vertex_count = 0;  // declared; face ids are checked against it
  std::size_t max_faces = 0;
  PolygonList* polygons = nullptr;  // the faces as listed, when asked for
  SourceLayout* layout = nullptr;   // where each vertex's x, y, z are, when asked for

  /// Records where the x, y, z of the next vertex record are.
  void locate(const SourceLayout::Range (&where)[3]) {
    if (layout) layout->v.push_back({where[0], where[1], where[2]});
  }

  Eigen::MatrixX3d V;
  bool v_direct = false;
  std::vector<double> xyz;

  Eigen::MatrixX3i F;
  Eigen::Index f_rows = 0;
  bool f_direct = false;
  std::vector<int> abc;

  std::size_t triangle_count() const {
    return f_direct ? static_cast<std::size_t>(f_rows) : abc.size() / 3;
  }
  void add_triangle(int a, int b, int c) {
    if (f_direct) {
      if (f_rows < F.rows()) {
        F(f_rows, 0) = a;
        F(f_rows, 1) = b;
        F(f_rows, 2) = c;
        ++f_rows;
        return;
      }
      spill();
    }
    abc.insert(abc.end(), {a, b, c});
  }
  /// Moves the triangles written so far into `abc` (a polygon made more triangles than faces).
  void spill() {
    abc.reserve(static_cast<std::size_t>(F.rows()) * 3 + 3);
    for (Eigen::Index i = 0; i < f_rows; ++i) abc.insert(abc.end(), {F(i, 0), F(i, 1), F(i, 2)});
    F.resize(0, 3);
    f_direct = false;
  }
  TriangleMesh finish() {
    TriangleMesh m = make_triangle_mesh(v_direct ? std::vector<double>() : xyz,
                                        f_direct ? std::vector<int>() : abc);
    if (v_direct) m.V = std::move(V);
    if (f_direct) {
      if (f_rows < F.rows()) F.conservativeResize(f_rows, 3);
      m.F = std::move(F);
    }
    return m;
  }
};

// ---------------------------------------------------------------------------------------------
// Binary

template <class T>
T load(const unsigned char* p, bool swap) {
  T v;
  if (swap) {
    unsigned char b[sizeof(T)];
    for (std::size_t i = 0; i < sizeof(T); ++i) b[i] = p[sizeof(T) - 1 - i];
    std::memcpy(&v, b, sizeof(T));
  } else {
    std::memcpy(&v, p, sizeof(T));
  }
  return v;
}

/// Integer value of an integer-typed field (floating types are excluded by the header checks).
std::int64_t load_as_int(const unsigned char* p, Type t, bool swap) {
  switch (t) {
    case Type::Int8: return static_cast<std::int8_t>(*p);
    case Type::Uint8: return *p;
    case Type::Int16: return load<std::int16_t>(p, swap);
    case Type::Uint16: return load<std::uint16_t>(p, swap);
    case Type::Int32: return load<std::int32_t>(p, swap);
    case Type::Uint32: return load<std::uint32_t>(p, swap);
    case Type::Float32:
    case Type::Float64: break;
  }
  return -1;
}

/// Value of a field of any type as a double (every integer type up to 32 bits is exact).
double load_as_double(const unsigned char* p, Type t, bool swap) {
  if (t == Type::Float32) return load<float>(p, swap);
  if (t == Type::Float64) return load<double>(p, swap);
  return static_cast<double>(load_as_int(p, t, swap));
}

std::string offset_str(std::size_t off) {
  return "byte offset " + std::to_string(off);
}

class BinaryParser {
 public:
  BinaryParser(std::string_view bytes, std::size_t start, bool big_endian)
      : p_(reinterpret_cast<const unsigned char*>(bytes.data())),
        size_(bytes.size()),
        pos_(start),
        swap_(big_endian != (std::endian::native == std::endian::big)) {}

  Status element(const Element& e, Sink& sink) {
    if (e.props.empty()) return {};  // records without properties hold no bytes
    const bool is_vertex = e.name == "vertex";
    const bool is_face = e.name == "face";
    const bool fixed = e.fixed_size();
    const std::size_t remaining = size_ - pos_;
    // Smallest possible record: lists hold their count, and a face's index list at least 3 ids.
    std::size_t min_rec = e.min_record_bytes();
    if (is_face)
      for (const Property& p : e.props)
        if (p.role == Role::Indices) min_rec += 3 * type_size(p.type);
    if (e.count > remaining / min_rec) {
      const std::uint64_t available = remaining / min_rec;
      return invalid_argument(
          "expected " + std::to_string(e.count) + " " + e.name + " records of " +
          (fixed ? "" : "at least ") + std::to_string(min_rec) + " bytes at " + offset_str(pos_) +
          ", file ends after " + (fixed ? "" : "at most ") + std::to_string(available) + " (" +
          std::to_string(remaining) + " bytes)");
    }
    // From here on e.count records of min_rec bytes exist: allocating e.count rows is backed.
    const Eigen::Index rows = static_cast<Eigen::Index>(e.count);
    if (is_vertex && fixed) {
      sink.V.resize(rows, 3);
      sink.v_direct = true;
    } else if (is_vertex) {
      sink.xyz.reserve(static_cast<std::size_t>(e.count) * 3);
    } else if (is_face) {
      sink.F.resize(rows, 3);
      sink.f_direct = true;
    }
    std::vector<int> poly;
    for (std::uint64_t i = 0; i < e.count; ++i) {
      const std::size_t record_start = pos_;
      double xyz[3] = {0, 0, 0};
      SourceLayout::Range where[3];
      for (const Property& pr : e.props) {
        if (!pr.is_list) {
          const std::size_t sz = type_size(pr.type);
          if (!fixed && size_ - pos_ < sz) return truncated(e, i, record_start);
          if (pr.role != Role::Skip) {
            xyz[static_cast<int>(pr.role) - 1] = load_as_double(p_ + pos_, pr.type, swap_);
            where[static_cast<int>(pr.role) - 1] = {pos_, pos_ + sz};
          }
          pos_ += sz;
          continue;
        }
        const std::size_t csz = type_size(pr.count_type);
        if (size_ - pos_ < csz) return truncated(e, i, record_start);
        const std::int64_t n = load_as_int(p_ + pos_, pr.count_type, swap_);
        const std::size_t count_offset = pos_;
        pos_ += csz;
        const std::size_t isz = type_size(pr.type);
        if (n < 0)
          return invalid_argument(e.name + " " + std::to_string(i) + " at " +
                                  offset_str(count_offset) + ": negative list length " +
                                  std::to_string(n));
        if (static_cast<std::uint64_t>(n) > (size_ - pos_) / isz)
          return truncated(e, i, record_start);
        if (pr.role != Role::Indices) {
          pos_ += static_cast<std::size_t>(n) * isz;
          continue;
        }
        if (n < 3)
          return invalid_argument("face " + std::to_string(i) + " at " + offset_str(record_start) +
                                  " has " + std::to_string(n) + " vertices, at least 3 needed");
        poly.clear();
        for (std::int64_t k = 0; k < n; ++k) {
          const std::int64_t idx = load_as_int(p_ + pos_, pr.type, swap_);
          if (idx < 0 || static_cast<std::uint64_t>(idx) >= sink.vertex_count)
            return invalid_argument("face " + std::to_string(i) + " at " +
                                    offset_str(record_start) + " references vertex " +
                                    std::to_string(idx) + " but the file has " +
                                    std::to_string(sink.vertex_count) + " vertices");
          poly.push_back(static_cast<int>(idx));
          pos_ += isz;
        }
        if (sink.triangle_count() + static_cast<std::size_t>(n - 2) > sink.max_faces)
          return resource_exhausted(
              "face " + std::to_string(i) + " at " + offset_str(record_start) + ": " +
              too_many("triangles", sink.triangle_count() + n - 2, sink.max_faces, "max_faces"));
        if (is_face) {
          if (sink.polygons) add_polygon(*sink.polygons, poly);
          for (std::size_t k = 1; k + 1 < poly.size(); ++k)
            sink.add_triangle(poly[0], poly[k], poly[k + 1]);
        }
      }
      if (is_vertex) {
        for (int k = 0; k < 3; ++k) {
          if (!std::isfinite(xyz[k]))
            return invalid_argument("vertex " + std::to_string(i) + " at " +
                                    offset_str(record_start) + " has a non-finite coordinate");
        }
        sink.locate(where);
        if (sink.v_direct) {
          const Eigen::Index r = static_cast<Eigen::Index>(i);
          sink.V(r, 0) = xyz[0];
          sink.V(r, 1) = xyz[1];
          sink.V(r, 2) = xyz[2];
        } else {
          sink.xyz.insert(sink.xyz.end(), xyz, xyz + 3);
        }
      }
    }
    return {};
  }

 private:
  Status truncated(const Element& e, std::uint64_t i, std::size_t record_start) const {
    return invalid_argument("expected " + std::to_string(e.count) + " " + e.name +
                            " records, file ends after " + std::to_string(i) + " (in " + e.name +
                            " " + std::to_string(i) + " at " + offset_str(record_start) + ")");
  }

  const unsigned char* p_;
  std::size_t size_;
  std::size_t pos_;
  bool swap_;
};

// ---------------------------------------------------------------------------------------------
// Ascii: one record per line.

Status parse_ascii(std::string_view bytes, const Header& h, const ReadLimits& limits, Sink& sink) {
  LineScanner lines(bytes, limits.max_line_length, h.data_offset, h.data_line);
  std::string_view line;
  std::vector<int> poly;
  for (const Element& e : h.elements) {
    if (e.props.empty()) continue;  // records without properties hold no values
    const bool is_vertex = e.name == "vertex";
    const bool is_face = e.name == "face";
    const std::size_t remaining = bytes.size() - lines.offset();
    const std::size_t min_line = 2 * std::max<std::size_t>(e.props.size(), 1);  // "0 " each
    if (is_vertex) reserve_backed(sink.xyz, e.count, remaining, min_line, 3);
    if (is_face) reserve_backed(sink.abc, e.count, remaining, 8, 3);
    for (std::uint64_t i = 0; i < e.count; ++i) {
      bool found = false;
      while (lines.next(line)) {
        if (!is_blank(line)) {
          found = true;
          break;
        }
      }
      DEFORM_RETURN_IF_ERROR(lines.status());
      if (!found)
        return invalid_argument("expected " + std::to_string(e.count) + " " + e.name +
                                " records, file ends after " + std::to_string(i) + " at line " +
                                std::to_string(lines.line_number()));
      const std::size_t ln = lines.line_number();
      Tokens tok(line);
      double xyz[3] = {0, 0, 0};
      SourceLayout::Range where[3];
      auto missing = [&](const Property& p) {
        return invalid_argument(at_line(ln) + e.name + " " + std::to_string(i) +
                                ": missing value for property " + p.name);
      };
      for (const Property& p : e.props) {
        if (!p.is_list) {
          const std::string_view t = tok.next();
          if (t.empty()) return missing(p);
          if (p.role == Role::Skip) continue;
          NumberError err;
          const double v = parse_double(t, err);
          if (err != NumberError::None) return coordinate_error(ln, i, err, t, p.name + " value");
          xyz[static_cast<int>(p.role) - 1] = v;
          where[static_cast<int>(p.role) - 1] = range_in(t, bytes);
          continue;
        }
        const std::string_view ct = tok.next();
        if (ct.empty()) return missing(p);
        std::uint64_t n = 0;
        if (!parse_uint64(ct, n))
          return invalid_argument(at_line(ln) + e.name + " " + std::to_string(i) +
                                  ": bad list length " + quote(ct) + " for property " + p.name);
        if (n > line.size())  // every item needs at least two bytes
          return invalid_argument(at_line(ln) + e.name + " " + std::to_string(i) + ": list " +
                                  p.name + " declares " + std::to_string(n) +
                                  " items but the line is " + std::to_string(line.size()) +
                                  " bytes long");
        if (p.role != Role::Indices) {
          for (std::uint64_t k = 0; k < n; ++k)
            if (tok.next().empty()) return missing(p);
          continue;
        }
        if (n < 3)
          return invalid_argument(at_line(ln) + "face " + std::to_string(i) + " has " +
                                  std::to_string(n) + " vertices, at least 3 needed");
        poly.clear();
        for (std::uint64_t k = 0; k < n; ++k) {
          const std::string_view t = tok.next();
          if (t.empty())
            return invalid_argument(at_line(ln) + "face " + std::to_string(i) + " declares " +
                                    std::to_string(n) + " vertices but lists " + std::to_string(k));
          std::int64_t idx = 0;
          if (!parse_int64(t, idx))
            return invalid_argument(at_line(ln) + "face " + std::to_string(i) +
                                    ": bad vertex index " + quote(t));
          if (idx < 0 || static_cast<std::uint64_t>(idx) >= sink.vertex_count)
            return invalid_argument(at_line(ln) + "face " + std::to_string(i) +
                                    " references vertex " + std::to_string(idx) +
                                    " but the file has " + std::to_string(sink.vertex_count) +
                                    " vertices");
          poly.push_back(static_cast<int>(idx));
        }
        if (sink.triangle_count() + (n - 2) > sink.max_faces)
          return resource_exhausted(at_line(ln) + too_many("triangles",
                                                           sink.triangle_count() + n - 2,
                                                           sink.max_faces, "max_faces"));
        if (is_face) {
          if (sink.polygons) add_polygon(*sink.polygons, poly);
          for (std::size_t k = 1; k + 1 < poly.size(); ++k)
            sink.add_triangle(poly[0], poly[k], poly[k + 1]);
        }
      }
      if (!tok.done())
        return invalid_argument(at_line(ln) + e.name + " " + std::to_string(i) +
                                " has more values than its " + std::to_string(e.props.size()) +
                                " properties");
      if (is_vertex) {
        sink.xyz.insert(sink.xyz.end(), xyz, xyz + 3);
        sink.locate(where);
      }
    }
  }
  return {};
}

/// Whether a PLY's vertex coordinates can take new positions in place, and how they are stored:
/// float32 or float64 properties, as text tokens or binary fields. Integer coordinates cannot
/// (nor, in ascii, could a reader that trusts the declared type read "0.25" back).
bool describe_fields(const Header& h, const Element& vertex, SourceLayout& layout) {
  layout.big_endian = h.format == Format::BinaryBig;
  for (const Property& p : vertex.props) {
    if (p.role == Role::Skip) continue;
    if (p.type != Type::Float32 && p.type != Type::Float64) return false;
    layout.v_fields[static_cast<int>(p.role) - 1] =
        h.format == Format::Ascii ? SourceLayout::Field::Text
        : p.type == Type::Float32 ? SourceLayout::Field::Float32
                                  : SourceLayout::Field::Float64;
  }
  return true;
}

}  // namespace

Result<Mesh> read_ply(std::string_view bytes, const ReadLimits& limits, PolygonList* polygons,
                      SourceLayout* layout) {
  const EffectiveLimits lim(limits);
  Header h;
  DEFORM_RETURN_IF_ERROR(parse_header(bytes, limits, h));
  Element* vertex = nullptr;
  Element* face = nullptr;
  DEFORM_RETURN_IF_ERROR(assign_roles(h, lim, vertex, face));
  DEFORM_RETURN_IF_ERROR(require_vertices(vertex->count));
  Sink sink;
  sink.vertex_count = vertex->count;
  sink.max_faces = lim.max_faces;
  sink.polygons = polygons;
  if (layout && describe_fields(h, *vertex, *layout)) sink.layout = layout;
  if (h.format == Format::Ascii) {
    DEFORM_RETURN_IF_ERROR(parse_ascii(bytes, h, limits, sink));
  } else {
    BinaryParser parser(bytes, h.data_offset, h.format == Format::BinaryBig);
    for (const Element& e : h.elements) DEFORM_RETURN_IF_ERROR(parser.element(e, sink));
  }
  return Mesh(sink.finish());
}

}  // namespace deform::detail
