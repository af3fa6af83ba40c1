// The checks a request's content passes before it reaches a session, as functions of the
// request and the server's options alone (no gRPC call, no service state): the service calls
// them, and tests/fuzz/fuzz_request runs them on hostile messages without a server.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"
#include "deform/deformer.h"
#include "deform/groups.h"
#include "deform/methods.h"
#include "deform/v1/deform.pb.h"
#include "ffd/controls.h"
#include "mesh/mesh.h"
#include "mesh/repair.h"
#include "mesh/validate.h"
#include "server/options.h"
#include "stream/quantization.h"

namespace deform::server {

namespace v1 = ::deform::v1;

/// An auxiliary input of a new session (CreateSessionHeader.inputs): its role and its upload
/// (a file's bytes, or raw arrays for MESH_FORMAT_ARRAYS).
struct AuxSpec {
  std::string role;
  v1::MeshFormat format = v1::MESH_FORMAT_UNSPECIFIED;
  std::string_view bytes;
  std::span<const double> positions;
  std::span<const std::uint32_t> triangles;
  std::span<const std::uint32_t> tetrahedra;
};

/// What a new session is made of: an upload, or a snapshot being restored.
struct SessionSpec {
  v1::MeshFormat format = v1::MESH_FORMAT_UNSPECIFIED;
  std::string_view bytes;             ///< file formats
  std::span<const double> positions;  ///< MESH_FORMAT_ARRAYS
  std::span<const std::uint32_t> triangles;
  std::span<const std::uint32_t> tetrahedra;
  std::string method = "arap";
  MethodOptions options;  ///< as given (defaults are filled in)
  std::string label;
  double quantization = 0;  ///< 0 = the server's default
  bool strict = false;
  std::string owner;
  std::string id;                   ///< restoring: the session's id; else empty
  std::string proposed_id;          ///< CreateSessionHeader.session_id (checked), or empty
  std::vector<VertexGroup> groups;  ///< empty: none yet
  std::vector<AuxSpec> inputs;      ///< auxiliary inputs, by role
  std::optional<LatticeSpec> lattice;
  /// Marker pairs (session vertex, input vertex: CreateSessionHeader.markers); empty: none.
  std::vector<std::pair<int, int>> markers;
};

/// The most iterations one call may ask for (Attach.iterations, DeformRequest.iterations).
constexpr std::uint32_t kMaxIterationsPerCall = 100000;
/// The fastest a simulated session's clock may run (Attach.time_scale: simulated seconds per
/// wall second).
constexpr double kMaxTimeScale = 1000;

/// Points the spec's raw arrays at a MeshArrays message (which must outlive the spec).
void set_arrays(const v1::MeshArrays& arrays, SessionSpec& spec);
void set_arrays(const v1::MeshArrays& arrays, AuxSpec& spec);

// An update's drive: server/drive.h (read_drive).

/// The roles of auxiliary inputs any method takes (MethodSpec::inputs), sorted.
const std::vector<std::string>& known_input_roles();

/// CreateSession's checks of the header's declared inputs against the method: each role known,
/// declared once, taken by the method, with a format, and not "markers" (those are
/// header.markers); every input the method needs declared; markers only for a method that
/// takes them (check_markers_taken); a lattice only for method lattice (and its degrees,
/// lattice_from_proto). Errors: InvalidArgument naming the role.
Status check_declared_inputs(const v1::CreateSessionHeader& header, const MethodSpec& method);

/// InvalidArgument when `count` > 0 marker pairs are given to a method that takes none
/// (MethodSpec::optional_inputs without "markers").
Status check_markers_taken(const MethodSpec& method, std::size_t count);

/// The auxiliary input whose vertices the markers' second ids index: the method's required
/// mesh input (register: "target", transfer: "source_rest"); empty for a method without one.
std::string marker_input_role(const MethodSpec& method);

/// CreateSession's checks of its header message, in order: an empty method becomes "arap"
/// (written into `header`) and must exist; the format must be set; a declared total_bytes must
/// not exceed max_upload_bytes. Errors: NotFound (method), InvalidArgument, ResourceExhausted.
Status check_create_header(v1::CreateSessionHeader& header, const LimitOptions& limits);

/// Every option of the method: the given values over the spec's defaults.
MethodOptions effective_options(const MethodSpec& spec, const MethodOptions& given);

/// An uploaded mesh, parsed and validated.
struct ParsedMesh {
  Mesh mesh;
  double parse_ms = 0;
  double validate_ms = 0;
  ValidationReport report;
  std::vector<int> unreferenced;  ///< held at rest (unless strict refused them); sorted
  /// Unless strict: the defects accepted and their treatments (mesh/repair.h), already
  /// applied to `mesh` (duplicate faces and faces repeating a vertex dropped).
  std::vector<Repair> repairs;
};

/// Reserves `bytes` of the memory budget for work about to start, until the caller's build
/// ends; the error (RESOURCE_EXHAUSTED naming `what`) refuses the work.
using ReserveMemory = std::function<Status(std::size_t bytes, const char* what)>;

/// Parses (a file format: read_mesh, Draco in the sandbox; or raw arrays) and validates an
/// uploaded mesh within `limits` (check_deformable). Unless `strict`, the defects repair.h
/// treats are accepted and treated (ParsedMesh::repairs); `strict` refuses them, and
/// unreferenced vertices, as InvalidArgument.
/// `reserve`, when given, is asked for the session's estimated peak (vertices x
/// limits.estimated_bytes_per_vertex) once the vertex count is known, before validation.
Result<ParsedMesh> parse_mesh(v1::MeshFormat format, std::string_view bytes,
                              std::span<const double> positions,
                              std::span<const std::uint32_t> triangles,
                              std::span<const std::uint32_t> tets, const LimitOptions& limits,
                              bool strict, const ReserveMemory& reserve = nullptr);

/// The part of building a session that needs no service: the mesh parsed and validated, the
/// method and its effective options, the frame grid and the method's precomputed model.
struct PreparedSession {
  ParsedMesh parsed;
  std::vector<std::pair<std::string, Mesh>> inputs;  ///< auxiliary inputs, parsed, by role
  const MethodSpec* method = nullptr;
  MethodOptions options;    ///< effective (every option of the method)
  double quantization = 0;  ///< the grid step as a fraction of the diagonal, in effect
  QuantizationGrid grid;
  std::unique_ptr<Model> model;
  double precompute_ms = 0;
};

/// InvalidArgument when the mesh has no elements (vertices only, a point cloud) and `method`
/// needs triangles or tetrahedra (every method today), saying so.
Status check_has_elements(const Mesh& mesh, const MethodSpec& method);

/// Errors: those of parse_mesh, find_method, check_has_elements,
/// QuantizationGrid::for_bounds and prepare_model; for the inputs, InvalidArgument naming the
/// role of one the method does not take, one given twice, one missing, or a cage that is not a
/// triangle mesh, and the errors of reading it (prefixed with its role); for the markers,
/// InvalidArgument for markers the method does not take or a pair whose session vertex or
/// input vertex is out of range of its mesh (the pair named, by index and ids).
/// `reserve`, when given, is asked for the parse's memory (twice the upload's size) before it
/// starts, for the estimated peak once the vertex count is known (parse_mesh), and for a
/// control structure's dense coordinates (8 bytes per vertex and control point).
Result<PreparedSession> prepare_session(const SessionSpec& spec, const ServerOptions& options,
                                        const ReserveMemory& reserve = nullptr);

}  // namespace deform::server
