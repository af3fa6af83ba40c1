#include "deform/arap_elements.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "common/index.h"
#include "common/timing.h"
#include "deform/constraint_split.h"
#include "deform/rotation_fit.h"
#include "deform/solve_common.h"
#include "laplacian/adjacency.h"
#include "laplacian/cotan_laplacian.h"
#include "laplacian/tet_laplacian.h"
#include "linalg/huge_pages.h"
#include "linalg/ordering.h"
#include "linalg/worker_pool.h"
#include "mesh/components.h"
#include "mesh/triangle_shape.h"

namespace deform {
namespace {

constexpr int kBlock = 512;  // elements or vertices per parallel task / partial energy
const std::string kMethodName = "arap";

// Edges of an element with K corners: local corner pairs, in the order of the weight tables
// (triangles: the edge opposite corner e; tetrahedra: kTetEdges).
template <int K>
constexpr int kEdges = K == 3 ? 3 : 6;
template <int K>
inline void edge_corners(int e, int& a, int& b) {
  if constexpr (K == 3) {
    a = (e + 1) % 3, b = (e + 2) % 3;
  } else {
    a = kTetEdges[e][0], b = kTetEdges[e][1];
  }
}

// Mesh-only data, internal (breadth-first) vertex ids, elements sorted by their first vertex.
template <int K>
struct ElementData {
  int n = 0, ne = 0;
  ArapOptions options;
  std::vector<int> order, rank, elimination;
  LargeVector<int> E;          // K vertices per element
  LargeVector<double> corner;  // 3 (K-1) per element: v_1 .. v_{K-1}; v_0 = -(v_1 + ... )
  LargeVector<double> inv_measure, rest;
  LargeVector<double> weight;     // kEdges<K> per element
  LargeVector<int> inc_ptr, inc;  // vertex -> K element + corner
  double rest_total = 0;
  Components components;  // file ids

