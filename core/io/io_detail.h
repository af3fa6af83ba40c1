// Private to core/io: the per-format readers and writers behind read_mesh/write_mesh, and the
// small helpers they share. Each reader follows mesh_io.h's contract (errors name the line or
// byte offset; no allocation sized from an unchecked header count; no exception escapes
// read_mesh, which catches std::bad_alloc around these calls).
#pragma once

#include <algorithm>
#include <charconv>
#include <climits>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <new>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"
#include "io/asset.h"
#include "io/mesh_io.h"
#include "mesh/mesh.h"

namespace deform::detail {

/// The polygon formats' readers also append the file's faces, before triangulation, to
/// `polygons`, and record where its numbers are in `layout`, when they are not null
/// (read_mesh_asset).
Result<Mesh> read_obj(std::string_view bytes, const ReadLimits& limits,
                      PolygonList* polygons = nullptr, SourceLayout* layout = nullptr);
Result<Mesh> read_off(std::string_view bytes, const ReadLimits& limits,
                      PolygonList* polygons = nullptr, SourceLayout* layout = nullptr);
Result<Mesh> read_ply(std::string_view bytes, const ReadLimits& limits,
                      PolygonList* polygons = nullptr, SourceLayout* layout = nullptr);
Result<Mesh> read_stl(std::string_view bytes, const ReadLimits& limits);
Result<Mesh> read_medit(std::string_view bytes, const ReadLimits& limits);
Result<Mesh> read_draco(std::string_view bytes, const ReadLimits& limits);

/// The faces the polygon writers put out: the rows of a #F x 3 triangle matrix, or polygons.
class FaceView {
 public:
  FaceView(const Eigen::MatrixX3i& F) : F_(&F) {}  // NOLINT(google-explicit-constructor)
  FaceView(const PolygonList& P) : P_(&P) {}       // NOLINT(google-explicit-constructor)
  Eigen::Index size() const { return F_ ? F_->rows() : static_cast<Eigen::Index>(P_->size()); }
  int corner_count(Eigen::Index f) const {
    return F_ ? 3 : P_->corner_count(static_cast<std::size_t>(f));
  }
  /// Corner k of face f.
  int id(Eigen::Index f, int k) const {
    return F_ ? (*F_)(f, k) : P_->ids[P_->offsets[static_cast<std::size_t>(f)] + k];
  }
  int max_corner_count() const {
    int m = 0;
    for (Eigen::Index f = 0; f < size(); ++f) m = std::max(m, corner_count(f));
    return m;
  }

