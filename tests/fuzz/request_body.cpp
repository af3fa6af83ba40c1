#include "request_body.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "finding.h"
#include "fuzz_request.pb.h"
#include "io/mesh_io.h"
#include "mesh/primitives.h"
#include "server/convert.h"
#include "server/request_validation.h"

namespace deform::fuzz {
namespace {

namespace v1 = ::deform::v1;

// The server's options, with a small vertex limit so that the fuzzer stays on small meshes
// (no check depends on the size).
const server::ServerOptions& server_options() {
  static const server::ServerOptions o = [] {
    server::ServerOptions o;
    o.limits.max_vertices = 1000;
    return o;
  }();
  return o;
}

// The fixed mesh of file-format uploads: a cube, written once in every text/binary format.
struct FixedMesh {
  std::vector<double> positions;
  std::vector<std::uint32_t> triangles;
  std::map<int, std::string> files;  // by v1::MeshFormat
};

const FixedMesh& fixed_mesh() {
  static const FixedMesh fixed = [] {
    FixedMesh f;
    const TriangleMesh cube = cube_surface();
    for (Eigen::Index i = 0; i < cube.V.rows(); ++i)
      for (int c = 0; c < 3; ++c) f.positions.push_back(cube.V(i, c));
    for (Eigen::Index i = 0; i < cube.F.rows(); ++i)
      for (int c = 0; c < 3; ++c) f.triangles.push_back(static_cast<std::uint32_t>(cube.F(i, c)));
    for (MeshFormat format :
         {MeshFormat::Obj, MeshFormat::Off, MeshFormat::Ply, MeshFormat::Stl, MeshFormat::Medit}) {
      Result<std::string> bytes = write_mesh(Mesh(cube), format);
      if (!bytes.is_ok()) finding("cannot write the fixed mesh: " + bytes.status().to_string());
      f.files[server::mesh_format_to_proto(format)] = std::move(bytes).value();
    }
    return f;
  }();
  return fixed;
}

// DEFORM_FUZZ_TRACE=1 prints what each step accepts and refuses (to check seeds).
bool tracing() {
  static const bool on = std::getenv("DEFORM_FUZZ_TRACE") != nullptr;
  return on;
}

void trace(const std::string& what) {
  if (tracing()) std::fprintf(stderr, "  %s\n", what.c_str());
}

void check_refusal(const Status& s, const std::string& where) {
  trace(where + ": refused: " + s.to_string());
  if (s.is_ok()) finding(where + ": an ok status reported as a refusal");
  if (s.message().empty()) finding(where + ": refused without a message (" + s.to_string() + ")");
}

void check_prepared(const server::PreparedSession& p) {
  const Eigen::MatrixX3d& V = positions(p.parsed.mesh);
  const Eigen::Index nv = V.rows();
  if (nv == 0) finding("a mesh without vertices was accepted");
  if (static_cast<std::size_t>(nv) > server_options().limits.max_vertices)
    finding("a mesh over max_vertices was accepted");
  if (!V.allFinite()) finding("a non-finite vertex position was accepted");
  auto in_range = [nv](const auto& ids) {
    return ids.size() == 0 || ((ids.array() >= 0).all() && (ids.array() < nv).all());
  };
  if (const auto* t = std::get_if<TetMesh>(&p.parsed.mesh)) {
    if (t->T.rows() == 0 || !in_range(t->T) || !in_range(t->F))
      finding("a tetrahedral mesh with bad ids was accepted");
  } else {
    const auto& m = std::get<TriangleMesh>(p.parsed.mesh);
    if (m.F.rows() == 0 || !in_range(m.F)) finding("a triangle mesh with bad ids was accepted");
  }
  const std::vector<int>& u = p.parsed.unreferenced;
  for (std::size_t i = 0; i < u.size(); ++i) {
    if (u[i] < 0 || u[i] >= nv || (i > 0 && u[i] <= u[i - 1]))
      finding("the unreferenced vertex list is unsorted or out of range");
  }
  if (!p.method || !p.model) finding("a session was prepared without a method or a model");
  if (p.model->vertex_count() != nv) finding("the model's vertex count differs from the mesh's");
  if (!(p.quantization > 0 && p.quantization <= 1))
    finding("a quantization outside (0, 1] was accepted");
  if (!std::isfinite(p.grid.step) || !(p.grid.step > 0) || !p.grid.origin.allFinite())
    finding("an unusable quantization grid was accepted (step " + std::to_string(p.grid.step) +
            ")");
}

struct Binding {
  GroupSet groups;
  std::unique_ptr<Deformer> deformer;
  Eigen::MatrixX3d targets;
};

void check_targets(const Binding& b) {
  if (b.targets.rows() != static_cast<Eigen::Index>(b.groups.constrained().size()))
    finding("the targets do not have one row per constrained vertex");
  if (!b.targets.allFinite()) finding("a non-finite target was accepted");
}

void check_groups(const GroupSet& set, int vertex_count) {
  std::vector<int> owner(static_cast<std::size_t>(vertex_count), -1);
  const auto& groups = set.groups();
  if (groups.empty()) finding("an empty group set was accepted");
  for (std::size_t g = 0; g < groups.size(); ++g) {
    if (groups[g].name.empty() || groups[g].vertices.empty())
      finding("an unnamed or empty group was accepted");
    if (set.find(groups[g].name) != static_cast<int>(g)) finding("a group name was accepted twice");
    const std::vector<int>& rows = set.rows(static_cast<int>(g));
    if (rows.size() != groups[g].vertices.size())
      finding("a group's target rows do not match its vertices");
    for (std::size_t i = 0; i < groups[g].vertices.size(); ++i) {
      const int v = groups[g].vertices[i];
      if (v < 0 || v >= vertex_count)
        finding("a group vertex out of range was accepted: " + std::to_string(v));
      if (owner[static_cast<std::size_t>(v)] >= 0) finding("a vertex in two groups was accepted");
      owner[static_cast<std::size_t>(v)] = static_cast<int>(g);
      const int r = rows[i];
      if (r < 0 || static_cast<std::size_t>(r) >= set.constrained().size() ||
          set.constrained()[static_cast<std::size_t>(r)] != v)
        finding("a group's target row does not hold its vertex");
    }
  }
  const std::vector<int>& c = set.constrained();
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (c[i] < 0 || c[i] >= vertex_count || (i > 0 && c[i] <= c[i - 1]))
      finding("the constrained ids are unsorted, repeated or out of range");
  }
}

// Session::set_groups' checks (server/session.cpp): the groups against the mesh and its
// unreferenced vertices, then the factorization; the targets start at rest.
std::optional<Binding> bind(std::vector<VertexGroup> groups, const server::PreparedSession& p,
                            const char* where) {
  const int nv = vertex_count(p.parsed.mesh);
  Result<GroupSet> set = GroupSet::create(std::move(groups), nv, p.parsed.unreferenced);
  if (!set.is_ok()) {
    check_refusal(set.status(), where);
    return std::nullopt;
  }
  check_groups(*set, nv);
  trace(std::string(where) + ": " + std::to_string(set->constrained().size()) +
        " constrained vertices");
  Result<std::unique_ptr<Deformer>> deformer = p.model->factorize(set->constrained());
  if (!deformer.is_ok()) {
    check_refusal(deformer.status(), where);
    return std::nullopt;
  }
  Binding b{std::move(set).value(), std::move(deformer).value(), {}};
  b.targets = b.groups.rest_targets(positions(p.parsed.mesh));
  check_targets(b);
  return b;
}

void run(const RequestCase& c) {
  const server::ServerOptions& options = server_options();

  // CreateSession, as its reactor takes the messages (server/service.cpp).
  v1::CreateSessionHeader header = c.header();
  if (Status s = server::check_create_header(header, options.limits); !s.is_ok())
    return check_refusal(s, "header");
  const FixedMesh& fixed = fixed_mesh();
  std::vector<double> positions_in;
  std::vector<std::uint32_t> triangles_in, tets_in;
  std::string_view bytes;
  v1::MeshFormat format = header.format();
  if (format == v1::MESH_FORMAT_ARRAYS) {
    for (const v1::MeshArrays& a : c.arrays()) {
      positions_in.insert(positions_in.end(), a.positions().begin(), a.positions().end());
      triangles_in.insert(triangles_in.end(), a.triangles().begin(), a.triangles().end());
      tets_in.insert(tets_in.end(), a.tetrahedra().begin(), a.tetrahedra().end());
    }
  } else {
    if (c.arrays_size() > 0) return;  // "arrays chunks need header.format MESH_FORMAT_ARRAYS"
    if (format == v1::MESH_FORMAT_DRACO) {
      format = v1::MESH_FORMAT_ARRAYS;  // never the sandbox here (see request_body.h)
      positions_in = fixed.positions;
      triangles_in = fixed.triangles;
    } else if (auto it = fixed.files.find(format); it != fixed.files.end()) {
      bytes = it->second;
    }
  }

  // CreateSession's build(): the spec, its groups, then DeformationService::build_session.
  server::SessionSpec spec;
  spec.format = format;
  spec.bytes = bytes;
  spec.positions = positions_in;
  spec.triangles = triangles_in;
  spec.tetrahedra = tets_in;
  spec.method = header.method();
  spec.options = server::options_from_proto(header.options());
  spec.label = header.label();
  spec.quantization = header.quantization();
  spec.strict = header.strict();
  {
    Result<std::vector<VertexGroup>> groups = server::groups_from_proto(header.groups());
    if (!groups.is_ok()) return check_refusal(groups.status(), "header groups");
    spec.groups = std::move(groups).value();
  }
  Result<server::PreparedSession> prepared = server::prepare_session(spec, options);
  if (!prepared.is_ok()) return check_refusal(prepared.status(), "upload");
  const server::PreparedSession& p = *prepared;
  check_prepared(p);
  trace("upload: " + std::to_string(vertex_count(p.parsed.mesh)) + " vertices, method " +
        p.method->name);
  std::optional<Binding> binding;
  if (!spec.groups.empty()) {
    binding = bind(spec.groups, p, "header groups");
    if (!binding) return;  // the session is closed again
  }

  // SetGroups: replaces the groups when they pass.
  if (c.has_set_groups()) {
    Result<std::vector<VertexGroup>> groups = server::groups_from_proto(c.set_groups().groups());
    if (!groups.is_ok()) {
      check_refusal(groups.status(), "SetGroups");
    } else if (std::optional<Binding> b = bind(std::move(groups).value(), p, "SetGroups")) {
      binding = std::move(b);
    }
  }

  // Edit updates (Session::post_update): apply_targets on a copy, kept when accepted.
  const Eigen::MatrixX3d& rest = positions(p.parsed.mesh);
  for (const v1::HandleUpdate& u : c.updates()) {
    if (!binding) return;  // FAILED_PRECONDITION: no groups
    Eigen::MatrixX3d next = binding->targets;
    const Status s =
        server::apply_targets(u.targets(), binding->groups, rest, bounding_box(rest), next);
    if (!s.is_ok()) {
      check_refusal(s, "update");
      continue;
    }
    binding->targets = std::move(next);
    check_targets(*binding);
    trace("update " + std::to_string(u.sequence()) + ": accepted");
  }
}

}  // namespace

int request_one(const std::uint8_t* data, std::size_t size) {
  if (size > (1u << 20)) return 0;
  RequestCase c;
  if (!c.ParseFromArray(data, static_cast<int>(size))) return 0;
  run(c);
  return 0;
}

}  // namespace deform::fuzz
