// The registry of methods.h: the methods of core/deform and core/ffd, one line each in
// build_specs().
#include "deform/methods.h"

#include <algorithm>
#include <limits>
#include <string>
#include <type_traits>
#include <variant>

#include "arap2d/arap2d.h"
#include "deform/arap.h"
#include "deform/arap_elements.h"
#include "deform/free_components.h"
#include "deform/laplacian_editing.h"
#include "deform/lse.h"
#include "deform/method_options.h"
#include "ffd/barycentric.h"
#include "ffd/coordinates.h"
#include "ffd/harmonic.h"
#include "ffd/lattice.h"
#include "ffd/mvc.h"
#include "ffd/wachspress.h"
#include "interpolate/arap_interpolation.h"
#include "mesh/components.h"
#include "multiscale/multiscale.h"
#include "register/registration.h"
#include "shape_matching/shape_matching.h"
#include "transfer/transfer.h"
#include "vgl/vgl.h"

namespace deform {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Dense coordinates hold 8 bytes per mesh vertex and control point.
Status check_coordinate_size(Eigen::Index points, Eigen::Index controls) {
  if (static_cast<double>(points) * static_cast<double>(controls) <= kMaxCoordinateEntries)
    return Status::ok();
  return resource_exhausted("the coordinates of " + std::to_string(points) + " vertices and " +
                            std::to_string(controls) + " control points would need " +
                            std::to_string(8.0 * points * controls / (1 << 30)) + " GiB");
}

OptionSpec coordinates_threads_option() {
  return {"threads",
          "int",
          "0",
          {},
          "threads of the precompute (the coordinates), 0 to 256; 0 = all hardware threads"};
}

// The free-form family: a control structure moves the mesh through fixed coordinates
// (ffd/coordinates.h); every mesh type works, since only its vertices matter.
Result<std::unique_ptr<Model>> prepare_free_form(const MethodSpec& spec, const OptionReader& r,
                                                 const Mesh& mesh, const MethodOptions&,
                                                 const ModelInputs& inputs);

void add_free_form_specs(std::vector<MethodSpec>& specs) {
  auto cage_method = [](std::string name, std::string description, std::vector<OptionSpec> extra) {
    MethodSpec m{std::move(name), std::move(description), false, true, true, std::move(extra)};
    m.options.push_back(coordinates_threads_option());
    m.controls = ControlKind::Cage;
    m.inputs = {"cage"};
    m.prepare = prepare_free_form;
    return m;
  };
  MethodSpec lattice{
      "lattice",
      "Free-form deformation with a trivariate Bernstein lattice (Sederberg & Parry 1986): the "
      "groups select lattice points (i + (l+1)(j + (m+1)k)); degree and box from the session's "
      "lattice (default 3x3x3 over the mesh's bounding box padded by 5% of its diagonal)",
      false,
      true,
      true,
      {coordinates_threads_option()}};
  lattice.controls = ControlKind::Lattice;
  lattice.prepare = prepare_free_form;
  specs.push_back(std::move(lattice));
  specs.push_back(cage_method(
      "mvc",
      "Mean value coordinates of a cage (3-D: Ju, Schaefer & Warren 2005, closed triangle cages; "
      "2-D: Floater 2003, planar polygon cages, chosen by the cage's dimension): smooth, defined "
      "outside the cage too, negative inside non-convex cages",
      {}));
  specs.push_back(cage_method(
      "harmonic",
      "Harmonic coordinates of a cage (Joshi et al. 2007): one Laplace solve per cage vertex on "
      "a grid inside the cage, one factorization for all; non-negative, smooth, linear precision "
      "to the grid's accuracy (reported at precompute)",
      {{"resolution",
        "int",
        "32",
        {},
        "grid cells along the longest side of the cage's bounding box, 4 to 256; memory and "
        "precompute grow with its cube (2-D: square)"}}));
  specs.push_back(cage_method(
      "wachspress",
      "Wachspress coordinates of a convex cage (polygon in 2-D; polyhedron with triangulated "
      "faces in 3-D): rational, non-negative inside; a cage that is not convex is refused",
      {}));
  specs.push_back(cage_method(
      "barycentric",
      "Piecewise-linear coordinates over a triangulation (2-D) or tetrahedralization (3-D) of the "
      "cage's interior made of its own vertices: the baseline, only C0 across elements",
      {}));
}

// Methods with a cage: the coordinates of the mesh's vertices in it.
Result<Coordinates> cage_coordinates(const MethodSpec& spec, const OptionReader& r,
                                     const Cage& cage, const Eigen::MatrixX3d& points) {
  DEFORM_ASSIGN_OR_RETURN(const int threads, r.get_int("threads", 0, 256));
  if (spec.name == "mvc") return mean_value_coordinates(cage, points, threads);
  if (spec.name == "wachspress") return wachspress_coordinates(cage, points, threads);
  if (spec.name == "barycentric") return barycentric_coordinates(cage, points, threads);
  if (spec.name == "harmonic") {
    HarmonicOptions o;
    DEFORM_ASSIGN_OR_RETURN(o.resolution, r.get_int("resolution", 4, 256));
    o.threads = threads;
    return harmonic_coordinates(cage, points, o);
  }
  return internal_error("method '" + spec.name + "' is listed but not built");
}

Status check_inputs(const MethodSpec& spec, const ModelInputs& inputs) {
  const bool wants_cage = spec.controls == ControlKind::Cage;
  if (wants_cage && !inputs.cage) {
    return invalid_argument("method '" + spec.name +
                            "' needs a cage: upload one as the auxiliary input 'cage'");
  }
  if (!wants_cage && inputs.cage) {
    return invalid_argument("method '" + spec.name + "' takes no cage (the cage methods: " +
                            "mvc, harmonic, wachspress, barycentric)");
  }
  if (spec.controls != ControlKind::Lattice && inputs.lattice) {
    return invalid_argument("method '" + spec.name + "' takes no lattice (method lattice does)");
  }
  // The shape-to-shape inputs, by role: needed (MethodSpec::inputs), taken when given
  // (optional_inputs) or refused.
  const std::pair<const char*, bool> roles[] = {{"target", inputs.target != nullptr},
                                                {"source_rest", inputs.source_rest != nullptr},
                                                {"pose", inputs.pose != nullptr},
                                                {"markers", inputs.markers != nullptr}};
  for (const auto& [role, given] : roles) {
    auto listed = [role = std::string(role)](const std::vector<std::string>& v) {
      return std::find(v.begin(), v.end(), role) != v.end();
    };
    if (listed(spec.inputs) && !given) {
      return invalid_argument("method '" + spec.name + "' needs the auxiliary input '" + role +
                              "'");
    }
    if (given && !listed(spec.inputs) && !listed(spec.optional_inputs))
      return invalid_argument("method '" + spec.name + "' takes no auxiliary input '" + role + "'");
  }
  return Status::ok();
}

Result<std::unique_ptr<Model>> prepare_free_form(const MethodSpec& spec, const OptionReader& r,
                                                 const Mesh& mesh, const MethodOptions&,
                                                 const ModelInputs& inputs) {
  const Eigen::MatrixX3d& points = positions(mesh);
  if (spec.controls == ControlKind::Lattice) {
    const LatticeSpec lattice = inputs.lattice.value_or(LatticeSpec{});
    DEFORM_ASSIGN_OR_RETURN(const int threads, r.get_int("threads", 0, 256));
    DEFORM_ASSIGN_OR_RETURN(const auto box, lattice_box(lattice, points));
    DEFORM_RETURN_IF_ERROR(
        check_coordinate_size(points.rows(), lattice_point_count(lattice.degree)));
    DEFORM_ASSIGN_OR_RETURN(Coordinates c,
                            lattice_coordinates(lattice.degree, box, points, threads));
    return make_coordinates_model(spec.name, ControlKind::Lattice, points,
                                  lattice_points(lattice.degree, box), std::move(c));
  }
  DEFORM_ASSIGN_OR_RETURN(Cage cage, make_cage(*inputs.cage));
  DEFORM_RETURN_IF_ERROR(check_coordinate_size(points.rows(), cage.V.rows()));
  DEFORM_ASSIGN_OR_RETURN(Coordinates c, cage_coordinates(spec, r, cage, points));
  return make_coordinates_model(spec.name, ControlKind::Cage, points, std::move(cage.V),
                                std::move(c));
}

// ---------------------------------------------------------------------------------------------
// The vertex-handle methods of core/deform.

Result<std::unique_ptr<Model>> prepare_laplacian(const MethodSpec&, const OptionReader& r,
                                                 const Mesh& mesh, const MethodOptions&,
                                                 const ModelInputs&) {
  LaplacianEditingOptions o;
  DEFORM_ASSIGN_OR_RETURN(o.solver, read_solver(r));
  DEFORM_ASSIGN_OR_RETURN(const int weights, r.get_enum("weights"));
  DEFORM_ASSIGN_OR_RETURN(const int constraints, r.get_enum("constraints"));
  DEFORM_ASSIGN_OR_RETURN(o.soft_weight, r.get_double("soft_weight", 0.0, true, kInf));
  o.weights = weights == 0 ? LaplacianWeights::Cotan : LaplacianWeights::Uniform;
  o.constraints = constraints == 0 ? ConstraintMode::Hard : ConstraintMode::Soft;
  return make_laplacian_editing_model(std::get<TriangleMesh>(mesh), o);
}

Result<std::unique_ptr<Model>> prepare_lse(const MethodSpec&, const OptionReader& r,
                                           const Mesh& mesh, const MethodOptions&,
                                           const ModelInputs&) {
  LseOptions o;
  DEFORM_ASSIGN_OR_RETURN(o.solver, read_solver(r));
  DEFORM_ASSIGN_OR_RETURN(const int weights, r.get_enum("weights"));
  o.weights = weights == 0 ? LaplacianWeights::Cotan : LaplacianWeights::Uniform;
  return make_lse_model(std::get<TriangleMesh>(mesh), o);
}

Result<std::unique_ptr<Model>> prepare_arap(const MethodSpec&, const OptionReader& r,
                                            const Mesh& mesh, const MethodOptions& options,
                                            const ModelInputs&) {
  ArapOptions o;
  DEFORM_ASSIGN_OR_RETURN(o.solver, read_solver(r));
  DEFORM_ASSIGN_OR_RETURN(const int energy, r.get_enum("energy"));
  DEFORM_ASSIGN_OR_RETURN(o.iterations, r.get_int("iterations", 1, 100000));
  DEFORM_ASSIGN_OR_RETURN(o.tolerance, r.get_double("tolerance", 0.0, false, kInf));
  const bool automatic = energy == 0;
  o.energy = energy <= 1   ? ArapEnergy::SpokesAndRims
             : energy == 2 ? ArapEnergy::Spokes
                           : ArapEnergy::Elements;
  if (is_volume(mesh)) {
    if (!automatic && o.energy != ArapEnergy::Elements) {
      return invalid_argument("option 'energy': '" + options.at("energy") +
                              "' is for triangle meshes; tetrahedral meshes use 'elements'");
    }
    o.energy = ArapEnergy::Elements;
    return make_arap_elements_model(mesh, o);
  }
  return make_arap_model(std::get<TriangleMesh>(mesh), o);
}

MethodSpec laplacian_spec() {
  MethodSpec m{
      "laplacian",
      "Laplacian editing on differential coordinates (Lipman et al. 2004; Sorkine et al. 2004 "
      "without implicit rotations): keeps L x close to the rest L p; one linear solve; details do "
      "not rotate with the handles",
      false,
      true,
      false,
      {
          weights_option(""),
          {"constraints",
           "enum",
           "hard",
           {"hard", "soft"},
           "hard: constrained vertices are eliminated and meet their targets exactly; soft: "
           "weighted least squares over every vertex"},
          {"soft_weight",
           "double",
           "100",
           {},
           "soft constraints only: penalty w^2 = soft_weight * mean(diag(L^T L)), unitless, > 0; "
           "the handle error decays like 1/soft_weight"},
          solver_option(),
          ordering_option(),
          threads_option(),
      }};
  m.prepare = prepare_laplacian;
  m.peak_bytes_per_vertex = 1900;
  m.free_components = true;
  return m;
}

MethodSpec arap_spec() {
  MethodSpec m{
      "arap",
      "As-rigid-as-possible deformation (Sorkine & Alexa 2007): alternates best-fit rotations "
      "(per vertex, or per element) and a global linear solve; energy never increases; "
      "tetrahedral meshes use the per-element energy",
      true,
      true,
      true,
      {
          {"energy",
           "enum",
           "auto",
           {"auto", "spokes_and_rims", "spokes", "elements"},
           "auto: spokes_and_rims for triangle meshes, elements for tetrahedral ones; "
           "spokes_and_rims: every edge of the faces around a vertex, cotangent weights unclamped "
           "(Chao et al. 2010); spokes: the one-ring edges, cotangent weights clamped to >= 0; "
           "elements: one rotation per triangle or tetrahedron (the only choice for tetrahedral "
           "meshes)"},
          {"iterations",
           "int",
           "10",
           {},
           "iterations per solve (local + global step), 1 to 100000; SolveOptions.max_iterations "
           "overrides"},
          {"tolerance",
           "double",
           "1e-4",
           {},
           "stop when |E_(k-1) - E_k| <= tolerance * E_(k-1); 0 disables; >= 0, unitless"},
          solver_option(),
          ordering_option(),
          threads_option(),
      }};
  m.prepare = prepare_arap;
  m.free_components = true;
  return m;
}

MethodSpec lse_spec() {
  MethodSpec m{
      "lse",
      "Laplacian surface editing with implicit transformations (Sorkine et al. 2004): each "
      "vertex's differential coordinate follows the linearized similarity s I + [h]x that best "
      "fits its 1-ring, in one linear solve of the coupled x, y, z system; details rotate and "
      "scale with the handles (exactly for translations and uniform scalings, to O(angle^2) for "
      "rotations; large rotations also distort them); needs 3 non-collinear constrained vertices "
      "per component",
      false,
      true,
      false,
      {
          weights_option("; the per-vertex similarity fit is unweighted either way"),
          solver_option(),
          ordering_option(),
          threads_option(),
      }};
  m.prepare = prepare_lse;
  m.peak_bytes_per_vertex = 11100;  // its 3n x 3n system
  m.free_components = true;
  return m;
}

// One line per method (family): the order is the listing's.
std::vector<MethodSpec> build_specs() {
  std::vector<MethodSpec> specs;
  specs.push_back(laplacian_spec());
  specs.push_back(arap_spec());
  specs.push_back(lse_spec());
  specs.push_back(arap2d_spec());
  specs.push_back(vgl_method_spec());
  add_free_form_specs(specs);
  specs.push_back(multiscale_spec(specs));
  specs.push_back(shape_matching_spec());
  specs.push_back(interpolate_spec());
  specs.push_back(register_spec());
  specs.push_back(transfer_spec());
  for (MethodSpec& m : specs)
    if (m.free_components) m.options.push_back(free_components_option());
  return specs;
}

std::string method_names() {
  std::string s;
  for (const MethodSpec& m : method_specs()) s += (s.empty() ? "" : ", ") + m.name;
  return s;
}

}  // namespace

