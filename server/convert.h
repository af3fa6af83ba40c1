// Conversions between deform.v1 messages and core types, used by the service and by tests.
#pragma once

#include <google/protobuf/map.h>
#include <google/protobuf/repeated_ptr_field.h>

#include <optional>
#include <vector>

#include "deform/deformer.h"
#include "deform/groups.h"
#include "deform/methods.h"
#include "deform/v1/deform.pb.h"
#include "ffd/controls.h"
#include "io/mesh_io.h"
#include "mesh/mesh.h"
#include "server/session.h"
#include "server/sim_clock.h"
#include "stream/quantization.h"

namespace deform::server {

namespace v1 = ::deform::v1;

/// The core format of a wire format. Errors: InvalidArgument for UNSPECIFIED (naming the
/// field) and ARRAYS (which has no file format).
Result<MeshFormat> mesh_format_from_proto(v1::MeshFormat format, const char* field);
v1::MeshFormat mesh_format_to_proto(MeshFormat format);

/// Groups from the wire. Errors: InvalidArgument for an unspecified role (naming the group).
/// Vertex ranges and overlaps are checked by GroupSet::create.
/// CreateSessionHeader.session_id: empty, or 16 lowercase hexadecimal digits (the form of the
/// ids the server picks). Errors: InvalidArgument saying so.
Result<std::string> proposed_session_id(const std::string& id);
Result<std::vector<VertexGroup>> groups_from_proto(
    const google::protobuf::RepeatedPtrField<v1::VertexGroup>& groups);
void group_to_proto(const VertexGroup& group, bool with_vertices, v1::VertexGroup* out);

/// How far targets may go: kTargetRangeDiagonals diagonals of the rest bounding box from its
/// centre. Far enough for any edit (a thousand times the mesh's size), near enough that the
/// solve's sums and the frame grid's int32 coordinates stay finite and exact.
constexpr double kTargetRangeDiagonals = 1000;

/// Applies wire targets on top of `targets` (#constrained x 3, GroupSet order).
/// Errors: NotFound for an unknown group; InvalidArgument for a fixed group, an affine matrix
/// without 12 entries, positions whose count is not 3 x the group's size, non-finite values
/// (given, or reached by the affine map), a target farther than kTargetRangeDiagonals
/// diagonals of `rest_bounds` from its centre, a target with neither affine nor positions, or
/// a group named twice. Each message names the group.
Status apply_targets(const google::protobuf::RepeatedPtrField<v1::GroupTarget>& wire,
                     const GroupSet& groups, const Eigen::MatrixX3d& rest,
                     const BoundingBox& rest_bounds, Eigen::MatrixX3d& targets);

MethodOptions options_from_proto(const google::protobuf::Map<std::string, std::string>& options);
void options_to_proto(const MethodOptions& options,
                      google::protobuf::Map<std::string, std::string>* out);

void method_to_proto(const MethodSpec& spec, v1::Method* out);

/// The lattice of a request (`present`: the message has one). Errors: InvalidArgument for a
/// degree list that is not three entries or empty, or a degree out of 1..kMaxLatticeDegree
/// (the box and padding are checked by lattice_box when the model is built).
Result<std::optional<LatticeSpec>> lattice_from_proto(bool present, const v1::Lattice& wire);
void lattice_to_proto(const LatticeSpec& spec, v1::Lattice* out);
/// Marker pairs (session vertex, input vertex), the order of ModelInputs::markers. Errors:
/// InvalidArgument for an id above INT32_MAX (naming the pair); the ranges against the meshes
/// are checked by prepare_session.
Result<std::vector<std::pair<int, int>>> markers_from_proto(
    const google::protobuf::RepeatedPtrField<v1::MarkerPair>& wire);
void markers_to_proto(const std::vector<std::pair<int, int>>& markers,
                      google::protobuf::RepeatedPtrField<v1::MarkerPair>* out);
/// What a session's groups select: kind, count, the control points' rest positions (when
/// `with_positions` and they are not the mesh's vertices), the lattice in effect and the
/// precomputation's figures.
void controls_to_proto(const Model& model, const Eigen::MatrixX3d& control_rest,
                       const std::optional<LatticeSpec>& lattice, bool with_positions,
                       v1::Controls* out);
void bounding_box_to_proto(const BoundingBox& box, v1::BoundingBox* out);
void grid_to_proto(const QuantizationGrid& grid, v1::Grid* out);
QuantizationGrid grid_from_proto(const v1::Grid& grid);
void solve_report_to_proto(const SolveReport& report, v1::SolveStats* out);

/// SimulationControl.action as a clock event. Errors: InvalidArgument for an unset action.
Result<ClockEvent> clock_event_from_proto(const v1::SimulationControl& control);
/// A simulated session's clock (GetSession).
void simulation_to_proto(const SimulationInfo& info, v1::Simulation* out);
/// The mesh as raw arrays (positions, triangles, tetrahedra).
void mesh_to_arrays(const Mesh& mesh, v1::MeshArrays* out);

}  // namespace deform::server
