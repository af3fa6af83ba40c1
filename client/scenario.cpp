#include "client/scenario.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "io/mesh_io.h"

namespace deform {
namespace {

using nlohmann::json;

Result<const json*> field(const json& obj, const char* key, json::value_t type,
                          const std::string& where) {
  auto it = obj.find(key);
  if (it == obj.end()) return invalid_argument(where + ": missing field '" + key + "'");
  const bool ok =
      it->type() == type ||
      (type == json::value_t::number_integer && it->type() == json::value_t::number_unsigned) ||
      (type == json::value_t::number_float && it->is_number());
  if (!ok) return invalid_argument(where + ": field '" + key + "' has the wrong type");
  return &*it;
}

std::string resolve(const std::string& path, const std::string& base_dir) {
  std::filesystem::path p = path;
  if (p.is_relative()) p = std::filesystem::path(base_dir) / p;
  return p.lexically_normal().string();
}

Result<Eigen::Vector3d> vec3(const json& obj, const char* key, const std::string& where) {
  DEFORM_ASSIGN_OR_RETURN(const json* v, field(obj, key, json::value_t::array, where));
  if (v->size() != 3) return invalid_argument(where + ": '" + key + "' needs 3 numbers");
  Eigen::Vector3d out;
  for (int i = 0; i < 3; ++i) {
    const json& x = (*v)[static_cast<std::size_t>(i)];
    if (!x.is_number()) return invalid_argument(where + ": '" + key + "' needs 3 numbers");
    out(i) = x.get<double>();
  }
  return out;
}

// The "controls" object (../shared/scenarios/README.md).
Result<ScenarioControls> parse_controls(const json& c, const std::string& base_dir) {
  const std::string where = "scenario: controls";
  if (!c.is_object()) return invalid_argument(where + " must be an object");
  ScenarioControls out;
  DEFORM_ASSIGN_OR_RETURN(const json* kind, field(c, "kind", json::value_t::string, where));
  if (auto it = c.find("points"); it != c.end() && it->is_number_integer())
    out.points = it->get<int>();
  const std::string k = kind->get<std::string>();
  if (k == "cage") {
    out.kind = ControlKind::Cage;
    DEFORM_ASSIGN_OR_RETURN(const json* mesh, field(c, "mesh", json::value_t::string, where));
    out.cage_path = resolve(mesh->get<std::string>(), base_dir);
    return out;
  }
  if (k != "lattice")
    return invalid_argument(where + ": kind must be 'cage' or 'lattice', not '" + k + "'");
  out.kind = ControlKind::Lattice;
  DEFORM_ASSIGN_OR_RETURN(const Eigen::Vector3d lo, vec3(c, "box_min", where));
  DEFORM_ASSIGN_OR_RETURN(const Eigen::Vector3d hi, vec3(c, "box_max", where));
  DEFORM_ASSIGN_OR_RETURN(const Eigen::Vector3d degree, vec3(c, "degree", where));
  out.lattice.box = std::array<Eigen::Vector3d, 2>{lo, hi};
  for (int a = 0; a < 3; ++a) {
    const double d = degree(a);
    if (d != std::floor(d) || d < 1 || d > kMaxLatticeDegree) {
      return invalid_argument(where + ": degree entries must be integers from 1 to " +
                              std::to_string(kMaxLatticeDegree));
    }
    out.lattice.degree[static_cast<std::size_t>(a)] = static_cast<int>(d);
  }
  return out;
}

// The "groups" array.
Result<std::vector<VertexGroup>> parse_groups(const json& doc) {
  std::vector<VertexGroup> out;
  DEFORM_ASSIGN_OR_RETURN(const json* groups,
                          field(doc, "groups", json::value_t::array, "scenario"));
  for (std::size_t g = 0; g < groups->size(); ++g) {
    const json& jg = (*groups)[g];
    const std::string where = "scenario: groups[" + std::to_string(g) + "]";
    if (!jg.is_object()) return invalid_argument(where + " must be an object");
    VertexGroup group;
    DEFORM_ASSIGN_OR_RETURN(const json* gname, field(jg, "name", json::value_t::string, where));
    group.name = gname->get<std::string>();
    DEFORM_ASSIGN_OR_RETURN(const json* motion, field(jg, "motion", json::value_t::string, where));
    const std::string m = motion->get<std::string>();
    if (m == "fixed") {
      group.role = GroupRole::Fixed;
    } else if (m == "moving") {
      group.role = GroupRole::Handle;
    } else {
      return invalid_argument(where + ": motion must be 'fixed' or 'moving', not '" + m + "'");
    }
    DEFORM_ASSIGN_OR_RETURN(const json* verts, field(jg, "vertices", json::value_t::array, where));
    group.vertices.reserve(verts->size());
    for (const json& v : *verts) {
      if (!v.is_number_integer()) return invalid_argument(where + ": vertex ids must be integers");
      group.vertices.push_back(v.get<int>());
    }
    out.push_back(std::move(group));
  }

  return out;
}

// The "frames" array; each names moving groups of `groups`.
Result<std::vector<ScenarioFrame>> parse_frames(const json& doc,
                                                const std::vector<VertexGroup>& groups) {
  std::vector<ScenarioFrame> out;
  DEFORM_ASSIGN_OR_RETURN(const json* frames,
                          field(doc, "frames", json::value_t::array, "scenario"));
  out.reserve(frames->size());
  for (std::size_t k = 0; k < frames->size(); ++k) {
    const json& jf = (*frames)[k];
    const std::string where = "scenario: frames[" + std::to_string(k) + "]";
    if (!jf.is_object()) return invalid_argument(where + " must be an object");
    ScenarioFrame frame;
    for (const auto& [gname, matrix] : jf.items()) {
      int g = -1;
      for (std::size_t i = 0; i < groups.size(); ++i) {
        if (groups[i].name == gname) g = static_cast<int>(i);
      }
      if (g < 0) return invalid_argument(where + ": unknown group '" + gname + "'");
      if (groups[static_cast<std::size_t>(g)].role != GroupRole::Handle) {
        return invalid_argument(where + ": group '" + gname + "' is fixed");
      }
      if (!matrix.is_array() || matrix.size() != 12) {
        return invalid_argument(where + ": group '" + gname + "' needs a 3x4 matrix of 12 numbers");
      }
      Affine A;
      for (int i = 0; i < 12; ++i) {
        if (!matrix[static_cast<std::size_t>(i)].is_number()) {
          return invalid_argument(where + ": group '" + gname + "' matrix entry " +
                                  std::to_string(i) + " is not a number");
        }
        A(i / 4, i % 4) = matrix[static_cast<std::size_t>(i)].get<double>();
      }
      frame.moves.emplace_back(g, A);
    }
    out.push_back(std::move(frame));
  }
  return out;
}

}  // namespace

std::string Scenario::default_method() const {
  switch (controls.kind) {
    case ControlKind::Cage: return "mvc";
    case ControlKind::Lattice: return "lattice";
    case ControlKind::Vertices: break;
  }
  return "arap";
}

Result<Scenario> parse_scenario(const std::string& json_text, const std::string& base_dir) {
  json doc = json::parse(json_text, nullptr, /*allow_exceptions=*/false, /*ignore_comments=*/true);
  if (doc.is_discarded()) return invalid_argument("scenario is not valid JSON");
  if (!doc.is_object()) return invalid_argument("scenario: top level must be an object");

  Scenario s;
  DEFORM_ASSIGN_OR_RETURN(const json* name, field(doc, "name", json::value_t::string, "scenario"));
  s.name = name->get<std::string>();
  if (auto it = doc.find("description"); it != doc.end() && it->is_string())
    s.description = it->get<std::string>();
  DEFORM_ASSIGN_OR_RETURN(const json* mesh, field(doc, "mesh", json::value_t::string, "scenario"));
  s.mesh_path = resolve(mesh->get<std::string>(), base_dir);
  if (auto it = doc.find("vertices"); it != doc.end()) {
    // The mesh's vertex count, as a check: one that cannot be checked is an error, not skipped.
    if (!it->is_number_unsigned() || it->get<std::uint64_t>() > 2'147'483'647u)
      return invalid_argument(
          "scenario: 'vertices' must be the mesh's vertex count, an integer "
          ">= 0, not " +
          it->dump());
    s.vertices = it->get<int>();
  }
  if (auto it = doc.find("controls"); it != doc.end()) {
    DEFORM_ASSIGN_OR_RETURN(s.controls, parse_controls(*it, base_dir));
  }

  DEFORM_ASSIGN_OR_RETURN(s.groups, parse_groups(doc));
  DEFORM_ASSIGN_OR_RETURN(s.frames, parse_frames(doc, s.groups));
  return s;
}

Result<Scenario> load_scenario(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return not_found("cannot open scenario file '" + path + "'");
  std::ostringstream text;
  text << in.rdbuf();
  const std::filesystem::path p = std::filesystem::absolute(path);
  const std::string base = p.parent_path().parent_path().string();
  auto s = parse_scenario(text.str(), base);
  if (!s.is_ok()) return s.status().with_context(path);
  return s;
}

Result<TriangleMesh> load_scenario_cage(const Scenario& scenario) {
  if (scenario.controls.kind != ControlKind::Cage)
    return invalid_argument("scenario '" + scenario.name + "' has no cage");
  DEFORM_ASSIGN_OR_RETURN(Mesh mesh, read_mesh_file(scenario.controls.cage_path));
  if (is_volume(mesh))
    return invalid_argument(scenario.controls.cage_path + " is a tetrahedral mesh, not a cage");
  TriangleMesh cage = std::get<TriangleMesh>(std::move(mesh));
  if (scenario.controls.points > 0 && cage.vertex_count() != scenario.controls.points) {
    return invalid_argument("scenario '" + scenario.name + "' declares a cage of " +
                            std::to_string(scenario.controls.points) + " points but " +
                            scenario.controls.cage_path + " has " +
                            std::to_string(cage.vertex_count()));
  }
  return cage;
}

Status check_vertex_count(const Scenario& scenario, int vertex_count) {
  if (scenario.vertices <= 0 || vertex_count == scenario.vertices) return Status::ok();
  return invalid_argument("scenario '" + scenario.name + "' declares " +
                          std::to_string(scenario.vertices) + " vertices but its mesh " +
                          scenario.mesh_path + " has " + std::to_string(vertex_count));
}

Result<Mesh> load_scenario_mesh(const Scenario& scenario) {
  DEFORM_ASSIGN_OR_RETURN(Mesh mesh, read_mesh_file(scenario.mesh_path));
  DEFORM_RETURN_IF_ERROR(check_vertex_count(scenario, vertex_count(mesh)));
  return mesh;
}

Status apply_frame(const Scenario& scenario, int k, const GroupSet& groups,
                   const Eigen::MatrixX3d& rest, Eigen::MatrixX3d& targets) {
  if (k < 0 || k >= static_cast<int>(scenario.frames.size())) {
    return invalid_argument("frame " + std::to_string(k) + " is out of range");
  }
  for (const auto& [g, A] : scenario.frames[static_cast<std::size_t>(k)].moves) {
    const int gi = groups.find(scenario.groups[static_cast<std::size_t>(g)].name);
    if (gi < 0)
      return not_found("group '" + scenario.groups[static_cast<std::size_t>(g)].name +
                       "' is not defined");
    DEFORM_RETURN_IF_ERROR(groups.set_affine(gi, A, rest, targets));
  }
  return Status::ok();
}

Result<Eigen::MatrixX3d> final_control_positions(const Scenario& scenario,
                                                 const Eigen::MatrixX3d& rest) {
  DEFORM_ASSIGN_OR_RETURN(GroupSet groups,
                          GroupSet::create(scenario.groups, static_cast<int>(rest.rows())));
  Eigen::MatrixX3d targets = groups.rest_targets(rest);
  for (int k = 0; k < static_cast<int>(scenario.frames.size()); ++k)
    DEFORM_RETURN_IF_ERROR(apply_frame(scenario, k, groups, rest, targets));
  Eigen::MatrixX3d C = rest;
  for (std::size_t r = 0; r < groups.constrained().size(); ++r)
    C.row(groups.constrained()[r]) = targets.row(static_cast<Eigen::Index>(r));
  return C;
}

}  // namespace deform