  std::size_t memory_bytes() const {
    auto bytes = [](const auto& v) { return v.capacity() * sizeof(v[0]); };
    return sizeof(*this) + bytes(order) + bytes(rank) + bytes(elimination) + bytes(E) +
           bytes(corner) + bytes(inv_measure) + bytes(rest) + bytes(weight) + bytes(inc_ptr) +
           bytes(inc) + bytes(components.label);
  }
};

template <int K>
using ElementMatrix = Eigen::Matrix<int, Eigen::Dynamic, K>;

// Cotangent weights per element edge, validating the mesh (degenerate tets are refused;
// weightless triangles get no weight).
Result<Eigen::MatrixXd> element_weights(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F) {
  DEFORM_ASSIGN_OR_RETURN(Eigen::MatrixX3d C, cotangent_half_weights(V, F));
  return Eigen::MatrixXd(C);
}
Result<Eigen::MatrixXd> element_weights(const Eigen::MatrixX3d& V, const Eigen::MatrixX4i& T) {
  DEFORM_ASSIGN_OR_RETURN(auto W, tet_cotan_weights(V, T));
  return Eigen::MatrixXd(W);
}

template <int K>
Result<std::shared_ptr<ElementData<K>>> precompute(const Eigen::MatrixX3d& V,
                                                   const ElementMatrix<K>& file_E,
                                                   const ArapOptions& options) {
  DEFORM_RETURN_IF_ERROR(element_weights(V, file_E).status());  // validation first
  auto d = std::make_shared<ElementData<K>>();
  d->options = options;
  d->n = static_cast<int>(V.rows());
  d->ne = static_cast<int>(file_E.rows());
  const std::size_t n = to_size(d->n), ne = to_size(d->ne);  // table sizes

  // The fill-reducing order of the file-order graph, on a second thread (PendingOrder) while
  // the tables are built.
  const auto file_graph = std::make_shared<const VertexAdjacency>(vertex_adjacency(d->n, file_E));
  PendingOrder elimination;
  if (options.solver.backend != CholeskyBackend::Eigen) {
    elimination.start(file_graph, options.solver.ordering, options.solver.threads == 1);
  }
  d->order = breadth_first_order(*file_graph);
  d->rank = inverse_permutation(d->order);
  Eigen::MatrixX3d P(d->n, 3);
  for (int i = 0; i < d->n; ++i) P.row(i) = V.row(d->order[i]);
  ElementMatrix<K> IE(d->ne, K);
  {
    std::vector<std::pair<int, int>> key(ne);
    for (int e = 0; e < d->ne; ++e) {
      int m = d->n;
      for (int k = 0; k < K; ++k) m = std::min(m, d->rank[file_E(e, k)]);
      key[e] = {m, e};
    }
    std::sort(key.begin(), key.end());
    for (int e = 0; e < d->ne; ++e)
      for (int k = 0; k < K; ++k) IE(e, k) = d->rank[file_E(key[e].second, k)];
  }
  DEFORM_ASSIGN_OR_RETURN(const Eigen::MatrixXd W, element_weights(P, IE));

  d->E.resize(K * ne);
  d->corner.resize(3 * (K - 1) * ne);
  d->inv_measure.resize(ne);
  d->rest.resize(ne);
  d->weight.resize(kEdges<K> * ne);
  d->inc_ptr.assign(n + 1, 0);
  for (Eigen::Index e = 0; e < d->ne; ++e) {
    Eigen::Vector3d p[K], v[K];
    for (int k = 0; k < K; ++k) {
      d->E[K * e + k] = IE(e, k);
      p[k] = P.row(IE(e, k));
      v[k].setZero();
      ++d->inc_ptr[IE(e, k) + 1];
    }
    double rest = 0;
    for (int q = 0; q < kEdges<K>; ++q) {
      int a, b;
      edge_corners<K>(q, a, b);
      const double w = W(e, q);
      d->weight[kEdges<K> * e + q] = w;
      v[a] += w * (p[a] - p[b]);
      v[b] += w * (p[b] - p[a]);
      rest += w * (p[a] - p[b]).squaredNorm();
    }
    for (int a = 1; a < K; ++a)
      for (int c = 0; c < 3; ++c) d->corner[3 * (K - 1) * e + 3 * (a - 1) + c] = v[a][c];
    double measure;
    if constexpr (K == 3) {
      measure = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).norm();
    } else {
      measure = std::abs((p[1] - p[0]).dot((p[2] - p[0]).cross(p[3] - p[0]))) / 6.0;
    }
    // A weightless triangle (zero weights, or the uniform fallback): the identity behind the
    // energy's first term holds for cotangent weights only, so the term is left out.
    bool weightless = false;
    if constexpr (K == 3) weightless = weightless_triangle(p[0], p[1], p[2]);
    d->inv_measure[e] = weightless ? 0.0 : 1.0 / measure;
    d->rest[e] = rest;
    d->rest_total += rest;
  }
  for (std::size_t v = 0; v < n; ++v) d->inc_ptr[v + 1] += d->inc_ptr[v];
  d->inc.resize(to_size(d->inc_ptr[n]));
  {
    std::vector<int> fill(d->inc_ptr.begin(), d->inc_ptr.end() - 1);
    for (int e = 0; e < d->ne; ++e)
      for (int k = 0; k < K; ++k) d->inc[fill[IE(e, k)]++] = K * e + k;
  }
  d->components = connected_components(d->n, file_E);
  DEFORM_ASSIGN_OR_RETURN(d->elimination, elimination.take());
  for (int& v : d->elimination) v = d->rank[v];
  return d;
}

class ElementState final : public detail::ArapTimedState {
 public:
  const void* owner = nullptr;
  LargeVector<double> R;  // 9 per element
  bool has_rotations = false;
  LargeVector<double> x;         // 3 per internal vertex
  LargeVector<double> x_before;  // x before the iteration (SolveOptions::move_tolerance)
  Eigen::MatrixX3d B, T;
  CholeskyWorkspace workspace;
  StatePool pool;
  bool worthwhile = true;  // whether the mesh is large enough for the pool (StatePool)
  std::vector<double> partial;

