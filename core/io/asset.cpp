// Mesh assets: reading a file's polygons and layout, and writing it back with new positions.
#include "io/asset.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <exception>
#include <iterator>
#include <new>
#include <string>
#include <utility>

#include "io/io_detail.h"

namespace deform {
namespace {

bool holds_polygons(MeshFormat f) {
  return f == MeshFormat::Obj || f == MeshFormat::Off || f == MeshFormat::Ply;
}

/// One stretch of the source to replace by a number.
struct Replacement {
  SourceLayout::Range range;
  double value;
};

/// A text source with its vertex coordinates replaced by V and (OBJ) its `vn` numbers by the
/// recomputed normals (rows of zero length keep their text).
std::string rewrite_text(const MeshAsset& asset, const Eigen::MatrixX3d& V,
                         const WriteOptions& options) {
  const Eigen::MatrixX3d N =
      asset.format == MeshFormat::Obj ? mesh_asset_normals(asset, V) : Eigen::MatrixX3d();
  std::vector<Replacement> edits;
  edits.reserve(3 * (asset.layout.v.size() + asset.layout.vn.size()));
  for (std::size_t i = 0; i < asset.layout.v.size(); ++i)
    for (int k = 0; k < 3; ++k)
      edits.push_back({asset.layout.v[i][k], V(static_cast<Eigen::Index>(i), k)});
  for (std::size_t j = 0; j < asset.layout.vn.size(); ++j) {
    const auto& r = asset.layout.vn[j];
    const Eigen::Index row = static_cast<Eigen::Index>(j);
    if (r[0].end > r[0].begin && N.row(row).squaredNorm() > 0)
      for (int k = 0; k < 3; ++k) edits.push_back({r[k], N(row, k)});
  }
  // In file order (a PLY may list z before x): the ranges are disjoint tokens.
  std::sort(edits.begin(), edits.end(), [](const Replacement& a, const Replacement& b) {
    return a.range.begin < b.range.begin;
  });
  const std::string& src = asset.source;
  std::string out;
  out.reserve(src.size() + src.size() / 4);
  std::size_t at = 0;
  for (const Replacement& e : edits) {
    out.append(src, at, e.range.begin - at);
    detail::append_number(out, e.value, options.precision);
    at = e.range.end;
  }
  out.append(src, at, std::string::npos);
  return out;
}

template <class T>
void store(char* at, T value, bool big_endian) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &value, sizeof(T));
  if (big_endian != (std::endian::native == std::endian::big))
    std::reverse(std::begin(b), std::end(b));
  std::memcpy(at, b, sizeof(T));
}

/// A binary PLY source with each vertex's float32 or float64 x, y, z fields overwritten by V.
std::string rewrite_binary(const MeshAsset& asset, const Eigen::MatrixX3d& V) {
  std::string out = asset.source;
  const SourceLayout& L = asset.layout;
  for (std::size_t i = 0; i < L.v.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      char* at = out.data() + L.v[i][k].begin;
      const double x = V(static_cast<Eigen::Index>(i), k);
      if (L.v_fields[k] == SourceLayout::Field::Float32) {
        store<float>(at, static_cast<float>(x), L.big_endian);
      } else {
        store<double>(at, x, L.big_endian);
      }
    }
  }
  return out;
}

Result<std::string> write_impl(const MeshAsset& asset, const Eigen::MatrixX3d& V, MeshFormat format,
                               const WriteOptions& options) {
  const Eigen::Index nv = vertex_count(asset.mesh);
  if (V.rows() != nv)
    return invalid_argument("the new positions have " + std::to_string(V.rows()) +
                            " rows but the mesh has " + std::to_string(nv) + " vertices");
  const bool polygons = holds_polygons(asset.format) && holds_polygons(format) &&
                        std::holds_alternative<TriangleMesh>(asset.mesh);
  if (!polygons) {
    Mesh moved = asset.mesh;
    std::visit([&V](auto& m) { m.V = V; }, moved);
    return write_mesh(moved, format, options);
  }
  DEFORM_RETURN_IF_ERROR(detail::check_precision(format, options));
  DEFORM_RETURN_IF_ERROR(detail::check_writable(V, asset.polygons, nullptr));
  // The same format, a layout of every vertex: the file itself with new numbers.
  if (asset.format == format && asset.layout.v.size() == static_cast<std::size_t>(nv)) {
    if (format == MeshFormat::Obj &&
        asset.layout.corner_normals.size() != asset.polygons.ids.size())
      return internal_error("the OBJ asset's layout does not match its mesh");
    const bool binary = asset.layout.v_fields[0] != SourceLayout::Field::Text;
    if (binary) {
      // A float32 field holds what a float holds: refuse only what it cannot hold at all.
      for (Eigen::Index i = 0; i < nv; ++i)
        for (int k = 0; k < 3; ++k)
          if (asset.layout.v_fields[k] == SourceLayout::Field::Float32 &&
              !std::isfinite(static_cast<float>(V(i, k))))
            return invalid_argument("vertex " + std::to_string(i) +
                                    " does not fit the file's float32 coordinates");
      return rewrite_binary(asset, V);
    }
    return rewrite_text(asset, V, options);
  }
  switch (format) {
    case MeshFormat::Obj: return detail::write_obj(V, asset.polygons, options);
    case MeshFormat::Off: return detail::write_off(V, asset.polygons, options);
    case MeshFormat::Ply: return detail::write_ply(V, asset.polygons, options);
    default: break;
  }
  return internal_error("unexpected output format");
}

}  // namespace

