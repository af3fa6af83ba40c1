#include "multiscale/multiscale.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "common/timing.h"
#include "deform/constraint_split.h"
#include "deform/method_options.h"
#include "deform/solve_common.h"
#include "laplacian/adjacency.h"
#include "laplacian/cotan_laplacian.h"
#include "laplacian/mass_matrix.h"
#include "linalg/worker_pool.h"
#include "mesh/components.h"
#include "mesh/primitives.h"
#include "multiscale/detail_frames.h"

namespace deform {
namespace {

const std::string kMethodName = "multiscale";
constexpr int kDecodeBlock = 2048;

struct MultiscaleData {
  MultiscaleOptions options;
  TriangleMesh mesh;
  Eigen::SparseMatrix<double> A;  // I + (scale h)^4 L^2 / m^2, full symmetric storage
  std::vector<char> boundary;     // per vertex: on a boundary edge (one face)
  Components components;

  std::size_t memory_bytes() const {
    return sizeof(*this) + static_cast<std::size_t>(A.nonZeros()) * (sizeof(double) + sizeof(int)) +
           static_cast<std::size_t>(mesh.V.size()) * 8 +
           static_cast<std::size_t>(mesh.F.size()) * 4 + boundary.capacity() +
           components.label.capacity() * sizeof(int);
  }
};

class MultiscaleState final : public SolveState {
 public:
  const void* owner = nullptr;
  std::unique_ptr<SolveState> base;
  Eigen::MatrixX3d base_x;  // the base's positions: its warm start and result
  StatePool pool;
};

class MultiscaleDeformer final : public Deformer {
 public:
  MultiscaleDeformer(std::shared_ptr<const MultiscaleData> data, std::vector<int> constrained,
                     Eigen::MatrixX3d base_rest, std::unique_ptr<Model> base_model,
                     std::unique_ptr<Deformer> base, DetailEncoding details)
      : data_(std::move(data)),
        constrained_(std::move(constrained)),
        base_rest_(std::move(base_rest)),
        base_model_(std::move(base_model)),
        base_(std::move(base)),
        details_(std::move(details)) {}

  const std::vector<int>& constrained() const override { return constrained_; }
  int vertex_count() const override { return details_.vertex_count; }
  bool iterative() const override { return base_->iterative(); }
  std::unique_ptr<SolveState> make_state() const override {
    auto s = std::make_unique<MultiscaleState>();
    s->owner = this;
    s->base = base_->make_state();
    s->base_x = base_rest_;
    return s;
  }
  std::size_t memory_bytes() const override {
    return sizeof(*this) + data_->memory_bytes() + constrained_.capacity() * sizeof(int) +
           static_cast<std::size_t>(base_rest_.size()) * 8 + base_model_->memory_bytes() +
           base_->memory_bytes() + details_.memory_bytes();
  }

  Result<SolveReport> solve(const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                            const SolveOptions& options, SolveState& state) const override {
    const auto start = Clock::now();
    auto* st = detail::own_state<MultiscaleState>(state, this);
    if (!st) return detail::foreign_state();
    DEFORM_RETURN_IF_ERROR(check_solve_inputs(targets, X));
    DEFORM_ASSIGN_OR_RETURN(SolveReport report,
                            base_->solve(targets, st->base_x, options, *st->base));
    WorkerPool* pool = st->pool.get(
        options.threads, parallel_worthwhile(details_.vertex_count, kDecodeBlock), options.pool);
    decode_details(details_, st->base_x, X, pool);
    if (!X.allFinite()) return numerical_failure("the multi-scale reconstruction is not finite");
    report.total_ms = ms_since(start);
    return report;
  }

  double finish_deferred(SolveState& state, int threads) const override {
    auto* st = detail::own_state<MultiscaleState>(state, this);
    return st ? base_->finish_deferred(*st->base, threads) : -1;
  }