  WorkerPool* threads(int requested, WorkerPool* lent = nullptr) {
    return pool.get(requested, worthwhile, lent);
  }
};

template <int K>
class ElementDeformer final : public Deformer {
 public:
  ElementDeformer(std::shared_ptr<const ElementData<K>> data, std::vector<int> constrained,
                  std::vector<int> target_row, ConstraintSplit split, Coupling coupling,
                  SparseCholesky solver)
      : data_(std::move(data)),
        constrained_(std::move(constrained)),
        target_row_(std::move(target_row)),
        split_(std::move(split)),
        coupling_(std::move(coupling)),
        solver_(std::move(solver)) {}

  const std::vector<int>& constrained() const override { return constrained_; }
  int vertex_count() const override { return data_->n; }
  bool iterative() const override { return true; }
  std::unique_ptr<SolveState> make_state() const override {
    auto s = std::make_unique<ElementState>();
    s->owner = this;
    s->R.resize(9 * to_size(data_->ne));
    s->x.resize(3 * to_size(data_->n));
    s->B.setZero(static_cast<Eigen::Index>(split_.unconstrained.size()), 3);  // touched now
    s->T.setZero(static_cast<Eigen::Index>(split_.constrained.size()), 3);
    s->partial.assign(to_size((data_->ne + kBlock - 1) / kBlock), 0.0);
    s->worthwhile = parallel_worthwhile(std::max(data_->ne, data_->n), kBlock);
    s->workspace = solver_.make_workspace();
    return s;
  }
  std::size_t memory_bytes() const override {
    return sizeof(*this) + data_->memory_bytes() + split_.memory_bytes() +
           coupling_.memory_bytes() + solver_.memory_bytes() +
           (constrained_.capacity() + target_row_.capacity()) * sizeof(int);
  }

  Result<SolveReport> solve(const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                            const SolveOptions& options, SolveState& state) const override {
    const auto start = Clock::now();
    const ElementData<K>& d = *data_;
    auto* st = detail::own_state<ElementState>(state, this);
    if (!st) return detail::foreign_state();
    DEFORM_RETURN_IF_ERROR(check_solve_inputs(targets, X));
    const Eigen::Index nc = static_cast<Eigen::Index>(split_.constrained.size());
    for (Eigen::Index j = 0; j < nc; ++j) st->T.row(j) = targets.row(target_row_[j]);
    const int iterations =
        options.max_iterations > 0 ? options.max_iterations : d.options.iterations;
    const double tolerance = options.tolerance >= 0 ? options.tolerance : d.options.tolerance;
    WorkerPool* pool = st->threads(options.threads, options.pool);
    st->timings = {};
    SolveReport report;
    report.energies.reserve(to_size(std::min(iterations, 4096)));
    detail::IterationTest test{d.rest_total > 0 ? d.rest_total : 1.0, tolerance};
    test.rule = options.stop_rule;
    auto t0 = Clock::now();
    if (!st->has_rotations) {
      if (!X.allFinite()) return invalid_argument("the initial positions X are not finite");
      for (Eigen::Index i = 0; i < d.n; ++i)
        for (int k = 0; k < 3; ++k) st->x[3 * i + k] = X(d.order[i], k);
      for (Eigen::Index e = 0; e < d.ne; ++e)
        for (int k = 0; k < 9; ++k) st->R[9 * e + k] = (k % 4 == 0) ? 1.0 : 0.0;
      test.previous = local_step(*st, pool);
      test.have_previous = true;
      st->has_rotations = true;
    }
    st->timings.local_ms += ms_since(t0);
    report.stop_reason = StopReason::MaxIterations;
    const bool by_moves = options.move_tolerance > 0;
    const std::size_t size = 3 * to_size(d.n);
    if (by_moves && st->x_before.size() != size) st->x_before.resize(size);
    for (int k = 1; k <= iterations; ++k) {
      if (by_moves) std::copy(st->x.data(), st->x.data() + size, st->x_before.data());
      DEFORM_RETURN_IF_ERROR(global_step(*st, pool));
      t0 = Clock::now();
      const double energy = local_step(*st, pool);
      st->timings.local_ms += ms_since(t0);
      if (!std::isfinite(energy)) {
        st->has_rotations = false;
        return detail::non_finite_energy(k);
      }
      const double move =
          by_moves ? detail::largest_move(st->x.data(), st->x_before.data(), d.n) : -1;
      if (detail::stop_after_iteration(k, iterations, energy, options, test, report, move)) break;
    }
    for (Eigen::Index i = 0; i < d.n; ++i)
      for (int k = 0; k < 3; ++k) X(d.order[i], k) = st->x[3 * i + k];
    if (!X.allFinite()) {
      st->has_rotations = false;
      return numerical_failure("the ARAP solution is not finite");
    }
    detail::finish_iterative_report(test, st->timings, start, report);
    return report;
  }

