#include "server/convert.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <unordered_set>

namespace deform::server {

Result<MeshFormat> mesh_format_from_proto(v1::MeshFormat format, const char* field) {
  switch (format) {
    case v1::MESH_FORMAT_OBJ: return MeshFormat::Obj;
    case v1::MESH_FORMAT_OFF: return MeshFormat::Off;
    case v1::MESH_FORMAT_PLY: return MeshFormat::Ply;
    case v1::MESH_FORMAT_STL: return MeshFormat::Stl;
    case v1::MESH_FORMAT_MEDIT: return MeshFormat::Medit;
    case v1::MESH_FORMAT_DRACO: return MeshFormat::Draco;
    case v1::MESH_FORMAT_ARRAYS:
      return invalid_argument(std::string(field) + ": MESH_FORMAT_ARRAYS is not a file format");
    default:
      return invalid_argument(std::string(field) +
                              " must be set (OBJ, OFF, PLY, STL, MEDIT, DRACO or ARRAYS)");
  }
}

v1::MeshFormat mesh_format_to_proto(MeshFormat format) {
  switch (format) {
    case MeshFormat::Obj: return v1::MESH_FORMAT_OBJ;
    case MeshFormat::Off: return v1::MESH_FORMAT_OFF;
    case MeshFormat::Ply: return v1::MESH_FORMAT_PLY;
    case MeshFormat::Stl: return v1::MESH_FORMAT_STL;
    case MeshFormat::Medit: return v1::MESH_FORMAT_MEDIT;
    case MeshFormat::Draco: return v1::MESH_FORMAT_DRACO;
  }
  return v1::MESH_FORMAT_UNSPECIFIED;
}

Result<std::vector<VertexGroup>> groups_from_proto(
    const google::protobuf::RepeatedPtrField<v1::VertexGroup>& groups) {
  std::vector<VertexGroup> out;
  out.reserve(static_cast<std::size_t>(groups.size()));
  for (int g = 0; g < groups.size(); ++g) {
    const v1::VertexGroup& wire = groups[g];
    VertexGroup group;
    group.name = wire.name();
    switch (wire.role()) {
      case v1::VertexGroup::ROLE_FIXED: group.role = GroupRole::Fixed; break;
      case v1::VertexGroup::ROLE_HANDLE: group.role = GroupRole::Handle; break;
      default:
        return invalid_argument("groups[" + std::to_string(g) + "] ('" + wire.name() +
                                "'): role must be ROLE_FIXED or ROLE_HANDLE");
    }
    group.vertices.reserve(static_cast<std::size_t>(wire.vertices_size()));
    for (std::uint32_t v : wire.vertices()) {
      if (v > static_cast<std::uint32_t>(INT32_MAX)) {
        return invalid_argument("group '" + wire.name() + "': vertex " + std::to_string(v) +
                                " is out of range");
      }
      group.vertices.push_back(static_cast<int>(v));
    }
    out.push_back(std::move(group));
  }
  return out;
}

void group_to_proto(const VertexGroup& group, bool with_vertices, v1::VertexGroup* out) {
  out->set_name(group.name);
  out->set_role(group.role == GroupRole::Fixed ? v1::VertexGroup::ROLE_FIXED
                                               : v1::VertexGroup::ROLE_HANDLE);
  if (with_vertices) {
    out->mutable_vertices()->Reserve(static_cast<int>(group.vertices.size()));
    for (int v : group.vertices) out->add_vertices(static_cast<std::uint32_t>(v));
  }
}

namespace {

// The range check of apply_targets for the rows of group `g` (finite ones: checked before).
Status check_target_range(int i, const v1::GroupTarget& t, const GroupSet& groups, int g,
                          const BoundingBox& bounds, const Eigen::MatrixX3d& targets) {
  const Eigen::RowVector3d center = (0.5 * (bounds.min + bounds.max)).transpose();
  const double limit = kTargetRangeDiagonals * std::max(bounds.diagonal(), 1e-300);
  const std::vector<int>& rows = groups.rows(g);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const double d = (targets.row(rows[r]) - center).norm();
    if (!(d <= limit)) {
      char buf[160];
      std::snprintf(
          buf, sizeof buf,
          "): vertex %d would go %.3g from the mesh's centre, farther than %.0f bounding-box "
          "diagonals (%.3g)",
          groups.groups()[static_cast<std::size_t>(g)].vertices[r], d, kTargetRangeDiagonals,
          limit);
      return invalid_argument("targets[" + std::to_string(i) + "] (group '" + t.group() + "'" +
                              buf);
    }
  }
  return Status::ok();
}

}  // namespace

