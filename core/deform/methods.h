// The registry of deformation methods: what the server offers, with its options, and the one
// entry point that builds a Model from a method name, a mesh and options.
//
// Adding a method: its folder under core/ defines a function returning its MethodSpec (options,
// flags and `prepare`, which reads the options with OptionReader and builds the Model), and
// build_specs() in methods.cpp gets one line calling it.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"
#include "deform/deformer.h"
#include "ffd/controls.h"
#include "mesh/mesh.h"

namespace deform {

/// One option of a method, as listed to clients.
struct OptionSpec {
  std::string name;
  std::string type;  ///< "int", "double", "bool" or "enum"
  std::string default_value;
  std::vector<std::string> choices;  ///< for "enum"
  std::string description;           ///< meaning, units, range
};

class OptionReader;
struct MethodSpec;

/// Builds a method's model. Called by prepare_model after the mesh type (surface/volume) and
/// the inputs were checked against the spec; `r` reads the spec's options from `options`.
using PrepareModel = Result<std::unique_ptr<Model>> (*)(const MethodSpec& spec,
                                                        const OptionReader& r, const Mesh& mesh,
                                                        const MethodOptions& options,
                                                        const ModelInputs& inputs);

/// A method, as listed to clients (`deformctl methods`).
struct MethodSpec {
  std::string name;  ///< short and lowercase: "arap", "laplacian"
  std::string description;
  bool iterative = false;
  bool surface = true;  ///< accepts triangle meshes
  bool volume = false;  ///< accepts tetrahedral meshes
  std::vector<OptionSpec> options;
  /// What the session's groups select and its targets move (deformer.h).
  ControlKind controls = ControlKind::Vertices;
  /// Auxiliary inputs it needs beside the mesh, by role (ModelInputs): "cage", "target",
  /// "source_rest", "pose".
  std::vector<std::string> inputs{};
  /// Auxiliary inputs it takes when given ("markers").
  std::vector<std::string> optional_inputs{};
  /// What drives a solve: "targets" (group targets, every method today). Later families add
  /// "parameter" (a scalar), "time" (simulation) and "pose" (whole poses).
  std::vector<std::string> drives{"targets"};
  /// What it needs of a surface beyond triangles (prepare refuses other meshes with
  /// InvalidArgument): "planar" (every vertex at one z), "closed" (no boundary edge).
  std::vector<std::string> mesh_requirements{};
  /// Accepts a mesh without elements: a point cloud (a TriangleMesh without faces; meshless
  /// methods). Every other method refuses one.
  bool point_clouds = false;
  /// A session's peak memory per mesh vertex while it is created with the default options
  /// (model, factorization and their scratch; measured as deformd's VmHWM growth creating an
  /// armadillo-wave session of 43k vertices, rounded up), for admission before anything is
  /// built; 0 = within the server's default estimate (ARAP's, 1.1 KB).
  double peak_bytes_per_vertex = 0;
  /// Builds the model (never null for a listed method).
  PrepareModel prepare = nullptr;
  /// Vertex-handle methods: takes the free_components option (free_components.h), and
  /// prepare_model wraps the model so components without a constrained vertex follow, rest or
  /// are refused.
  bool free_components = false;
};

/// Every method built in, in a stable order.
const std::vector<MethodSpec>& method_specs();

/// The spec of a method. Errors: NotFound naming the method and listing the known ones.
Result<const MethodSpec*> find_method(std::string_view name);

/// The memory a model of `spec` is expected to hold at its peak beyond the mesh's own
/// (for the server's admission, before it is built): dense coordinates take 8 bytes per vertex
/// and control point, and harmonic coordinates' grid factorization about 32 r^4 bytes at
/// resolution r (r^3 unknowns in 3-D; measured 25 MB at r = 32, 490 MB at r = 64), 64 r^2 for a
/// planar cage. `planar`: the cage is planar. Errors: the options' (InvalidArgument).
Result<double> estimated_model_bytes(const MethodSpec& spec, const MethodOptions& options,
                                     Eigen::Index vertices, Eigen::Index controls, bool planar);

/// The peak bytes per vertex a session of `spec` with `options` is expected to reach while it
/// is created (MethodSpec::peak_bytes_per_vertex; multiscale: its own plus its base's); 0 when
/// within the server's default estimate. Errors: the options' (InvalidArgument).
Result<double> estimated_peak_bytes_per_vertex(const MethodSpec& spec,
                                               const MethodOptions& options);

/// Builds a Model. Errors: NotFound for an unknown method; InvalidArgument for an unknown
/// option key, a value that does not parse or is out of range (the message names the key), or
/// a mesh the method cannot take (a tet mesh for a surface method, degenerate tetrahedra that
/// make its weights infinite), a missing input the method needs or one it does not take, and
/// the errors of the control structure's checks (make_cage, check_encloses, lattice_box).
Result<std::unique_ptr<Model>> prepare_model(std::string_view method, const Mesh& mesh,
                                             const MethodOptions& options,
                                             const ModelInputs& inputs = {});

}  // namespace deform
