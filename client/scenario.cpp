#include "client/scenario.h"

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

}  // namespace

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
  std::filesystem::path mesh_path = mesh->get<std::string>();
  if (mesh_path.is_relative()) mesh_path = std::filesystem::path(base_dir) / mesh_path;
  s.mesh_path = mesh_path.lexically_normal().string();
  if (auto it = doc.find("vertices"); it != doc.end() && it->is_number_integer())
    s.vertices = it->get<int>();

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
    s.groups.push_back(std::move(group));
  }

  DEFORM_ASSIGN_OR_RETURN(const json* frames,
                          field(doc, "frames", json::value_t::array, "scenario"));
  s.frames.reserve(frames->size());
  for (std::size_t k = 0; k < frames->size(); ++k) {
    const json& jf = (*frames)[k];
    const std::string where = "scenario: frames[" + std::to_string(k) + "]";
    if (!jf.is_object()) return invalid_argument(where + " must be an object");
    ScenarioFrame frame;
    for (const auto& [gname, matrix] : jf.items()) {
      int g = -1;
      for (std::size_t i = 0; i < s.groups.size(); ++i) {
        if (s.groups[i].name == gname) g = static_cast<int>(i);
      }
      if (g < 0) return invalid_argument(where + ": unknown group '" + gname + "'");
      if (s.groups[static_cast<std::size_t>(g)].role != GroupRole::Handle) {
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
    s.frames.push_back(std::move(frame));
  }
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

Result<Mesh> load_scenario_mesh(const Scenario& scenario) {
  DEFORM_ASSIGN_OR_RETURN(Mesh mesh, read_mesh_file(scenario.mesh_path));
  if (scenario.vertices > 0 && vertex_count(mesh) != scenario.vertices) {
    return invalid_argument("scenario '" + scenario.name + "' declares " +
                            std::to_string(scenario.vertices) + " vertices but " +
                            scenario.mesh_path + " has " + std::to_string(vertex_count(mesh)));
  }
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

}  // namespace deform
