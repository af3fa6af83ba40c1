// Mesh assets: reading a file's polygons and OBJ layout, and writing it back with new positions.
#include "io/asset.h"

#include <Eigen/Geometry>
#include <exception>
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
  ObjLayout::Range range;
  double value;
};

/// The OBJ source with its `v` numbers replaced by V and its `vn` numbers by the recomputed
/// normals (rows of zero length keep their text).
std::string rewrite_obj(const MeshAsset& asset, const Eigen::MatrixX3d& V,
                        const WriteOptions& options) {
  const Eigen::MatrixX3d N = mesh_asset_normals(asset, V);
  // Both lists are in file order; merged, the replacements are too.
  std::vector<Replacement> edits;
  edits.reserve(3 * (asset.obj.v.size() + asset.obj.vn.size()));
  std::size_t iv = 0, in = 0;
  const std::size_t nv = asset.obj.v.size(), nn = asset.obj.vn.size();
  while (iv < nv || in < nn) {
    const bool take_v =
        in == nn || (iv < nv && asset.obj.v[iv][0].begin < asset.obj.vn[in][0].begin);
    if (take_v) {
      for (int k = 0; k < 3; ++k)
        edits.push_back({asset.obj.v[iv][k], V(static_cast<Eigen::Index>(iv), k)});
      ++iv;
      continue;
    }
    const auto& r = asset.obj.vn[in];
    const Eigen::Index row = static_cast<Eigen::Index>(in);
    if (r[0].end > r[0].begin && N.row(row).squaredNorm() > 0)
      for (int k = 0; k < 3; ++k) edits.push_back({r[k], N(row, k)});
    ++in;
  }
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
  if (asset.format == MeshFormat::Obj && format == MeshFormat::Obj) {
    if (asset.obj.v.size() != static_cast<std::size_t>(nv) ||
        asset.obj.corner_normals.size() != asset.polygons.ids.size())
      return internal_error("the OBJ asset's layout does not match its mesh");
    return rewrite_obj(asset, V, options);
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
    const bool obj = format == MeshFormat::Obj;
    DEFORM_ASSIGN_OR_RETURN(
        asset.mesh,
        detail::read_any(bytes, format, limits, holds_polygons(format) ? &asset.polygons : nullptr,
                         obj ? &asset.obj : nullptr));
    if (obj) asset.source = std::string(bytes);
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
  try {
    return write_impl(asset, V, format, options);
  } catch (const std::bad_alloc&) {
    return resource_exhausted(std::string("out of memory writing a ") + mesh_format_name(format) +
                              " file");
  } catch (const std::exception& e) {
    return internal_error(std::string("writing a ") + mesh_format_name(format) +
                          " file: " + e.what());
  }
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
  const ObjLayout& obj = asset.obj;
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