 private:
  const Eigen::MatrixX3i* F_ = nullptr;
  const PolygonList* P_ = nullptr;
};

/// Writers take a mesh already checked by check_writable (ids in range, finite coordinates).
/// @param[in] V  #V x 3 positions
/// @param[in] F  the faces: triangles, or (OBJ, OFF, PLY) polygons. PLY lists corners as
///               `list uchar int vertex_indices`, `list int int` when a face has more than 255
/// @param[in] T  #T x 4 tetrahedra (MEDIT only; empty for a surface)
std::string write_obj(const Eigen::MatrixX3d& V, const FaceView& F, const WriteOptions& options);
std::string write_off(const Eigen::MatrixX3d& V, const FaceView& F, const WriteOptions& options);
std::string write_ply(const Eigen::MatrixX3d& V, const FaceView& F, const WriteOptions& options);
std::string write_medit(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                        const Eigen::MatrixX4i& T, const WriteOptions& options);
std::string write_stl(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F);
Result<std::string> write_draco(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                                const WriteOptions& options);

/// Finite coordinates and face (and, when T is not null, tetrahedron) ids in range: what every
/// writer needs. Errors: InvalidArgument naming the vertex, face or tetrahedron.
Status check_writable(const Eigen::MatrixX3d& V, const FaceView& F, const Eigen::MatrixX4i* T);
/// WriteOptions::precision within 1..17 when `format` is a text format. Errors: InvalidArgument.
Status check_precision(MeshFormat format, const WriteOptions& options);
/// read_mesh, and with `polygons` and `layout` (either may be null) what read_mesh_asset needs
/// (the polygon formats fill them).
Result<Mesh> read_any(std::string_view bytes, MeshFormat format, const ReadLimits& limits,
                      PolygonList* polygons, SourceLayout* layout);
/// Writes `bytes` to `path` atomically, as write_mesh_file documents (temporary file in the same
/// folder, fsync, rename, fsync of the folder). Errors: as write_mesh_file.
Status write_file_atomically(const std::string& bytes, const std::string& path);
/// The whole content of a regular file. Errors: as read_mesh_file's file access.
Result<std::string> file_contents(const std::string& path);

/// Appends a number as the text writers spell it (std::to_chars): the shortest text that reads
/// back as the same double when precision >= 17, else `precision` significant digits.
inline void append_number(std::string& s, double v, int precision) {
  char buf[64];
  const auto r = precision >= 17 ? std::to_chars(buf, buf + sizeof buf, v)
                                 : std::to_chars(buf, buf + sizeof buf, v,
                                                 std::chars_format::general, precision);
  s.append(buf, r.ptr);
}

/// Limits clamped to what an Eigen int index can hold.
struct EffectiveLimits {
  std::size_t max_vertices;
  std::size_t max_faces;
  std::size_t max_tets;
  explicit EffectiveLimits(const ReadLimits& l)
      : max_vertices(std::min<std::size_t>(l.max_vertices, INT_MAX)),
        max_faces(std::min<std::size_t>(l.max_faces, INT_MAX)),
        max_tets(std::min<std::size_t>(l.max_tets, INT_MAX)) {}
};

/// reserve() capped by what the remaining bytes could hold, so that a lying header count
/// cannot make us allocate: at most bytes_remaining / min_record_bytes elements.
template <class T>
void reserve_backed(std::vector<T>& v, std::uint64_t declared, std::size_t bytes_remaining,
                    std::size_t min_record_bytes, std::size_t per_record = 1) {
  const std::uint64_t backed = bytes_remaining / std::max<std::size_t>(min_record_bytes, 1);
  v.reserve(static_cast<std::size_t>(std::min(declared, backed)) * per_record);
}

/// Builds a TriangleMesh from flat arrays: xyz holds #V x 3 coordinates, abc #F x 3 ids.
inline TriangleMesh make_triangle_mesh(const std::vector<double>& xyz,
                                       const std::vector<int>& abc) {
  TriangleMesh m;
  const Eigen::Index nv = static_cast<Eigen::Index>(xyz.size() / 3);
  const Eigen::Index nf = static_cast<Eigen::Index>(abc.size() / 3);
  m.V.resize(nv, 3);
  m.F.resize(nf, 3);
  for (Eigen::Index i = 0; i < nv; ++i) {
    m.V(i, 0) = xyz[3 * i];
    m.V(i, 1) = xyz[3 * i + 1];
    m.V(i, 2) = xyz[3 * i + 2];
  }
  for (Eigen::Index i = 0; i < nf; ++i) {
    m.F(i, 0) = abc[3 * i];
    m.F(i, 1) = abc[3 * i + 1];
    m.F(i, 2) = abc[3 * i + 2];
  }
  return m;
}

/// The byte range of a token (a view into `bytes`) inside `bytes`.
inline SourceLayout::Range range_in(std::string_view token, std::string_view bytes) {
  const std::size_t b = static_cast<std::size_t>(token.data() - bytes.data());
  return {b, b + token.size()};
}

/// Appends one face to a polygon list.
inline void add_polygon(PolygonList& polygons, const std::vector<int>& face) {
  polygons.ids.insert(polygons.ids.end(), face.begin(), face.end());
  polygons.offsets.push_back(polygons.ids.size());
}

/// "file has no vertices" check shared by every reader.
inline Status require_vertices(std::size_t count) {
  if (count == 0) return invalid_argument("the file has no vertices");
  return {};
}

inline std::string too_many(const char* what, std::uint64_t count, std::size_t limit,
                            const char* limit_name) {
  return std::to_string(count) + " " + what + " is more than the limit of " +
         std::to_string(limit) + " (ReadLimits::" + limit_name + ")";
}

/// Runs a writer, turning its exceptions into errors that name the format (`write` returns
/// Result<std::string>): out of memory is ResourceExhausted, anything else Internal.
template <class Write>
Result<std::string> guarded_write(MeshFormat format, Write&& write) {
  const std::string what = std::string(" a ") + mesh_format_name(format) + " file";
  try {
    return write();
  } catch (const std::bad_alloc&) {
    return resource_exhausted("out of memory writing" + what);
  } catch (const std::exception& e) {
    return internal_error("writing" + what + ": " + e.what());
  } catch (...) {
    return internal_error("writing" + what + ": unknown exception");
  }
}

}  // namespace deform::detail