 private:
  // Per element: C = sum_a (x_a - x_0) v_a^T, its best rotation, its energy
  // ||C||^2 / measure + rest - 2 tr(R^T C) (C = measure x J x projector, see arap.h).
  double local_step(ElementState& st, WorkerPool* pool) const {
    const ElementData<K>& d = *data_;
    const double* x = st.x.data();
    double* R = st.R.data();
    parallel_blocks(pool, d.ne, kBlock, [&](int b, int begin, int end) {
      double energy = 0;
      for (int e = begin; e < end; ++e) {
        const int* ev = d.E.data() + static_cast<std::size_t>(K) * static_cast<std::size_t>(e);
        const double* v =
            d.corner.data() + static_cast<std::size_t>(3 * (K - 1)) * static_cast<std::size_t>(e);
        const double* x0 = x + 3 * ev[0];
        double C[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
        for (int a = 1; a < K; ++a) {
          const double* xa = x + 3 * ev[a];
          const double dx[3] = {xa[0] - x0[0], xa[1] - x0[1], xa[2] - x0[2]};
          const double* va = v + 3 * (a - 1);
          for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) C[3 * r + c] += dx[r] * va[c];
        }
        double c2 = 0;
        for (int k = 0; k < 9; ++k) c2 += C[k] * C[k];
        const double t = refit_rotation(C, R + 9 * static_cast<std::size_t>(e));
        energy += c2 * d.inv_measure[e] + d.rest[e] - 2.0 * t;
      }
      st.partial[b] = energy;
    });
    double energy = 0;
    for (double e : st.partial) energy += e;
    return energy;
  }

  // b_j = sum over the elements e around j of R_e v_{j,e}; then b_u - A_uc x_c and the solve.
  Status global_step(ElementState& st, WorkerPool* pool) const {
    const ElementData<K>& d = *data_;
    const double* R = st.R.data();
    Eigen::MatrixX3d& B = st.B;
    const int nu = static_cast<int>(split_.unconstrained.size());
    auto t0 = Clock::now();
    parallel_blocks(pool, nu, kBlock, [&](int, int begin, int end) {
      for (int r = begin; r < end; ++r) {
        const int j = split_.unconstrained[r];
        double b0 = 0, b1 = 0, b2 = 0;
        for (int q = d.inc_ptr[j]; q < d.inc_ptr[j + 1]; ++q) {
          const int e = d.inc[q] / K, a = d.inc[q] % K;
          const double* v =
              d.corner.data() + static_cast<std::size_t>(3 * (K - 1)) * static_cast<std::size_t>(e);
          double va[3];
          if (a == 0) {
            va[0] = va[1] = va[2] = 0;
            for (int c = 1; c < K; ++c)
              va[0] -= v[3 * (c - 1)], va[1] -= v[3 * (c - 1) + 1], va[2] -= v[3 * (c - 1) + 2];
          } else {
            va[0] = v[3 * (a - 1)], va[1] = v[3 * (a - 1) + 1], va[2] = v[3 * (a - 1) + 2];
          }
          const double* Re = R + 9 * static_cast<std::size_t>(e);
          b0 += Re[0] * va[0] + Re[1] * va[1] + Re[2] * va[2];
          b1 += Re[3] * va[0] + Re[4] * va[1] + Re[5] * va[2];
          b2 += Re[6] * va[0] + Re[7] * va[1] + Re[8] * va[2];
        }
        B(r, 0) = b0, B(r, 1) = b1, B(r, 2) = b2;
      }
    });
    coupling_.subtract_from(st.T, B);
    st.timings.rhs_ms += ms_since(t0);
    t0 = Clock::now();
    DEFORM_RETURN_IF_ERROR(solver_.solve(B, B, st.workspace, pool));
    st.timings.solve_ms += ms_since(t0);
    detail::scatter_solution(split_, B, st.T, st.x.data());
    return Status::ok();
  }