Status apply_targets(const google::protobuf::RepeatedPtrField<v1::GroupTarget>& wire,
                     const GroupSet& groups, const Eigen::MatrixX3d& rest,
                     const BoundingBox& rest_bounds, Eigen::MatrixX3d& targets) {
  std::unordered_set<int> seen;
  for (int i = 0; i < wire.size(); ++i) {
    const v1::GroupTarget& t = wire[i];
    const int g = groups.find(t.group());
    if (g < 0)
      return not_found("targets[" + std::to_string(i) + "]: group '" + t.group() +
                       "' does not exist");
    if (!seen.insert(g).second) {
      return invalid_argument("targets[" + std::to_string(i) + "]: group '" + t.group() +
                              "' is given twice");
    }
    switch (t.target_case()) {
      case v1::GroupTarget::kAffine: {
        const auto& m = t.affine().m();
        if (m.size() != 12) {
          return invalid_argument("targets[" + std::to_string(i) + "] (group '" + t.group() +
                                  "'): affine needs 12 numbers (a row-major 3x4 matrix), got " +
                                  std::to_string(m.size()));
        }
        Affine A;
        for (int k = 0; k < 12; ++k) A(k / 4, k % 4) = m[k];
        DEFORM_RETURN_IF_ERROR(groups.set_affine(g, A, rest, targets));
        // A finite matrix can still overflow: 1e308 * x + 1e308 is infinite.
        const std::vector<int>& rows = groups.rows(g);
        for (std::size_t r = 0; r < rows.size(); ++r) {
          if (!targets.row(rows[r]).allFinite()) {
            return invalid_argument(
                "targets[" + std::to_string(i) + "] (group '" + t.group() +
                "'): the affine map takes vertex " +
                std::to_string(groups.groups()[static_cast<std::size_t>(g)].vertices[r]) +
                " to a non-finite position");
          }
        }
        DEFORM_RETURN_IF_ERROR(check_target_range(i, t, groups, g, rest_bounds, targets));
        break;
      }
      case v1::GroupTarget::kPositions: {
        const auto& xyz = t.positions().xyz();
        const std::size_t n = groups.rows(g).size();
        if (static_cast<std::size_t>(xyz.size()) != 3 * n) {
          return invalid_argument("targets[" + std::to_string(i) + "] (group '" + t.group() +
                                  "'): " + std::to_string(xyz.size()) +
                                  " numbers given, the group needs 3 x " + std::to_string(n));
        }
        Eigen::MatrixX3d P(static_cast<Eigen::Index>(n), 3);
        for (std::size_t r = 0; r < n; ++r)
          for (int c = 0; c < 3; ++c)
            P(static_cast<Eigen::Index>(r), c) = xyz[static_cast<int>(3 * r) + c];
        DEFORM_RETURN_IF_ERROR(groups.set_positions(g, P, targets));
        DEFORM_RETURN_IF_ERROR(check_target_range(i, t, groups, g, rest_bounds, targets));
        break;
      }
      default:
        return invalid_argument("targets[" + std::to_string(i) + "] (group '" + t.group() +
                                "'): set either affine or positions");
    }
  }
  return Status::ok();
}

MethodOptions options_from_proto(const google::protobuf::Map<std::string, std::string>& options) {
  MethodOptions out;
  for (const auto& [k, v] : options) out.emplace(k, v);
  return out;
}

void options_to_proto(const MethodOptions& options,
                      google::protobuf::Map<std::string, std::string>* out) {
  for (const auto& [k, v] : options) (*out)[k] = v;
}

Result<ClockEvent> clock_event_from_proto(const v1::SimulationControl& control) {
  switch (control.action()) {
    case v1::SimulationControl::ACTION_PAUSE: return ClockEvent::Pause;
    case v1::SimulationControl::ACTION_RESUME: return ClockEvent::Resume;
    case v1::SimulationControl::ACTION_STEP: return ClockEvent::Step;
    case v1::SimulationControl::ACTION_RESET: return ClockEvent::Reset;
    default:
      return invalid_argument("simulation.action " + std::to_string(control.action()) +
                              " is not one of PAUSE, RESUME, STEP, RESET");
  }
}