 private:
  std::shared_ptr<const MultiscaleData> data_;
  std::vector<int> constrained_;
  Eigen::MatrixX3d base_rest_;
  std::unique_ptr<Model> base_model_;  // outlives base_, which may refer to its data
  std::unique_ptr<Deformer> base_;
  DetailEncoding details_;
};

class MultiscaleModel final : public Model {
 public:
  explicit MultiscaleModel(std::shared_ptr<const MultiscaleData> data) : data_(std::move(data)) {}
  const std::string& method() const override { return kMethodName; }
  int vertex_count() const override { return data_->mesh.vertex_count(); }
  std::size_t memory_bytes() const override { return sizeof(*this) + data_->memory_bytes(); }

  Result<std::unique_ptr<Deformer>> factorize(const std::vector<int>& constrained) const override {
    const MultiscaleData& d = *data_;
    DEFORM_RETURN_IF_ERROR(check_constraints(d.components, constrained));
    std::vector<int> held;
    std::size_t k = 0;
    for (int v = 0; v < d.mesh.vertex_count(); ++v) {
      const bool is_constrained = k < constrained.size() && constrained[k] == v;
      k += is_constrained;
      if (is_constrained || d.boundary[static_cast<std::size_t>(v)]) held.push_back(v);
    }
    Eigen::MatrixX3d B = d.mesh.V;
    if (d.options.scale > 0) {
      DEFORM_ASSIGN_OR_RETURN(B, smooth_base(d.A, d.mesh.V, held, d.options.solver));
    }
    DEFORM_ASSIGN_OR_RETURN(
        std::unique_ptr<Model> base_model,
        prepare_model(d.options.base, Mesh{TriangleMesh{B, d.mesh.F}}, d.options.base_options));
    DEFORM_ASSIGN_OR_RETURN(std::unique_ptr<Deformer> base, base_model->factorize(constrained));
    DEFORM_ASSIGN_OR_RETURN(DetailEncoding details, encode_details(d.mesh.V, B, d.mesh.F));
    return std::unique_ptr<Deformer>(new MultiscaleDeformer(data_, constrained, std::move(B),
                                                            std::move(base_model), std::move(base),
                                                            std::move(details)));
  }