const std::vector<MethodSpec>& method_specs() {
  static const std::vector<MethodSpec> specs = build_specs();
  return specs;
}

Result<const MethodSpec*> find_method(std::string_view name) {
  for (const MethodSpec& m : method_specs())
    if (m.name == name) return &m;
  return not_found("unknown method '" + std::string(name) + "' (known: " + method_names() + ")");
}

Result<double> estimated_model_bytes(const MethodSpec& spec, const MethodOptions& options,
                                     Eigen::Index vertices, Eigen::Index controls, bool planar) {
  if (spec.controls == ControlKind::Vertices) return 0.0;
  double bytes = 8.0 * static_cast<double>(vertices) * static_cast<double>(controls);
  if (spec.name == "harmonic") {
    DEFORM_ASSIGN_OR_RETURN(const OptionReader r, OptionReader::create(spec, options));
    DEFORM_ASSIGN_OR_RETURN(const int resolution, r.get_int("resolution", 4, 256));
    const double n = resolution;
    bytes += planar ? 64 * n * n : 32 * n * n * n * n;
  }
  return bytes;
}

Result<double> estimated_peak_bytes_per_vertex(const MethodSpec& spec,
                                               const MethodOptions& options) {
  if (spec.name != "multiscale") return spec.peak_bytes_per_vertex;
  // The decomposition's own (spec.peak_bytes_per_vertex) plus its base method's.
  DEFORM_RETURN_IF_ERROR(OptionReader::create(spec, options).status());
  const auto base = options.find("base");
  const std::string name = base != options.end() ? base->second : "laplacian";
  DEFORM_ASSIGN_OR_RETURN(const MethodSpec* b, find_method(name));
  return spec.peak_bytes_per_vertex + b->peak_bytes_per_vertex;
}

