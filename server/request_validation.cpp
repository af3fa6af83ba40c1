#include "server/request_validation.h"

#include <type_traits>

#include "common/timing.h"
#include "io/mesh_io.h"
#include "mesh/components.h"
#include "mesh/mesh_arrays.h"
#include "server/convert.h"
#include "server/draco_sandbox.h"

namespace deform::server {
void set_arrays(const v1::MeshArrays& a, SessionSpec& spec) {
  spec.positions = std::span<const double>(a.positions().data(), a.positions().size());
  spec.triangles = std::span<const std::uint32_t>(a.triangles().data(), a.triangles().size());
  spec.tetrahedra = std::span<const std::uint32_t>(a.tetrahedra().data(), a.tetrahedra().size());
}

Status check_create_header(v1::CreateSessionHeader& header, const LimitOptions& limits) {
  if (header.method().empty()) header.set_method("arap");
  DEFORM_RETURN_IF_ERROR(find_method(header.method()).status());
  if (header.format() == v1::MESH_FORMAT_UNSPECIFIED) {
    return invalid_argument("CreateSession: header.format must be set");
  }
  if (header.total_bytes() > limits.max_upload_bytes) {
    return resource_exhausted("CreateSession: upload of " + std::to_string(header.total_bytes()) +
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
  if (format == v1::MESH_FORMAT_ARRAYS) {
    if (positions.size() / 3 > limits.max_vertices) {
      return resource_exhausted("the mesh has " + std::to_string(positions.size() / 3) +
                                " vertices; this server accepts at most " +
                                std::to_string(limits.max_vertices));
    }
    DEFORM_ASSIGN_OR_RETURN(out.mesh, mesh_from_arrays(positions, triangles, tets));
  } else {
    DEFORM_ASSIGN_OR_RETURN(MeshFormat f, mesh_format_from_proto(format, "format"));
    ReadLimits read_limits;
    read_limits.max_vertices = limits.max_vertices;
    if (f == MeshFormat::Draco) {
      // Never in this process: see draco_sandbox.h.
      SandboxLimits sandbox;
      sandbox.address_space_bytes = limits.draco_memory_bytes;
      DEFORM_ASSIGN_OR_RETURN(out.mesh, decode_draco_sandboxed(bytes, read_limits, sandbox));
    } else {
      DEFORM_ASSIGN_OR_RETURN(out.mesh, read_mesh(bytes, f, read_limits));
    }
  }
  out.parse_ms = ms_since(start);
  if (static_cast<std::size_t>(vertex_count(out.mesh)) > limits.max_vertices) {
    return resource_exhausted("the mesh has " + std::to_string(vertex_count(out.mesh)) +
                              " vertices; this server accepts at most " +
                              std::to_string(limits.max_vertices));
  }
  if (reserve) {
    DEFORM_RETURN_IF_ERROR(reserve(
        static_cast<std::size_t>(vertex_count(out.mesh)) * limits.estimated_bytes_per_vertex,
        "the session (its estimated peak)"));
  }
  start = Clock::now();
  out.report = std::visit([](const auto& m) { return validate_mesh(m); }, out.mesh);
  out.validate_ms = ms_since(start);
  DeformableOptions deformable;
  deformable.allow_unreferenced = !strict;
  DEFORM_RETURN_IF_ERROR(check_deformable(out.report, deformable));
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
  if (elements > 0) return Status::ok();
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
    const std::size_t upload = spec.bytes.size() + 8 * spec.positions.size() +
                               4 * (spec.triangles.size() + spec.tetrahedra.size());
    DEFORM_RETURN_IF_ERROR(reserve(2 * upload, "parsing the upload"));
  }
  DEFORM_ASSIGN_OR_RETURN(out.parsed,
                          parse_mesh(spec.format, spec.bytes, spec.positions, spec.triangles,
                                     spec.tetrahedra, options.limits, spec.strict, reserve));
  DEFORM_ASSIGN_OR_RETURN(out.method, find_method(spec.method.empty() ? "arap" : spec.method));
  DEFORM_RETURN_IF_ERROR(check_has_elements(out.parsed.mesh, *out.method));
  out.options = effective_options(*out.method, spec.options);
  out.quantization = spec.quantization > 0 ? spec.quantization : options.quantization;
  DEFORM_ASSIGN_OR_RETURN(
      out.grid,
      QuantizationGrid::for_bounds(bounding_box(positions(out.parsed.mesh)), out.quantization));
  const auto start = Clock::now();
  DEFORM_ASSIGN_OR_RETURN(out.model, prepare_model(out.method->name, out.parsed.mesh, out.options));
  out.precompute_ms = ms_since(start);
  return out;
}

}  // namespace deform::server