void simulation_to_proto(const SimulationInfo& info, v1::Simulation* out) {
  switch (info.clock) {
    case ClockState::Running: out->set_clock(v1::Simulation::CLOCK_STATE_RUNNING); break;
    case ClockState::Paused: out->set_clock(v1::Simulation::CLOCK_STATE_PAUSED); break;
    default: out->set_clock(v1::Simulation::CLOCK_STATE_DETACHED); break;
  }
  out->set_simulated_seconds(info.simulated_seconds);
  out->set_frames(info.frames);
  out->set_frames_late(info.frames_late);
  out->set_frames_dropped(info.frames_dropped);
  out->set_frame_seconds(info.frame_seconds);
  out->set_time_scale(info.time_scale);
}

void method_to_proto(const MethodSpec& spec, v1::Method* out) {
  out->set_name(spec.name);
  out->set_description(spec.description);
  out->set_iterative(spec.iterative);
  out->set_surface(spec.surface);
  out->set_volume(spec.volume);
  for (const OptionSpec& o : spec.options) {
    v1::MethodOption* w = out->add_options();
    w->set_name(o.name);
    w->set_type(o.type);
    w->set_default_value(o.default_value);
    for (const auto& c : o.choices) w->add_choices(c);
    w->set_description(o.description);
  }
  out->set_controls(control_kind_name(spec.controls));
  for (const std::string& i : spec.inputs) out->add_inputs(i);
  for (const std::string& d : spec.drives) out->add_drives(d);
  for (const std::string& i : spec.optional_inputs) out->add_optional_inputs(i);
}

Result<std::vector<std::pair<int, int>>> markers_from_proto(
    const google::protobuf::RepeatedPtrField<v1::MarkerPair>& wire) {
  std::vector<std::pair<int, int>> out;
  out.reserve(static_cast<std::size_t>(wire.size()));
  for (int k = 0; k < wire.size(); ++k) {
    const v1::MarkerPair& m = wire.Get(k);
    constexpr auto kMax = static_cast<std::uint32_t>(INT32_MAX);
    if (m.session_vertex() > kMax || m.input_vertex() > kMax) {
      return invalid_argument("marker " + std::to_string(k) + " (" +
                              std::to_string(m.session_vertex()) + ", " +
                              std::to_string(m.input_vertex()) + "): vertex id out of range");
    }
    out.emplace_back(static_cast<int>(m.session_vertex()), static_cast<int>(m.input_vertex()));
  }
  return out;
}

void markers_to_proto(const std::vector<std::pair<int, int>>& markers,
                      google::protobuf::RepeatedPtrField<v1::MarkerPair>* out) {
  out->Reserve(static_cast<int>(markers.size()));
  for (const auto& [s, i] : markers) {
    v1::MarkerPair* m = out->Add();
    m->set_session_vertex(static_cast<std::uint32_t>(s));
    m->set_input_vertex(static_cast<std::uint32_t>(i));
  }
}

Result<std::optional<LatticeSpec>> lattice_from_proto(bool present, const v1::Lattice& wire) {
  if (!present) return std::optional<LatticeSpec>{};
  LatticeSpec spec;
  if (wire.degree_size() != 0 && wire.degree_size() != 3) {
    return invalid_argument("lattice.degree has " + std::to_string(wire.degree_size()) +
                            " entries; give three (l, m, n) or none");
  }
  for (int a = 0; a < wire.degree_size(); ++a) {
    const std::uint32_t d = wire.degree(a);
    if (d < 1 || d > static_cast<std::uint32_t>(kMaxLatticeDegree)) {
      return invalid_argument("lattice.degree[" + std::to_string(a) + "] is " + std::to_string(d) +
                              "; each degree must be 1 to " + std::to_string(kMaxLatticeDegree));
    }
    spec.degree[static_cast<std::size_t>(a)] = static_cast<int>(d);
  }
  if (wire.has_box()) {
    const v1::Vec3& lo = wire.box().min();
    const v1::Vec3& hi = wire.box().max();
    spec.box = std::array<Eigen::Vector3d, 2>{Eigen::Vector3d(lo.x(), lo.y(), lo.z()),
                                              Eigen::Vector3d(hi.x(), hi.y(), hi.z())};
  }
  if (wire.has_padding()) spec.padding = wire.padding();
  return std::optional<LatticeSpec>(spec);
}

void lattice_to_proto(const LatticeSpec& spec, v1::Lattice* out) {
  out->clear_degree();
  for (int d : spec.degree) out->add_degree(static_cast<std::uint32_t>(d));
  if (spec.box) {
    BoundingBox box;
    box.min = (*spec.box)[0];
    box.max = (*spec.box)[1];
    bounding_box_to_proto(box, out->mutable_box());
  }
  out->set_padding(spec.padding);
}

