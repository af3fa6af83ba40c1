// STL reader, ascii and binary. STL stores a triangle soup; exactly equal positions are welded
// into one vertex, numbered in order of first occurrence.
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <unordered_map>
#include <vector>

#include "io/io_detail.h"
#include "io/text_scanner.h"

namespace deform::detail {
namespace {

constexpr std::size_t kHeaderBytes = 84;  // 80-byte header + uint32 triangle count
constexpr std::size_t kRecordBytes = 50;  // normal, 3 vertices (float32 x 12), uint16 attribute

struct PositionKey {
  double x, y, z;
  bool operator==(const PositionKey& o) const { return x == o.x && y == o.y && z == o.z; }
};

struct PositionHash {
  std::size_t operator()(const PositionKey& k) const {
    std::uint64_t h = 0x9e3779b97f4a7c15ull;
    for (double d : {k.x, k.y, k.z}) {
      std::uint64_t b;
      std::memcpy(&b, &d, sizeof b);
      h ^= b + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
      h *= 0xff51afd7ed558ccdull;
    }
    return static_cast<std::size_t>(h ^ (h >> 33));
  }
};

/// Welds positions as they come; fails when the number of distinct positions passes the limit.
class Welder {
 public:
  Welder(std::size_t expected_corners, std::size_t max_vertices) : max_(max_vertices) {
    ids_.reserve(expected_corners / 4);
    xyz_.reserve(expected_corners / 2);
  }
  /// The id of (x, y, z), or -1 when a new vertex would pass the limit. -0.0 welds with 0.0.
  int id(double x, double y, double z) {
    const PositionKey key{x + 0.0, y + 0.0, z + 0.0};
    const auto [it, inserted] = ids_.try_emplace(key, static_cast<int>(xyz_.size() / 3));
    if (inserted) {
      if (xyz_.size() / 3 >= max_) return -1;
      xyz_.insert(xyz_.end(), {x, y, z});
    }
    return it->second;
  }
  std::vector<double>& xyz() { return xyz_; }

