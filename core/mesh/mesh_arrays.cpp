#include "mesh/mesh_arrays.h"

#include <cmath>
#include <string>

#include "mesh/primitives.h"

namespace deform {
namespace {

template <int K, class Matrix>
Status fill_elements(std::span<const std::uint32_t> ids, std::size_t vertex_count, const char* what,
                     Matrix& out) {
  if (ids.size() % K != 0) {
    return invalid_argument(std::string(what) + " array has " + std::to_string(ids.size()) +
                            " ids, not a multiple of " + std::to_string(K));
  }
  out.resize(static_cast<Eigen::Index>(ids.size() / K), K);
  for (std::size_t e = 0; e < ids.size() / K; ++e) {
    for (int k = 0; k < K; ++k) {
      const std::uint32_t v = ids[K * e + static_cast<std::size_t>(k)];
      if (v >= vertex_count) {
        return invalid_argument(std::string(what) + " " + std::to_string(e) +
                                " references vertex " + std::to_string(v) + " but there are " +
                                std::to_string(vertex_count) + " vertices");
      }
      out(static_cast<Eigen::Index>(e), k) = static_cast<int>(v);
    }
  }
  return Status::ok();
}

}  // namespace

Result<Mesh> mesh_from_arrays(std::span<const double> positions,
                              std::span<const std::uint32_t> triangles,
                              std::span<const std::uint32_t> tetrahedra) {
  if (positions.size() % 3 != 0) {
    return invalid_argument("positions array has " + std::to_string(positions.size()) +
                            " numbers, not a multiple of 3");
  }
  const std::size_t n = positions.size() / 3;
  if (n == 0) return invalid_argument("the mesh has no vertices");
  if (n > static_cast<std::size_t>(INT32_MAX)) return resource_exhausted("too many vertices");
  Eigen::MatrixX3d V(static_cast<Eigen::Index>(n), 3);
  for (std::size_t i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) {
      const double x = positions[3 * i + static_cast<std::size_t>(c)];
      if (!std::isfinite(x)) {
        return invalid_argument("vertex " + std::to_string(i) + " has a non-finite coordinate");
      }
      V(static_cast<Eigen::Index>(i), c) = x;
    }
  }
  Eigen::MatrixX3i F;
  DEFORM_RETURN_IF_ERROR(fill_elements<3>(triangles, n, "triangle", F));
  if (!tetrahedra.empty()) {
    TetMesh m;
    m.V = std::move(V);
    DEFORM_RETURN_IF_ERROR(fill_elements<4>(tetrahedra, n, "tetrahedron", m.T));
    m.F = F.rows() > 0 ? std::move(F) : boundary_faces(m.T);
    return Mesh(std::move(m));
  }
  TriangleMesh m;
  m.V = std::move(V);
  m.F = std::move(F);
  return Mesh(std::move(m));
}

}  // namespace deform