 private:
  std::shared_ptr<const MultiscaleData> data_;
};

// Whether `m` can be a base: a vertex-handle method on triangle meshes (and not this one).
bool can_be_base(const MethodSpec& m) {
  return m.controls == ControlKind::Vertices && m.surface && m.free_components &&
         m.name != kMethodName;
}

bool lists_option(const MethodSpec& m, const std::string& key) {
  return std::any_of(m.options.begin(), m.options.end(),
                     [&](const OptionSpec& o) { return o.name == key; });
}

// The options this method reads itself (solver, ordering and threads also go to the base).
bool own_option(const std::string& key) {
  return key == "base" || key == "scale" || key == "solver" || key == "ordering" ||
         key == "threads" || key == "free_components";
}

Result<std::unique_ptr<Model>> prepare_multiscale(const MethodSpec& spec, const OptionReader& r,
                                                  const Mesh& mesh, const MethodOptions& options,
                                                  const ModelInputs&) {
  MultiscaleOptions o;
  DEFORM_ASSIGN_OR_RETURN(const int base, r.get_enum("base"));
  const OptionSpec& base_spec = *std::find_if(spec.options.begin(), spec.options.end(),
                                              [](const OptionSpec& s) { return s.name == "base"; });
  o.base = base_spec.choices[static_cast<std::size_t>(base)];
  DEFORM_ASSIGN_OR_RETURN(o.scale, r.get_double("scale", 0.0, false, 1000.0));
  DEFORM_ASSIGN_OR_RETURN(o.solver, read_solver(r));
  DEFORM_ASSIGN_OR_RETURN(const MethodSpec* b, find_method(o.base));
  for (const auto& [key, value] : options) {
    if (key == "free_components" || key == "base" || key == "scale") continue;
    // Clients may send every listed option with its default: only a value that differs from
    // the default asks for something the base does not take.
    const auto listed = std::find_if(spec.options.begin(), spec.options.end(),
                                     [&](const OptionSpec& s) { return s.name == key; });
    const bool is_default = listed != spec.options.end() && listed->default_value == value;
    if (lists_option(*b, key)) {
      o.base_options[key] = value;
    } else if (!own_option(key) && !is_default) {
      std::string valid;
      for (const OptionSpec& s : b->options)
        if (s.name != "free_components") valid += (valid.empty() ? "" : ", ") + s.name;
      return invalid_argument("option '" + key + "' is not an option of base=" + o.base +
                              " (its options: " + valid + ")");
    }
  }
  return make_multiscale_model(std::get<TriangleMesh>(mesh), o);
}

}  // namespace

Result<std::unique_ptr<Model>> make_multiscale_model(const TriangleMesh& mesh,
                                                     const MultiscaleOptions& options) {
  if (!(options.scale >= 0) || !std::isfinite(options.scale))
    return invalid_argument("scale must be finite and >= 0 (got " + std::to_string(options.scale) +
                            ")");
  DEFORM_ASSIGN_OR_RETURN(const MethodSpec* base, find_method(options.base));
  if (!can_be_base(*base)) {
    return invalid_argument("base '" + options.base +
                            "' is not a vertex-handle method for triangle meshes");
  }
  // The base's options, read as the base reads them, on a tetrahedron: their errors now rather
  // than at the first factorize, at none of the real mesh's cost. A base that needs a planar
  // mesh (arap2d) reads them on the mesh itself, whose base is planar too (the smoothing keeps
  // a constant z), so that a mesh off a plane is refused now as well; its model is linear in
  // the mesh and cheap.
  const auto& needs = base->mesh_requirements;
  const bool planar = std::find(needs.begin(), needs.end(), "planar") != needs.end();
  DEFORM_RETURN_IF_ERROR(
      prepare_model(options.base, Mesh{planar ? mesh : tetrahedron_surface()}, options.base_options)
          .status()
          .with_context("base=" + options.base));

  auto d = std::make_shared<MultiscaleData>();
  d->options = options;
  d->mesh = mesh;
  const int n = mesh.vertex_count();
  DEFORM_ASSIGN_OR_RETURN(d->A, smoothing_operator(mesh, options.scale));
  const VertexAdjacency adjacency = vertex_adjacency(n, mesh.F);
  // Boundary edges: those of one face.
  std::vector<int> faces_per_entry(adjacency.neighbors.size(), 0);
  for (int f = 0; f < mesh.face_count(); ++f)
    for (int e = 0; e < 3; ++e) {
      const int a = mesh.F(f, e), b = mesh.F(f, (e + 1) % 3);
      ++faces_per_entry[static_cast<std::size_t>(adjacency.find(std::min(a, b), std::max(a, b)))];
    }
  d->boundary.assign(static_cast<std::size_t>(n), 0);
  for (int i = 0; i < n; ++i)
    for (int p = adjacency.offsets[i]; p < adjacency.offsets[i + 1]; ++p)
      if (faces_per_entry[static_cast<std::size_t>(p)] +
              faces_per_entry[static_cast<std::size_t>(
                  adjacency.find(adjacency.neighbors[p], i))] ==
          1)
        d->boundary[static_cast<std::size_t>(i)] = 1;
  d->components = connected_components(n, mesh.F);
  return std::unique_ptr<Model>(new MultiscaleModel(std::move(d)));
}

Result<Eigen::SparseMatrix<double>> smoothing_operator(const TriangleMesh& mesh, double scale) {
  const int n = mesh.vertex_count();
  Eigen::SparseMatrix<double> A(n, n);
  A.setIdentity();
  if (scale == 0) return A;
  DEFORM_ASSIGN_OR_RETURN(const Eigen::SparseMatrix<double> L, cotan_laplacian(mesh));
  DEFORM_ASSIGN_OR_RETURN(const Eigen::VectorXd mass,
                          mass_matrix(mesh, MassMatrixType::Barycentric));
  const VertexAdjacency adjacency = vertex_adjacency(n, mesh.F);
  double edge_sum = 0;
  for (int i = 0; i < n; ++i)
    for (int p = adjacency.offsets[i]; p < adjacency.offsets[i + 1]; ++p)
      edge_sum += (mesh.V.row(adjacency.neighbors[p]) - mesh.V.row(i)).norm();
  const double h = adjacency.neighbors.empty() ? 0 : edge_sum / adjacency.neighbors.size();
  const double m = n > 0 ? mass.sum() / n : 0;
  const double c = m > 0 ? std::pow(scale * h, 4) / (m * m) : 0;
  A += c * (L * L);
  A.makeCompressed();
  return A;
}

Result<Eigen::MatrixX3d> smooth_base(const Eigen::SparseMatrix<double>& A,
                                     const Eigen::MatrixX3d& P, const std::vector<int>& held,
                                     const CholeskyOptions& solver_options) {
  if (held.size() == static_cast<std::size_t>(P.rows())) return P;
  const ConstraintSplit split = split_constraints(static_cast<int>(P.rows()), held);
  Eigen::SparseMatrix<double> Auu;
  Coupling coupling;
  split_matrix(A, split, Auu, coupling);
  DEFORM_ASSIGN_OR_RETURN(SparseCholesky solver, SparseCholesky::factorize(Auu, solver_options));
  Eigen::MatrixX3d held_rest(static_cast<Eigen::Index>(held.size()), 3);
  for (std::size_t k = 0; k < held.size(); ++k)
    held_rest.row(static_cast<Eigen::Index>(k)) = P.row(held[k]);
  Eigen::MatrixX3d rhs(static_cast<Eigen::Index>(split.unconstrained.size()), 3);
  for (std::size_t r = 0; r < split.unconstrained.size(); ++r)
    rhs.row(static_cast<Eigen::Index>(r)) = P.row(split.unconstrained[r]);
  coupling.subtract_from(held_rest, rhs);
  CholeskyWorkspace ws = solver.make_workspace();
  DEFORM_RETURN_IF_ERROR(solver.solve(rhs, rhs, ws));
  Eigen::MatrixX3d B = P;
  for (std::size_t r = 0; r < split.unconstrained.size(); ++r)
    B.row(split.unconstrained[r]) = rhs.row(static_cast<Eigen::Index>(r));
  if (!B.allFinite()) return numerical_failure("the multi-scale base surface is not finite");
  return B;
}

MethodSpec multiscale_spec(const std::vector<MethodSpec>& bases) {
  std::vector<std::string> names;
  for (const MethodSpec& m : bases)
    if (can_be_base(m)) names.push_back(m.name);
  MethodSpec spec{
      kMethodName,
      "Multi-scale editing (Kobbelt et al. 1998; Botsch & Sorkine 2008): the surface splits into "
      "a smooth base (bi-Laplacian smoothing with the constrained and boundary vertices held, "
      "features shorter than ~2 pi scale edges left out) and per-vertex details in the base's "
      "normal-tangent frames; the base is edited with the base method and the details are "
      "added back, rotating with the base's frames; iterative when the base is",
      true,
      true,
      false,
      {{"base", "enum", names.empty() ? "" : names.front(), names,
        "the method that edits the base surface; the options below that it lists are passed to "
        "it"},
       {"scale",
        "double",
        "1",
        {},
        "detail scale in mean edge lengths, 0 to 1000: the base minimizes |B - P|^2 + (scale "
        "h)^4 |L B|^2 / m^2 (h mean edge length, m mean vertex area); 0 = no details (the base "
        "method alone)"}}};
  // Every option of the bases, once, in their order; solver, ordering and threads are also the
  // decomposition's.
  for (const MethodSpec& m : bases) {
    if (!can_be_base(m)) continue;
    for (const OptionSpec& o : m.options) {
      if (lists_option(spec, o.name)) continue;
      OptionSpec copy = o;
      std::string takers;
      for (const MethodSpec& other : bases)
        if (can_be_base(other) && lists_option(other, o.name))
          takers += (takers.empty() ? "" : "|") + other.name;
      copy.description =
          (own_option(o.name) ? "this method and base=" : "base=") + takers + ": " + o.description;
      spec.options.push_back(std::move(copy));
    }
  }
  spec.prepare = prepare_multiscale;
  spec.peak_bytes_per_vertex = 800;  // the decomposition; the base's own comes on top
  spec.free_components = true;
  return spec;
}

}  // namespace deform
