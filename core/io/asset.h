// Mesh files as assets: a file's own polygons and, for OBJ, every line of it, so that a
// deformed mesh is written back as the file it came from with new positions instead of as a
// bare triangle soup.
//
// The service edits the fan triangulation read_mesh makes of a file's polygons; its vertices
// are the file's vertices in file order, unreferenced ones included, so new positions replace
// the file's vertex records one for one. What write_mesh_asset keeps:
//  - OBJ to OBJ: every byte except the numbers of `v` and `vn` statements. A `v` gets the new
//    x y z (its indentation, separators and whatever follows the third number, a w or vertex
//    colours, stay); a `vn` gets a recomputed unit normal (mesh_asset_normals). Texture
//    coordinates, `f` lines with their v/vt/vn triples, groups, objects, materials, smoothing
//    groups, comments and line endings are untouched.
//  - OFF to OFF and PLY to PLY: every byte except each vertex's x, y and z (so colours, normals,
//    PLY's other properties and elements, comments stay as they were; a PLY's normals are not
//    recomputed). A binary PLY keeps its encoding and field types: float32 coordinates get the
//    new positions rounded to float32. A binary PLY with integer coordinates is written as the
//    next case.
//  - OBJ, OFF or PLY in, OBJ, OFF or PLY out otherwise: the file's polygons, in file order, with
//    the new positions; nothing else of the file (texture coordinates, normals, colours, PLY's
//    other properties) is carried.
//  - Any other combination (STL, MEDIT, Draco, tetrahedral meshes): write_mesh of the
//    triangulation with the new positions.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"
#include "io/mesh_io.h"
#include "mesh/mesh.h"

namespace deform {

/// Faces of any size as a file lists them: face p is ids[offsets[p]] .. ids[offsets[p+1] - 1].
struct PolygonList {
  std::vector<std::size_t> offsets{0};  ///< #P + 1 entries, offsets[0] = 0, increasing
  std::vector<int> ids;                 ///< 0-based vertex ids, each face's corners in order

  std::size_t size() const { return offsets.size() - 1; }
  int corner_count(std::size_t p) const { return static_cast<int>(offsets[p + 1] - offsets[p]); }
};

/// Where a file's numbers to replace are: byte ranges into MeshAsset::source.
struct SourceLayout {
  struct Range {
    std::size_t begin = 0;
    std::size_t end = 0;  ///< one past the last byte
  };
  /// How a vertex coordinate is stored: a text token (OBJ, OFF, ascii PLY) or a binary PLY field.
  enum class Field : std::uint8_t { Text, Float32, Float64 };
  /// One per vertex record, in file order: where its x, y and z are. Empty when the file
  /// cannot be rewritten in place (a binary PLY with integer coordinates).
  std::vector<std::array<Range, 3>> v;
  std::array<Field, 3> v_fields{Field::Text, Field::Text, Field::Text};  ///< x, y, z
  bool big_endian = false;  ///< binary PLY fields' byte order
  /// OBJ: one per `vn` statement, in file order: its three tokens (empty ranges when the
  /// statement has fewer than three: it is then kept as it is).
  std::vector<std::array<Range, 3>> vn;
  /// OBJ: one per face corner, parallel to PolygonList::ids: the 0-based `vn` the corner names
  /// (`v/vt/vn`, `v//vn`; negative indices resolved), or -1 when it names none or one the file
  /// does not have.
  std::vector<int> corner_normals;
};

/// A mesh file as read: the triangulation the service edits and what writing it back needs.
struct MeshAsset {
  MeshFormat format = MeshFormat::Obj;  ///< the file's format
  Mesh mesh;                            ///< what read_mesh gives for the same bytes
  PolygonList polygons;  ///< OBJ, OFF, PLY: the faces before triangulation; otherwise empty
  std::string source;    ///< OBJ, OFF, PLY: the whole file; otherwise empty
  SourceLayout layout;   ///< OBJ, OFF, PLY: where its vertex (and OBJ `vn`) numbers are
};

/// Parses a mesh file as an asset. The triangulation is read_mesh's (same checks, same
/// errors); face p of `polygons` is fan-triangulated into F's rows sum_{q<p} (n_q - 2) onward.
/// Errors: as read_mesh.
Result<MeshAsset> read_mesh_asset(std::string_view bytes, MeshFormat format,
                                  const ReadLimits& limits = {});
/// Reads a file as an asset; the format comes from the extension. Errors: as read_mesh_file.
Result<MeshAsset> read_mesh_asset_file(const std::string& path, const ReadLimits& limits = {});

/// Serializes an asset with new positions (what is kept: the top of this file).
/// @param[in] asset    as read_mesh_asset gave it
/// @param[in] V        #V x 3 new positions in the file's vertex order
/// @param[in] format   the output format
/// @param[in] options  as write_mesh (precision also for the numbers written into a text file;
///                     `binary` is not used when a PLY is rewritten: it keeps its encoding)
/// Errors: InvalidArgument (V's row count is not the asset's vertex count, a non-finite
/// coordinate, an option out of range), ResourceExhausted (out of memory), Internal (the Draco
/// encoder failed).
Result<std::string> write_mesh_asset(const MeshAsset& asset, const Eigen::MatrixX3d& V,
                                     MeshFormat format, const WriteOptions& options = {});
/// Writes an asset with new positions to a file, atomically as write_mesh_file does; the format
/// comes from the extension. Errors: as write_mesh_asset and write_mesh_file.
Status write_mesh_asset_file(const MeshAsset& asset, const Eigen::MatrixX3d& V,
                             const std::string& path, const WriteOptions& options = {});

/// Vector area of each polygon: (1/2) sum_k (p_k - p_0) x (p_{k+1} - p_0), the sum of its fan
/// triangles' area vectors (length = area for a planar polygon; direction by the right-hand
/// rule over the corner order).
/// @param[in] V  #V x 3 positions
/// @param[in] P  polygons, ids in range
/// @return #P x 3
Eigen::MatrixX3d polygon_vector_areas(const Eigen::MatrixX3d& V, const PolygonList& P);

/// The recomputed OBJ normals: normal j is the normalized sum of the vector areas of the
/// polygons with a corner naming `vn` j (each polygon once). For the usual per-vertex normals
/// this is the area-weighted vertex normal; for normals split along a crease, each side's own
/// faces; for one normal per face, the face's normal. When no corner names a normal and the
/// file has as many `vn` as `v`, normal i is vertex i's area-weighted normal. A row is zero
/// (its `vn` is then written back unchanged) when no polygon names it or their areas cancel.
/// @param[in] asset  an OBJ asset
/// @param[in] V      #V x 3 positions
/// @return #VN x 3 (one row per `vn` statement), unit rows or zero rows
Eigen::MatrixX3d mesh_asset_normals(const MeshAsset& asset, const Eigen::MatrixX3d& V);

}  // namespace deform
