// Building a mesh from raw arrays (the wire's MeshArrays), with the same checks a file reader
// applies.
#pragma once

#include <cstdint>
#include <span>

#include "common/status.h"
#include "mesh/mesh.h"

namespace deform {

/// Builds a mesh from flat arrays: 3 doubles per vertex, 3 ids per triangle, 4 per tetrahedron.
/// With tetrahedra the result is a TetMesh (its F = the given triangles, or the boundary of the
/// tetrahedra when none are given), otherwise a TriangleMesh (without triangles: a point cloud,
/// which only meshless methods take, MethodSpec::point_clouds).
/// Errors (InvalidArgument, naming the element): a length that is not a multiple of 3 (4), no
/// vertices, a non-finite coordinate, an id out of range.
Result<Mesh> mesh_from_arrays(std::span<const double> positions,
                              std::span<const std::uint32_t> triangles,
                              std::span<const std::uint32_t> tetrahedra);

}  // namespace deform