Result<MeshAsset> read_mesh_asset(std::string_view bytes, MeshFormat format,
                                  const ReadLimits& limits) {
  try {
    MeshAsset asset;
    asset.format = format;
    const bool polygons = holds_polygons(format);
    DEFORM_ASSIGN_OR_RETURN(
        asset.mesh, detail::read_any(bytes, format, limits, polygons ? &asset.polygons : nullptr,
                                     polygons ? &asset.layout : nullptr));
    if (polygons) asset.source = std::string(bytes);
    return asset;
  } catch (const std::bad_alloc&) {
    return resource_exhausted(std::string("out of memory reading a ") + mesh_format_name(format) +
                              " file of " + std::to_string(bytes.size()) + " bytes as an asset");
  }
}

Result<MeshAsset> read_mesh_asset_file(const std::string& path, const ReadLimits& limits) {
  DEFORM_ASSIGN_OR_RETURN(const MeshFormat format, mesh_format_from_path(path));
  Result<std::string> bytes = detail::file_contents(path);
  if (!bytes.is_ok()) return bytes.status();
  Result<MeshAsset> asset = read_mesh_asset(*bytes, format, limits);
  if (!asset.is_ok()) return asset.status().with_context(path);
  return asset;
}

Result<std::string> write_mesh_asset(const MeshAsset& asset, const Eigen::MatrixX3d& V,
                                     MeshFormat format, const WriteOptions& options) {
  return detail::guarded_write(format, [&] { return write_impl(asset, V, format, options); });
}

Status write_mesh_asset_file(const MeshAsset& asset, const Eigen::MatrixX3d& V,
                             const std::string& path, const WriteOptions& options) {
  DEFORM_ASSIGN_OR_RETURN(const MeshFormat format, mesh_format_from_path(path));
  DEFORM_ASSIGN_OR_RETURN(const std::string bytes, write_mesh_asset(asset, V, format, options));
  return detail::write_file_atomically(bytes, path);
}

Eigen::MatrixX3d polygon_vector_areas(const Eigen::MatrixX3d& V, const PolygonList& P) {
  Eigen::MatrixX3d A = Eigen::MatrixX3d::Zero(static_cast<Eigen::Index>(P.size()), 3);
  for (std::size_t p = 0; p < P.size(); ++p) {
    const std::size_t b = P.offsets[p], e = P.offsets[p + 1];
    if (e - b < 3) continue;
    const Eigen::RowVector3d o = V.row(P.ids[b]);
    Eigen::RowVector3d sum = Eigen::RowVector3d::Zero();
    for (std::size_t k = b + 1; k + 1 < e; ++k)
      sum += (V.row(P.ids[k]) - o).cross(V.row(P.ids[k + 1]) - o);
    A.row(static_cast<Eigen::Index>(p)) = 0.5 * sum;
  }
  return A;
}

Eigen::MatrixX3d mesh_asset_normals(const MeshAsset& asset, const Eigen::MatrixX3d& V) {
  const SourceLayout& obj = asset.layout;
  const PolygonList& P = asset.polygons;
  const Eigen::Index count = static_cast<Eigen::Index>(obj.vn.size());
  Eigen::MatrixX3d N = Eigen::MatrixX3d::Zero(count, 3);
  if (count == 0) return N;
  bool any_named = false;
  for (int n : obj.corner_normals) any_named = any_named || n >= 0;
  // Which normal each corner contributes to: the one it names, or (a file with one `vn` per
  // `v` and no normal named) its vertex's.
  const bool per_vertex = !any_named && count == V.rows();
  if (!any_named && !per_vertex) return N;
  const std::vector<int>& target = per_vertex ? P.ids : obj.corner_normals;
  const Eigen::MatrixX3d A = polygon_vector_areas(V, P);
  // last[j] = the last polygon that added to normal j, so that a polygon adds once.
  std::vector<std::size_t> last(static_cast<std::size_t>(count), P.size());
  for (std::size_t p = 0; p < P.size(); ++p) {
    for (std::size_t c = P.offsets[p]; c < P.offsets[p + 1]; ++c) {
      const int j = target[c];
      if (j < 0 || last[static_cast<std::size_t>(j)] == p) continue;
      last[static_cast<std::size_t>(j)] = p;
      N.row(j) += A.row(static_cast<Eigen::Index>(p));
    }
  }
  for (Eigen::Index j = 0; j < count; ++j) {
    const double len = N.row(j).norm();
    if (len > 0 && std::isfinite(len)) {
      N.row(j) /= len;
    } else {
      N.row(j).setZero();
    }
  }
  return N;
}

}  // namespace deform
