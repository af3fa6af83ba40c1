// Recorded edit scenarios (../shared/scenarios/README.md): a mesh, vertex groups and frames of
// per-group affine targets. Read by deformctl replay, the load tester, tests and benchmarks.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "common/status.h"
#include "deform/deformer.h"
#include "deform/groups.h"
#include "ffd/controls.h"
#include "mesh/mesh.h"

namespace deform {

struct ScenarioFrame {
  /// (group index into Scenario::groups, absolute affine map of that group's rest positions)
  std::vector<std::pair<int, Affine>> moves;
};

/// The control structure of a scenario driven by control points ("controls"): its groups index
/// the structure's points instead of the mesh's vertices.
struct ScenarioControls {
  ControlKind kind = ControlKind::Vertices;  ///< Vertices: the scenario has no "controls"
  std::string cage_path;                     ///< kind Cage: resolved as Scenario::mesh_path
  LatticeSpec lattice;                       ///< kind Lattice: degree and box (always given)
  int points = 0;                            ///< declared point count (a check), 0 if absent
};

struct Scenario {
  std::string name;
  std::string description;
  std::string mesh_path;  ///< resolved: absolute, or relative to the working directory
  int vertices = 0;       ///< declared vertex count (checked against the mesh)
  std::vector<VertexGroup> groups;
  std::vector<ScenarioFrame> frames;
  ScenarioControls controls;
  /// The method a scenario suits by default: "arap" for vertex groups, "mvc" for a cage and
  /// "lattice" for a lattice.
  std::string default_method() const;
};

/// Parses a scenario file. `mesh` is resolved against the scenario file's grandparent folder
/// unless absolute. Errors: NotFound (no file), InvalidArgument (malformed JSON or a field that
/// is missing or of the wrong type, named; a frame naming an unknown or fixed group; a matrix
/// without 12 entries; a "controls" object of an unknown kind or without its fields).
Result<Scenario> load_scenario(const std::string& path);
/// Parses scenario JSON text; `base_dir` resolves a relative mesh path.
Result<Scenario> parse_scenario(const std::string& json_text, const std::string& base_dir);

/// Reads the scenario's cage (kind Cage) and checks its point count. Errors from
/// read_mesh_file; InvalidArgument when the scenario has no cage, the cage is a tetrahedral
/// mesh, or its count differs from `points`.
Result<TriangleMesh> load_scenario_cage(const Scenario& scenario);

/// InvalidArgument naming both counts when the scenario declares `vertices` and its mesh has
/// `vertex_count` others (read here, or counted by the server that parsed it); else OK.
Status check_vertex_count(const Scenario& scenario, int vertex_count);

/// Reads the scenario's mesh and checks its vertex count. Errors from read_mesh_file, or
/// check_vertex_count's.
Result<Mesh> load_scenario_mesh(const Scenario& scenario);

/// Targets of every constrained vertex (GroupSet order) after applying frame `k` on top of the
/// targets of the previous frames (a group a frame does not mention keeps its last target).
/// @param[in,out] targets  #constrained x 3; start from groups.rest_targets(rest).
Status apply_frame(const Scenario& scenario, int k, const GroupSet& groups,
                   const Eigen::MatrixX3d& rest, Eigen::MatrixX3d& targets);

/// Positions of every control point (the mesh's vertices, or a control structure's points) at
/// the scenario's last frame: `rest` with the constrained rows at their final targets.
/// Errors: those of GroupSet::create and apply_frame.
Result<Eigen::MatrixX3d> final_control_positions(const Scenario& scenario,
                                                 const Eigen::MatrixX3d& rest);

}  // namespace deform
