// Shared body of the mesh reader fuzz targets (and of their corpus regression test): parse the
// input with small limits, and abort (a finding) if a successful read breaks the reader's
// contract or validation crashes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>
#include <variant>

#include "finding.h"
#include "io/asset.h"
#include "io/mesh_io.h"
#include "mesh/validate.h"

namespace deform::fuzz {

/// The same bytes as an asset (io/asset.h): the same triangulation, polygons whose fans are
/// its triangles, and written back in their own format with their positions, the same polygons
/// and positions again.
inline void check_asset(std::string_view bytes, MeshFormat format, const ReadLimits& limits,
                        const Mesh& mesh) {
  const Result<MeshAsset> asset = read_mesh_asset(bytes, format, limits);
  if (!asset.is_ok()) finding("read_mesh accepts what read_mesh_asset refuses");
  const auto& m = std::get<TriangleMesh>(mesh);
  const auto& a = std::get<TriangleMesh>(asset->mesh);
  if (a.V != m.V || a.F != m.F) finding("an asset's triangulation is not read_mesh's");
  std::size_t fans = 0;
  for (std::size_t p = 0; p < asset->polygons.size(); ++p)
    fans += static_cast<std::size_t>(asset->polygons.corner_count(p) - 2);
  if (fans != static_cast<std::size_t>(m.F.rows()))
    finding("an asset's polygons do not make its triangles");
  const Result<std::string> again = write_mesh_asset(*asset, m.V, format);
  if (!again.is_ok()) finding("an asset that was read cannot be written");
  const Result<MeshAsset> back = read_mesh_asset(*again, format, limits);
  if (!back.is_ok()) finding("an asset written back cannot be read");
  if (std::get<TriangleMesh>(back->mesh).V != m.V || back->polygons.ids != asset->polygons.ids ||
      back->polygons.offsets != asset->polygons.offsets)
    finding("an asset written back is not the same mesh");
}

inline int read_one(const std::uint8_t* data, std::size_t size, MeshFormat format) {
  ReadLimits limits;
  limits.max_vertices = 1 << 20;
  limits.max_faces = 1 << 21;
  limits.max_tets = 1 << 21;
  limits.max_line_length = 1 << 16;
  const Result<Mesh> r =
      read_mesh(std::string_view(reinterpret_cast<const char*>(data), size), format, limits);
  if (!r.is_ok()) {
    if (r.status().message().empty())
      finding("an error without a message: " + r.status().to_string());
    return 0;
  }
  const Mesh& mesh = r.value();
  const Eigen::MatrixX3d& V = positions(mesh);
  if (V.rows() == 0) finding("a mesh without vertices was read");
  if (!V.allFinite()) finding("a non-finite vertex position was read");
  auto in_range = [&](const auto& ids) {
    return ids.size() == 0 || ((ids.array() >= 0).all() && (ids.array() < V.rows()).all());
  };
  if (const auto* t = std::get_if<TetMesh>(&mesh)) {
    if (!in_range(t->T) || !in_range(t->F))
      finding("a tetrahedral mesh with ids out of range was read");
    (void)validate_mesh(*t).summary();
  } else {
    const auto& m = std::get<TriangleMesh>(mesh);
    if (!in_range(m.F)) finding("a face id out of range was read");
    (void)validate_mesh(m).summary();
  }
  // What was read can be written again.
  if (!write_mesh(mesh, format == MeshFormat::Medit ? MeshFormat::Medit : MeshFormat::Obj).is_ok())
    finding("a mesh that was read cannot be written");
  if (format == MeshFormat::Obj || format == MeshFormat::Off || format == MeshFormat::Ply)
    check_asset(std::string_view(reinterpret_cast<const char*>(data), size), format, limits, mesh);
  return 0;
}

}  // namespace deform::fuzz