  std::shared_ptr<const ElementData<K>> data_;
  std::vector<int> constrained_, target_row_;
  ConstraintSplit split_;
  Coupling coupling_;
  SparseCholesky solver_;
};

// A_uu (lower, compressed columns) and A_uc of the elements' cotangent Laplacian.
template <int K>
Status factorize_system(const ElementData<K>& d, const ConstraintSplit& split, LargeVector<int>& p,
                        LargeVector<int>& i, LargeVector<double>& x, Coupling& coupling) {
  // Vertex v's neighbours and weights: each edge's weight summed over the elements around it.
  auto neighbours = [&](int v, std::vector<std::pair<int, double>>& nbr) {
    nbr.clear();
    for (int q = d.inc_ptr[v]; q < d.inc_ptr[v + 1]; ++q) {
      const int e = d.inc[q] / K, c = d.inc[q] % K;
      for (int k = 0; k < kEdges<K>; ++k) {
        int a, b;
        edge_corners<K>(k, a, b);
        if (a != c && b != c) continue;
        const int other = d.E[K * e + (a == c ? b : a)];
        nbr.emplace_back(other, d.weight[kEdges<K> * e + k]);
      }
    }
    detail::merge_neighbours(nbr);
  };
  detail::assemble_system(split, neighbours, p, i, x, coupling);
  return Status::ok();
}

template <int K>
class ElementModel final : public Model {
 public:
  explicit ElementModel(std::shared_ptr<const ElementData<K>> data) : data_(std::move(data)) {}
  const std::string& method() const override { return kMethodName; }
  int vertex_count() const override { return data_->n; }
  std::size_t memory_bytes() const override { return sizeof(*this) + data_->memory_bytes(); }

  Result<std::unique_ptr<Deformer>> factorize(const std::vector<int>& constrained) const override {
    const ElementData<K>& d = *data_;
    DEFORM_RETURN_IF_ERROR(check_constraints(d.components, constrained));
    detail::InternalConstraints internal = detail::internal_constraints(d.rank, constrained);
    ConstraintSplit split = split_constraints(d.n, internal.ids);
    LargeVector<int> p, i;
    LargeVector<double> x;
    Coupling coupling;
    DEFORM_RETURN_IF_ERROR(factorize_system(d, split, p, i, x, coupling));
    std::vector<int> order;
    if (!d.elimination.empty()) {
      order.reserve(split.unconstrained.size());
      for (int v : d.elimination) {
        const int slot = split.slot[v];
        if (slot >= 0) order.push_back(slot);
      }
    }
    const CscView view{static_cast<int>(p.size()) - 1, p.data(), i.data(), x.data()};
    DEFORM_ASSIGN_OR_RETURN(
        SparseCholesky solver,
        SparseCholesky::factorize(view, d.options.solver, order.empty() ? nullptr : &order));
    return std::unique_ptr<Deformer>(
        new ElementDeformer<K>(data_, constrained, std::move(internal.target_row), std::move(split),
                               std::move(coupling), std::move(solver)));
  }

 private:
  std::shared_ptr<const ElementData<K>> data_;
};

}  // namespace

Result<std::unique_ptr<Model>> make_arap_elements_model(const Mesh& mesh,
                                                        const ArapOptions& options) {
  DEFORM_RETURN_IF_ERROR(detail::check_iteration_options(options));
  if (const auto* t = std::get_if<TetMesh>(&mesh)) {
    DEFORM_ASSIGN_OR_RETURN(std::shared_ptr<ElementData<4>> d, precompute<4>(t->V, t->T, options));
    return std::unique_ptr<Model>(new ElementModel<4>(std::move(d)));
  }
  const auto& m = std::get<TriangleMesh>(mesh);
  DEFORM_ASSIGN_OR_RETURN(std::shared_ptr<ElementData<3>> d, precompute<3>(m.V, m.F, options));
  return std::unique_ptr<Model>(new ElementModel<3>(std::move(d)));
}

}  // namespace deform
