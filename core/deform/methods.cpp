// The registry of methods.h. Adding a method: a spec in method_specs() and a branch in
// prepare_model() that reads its options with OptionReader.
#include "deform/methods.h"

#include <limits>
#include <string>

#include "deform/arap.h"
#include "deform/arap_elements.h"
#include "deform/laplacian_editing.h"
#include "deform/lse.h"
#include "deform/method_options.h"

namespace deform {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

OptionSpec solver_option() {
  return {"solver",
          "enum",
          "auto",
          {"auto", "supernodal", "cholmod", "eigen"},
          "sparse Cholesky backend of the linear system: supernodal (CHOLMOD analysis, own numeric "
          "factorization), cholmod (CHOLMOD supernodal as is) or eigen (SimplicialLDLT); auto = "
          "supernodal (core/linalg/sparse_cholesky.h)"};
}

OptionSpec threads_option() {
  return {"threads",
          "int",
          "0",
          {},
          "threads of the precompute and of each factorization, 0 to 256; 0 = all hardware "
          "threads, 1 = the calling thread only (solves take theirs from the solve request)"};
}

OptionSpec ordering_option() {
  return {
      "ordering",
      "enum",
      "auto",
      {"auto", "amd", "metis"},
      "fill-reducing ordering of the factorization: auto = amd; metis has a third less fill but "
      "costs 3-5x longer to compute (not with solver=eigen)"};
}

// The Laplacian's weights of the methods built on one (laplacian, lse); `note` ends the text.
OptionSpec weights_option(const std::string& note) {
  return {"weights",
          "enum",
          "cotan",
          {"cotan", "uniform"},
          "Laplacian: cotangent weights, or the uniform umbrella operator (x_i minus the mean of "
          "its neighbours)" +
              note};
}

Result<CholeskyOptions> read_solver(const OptionReader& r) {
  CholeskyOptions o;
  DEFORM_ASSIGN_OR_RETURN(const int backend, r.get_enum("solver"));
  DEFORM_ASSIGN_OR_RETURN(const int ordering, r.get_enum("ordering"));
  o.backend = static_cast<CholeskyBackend>(backend);  // choices listed in enum order
  o.ordering = static_cast<CholeskyOrdering>(ordering);
  DEFORM_ASSIGN_OR_RETURN(o.threads, r.get_int("threads", 0, 256));
  if (o.backend == CholeskyBackend::Eigen && o.ordering == CholeskyOrdering::Metis) {
    return invalid_argument(
        "option 'ordering': 'metis' needs solver=supernodal or cholmod (eigen orders with amd)");
  }
  return o;
}

std::vector<MethodSpec> build_specs() {
  std::vector<MethodSpec> specs;
  specs.push_back(MethodSpec{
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
      }});
  specs.push_back(MethodSpec{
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
      }});
  specs.push_back(MethodSpec{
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
      }});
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

Result<std::unique_ptr<Model>> prepare_model(std::string_view method, const Mesh& mesh,
                                             const MethodOptions& options) {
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
  DEFORM_ASSIGN_OR_RETURN(const CholeskyOptions solver, read_solver(r));

  if (spec->name == "laplacian") {
    LaplacianEditingOptions o;
    DEFORM_ASSIGN_OR_RETURN(const int weights, r.get_enum("weights"));
    DEFORM_ASSIGN_OR_RETURN(const int constraints, r.get_enum("constraints"));
    DEFORM_ASSIGN_OR_RETURN(o.soft_weight, r.get_double("soft_weight", 0.0, true, kInf));
    o.weights = weights == 0 ? LaplacianWeights::Cotan : LaplacianWeights::Uniform;
    o.constraints = constraints == 0 ? ConstraintMode::Hard : ConstraintMode::Soft;
    o.solver = solver;
    return make_laplacian_editing_model(std::get<TriangleMesh>(mesh), o);
  }
  if (spec->name == "lse") {
    LseOptions o;
    DEFORM_ASSIGN_OR_RETURN(const int weights, r.get_enum("weights"));
    o.weights = weights == 0 ? LaplacianWeights::Cotan : LaplacianWeights::Uniform;
    o.solver = solver;
    return make_lse_model(std::get<TriangleMesh>(mesh), o);
  }
  if (spec->name == "arap") {
    ArapOptions o;
    DEFORM_ASSIGN_OR_RETURN(const int energy, r.get_enum("energy"));
    DEFORM_ASSIGN_OR_RETURN(o.iterations, r.get_int("iterations", 1, 100000));
    DEFORM_ASSIGN_OR_RETURN(o.tolerance, r.get_double("tolerance", 0.0, false, kInf));
    const bool automatic = energy == 0;
    o.energy = energy <= 1   ? ArapEnergy::SpokesAndRims
               : energy == 2 ? ArapEnergy::Spokes
                             : ArapEnergy::Elements;
    o.solver = solver;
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
  return internal_error("method '" + spec->name + "' is listed but not built");
}

}  // namespace deform