void controls_to_proto(const Model& model, const Eigen::MatrixX3d& control_rest,
                       const std::optional<LatticeSpec>& lattice, bool with_positions,
                       v1::Controls* out) {
  out->set_kind(control_kind_name(model.control_kind()));
  out->set_point_count(static_cast<std::uint32_t>(model.control_count()));
  if (model.control_kind() == ControlKind::Lattice) {
    // The lattice in effect: the given degree, and its box as the model resolved it (its
    // points' corners), padding included.
    LatticeSpec effective = lattice.value_or(LatticeSpec{});
    effective.box = std::array<Eigen::Vector3d, 2>{control_rest.colwise().minCoeff().transpose(),
                                                   control_rest.colwise().maxCoeff().transpose()};
    lattice_to_proto(effective, out->mutable_lattice());
  }
  if (with_positions && model.control_kind() != ControlKind::Vertices) {
    out->mutable_rest_positions()->Reserve(static_cast<int>(control_rest.size()));
    for (Eigen::Index i = 0; i < control_rest.rows(); ++i)
      for (int c = 0; c < 3; ++c) out->add_rest_positions(control_rest(i, c));
  }
  for (const auto& [name, value] : model.precompute_figures())
    (*out->mutable_precompute_figures())[name] = value;
}

void bounding_box_to_proto(const BoundingBox& box, v1::BoundingBox* out) {
  out->mutable_min()->set_x(box.min.x());
  out->mutable_min()->set_y(box.min.y());
  out->mutable_min()->set_z(box.min.z());
  out->mutable_max()->set_x(box.max.x());
  out->mutable_max()->set_y(box.max.y());
  out->mutable_max()->set_z(box.max.z());
  out->set_diagonal(box.diagonal());
}

void grid_to_proto(const QuantizationGrid& grid, v1::Grid* out) {
  out->mutable_origin()->set_x(grid.origin.x());
  out->mutable_origin()->set_y(grid.origin.y());
  out->mutable_origin()->set_z(grid.origin.z());
  out->set_step(grid.step);
}

QuantizationGrid grid_from_proto(const v1::Grid& grid) {
  QuantizationGrid g;
  g.origin = Eigen::Vector3d(grid.origin().x(), grid.origin().y(), grid.origin().z());
  g.step = grid.step();
  return g;
}

void solve_report_to_proto(const SolveReport& report, v1::SolveStats* out) {
  out->set_iterations(static_cast<std::uint32_t>(report.iterations));
  out->set_energy(report.energy);
  out->set_converged(report.converged);
  out->set_solve_ms(report.total_ms);
  out->set_local_ms(report.local_ms);
  out->set_global_ms(report.global_ms);
}

void mesh_to_arrays(const Mesh& mesh, v1::MeshArrays* out) {
  const Eigen::MatrixX3d& V = positions(mesh);
  auto* p = out->mutable_positions();
  p->Resize(static_cast<int>(3 * V.rows()), 0.0);
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    for (int c = 0; c < 3; ++c) p->Set(static_cast<int>(3 * i + c), V(i, c));
  const Eigen::MatrixX3i& F =
      std::visit([](const auto& m) -> const Eigen::MatrixX3i& { return m.F; }, mesh);
  auto* t = out->mutable_triangles();
  t->Resize(static_cast<int>(3 * F.rows()), 0);
  for (Eigen::Index i = 0; i < F.rows(); ++i)
    for (int c = 0; c < 3; ++c)
      t->Set(static_cast<int>(3 * i + c), static_cast<std::uint32_t>(F(i, c)));
  if (const auto* tm = std::get_if<TetMesh>(&mesh)) {
    auto* q = out->mutable_tetrahedra();
    q->Resize(static_cast<int>(4 * tm->T.rows()), 0);
    for (Eigen::Index i = 0; i < tm->T.rows(); ++i)
      for (int c = 0; c < 4; ++c)
        q->Set(static_cast<int>(4 * i + c), static_cast<std::uint32_t>(tm->T(i, c)));
  }
}

Result<std::string> proposed_session_id(const std::string& id) {
  const bool ok = id.size() == 16 && std::all_of(id.begin(), id.end(), [](char c) {
                    return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
                  });
  if (!id.empty() && !ok) {
    return invalid_argument("a proposed session id is 16 lowercase hexadecimal digits, not '" +
                            id.substr(0, 40) + "'");
  }
  return id;
}

}  // namespace deform::server
