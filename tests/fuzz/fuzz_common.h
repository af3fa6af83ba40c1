// Shared body of the mesh reader fuzz targets (and of their corpus regression test): parse the
// input with small limits, and abort (a finding) if a successful read breaks the reader's
// contract or validation crashes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>
#include <variant>

#include "finding.h"
#include "io/mesh_io.h"
#include "mesh/validate.h"

namespace deform::fuzz {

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
  return 0;
}

}  // namespace deform::fuzz