Result<std::unique_ptr<Model>> prepare_model(std::string_view method, const Mesh& mesh,
                                             const MethodOptions& options,
                                             const ModelInputs& inputs) {
  DEFORM_ASSIGN_OR_RETURN(const MethodSpec* spec, find_method(method));
  DEFORM_ASSIGN_OR_RETURN(const OptionReader r, OptionReader::create(*spec, options));
  if (is_volume(mesh) && !spec->volume) {
    return invalid_argument("method '" + spec->name +
                            "' deforms triangle meshes; this is a tetrahedral mesh");
  }
  if (!is_volume(mesh) && !spec->surface) {
    return invalid_argument("method '" + spec->name +
                            "' deforms tetrahedral meshes; this is a triangle mesh");
  }
  DEFORM_RETURN_IF_ERROR(check_inputs(*spec, inputs));
  if (!spec->prepare) return internal_error("method '" + spec->name + "' is listed but not built");
  DEFORM_ASSIGN_OR_RETURN(std::unique_ptr<Model> model,
                          spec->prepare(*spec, r, mesh, options, inputs));
  if (!spec->free_components) return model;
  DEFORM_ASSIGN_OR_RETURN(const int free, r.get_enum("free_components"));
  Components components = std::visit(
      [](const auto& m) {
        if constexpr (std::is_same_v<std::decay_t<decltype(m)>, TetMesh>) {
          return connected_components(m.vertex_count(), m.T);
        } else {
          return connected_components(m.vertex_count(), m.F);
        }
      },
      mesh);
  return with_free_components(std::move(model), std::move(components), positions(mesh),
                              static_cast<FreeComponents>(free));  // choices in enum order
}

}  // namespace deform
