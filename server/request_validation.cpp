#include "server/request_validation.h"

#include <algorithm>
#include <cmath>
#include <type_traits>

#include "common/timing.h"
#include "io/mesh_io.h"
#include "mesh/components.h"
#include "mesh/mesh_arrays.h"
#include "mesh/repair.h"
#include "server/convert.h"
#include "server/draco_sandbox.h"
#include "server/drive.h"

namespace deform::server {
namespace {

template <class Spec>
void point_at(const v1::MeshArrays& a, Spec& spec) {
  spec.positions = std::span<const double>(a.positions().data(), a.positions().size());
  spec.triangles = std::span<const std::uint32_t>(a.triangles().data(), a.triangles().size());
  spec.tetrahedra = std::span<const std::uint32_t>(a.tetrahedra().data(), a.tetrahedra().size());
}

std::size_t upload_bytes(std::string_view bytes, std::span<const double> positions,
                         std::span<const std::uint32_t> triangles,
                         std::span<const std::uint32_t> tets) {
  return bytes.size() + 8 * positions.size() + 4 * (triangles.size() + tets.size());
}

// Reads an upload (a file format: read_mesh, Draco in the sandbox; or raw arrays) within the
// vertex limit.
Result<Mesh> read_upload(v1::MeshFormat format, std::string_view bytes,
                         std::span<const double> positions,
                         std::span<const std::uint32_t> triangles,
                         std::span<const std::uint32_t> tets, const LimitOptions& limits) {
  auto too_many = [&limits](std::size_t n) {
    return resource_exhausted("the mesh has " + std::to_string(n) +
                              " vertices; this server accepts at most " +
                              std::to_string(limits.max_vertices));
  };
  Mesh mesh;
  if (format == v1::MESH_FORMAT_ARRAYS) {
    if (positions.size() / 3 > limits.max_vertices) return too_many(positions.size() / 3);
    DEFORM_ASSIGN_OR_RETURN(mesh, mesh_from_arrays(positions, triangles, tets));
  } else {
    DEFORM_ASSIGN_OR_RETURN(MeshFormat f, mesh_format_from_proto(format, "format"));
    ReadLimits read_limits;
    read_limits.max_vertices = limits.max_vertices;
    if (f == MeshFormat::Draco) {
      // Never in this process: see draco_sandbox.h.
      SandboxLimits sandbox;
      sandbox.address_space_bytes = limits.draco_memory_bytes;
      DEFORM_ASSIGN_OR_RETURN(mesh, decode_draco_sandboxed(bytes, read_limits, sandbox));
    } else {
      DEFORM_ASSIGN_OR_RETURN(mesh, read_mesh(bytes, f, read_limits));
    }
  }
  if (static_cast<std::size_t>(vertex_count(mesh)) > limits.max_vertices)
    return too_many(static_cast<std::size_t>(vertex_count(mesh)));
  return mesh;
}

// Marker pairs are vertex ids, not a mesh: they travel in their own field.
Status markers_not_an_upload() {
  return invalid_argument(
      "'markers' is not an auxiliary upload: give the pairs in the markers field "
      "(CreateSessionHeader.markers, DeformRequest.markers)");
}

// Each pair's ids within the session mesh's and the marked input's vertex counts.
Status check_marker_ranges(const std::vector<std::pair<int, int>>& markers,
                           const std::string& input_role, int session_vertices,
                           int input_vertices) {
  for (std::size_t k = 0; k < markers.size(); ++k) {
    const auto [s, i] = markers[k];
    const bool session_ok = s >= 0 && s < session_vertices;
    if (session_ok && i >= 0 && i < input_vertices) continue;
    const std::string pair =
        "marker " + std::to_string(k) + " (" + std::to_string(s) + ", " + std::to_string(i) + "): ";
    if (!session_ok) {
      return invalid_argument(pair + "session vertex " + std::to_string(s) +
                              " is out of range (the mesh has " + std::to_string(session_vertices) +
                              " vertices)");
    }
    return invalid_argument(pair + "input vertex " + std::to_string(i) +
                            " is out of range (the auxiliary input '" + input_role + "' has " +
                            std::to_string(input_vertices) + " vertices)");
  }
  return Status::ok();
}

bool takes(const MethodSpec& method, const std::string& role) {
  auto in = [&role](const std::vector<std::string>& v) {
    return std::find(v.begin(), v.end(), role) != v.end();
  };
  return in(method.inputs) || in(method.optional_inputs);
}

Status check_role(const MethodSpec& method, const std::string& role) {
  const std::vector<std::string>& known = known_input_roles();
  if (std::find(known.begin(), known.end(), role) == known.end()) {
    std::string list;
    for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
    return invalid_argument("unknown auxiliary input '" + role + "' (known: " + list + ")");
  }
  if (!takes(method, role)) {
    return invalid_argument("method '" + method.name + "' takes no auxiliary input '" + role + "'");
  }
  return Status::ok();
}

// Parses the spec's auxiliary inputs for `method`, in the order given.
Result<std::vector<std::pair<std::string, Mesh>>> parse_inputs(const SessionSpec& spec,
                                                               const MethodSpec& method,
                                                               const LimitOptions& limits) {
  std::vector<std::pair<std::string, Mesh>> out;
  for (const AuxSpec& a : spec.inputs) {
    DEFORM_RETURN_IF_ERROR(check_role(method, a.role));
    if (a.role == "markers") return markers_not_an_upload();
    for (const auto& [role, mesh] : out)
      if (role == a.role) return invalid_argument("auxiliary input '" + a.role + "' given twice");
    Result<Mesh> mesh =
        read_upload(a.format, a.bytes, a.positions, a.triangles, a.tetrahedra, limits);
    if (!mesh.is_ok()) return mesh.status().with_context("auxiliary input '" + a.role + "'");
    if (a.role == "cage" && is_volume(*mesh)) {
      return invalid_argument(
          "auxiliary input 'cage' is a tetrahedral mesh; a cage is a "
          "closed triangle mesh (or a planar polygon)");
    }
    if (a.role != "cage" && is_volume(*mesh)) {
      return invalid_argument("auxiliary input '" + a.role +
                              "' is a tetrahedral mesh; the shape-to-shape methods take "
                              "triangle meshes");
    }
    out.emplace_back(a.role, std::move(mesh).value());
  }
  for (const std::string& role : method.inputs) {
    const bool given =
        std::any_of(out.begin(), out.end(), [&role](const auto& in) { return in.first == role; });
    if (!given) {
      return invalid_argument("method '" + method.name + "' needs the auxiliary input '" + role +
                              "'");
    }
  }
  return out;
}

// Control points of the structure the inputs describe, for the memory estimate: 0 for none.
Eigen::Index control_points(const MethodSpec& method, const ModelInputs& inputs) {
  if (method.controls == ControlKind::Cage && inputs.cage) return inputs.cage->V.rows();
  if (method.controls != ControlKind::Lattice) return 0;
  return lattice_point_count(inputs.lattice.value_or(LatticeSpec{}).degree);
}

bool planar_cage(const ModelInputs& inputs) {
  if (!inputs.cage || inputs.cage->V.rows() == 0) return false;
  const auto z = inputs.cage->V.col(2);
  return z.maxCoeff() == z.minCoeff();
}

}  // namespace

void set_arrays(const v1::MeshArrays& a, SessionSpec& spec) {
  point_at(a, spec);
}
void set_arrays(const v1::MeshArrays& a, AuxSpec& spec) {
  point_at(a, spec);
}

Result<SessionDrive> read_drive(bool has_parameter, double parameter, const v1::Positions* pose,
                                const std::string& method) {
  SessionDrive out;
  if (!has_parameter && !pose) return out;
  const char* drive = has_parameter ? "parameter" : "pose";
  DEFORM_ASSIGN_OR_RETURN(const MethodSpec* spec, find_method(method));
  if (std::find(spec->drives.begin(), spec->drives.end(), drive) == spec->drives.end()) {
    std::string drives;
    for (const std::string& d : spec->drives) drives += (drives.empty() ? "" : ", ") + d;
    return invalid_argument("drive: method '" + method + "' is not driven by a " + drive +
                            " (it is driven by: " + drives + ")");
  }
  if (has_parameter) {
    if (!std::isfinite(parameter)) return invalid_argument("drive.parameter is not finite");
    out.kind = Drive::Kind::Parameter;
    out.parameter = parameter;
    return out;
  }
  const int n = pose->xyz_size();
  if (n == 0 || n % 3 != 0) {
    return invalid_argument("drive.pose has " + std::to_string(n) +
                            " numbers; give 3 per vertex of the source");
  }
  auto P = std::make_shared<Eigen::MatrixX3d>(n / 3, 3);
  for (int i = 0; i < n / 3; ++i) {
    for (int c = 0; c < 3; ++c) {
      const double v = pose->xyz(3 * i + c);
      if (!std::isfinite(v))
        return invalid_argument("drive.pose: vertex " + std::to_string(i) + " is not finite");
      (*P)(i, c) = v;
    }
  }
  out.kind = Drive::Kind::Pose;
  out.pose = std::move(P);
  return out;
}

const std::vector<std::string>& known_input_roles() {
  static const std::vector<std::string> roles = [] {
    std::vector<std::string> r;
    for (const MethodSpec& m : method_specs()) {
      for (const auto* list : {&m.inputs, &m.optional_inputs})
        for (const std::string& i : *list)
          if (std::find(r.begin(), r.end(), i) == r.end()) r.push_back(i);
    }
    std::sort(r.begin(), r.end());
    return r;
  }();
  return roles;
}

Status check_markers_taken(const MethodSpec& method, std::size_t count) {
  if (count == 0 || takes(method, "markers")) return Status::ok();
  return invalid_argument("method '" + method.name + "' takes no markers (" +
                          std::to_string(count) + " pairs given; transfer and register do)");
}

std::string marker_input_role(const MethodSpec& method) {
  return method.inputs.empty() ? std::string() : method.inputs.front();
}

Status check_declared_inputs(const v1::CreateSessionHeader& header, const MethodSpec& method) {
  DEFORM_RETURN_IF_ERROR(
      check_markers_taken(method, static_cast<std::size_t>(header.markers_size())));
  for (int k = 0; k < header.inputs_size(); ++k) {
    const v1::AuxInput& in = header.inputs(k);
    DEFORM_RETURN_IF_ERROR(check_role(method, in.role()));
    if (in.role() == "markers") return markers_not_an_upload();
    for (int j = 0; j < k; ++j) {
      if (header.inputs(j).role() == in.role())
        return invalid_argument("auxiliary input '" + in.role() + "' declared twice");
    }
    if (in.format() == v1::MESH_FORMAT_UNSPECIFIED)
      return invalid_argument("auxiliary input '" + in.role() + "': format must be set");
  }
  for (const std::string& role : method.inputs) {
    const bool declared =
        std::any_of(header.inputs().begin(), header.inputs().end(),
                    [&role](const v1::AuxInput& in) { return in.role() == role; });
    if (!declared) {
      return invalid_argument("method '" + method.name + "' needs the auxiliary input '" + role +
                              "': declare it in header.inputs and upload it in aux chunks");
    }
  }
  if (header.has_lattice() && method.controls != ControlKind::Lattice) {
    return invalid_argument("method '" + method.name + "' takes no lattice (method lattice does)");
  }
  return lattice_from_proto(header.has_lattice(), header.lattice()).status();
}

Status check_create_header(v1::CreateSessionHeader& header, const LimitOptions& limits) {
  if (header.method().empty()) header.set_method("arap");
  DEFORM_ASSIGN_OR_RETURN(const MethodSpec* method, find_method(header.method()));
  DEFORM_RETURN_IF_ERROR(check_declared_inputs(header, *method));
  if (header.format() == v1::MESH_FORMAT_UNSPECIFIED) {
    return invalid_argument("CreateSession: header.format must be set");
  }
  std::uint64_t declared =
      std::min<std::uint64_t>(header.total_bytes(), limits.max_upload_bytes + 1);
  for (const v1::AuxInput& in : header.inputs())
    declared += std::min<std::uint64_t>(in.total_bytes(), limits.max_upload_bytes + 1);
  if (declared > limits.max_upload_bytes) {
    return resource_exhausted("CreateSession: upload of " + std::to_string(declared) +
                              " bytes exceeds the limit of " +
                              std::to_string(limits.max_upload_bytes));
  }
  return Status::ok();
}

MethodOptions effective_options(const MethodSpec& spec, const MethodOptions& given) {
  MethodOptions out;
  for (const OptionSpec& o : spec.options) out[o.name] = o.default_value;
  for (const auto& [k, v] : given) out[k] = v;
  return out;
}

Result<ParsedMesh> parse_mesh(v1::MeshFormat format, std::string_view bytes,
                              std::span<const double> positions,
                              std::span<const std::uint32_t> triangles,
                              std::span<const std::uint32_t> tets, const LimitOptions& limits,
                              bool strict, const ReserveMemory& reserve) {
  ParsedMesh out;
  auto start = Clock::now();
  DEFORM_ASSIGN_OR_RETURN(out.mesh, read_upload(format, bytes, positions, triangles, tets, limits));
  out.parse_ms = ms_since(start);
  if (reserve) {
    DEFORM_RETURN_IF_ERROR(reserve(
        static_cast<std::size_t>(vertex_count(out.mesh)) * limits.estimated_bytes_per_vertex,
        "the session (its estimated peak)"));
  }
  start = Clock::now();
  out.report = std::visit([](const auto& m) { return validate_mesh(m); }, out.mesh);
  out.validate_ms = ms_since(start);
  // A point cloud (no element at all) has no unreferenced vertex to hold: its points are what
  // a meshless method moves; methods that need elements refuse it (check_has_elements).
  const bool cloud = std::visit(
      [](const auto& m) {
        if constexpr (std::is_same_v<std::decay_t<decltype(m)>, TetMesh>) {
          return m.T.rows() == 0;
        } else {
          return m.F.rows() == 0;
        }
      },
      out.mesh);
  if (cloud) out.report.unreferenced_vertices = {};
  DeformableOptions deformable;
  deformable.allow_unreferenced = !strict;
  deformable.accept_editable = !strict;
  DEFORM_RETURN_IF_ERROR(check_deformable(out.report, deformable));
  if (!strict)
    out.repairs = std::visit([&](auto& m) { return repair_for_editing(m, out.report); }, out.mesh);
  if (out.report.unreferenced_vertices.count > 0) {
    out.unreferenced = std::visit(
        [](const auto& m) {
          if constexpr (std::is_same_v<std::decay_t<decltype(m)>, TetMesh>) {
            return unreferenced_vertices(m.vertex_count(), m.T);
          } else {
            return unreferenced_vertices(m.vertex_count(), m.F);
          }
        },
        out.mesh);
  }
  return out;
}

Status check_has_elements(const Mesh& mesh, const MethodSpec& method) {
  const bool tets = std::holds_alternative<TetMesh>(mesh);
  const Eigen::Index elements =
      tets ? std::get<TetMesh>(mesh).T.rows() : std::get<TriangleMesh>(mesh).F.rows();
  if (elements > 0 || (method.point_clouds && !tets)) return Status::ok();
  const char* needs = method.surface && method.volume ? "triangles or tetrahedra"
                      : method.volume                 ? "tetrahedra"
                                                      : "triangles";
  return invalid_argument("the mesh has " + std::to_string(vertex_count(mesh)) +
                          " vertices and no " + (tets ? "tetrahedra" : "faces") + "; method '" +
                          method.name + "' needs " + needs);
}

Result<PreparedSession> prepare_session(const SessionSpec& spec, const ServerOptions& options,
                                        const ReserveMemory& reserve) {
  PreparedSession out;
  if (reserve) {
    std::size_t upload = upload_bytes(spec.bytes, spec.positions, spec.triangles, spec.tetrahedra);
    for (const AuxSpec& a : spec.inputs)
      upload += upload_bytes(a.bytes, a.positions, a.triangles, a.tetrahedra);
    DEFORM_RETURN_IF_ERROR(reserve(2 * upload, "parsing the upload"));
  }
  DEFORM_ASSIGN_OR_RETURN(
      out.parsed,
      parse_mesh(spec.format, spec.bytes, spec.positions, spec.triangles, spec.tetrahedra,
                 options.limits, spec.strict || options.limits.strict_meshes, reserve));
  DEFORM_ASSIGN_OR_RETURN(out.method, find_method(spec.method.empty() ? "arap" : spec.method));
  DEFORM_RETURN_IF_ERROR(check_has_elements(out.parsed.mesh, *out.method));
  out.options = effective_options(*out.method, spec.options);
  if (reserve) {
    // A method whose peak exceeds the default estimate parse_mesh reserved: the difference.
    DEFORM_ASSIGN_OR_RETURN(const double per_vertex,
                            estimated_peak_bytes_per_vertex(*out.method, out.options));
    const double extra =
        (per_vertex - static_cast<double>(options.limits.estimated_bytes_per_vertex)) *
        static_cast<double>(vertex_count(out.parsed.mesh));
    if (extra > 0) {
      DEFORM_RETURN_IF_ERROR(reserve(static_cast<std::size_t>(std::min(extra, 1e18)),
                                     "the method's system (its estimated peak)"));
    }
  }
  out.quantization = spec.quantization > 0 ? spec.quantization : options.quantization;
  DEFORM_ASSIGN_OR_RETURN(
      out.grid,
      QuantizationGrid::for_bounds(bounding_box(positions(out.parsed.mesh)), out.quantization));
  DEFORM_ASSIGN_OR_RETURN(out.inputs, parse_inputs(spec, *out.method, options.limits));
  ModelInputs inputs;
  for (const auto& [role, mesh] : out.inputs) {
    const TriangleMesh* triangles = std::get_if<TriangleMesh>(&mesh);
    if (role == "cage") inputs.cage = triangles;
    if (role == "target") inputs.target = triangles;
    if (role == "source_rest") inputs.source_rest = triangles;
    if (role == "pose") inputs.pose = triangles;
  }
  inputs.lattice = spec.lattice;
  if (!spec.markers.empty()) {
    DEFORM_RETURN_IF_ERROR(check_markers_taken(*out.method, spec.markers.size()));
    const std::string role = marker_input_role(*out.method);
    const auto marked = std::find_if(out.inputs.begin(), out.inputs.end(),
                                     [&role](const auto& in) { return in.first == role; });
    if (marked == out.inputs.end())
      return internal_error("markers: no input '" + role + "' after parse_inputs");
    DEFORM_RETURN_IF_ERROR(check_marker_ranges(spec.markers, role, vertex_count(out.parsed.mesh),
                                               vertex_count(marked->second)));
    inputs.markers = &spec.markers;
  }
  if (reserve) {
    DEFORM_ASSIGN_OR_RETURN(
        const double bytes,
        estimated_model_bytes(*out.method, out.options, vertex_count(out.parsed.mesh),
                              control_points(*out.method, inputs), planar_cage(inputs)));
    if (bytes > 0) {
      DEFORM_RETURN_IF_ERROR(
          reserve(static_cast<std::size_t>(std::min(bytes, 1e18)),
                  "the control structure's coordinates (and their precomputation)"));
    }
  }
  const auto start = Clock::now();
  DEFORM_ASSIGN_OR_RETURN(out.model,
                          prepare_model(out.method->name, out.parsed.mesh, out.options, inputs));
  out.precompute_ms = ms_since(start);
  return out;
}

}  // namespace deform::server
