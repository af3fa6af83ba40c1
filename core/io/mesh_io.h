// Reading and writing mesh files. Readers take the whole file as bytes (uploads arrive that
// way) and keep the file's vertex order exactly (STL aside: its triangle soup is welded, first
// occurrence first). A malformed file is an InvalidArgument error naming the line (text
// formats), the element or the byte offset (binary formats); never a crash, a hang, or a
// partial mesh. No allocation is sized from a header count before the data to back it has been
// seen (a header may lie): buffers grow with the data, or are sized once the remaining bytes
// are known to hold that many records.
//
// Ids in messages are 0-based (as in V and F); line numbers are 1-based. A file with no
// vertex at all is an error in every format; a text file with vertices and no faces reads as a
// TriangleMesh with an empty F.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "common/status.h"
#include "mesh/mesh.h"

namespace deform {

enum class MeshFormat {
  Obj,    ///< Wavefront OBJ: `v` and `f` lines; polygons fan-triangulated; negative (relative)
          ///< indices; `v/vt/vn` references ignored; other statements ignored
  Off,    ///< OFF (also COFF/NOFF headers; polygons fan-triangulated)
  Ply,    ///< PLY: ascii, binary_little_endian, binary_big_endian; any property order; extra
          ///< properties and elements skipped; `vertex_indices` or `vertex_index` lists
  Stl,    ///< STL, ascii or binary (a binary file whose size matches its triangle count is
          ///< binary even when its header starts with "solid"); exactly equal positions welded
  Medit,  ///< MEDIT .mesh (ascii): Vertices, Triangles, Tetrahedra blocks, 1-based
  Draco,  ///< Draco .drc (mesh or point cloud with faces)
};

/// "obj", "off", "ply", "stl", "mesh", "drc" (case-insensitive, optional leading dot).
/// Errors: InvalidArgument listing the known names.
Result<MeshFormat> mesh_format_from_name(std::string_view name);
/// The format of a path from its extension. Errors: InvalidArgument.
Result<MeshFormat> mesh_format_from_path(std::string_view path);
/// Canonical lowercase extension without the dot ("obj", "mesh", ...).
const char* mesh_format_name(MeshFormat f);

/// Limits that protect the reader from hostile input. Exceeding one is ResourceExhausted, naming
/// the limit. Counts above INT_MAX are refused whatever the limit (Eigen ids are int).
struct ReadLimits {
  std::size_t max_vertices = 50'000'000;  ///< vertices (STL: after welding)
  std::size_t max_faces = 100'000'000;    ///< triangles after fan triangulation
  std::size_t max_tets = 100'000'000;     ///< MEDIT tetrahedra
  std::size_t max_line_length = 1 << 20;  ///< text formats: longest accepted line, bytes
};

/// Parses a mesh. A MEDIT file with tetrahedra gives a TetMesh (F = its Triangles block, which
/// need not be the tets' boundary); every other file gives a TriangleMesh.
/// @param[in] bytes   the whole file
/// @param[in] format  how to parse it (no sniffing, except ascii/binary inside STL)
/// @param[in] limits  size limits
/// Errors: InvalidArgument (malformed: empty file, no vertices, bad syntax, non-finite
/// coordinate, face id out of range, face with fewer than 3 vertices, truncated data, garbage;
/// with its line, element or byte offset), ResourceExhausted (over a limit, or out of memory),
/// Unimplemented (a format feature not supported: PLY face indices of a floating-point type,
/// binary OFF, 4-D OFF, MEDIT Dimension 2, hexahedra/prisms/pyramids).
Result<Mesh> read_mesh(std::string_view bytes, MeshFormat format, const ReadLimits& limits = {});
/// Reads a file; the format comes from the extension. Errors as read_mesh (messages prefixed
/// with the path), plus NotFound when the file cannot be opened, InvalidArgument for an
/// unknown extension or a path that is not a regular file, DataLoss when reading fails.
Result<Mesh> read_mesh_file(const std::string& path, const ReadLimits& limits = {});

struct WriteOptions {
  bool binary = true;  ///< PLY: binary_little_endian (true) or ascii
  /// Text formats (OBJ, OFF, ascii PLY, MEDIT): significant digits, 1 to 17. 17 writes the
  /// shortest text that reads back as the same double (exact round trip).
  int precision = 17;
  /// Draco: quantization bits for positions, 1 to 30 (positions go through float32 first), or
  /// 0 for no quantization (positions stored as float64: exact round trip).
  int draco_position_bits = 16;
};

/// Serializes a mesh in file order. Every format can be written:
///  - OBJ, OFF, PLY (float64 x/y/z, `list uchar int vertex_indices`), MEDIT: exact round trip.
///  - Draco: sequential encoding, which keeps the vertex and face order.
///  - STL: binary, float32, one record per face; lossy (reading it back welds positions and
///    renumbers vertices by first use, and drops unreferenced ones).
/// A TetMesh is written as its surface F by the surface formats (as boundary_faces(T) when F
/// is empty); MEDIT writes its Triangles (F, when not empty) and Tetrahedra.
/// Errors: InvalidArgument (an id out of range, a non-finite coordinate, or an option out of
/// range, naming it), ResourceExhausted (out of memory), Internal when the encoder fails.
Result<std::string> write_mesh(const Mesh& mesh, MeshFormat format,
                               const WriteOptions& options = {});
/// Writes to a file atomically: a temporary file in the same folder, fsync, then rename (and
/// fsync of the folder); the temporary file is removed on failure. The format comes from the
/// extension. Errors: as write_mesh; InvalidArgument (unknown extension), NotFound (the folder
/// does not exist), FailedPrecondition (permission denied, read-only file system),
/// ResourceExhausted (disk full or quota), Internal (any other I/O error); each names the path
/// and the system's reason.
Status write_mesh_file(const Mesh& mesh, const std::string& path, const WriteOptions& options = {});

}  // namespace deform