 private:
  std::size_t max_;
  std::unordered_map<PositionKey, int, PositionHash> ids_;
  std::vector<double> xyz_;
};

Result<Mesh> read_binary(std::string_view bytes, const EffectiveLimits& lim) {
  std::uint32_t count = 0;
  std::memcpy(&count, bytes.data() + 80, 4);  // little endian on disk
  if constexpr (std::endian::native == std::endian::big) count = __builtin_bswap32(count);
  const std::uint64_t needed = kHeaderBytes + std::uint64_t{count} * kRecordBytes;
  if (needed > bytes.size()) {
    const std::size_t complete = (bytes.size() - kHeaderBytes) / kRecordBytes;
    return invalid_argument("binary STL: the header declares " + std::to_string(count) +
                            " triangles (" + std::to_string(needed) + " bytes) but the file has " +
                            std::to_string(bytes.size()) + " bytes; it ends in triangle " +
                            std::to_string(complete) + " at byte offset " +
                            std::to_string(kHeaderBytes + complete * kRecordBytes));
  }
  if (count > lim.max_faces)
    return resource_exhausted("binary STL: " +
                              too_many("triangles", count, lim.max_faces, "max_faces"));
  if (count == 0) return invalid_argument("binary STL with 0 triangles: the file has no vertices");
  Welder welder(std::size_t{count} * 3, lim.max_vertices);
  std::vector<int> abc;
  abc.reserve(std::size_t{count} * 3);
  const unsigned char* p = reinterpret_cast<const unsigned char*>(bytes.data()) + kHeaderBytes;
  for (std::uint32_t t = 0; t < count; ++t, p += kRecordBytes) {
    for (int c = 0; c < 3; ++c) {
      float f[3];
      std::memcpy(f, p + 12 + 12 * c, 12);
      if constexpr (std::endian::native == std::endian::big) {
        for (float& v : f) {
          std::uint32_t b;
          std::memcpy(&b, &v, 4);
          b = __builtin_bswap32(b);
          std::memcpy(&v, &b, 4);
        }
      }
      if (!std::isfinite(f[0]) || !std::isfinite(f[1]) || !std::isfinite(f[2]))
        return invalid_argument(
            "binary STL: triangle " + std::to_string(t) + " corner " + std::to_string(c) +
            " at byte offset " +
            std::to_string(kHeaderBytes + std::size_t{t} * kRecordBytes + 12 + 12 * c) +
            " has a non-finite coordinate");
      const int id = welder.id(f[0], f[1], f[2]);
      if (id < 0)
        return resource_exhausted("binary STL: triangle " + std::to_string(t) + ": more than " +
                                  std::to_string(lim.max_vertices) +
                                  " distinct vertices (ReadLimits::max_vertices)");
      abc.push_back(id);
    }
  }
  // Trailing bytes after the declared triangles (some exporters pad) are ignored.
  return Mesh(make_triangle_mesh(welder.xyz(), abc));
}

Result<Mesh> read_ascii(std::string_view bytes, const ReadLimits& limits,
                        const EffectiveLimits& lim) {
  LineScanner lines(bytes, limits.max_line_length);
  std::string_view line;
  Welder welder(bytes.size() / 40, lim.max_vertices);  // "vertex 0 0 0" lines, roughly
  std::vector<int> abc;
  std::vector<int> loop;
  enum class State { OutsideSolid, InSolid, InFacet, InLoop, AfterLoop };
  State state = State::OutsideSolid;
  std::size_t facets = 0;
  bool saw_solid = false;
  while (lines.next(line)) {
    Tokens tok(line);
    const std::string_view kw = tok.next();
    if (kw.empty()) continue;
    const std::size_t ln = lines.line_number();
    auto unexpected = [&] {
      return invalid_argument(at_line(ln) + "unexpected " + quote(kw) + " in ascii STL");
    };
    if (iequals(kw, "solid")) {
      if (state != State::OutsideSolid) return unexpected();
      state = State::InSolid;
      saw_solid = true;
    } else if (iequals(kw, "endsolid")) {
      if (state != State::InSolid) return unexpected();
      state = State::OutsideSolid;
    } else if (iequals(kw, "facet")) {
      if (state != State::InSolid) return unexpected();
      state = State::InFacet;  // "normal nx ny nz" ignored: recomputed from the corners
    } else if (iequals(kw, "outer")) {
      if (state != State::InFacet || !iequals(tok.next(), "loop")) return unexpected();
      state = State::InLoop;
      loop.clear();
    } else if (iequals(kw, "vertex")) {
      if (state != State::InLoop) return unexpected();
      double v[3];
      for (int k = 0; k < 3; ++k) {
        const std::string_view t = tok.next();
        NumberError err;
        v[k] = parse_double(t, err);
        if (t.empty() || err == NumberError::Syntax)
          return invalid_argument(at_line(ln) + "facet " + std::to_string(facets) +
                                  ": expected 3 coordinates after 'vertex', found " + quote(t));
        if (err == NumberError::NotFinite)
          return invalid_argument(at_line(ln) + "facet " + std::to_string(facets) +
                                  ": vertex has a non-finite coordinate " + quote(t));
      }
      const int id = welder.id(v[0], v[1], v[2]);
      if (id < 0)
        return resource_exhausted(at_line(ln) + "more than " + std::to_string(lim.max_vertices) +
                                  " distinct vertices (ReadLimits::max_vertices)");
      loop.push_back(id);
    } else if (iequals(kw, "endloop")) {
      if (state != State::InLoop) return unexpected();
      if (loop.size() < 3)
        return invalid_argument(at_line(ln) + "facet " + std::to_string(facets) + " has " +
                                std::to_string(loop.size()) + " vertices, at least 3 needed");
      if (abc.size() / 3 + loop.size() - 2 > lim.max_faces)
        return resource_exhausted(at_line(ln) + too_many("triangles",
                                                         abc.size() / 3 + loop.size() - 2,
                                                         lim.max_faces, "max_faces"));
      for (std::size_t k = 1; k + 1 < loop.size(); ++k)
        abc.insert(abc.end(), {loop[0], loop[k], loop[k + 1]});
      state = State::AfterLoop;
    } else if (iequals(kw, "endfacet")) {
      if (state != State::AfterLoop) return unexpected();
      state = State::InSolid;
      ++facets;
    } else {
      return unexpected();
    }
  }
  DEFORM_RETURN_IF_ERROR(lines.status());
  if (!saw_solid) return invalid_argument("ascii STL without 'solid'");
  if (state != State::OutsideSolid)
    return invalid_argument("ascii STL: file ends at line " + std::to_string(lines.line_number()) +
                            " inside a solid (no endsolid) after " + std::to_string(facets) +
                            " facets");
  DEFORM_RETURN_IF_ERROR(require_vertices(welder.xyz().size() / 3));
  return Mesh(make_triangle_mesh(welder.xyz(), abc));
}

bool starts_with_solid(std::string_view bytes) {
  std::size_t i = 0;
  while (i < bytes.size() && (is_space(bytes[i]) || bytes[i] == '\n')) ++i;
  return bytes.size() - i >= 5 && iequals(bytes.substr(i, 5), "solid") &&
         (bytes.size() - i == 5 || is_space(bytes[i + 5]) || bytes[i + 5] == '\n');
}

}  // namespace

Result<Mesh> read_stl(std::string_view bytes, const ReadLimits& limits) {
  const EffectiveLimits lim(limits);
  if (bytes.empty()) return invalid_argument("empty STL file");
  // A binary file whose size matches its triangle count is binary even if its header starts
  // with "solid" (many exporters write that).
  if (bytes.size() >= kHeaderBytes) {
    std::uint32_t count = 0;
    std::memcpy(&count, bytes.data() + 80, 4);
    if constexpr (std::endian::native == std::endian::big) count = __builtin_bswap32(count);
    if (kHeaderBytes + std::uint64_t{count} * kRecordBytes == bytes.size())
      return read_binary(bytes, lim);
  }
  if (starts_with_solid(bytes)) return read_ascii(bytes, limits, lim);
  if (bytes.size() < kHeaderBytes)
    return invalid_argument("not an STL file: " + std::to_string(bytes.size()) +
                            " bytes, too short for a binary header and not ascii ('solid')");
  return read_binary(bytes, lim);
}

}  // namespace deform::detail
