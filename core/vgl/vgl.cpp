#include "vgl/vgl.h"

#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "common/index.h"
#include "common/timing.h"
#include "deform/anderson.h"
#include "deform/constraint_split.h"
#include "deform/method_options.h"
#include "deform/rotation_fit.h"
#include "deform/solve_common.h"
#include "laplacian/cotan_laplacian.h"
#include "laplacian/mesh_checks.h"
#include "linalg/worker_pool.h"
#include "mesh/components.h"

namespace deform {
namespace {

const std::string kMethodName = "vgl";
constexpr int kBlock = 1024;  // points per block of the parallel local step
using RowMatrix3d = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
// Targets within this fraction of the diagonal of a rigid motion of their rest positions count
// as that rigid motion (vgl.h, step 1).
constexpr double kRigid = 1e-12;

// Everything that depends on the mesh only; shared (immutably) by the Model and its Deformers.
struct VglData {
  VglOptions options;
  int n = 0;  // surface vertices
  int N = 0;  // graph points
  VolumetricGraph graph;
  // M = [L_s ; sqrt(beta) L_g], (n + N) x N: E(x, R) = |M x - R Delta|^2, row r rotated by the
  // rotation of point (r < n ? r : r - n).
  Eigen::SparseMatrix<double> M;
  Eigen::SparseMatrix<double, Eigen::RowMajor> Mrows;  // the same, by rows (the energy)
  Eigen::MatrixX3d Delta;                              // M p
  Eigen::SparseMatrix<double> A;                       // M^T M, full symmetric storage
  double rest_energy = 0;                              // |Delta|^2
  double beta = 0;
  double diagonal = 0;    // of the rest bounding box
  Components components;  // of the surface
  std::map<std::string, double> figures;

  int point_of_row(int r) const { return r < n ? r : r - n; }
  std::size_t memory_bytes() const {
    auto sparse = [](const auto& S) {
      return to_size(S.nonZeros()) * (sizeof(double) + sizeof(int)) +
             to_size(S.outerSize() + 1) * sizeof(int);
    };
    return sizeof(*this) + sparse(M) + sparse(Mrows) + sparse(A) +
           to_size(Delta.size() + graph.P.size()) * sizeof(double) +
           graph.adjacency.neighbors.capacity() * (sizeof(int) + sizeof(double)) +
           components.label.capacity() * sizeof(int);
  }
};

// The growth of the fixed-point residual an accelerated step may cause before it is rejected.
constexpr double kResidualGrowth = 2;

class VglState final : public SolveState {
 public:
  const void* owner = nullptr;
  std::vector<double> R;        // 9 per graph point, row-major
  Eigen::MatrixX3d X;           // N x 3: the last solution of every graph point
  Eigen::MatrixX3d X_previous;  // N x 3: the iterate before (stop rule, acceleration)
  // SolveOptions::accelerate: Anderson acceleration of x <- G(x) on the graph points (made by
  // the first accelerated solve; its history belongs to last_targets while anderson_valid),
  // the plain image G(x) of the last accepted iterate and its residual |G(x) - x|.
  std::unique_ptr<AndersonAcceleration> anderson;
  bool anderson_valid = false;
  bool accelerated = false;  // st.X is an accelerated point (not a plain G(x))
  Eigen::MatrixX3d plain;
  double plain_residual = 0;
  Eigen::MatrixX3d Y;           // (n + N) x 3: R Delta
  Eigen::MatrixX3d B;           // #unconstrained x 3: right-hand side, then solution
  std::vector<double> partial;  // per-block sums of the energy
  Eigen::MatrixX3d last_targets;
  double last_energy = -1;
  bool pending_fit = false;  // the last global step's local step was deferred
  CholeskyWorkspace workspace;
  StatePool pool;
};

class VglDeformer final : public Deformer {
 public:
  VglDeformer(std::shared_ptr<const VglData> data, ConstraintSplit split, Coupling coupling,
              Eigen::SparseMatrix<double, Eigen::RowMajor> Mt_u, SparseCholesky solver)
      : data_(std::move(data)),
        split_(std::move(split)),
        coupling_(std::move(coupling)),
        Mt_u_(std::move(Mt_u)),
        solver_(std::move(solver)) {
    const VglData& d = *data_;
    for (int v : split_.constrained) rest_c_.push_back(d.graph.P.row(v).transpose());
    for (const auto& p : rest_c_) rest_centroid_ += p;
    if (!rest_c_.empty()) rest_centroid_ /= static_cast<double>(rest_c_.size());
  }

  const std::vector<int>& constrained() const override { return split_.constrained; }
  int vertex_count() const override { return data_->n; }
  bool iterative() const override { return true; }
  std::unique_ptr<SolveState> make_state() const override {
    const VglData& d = *data_;
    auto s = std::make_unique<VglState>();
    s->owner = this;
    s->R.assign(9 * to_size(d.N), 0.0);
    for (int i = 0; i < d.N; ++i)
      s->R[9 * to_size(i)] = s->R[9 * to_size(i) + 4] = s->R[9 * to_size(i) + 8] = 1.0;
    s->X = d.graph.P;
    s->Y.setZero(d.n + d.N, 3);
    s->partial.reserve(to_size((d.n + d.N) / kBlock + 1));
    s->B.setZero(solver_.rows(), 3);
    s->workspace = solver_.make_workspace();
    return s;
  }
  std::size_t memory_bytes() const override {
    return sizeof(*this) + data_->memory_bytes() + split_.memory_bytes() +
           coupling_.memory_bytes() + solver_.memory_bytes() +
           to_size(Mt_u_.nonZeros()) * (sizeof(double) + sizeof(int));
  }

  Result<SolveReport> solve(const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                            const SolveOptions& options, SolveState& state) const override;
  double finish_deferred(SolveState& state, int threads) const override {
    auto* st = detail::own_state<VglState>(state, this);
    if (!st || !st->pending_fit) return -1;
    local_step(*st, st->pool.get(threads, parallel_worthwhile(data_->N, kBlock)));
    st->pending_fit = false;
    return st->last_energy;
  }

 private:
  void local_step(VglState& st, WorkerPool* pool) const;
  RowMatrix3d global_rotation(const Eigen::MatrixX3d& targets, bool& rigid) const;
  double energy(VglState& st, WorkerPool* pool) const;
  void right_hand_side(VglState& st, WorkerPool* pool) const;

  std::shared_ptr<const VglData> data_;
  ConstraintSplit split_;
  Coupling coupling_;
  Eigen::SparseMatrix<double, Eigen::RowMajor> Mt_u_;  // rows of M^T of the unconstrained
  SparseCholesky solver_;
  std::vector<Eigen::Vector3d> rest_c_;  // rest positions of the constrained vertices
  Eigen::Vector3d rest_centroid_ = Eigen::Vector3d::Zero();
};

// R_i <- the rotation best fitting point i's weighted graph edges from rest to st.X.
void VglDeformer::local_step(VglState& st, WorkerPool* pool) const {
  const VglData& d = *data_;
  const VertexAdjacency& a = d.graph.adjacency;
  const Eigen::MatrixX3d& P = d.graph.P;
  parallel_blocks(pool, d.N, kBlock, [&](int, int begin, int end) {
    for (int i = begin; i < end; ++i) {
      RowMatrix3d S = RowMatrix3d::Zero();
      for (int p = a.offsets[i]; p < a.offsets[i + 1]; ++p) {
        const int j = a.neighbors[to_size(p)];
        const Eigen::Vector3d e = (st.X.row(j) - st.X.row(i)).transpose();
        const Eigen::Vector3d e0 = (P.row(j) - P.row(i)).transpose();
        S.noalias() += d.graph.w[to_size(p)] * e * e0.transpose();
      }
      fit_rotation(S.data(), st.R.data() + 9 * to_size(i));
    }
  });
}

// The best rotation of the constrained vertices from rest to the targets, about the centroids;
// `rigid`: the targets are that rotation and a translation of the rest positions, to within
// kRigid of the diagonal.
RowMatrix3d VglDeformer::global_rotation(const Eigen::MatrixX3d& targets, bool& rigid) const {
  const Eigen::Vector3d c = targets.colwise().mean().transpose();
  RowMatrix3d S = RowMatrix3d::Zero();
  for (std::size_t k = 0; k < rest_c_.size(); ++k) {
    S.noalias() += (targets.row(static_cast<Eigen::Index>(k)).transpose() - c) *
                   (rest_c_[k] - rest_centroid_).transpose();
  }
  RowMatrix3d R;
  fit_rotation(S.data(), R.data());
  double worst = 0;
  for (std::size_t k = 0; k < rest_c_.size(); ++k) {
    const Eigen::Vector3d r = targets.row(static_cast<Eigen::Index>(k)).transpose() - c -
                              R * (rest_c_[k] - rest_centroid_);
    worst = std::max(worst, r.norm());
  }
  rigid = worst <= kRigid * data_->diagonal;
  return R;
}

// |M x - R Delta|^2 with st.Y = R Delta, summed per block in block order (the same with any
// pool).
double VglDeformer::energy(VglState& st, WorkerPool* pool) const {
  const VglData& d = *data_;
  const int rows = d.n + d.N;
  const int blocks = (rows + kBlock - 1) / kBlock;
  st.partial.assign(to_size(blocks), 0.0);
  parallel_blocks(pool, rows, kBlock, [&](int b, int begin, int end) {
    double sum = 0;
    for (int r = begin; r < end; ++r) {
      Eigen::RowVector3d e = -st.Y.row(r);
      for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(d.Mrows, r); it; ++it)
        e += it.value() * st.X.row(it.col());
      sum += e.squaredNorm();
    }
    st.partial[to_size(b)] = sum;
  });
  double e = 0;
  for (double x : st.partial) e += x;
  return e;
}

// B = (M^T R Delta)_u, row blocks on the pool: Y = R Delta first, then the rows of M^T.
void VglDeformer::right_hand_side(VglState& st, WorkerPool* pool) const {
  const VglData& d = *data_;
  parallel_blocks(pool, d.n + d.N, kBlock, [&](int, int begin, int end) {
    for (int r = begin; r < end; ++r) {
      const Eigen::Map<const RowMatrix3d> Ri(st.R.data() + 9 * to_size(d.point_of_row(r)));
      st.Y.row(r).noalias() = (Ri * d.Delta.row(r).transpose()).transpose();
    }
  });
  parallel_blocks(pool, static_cast<int>(Mt_u_.rows()), kBlock, [&](int, int begin, int end) {
    for (int r = begin; r < end; ++r) {
      Eigen::RowVector3d b = Eigen::RowVector3d::Zero();
      for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(Mt_u_, r); it; ++it)
        b += it.value() * st.Y.row(it.col());
      st.B.row(r) = b;
    }
  });
}

Result<SolveReport> VglDeformer::solve(const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                                       const SolveOptions& options, SolveState& state) const {
  const auto start = Clock::now();
  const VglData& d = *data_;
  auto* st = detail::own_state<VglState>(state, this);
  if (!st) return detail::foreign_state();
  DEFORM_RETURN_IF_ERROR(check_solve_inputs(targets, X));
  WorkerPool* pool = st->pool.get(options.threads, parallel_worthwhile(d.N, kBlock), options.pool);
  const int iterations = options.max_iterations > 0 ? options.max_iterations : d.options.iterations;
  const double tolerance = options.tolerance >= 0 ? options.tolerance : d.options.tolerance;
  SolveReport report;
  report.stop_reason = StopReason::MaxIterations;
  double local_ms = 0, global_ms = 0;
  auto timed_local = [&] {
    const auto t = Clock::now();
    local_step(*st, pool);
    local_ms += ms_since(t);
  };
  if (st->pending_fit) timed_local(), st->pending_fit = false;

  // Step 1: the previous solve's rotations, or the targets' global rotation when they are a
  // rigid motion of the rest positions.
  bool rigid = false;
  const RowMatrix3d R0 = global_rotation(targets, rigid);
  if (rigid) {
    for (int i = 0; i < d.N; ++i) Eigen::Map<RowMatrix3d>(st->R.data() + 9 * to_size(i)) = R0;
  }
  const bool same_targets = st->last_targets.rows() == targets.rows() &&
                            st->last_targets == targets && st->last_energy >= 0;
  double previous = same_targets ? st->last_energy : -1;
  st->last_targets = targets;
  // StopRule::EstimatedExcess is read on the positions, not on the energy: E(x, R) with R fitted
  // to the graph's edges is not a Lyapunov function of this iteration (it can rise while the
  // shape still drifts toward the fixed point, as it does on armadillo-wave, where the energy
  // stops changing hundreds of iterations before the volume does). With d_k the RMS move of
  // the graph points in iteration k relative to the diagonal, the solve stops when the
  // distance still to travel at the observed linear rate, d_k r / (1 - r), is within
  // `tolerance` of the diagonal.
  const bool by_positions = options.stop_rule == StopRule::EstimatedExcess;
  // Anderson acceleration (SolveOptions::accelerate). Its safeguard is on the fixed-point
  // residual |G(x) - x|, not on the energy (which this iteration does not decrease
  // monotonically): when an accelerated point's residual exceeds kResidualGrowth times that of
  // the plain step it came from, the plain image G(x) of that step is taken instead and the
  // history restarts. On armadillo-wave's settle (window 5) a factor of 1 rejects most steps
  // (633 iterations against 970 plain), 2 settles in 96, 10 in 103, to the same volume.
  AndersonAcceleration* aa = nullptr;
  if (options.accelerate > 0) {
    const Eigen::Index size = 3 * static_cast<Eigen::Index>(d.N);
    if (!st->anderson || st->anderson->window() != options.accelerate) {
      st->anderson = std::make_unique<AndersonAcceleration>(size, options.accelerate);
      st->anderson_valid = false;
    }
    if (!st->anderson_valid || !same_targets) {
      st->anderson->reset();
      st->accelerated = false;
      st->anderson_valid = true;
    }
    aa = st->anderson.get();
  } else {
    st->anderson_valid = false;
    st->accelerated = false;
  }
  detail::IterationTest moves{1.0, tolerance};
  const double rms_scale = 1.0 / (d.diagonal * std::sqrt(static_cast<double>(d.N)));

  for (int k = 1; k <= iterations; ++k) {
    // Global step: B = (M^T R Delta)_u - A_uc t, then A_uu x_u = B.
    const auto t0 = Clock::now();
    if (by_positions || aa) st->X_previous = st->X;
    right_hand_side(*st, pool);
    coupling_.subtract_from(targets, st->B);
    DEFORM_RETURN_IF_ERROR(solver_.solve(st->B, st->B, st->workspace, pool));
    for (std::size_t r = 0; r < split_.unconstrained.size(); ++r)
      st->X.row(split_.unconstrained[r]) = st->B.row(static_cast<Eigen::Index>(r));
    for (std::size_t c = 0; c < split_.constrained.size(); ++c)
      st->X.row(split_.constrained[c]) = targets.row(static_cast<Eigen::Index>(c));
    if (!st->X.allFinite()) return numerical_failure("the VGL solution is not finite");
    if (aa) {
      // st->X = G(x) with x = X_previous.
      const double residual = (st->X - st->X_previous).norm();
      if (st->accelerated && residual > kResidualGrowth * st->plain_residual) {
        st->X = st->plain;  // the plain step the rejected point was accelerated from
        aa->reset();
        st->accelerated = false;
      } else {
        st->plain = st->X;
        st->plain_residual = residual;
        st->accelerated = aa->step(st->X_previous.data(), st->plain.data(), st->X.data());
      }
    }
    const double e = energy(*st, pool);
    global_ms += ms_since(t0);
    const double normalized = d.rest_energy > 0 ? e / d.rest_energy : e;
    report.iterations = k;
    if (report.energies.size() < kEnergyHistory) {
      report.energies.push_back(normalized);
    } else {
      report.energies.back() = normalized;
    }
    st->last_energy = normalized;
    const bool last = k == iterations;
    const bool converged =
        by_positions
            ? tolerance > 0 && detail::small_estimated_excess(
                                   (st->X - st->X_previous).norm() * rms_scale, 1.0, moves)
            : previous >= 0 && tolerance > 0 &&
                  (std::abs(previous - normalized) <= tolerance * previous || normalized <= 1e-28);
    const bool stop = !converged && !last && options.should_stop && options.should_stop();
    // Local step for the next iteration (or solve), unless deferred.
    if ((last || converged || stop) && options.defer_last_local_step) {
      st->pending_fit = true;
    } else {
      timed_local();
    }
    if (converged) {
      report.converged = true;
      report.stop_reason = StopReason::Converged;
      break;
    }
    if (stop) {
      report.stop_reason = StopReason::Cancelled;
      break;
    }
    previous = normalized;
  }
  X = st->X.topRows(d.n);
  report.energy = report.energies.back();
  report.local_ms = local_ms;
  report.global_ms = global_ms;
  report.total_ms = ms_since(start);
  return report;
}

class VglModel final : public Model {
 public:
  explicit VglModel(std::shared_ptr<const VglData> data) : data_(std::move(data)) {}
  const std::string& method() const override { return kMethodName; }
  int vertex_count() const override { return data_->n; }
  std::size_t memory_bytes() const override { return sizeof(*this) + data_->memory_bytes(); }
  std::map<std::string, double> precompute_figures() const override { return data_->figures; }

  Result<std::unique_ptr<Deformer>> factorize(const std::vector<int>& constrained) const override {
    const VglData& d = *data_;
    DEFORM_RETURN_IF_ERROR(check_constraints(d.components, constrained));
    ConstraintSplit split = split_constraints(d.N, constrained);
    Coupling coupling;
    Eigen::SparseMatrix<double> Auu;
    split_matrix(d.A, split, Auu, coupling);
    DEFORM_ASSIGN_OR_RETURN(SparseCholesky solver,
                            SparseCholesky::factorize(Auu, d.options.solver));
    // The rows of M^T of the unconstrained points, in their order.
    const Eigen::SparseMatrix<double, Eigen::RowMajor> Mt = d.M.transpose();
    Eigen::SparseMatrix<double, Eigen::RowMajor> Mt_u(
        static_cast<Eigen::Index>(split.unconstrained.size()), Mt.cols());
    Mt_u.reserve(Mt.nonZeros());
    for (std::size_t r = 0; r < split.unconstrained.size(); ++r) {
      Mt_u.startVec(static_cast<Eigen::Index>(r));
      for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(Mt,
                                                                          split.unconstrained[r]);
           it; ++it)
        Mt_u.insertBack(static_cast<Eigen::Index>(r), it.col()) = it.value();
    }
    Mt_u.finalize();
    return std::unique_ptr<Deformer>(new VglDeformer(data_, std::move(split), std::move(coupling),
                                                     std::move(Mt_u), std::move(solver)));
  }

 private:
  std::shared_ptr<const VglData> data_;
};

// The row-normalized graph Laplacian, N x N.
Eigen::SparseMatrix<double> graph_laplacian(const VolumetricGraph& g) {
  const VertexAdjacency& a = g.adjacency;
  const int N = a.vertex_count();
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(a.neighbors.size() + to_size(N));
  for (int i = 0; i < N; ++i) {
    double sum = 0;
    for (int p = a.offsets[i]; p < a.offsets[i + 1]; ++p) sum += g.w[to_size(p)];
    if (!(sum > 0)) continue;
    t.emplace_back(i, i, 1.0);
    for (int p = a.offsets[i]; p < a.offsets[i + 1]; ++p)
      t.emplace_back(i, a.neighbors[to_size(p)], -g.w[to_size(p)] / sum);
  }
  Eigen::SparseMatrix<double> L(N, N);
  L.setFromTriplets(t.begin(), t.end());
  return L;
}

double mean_diagonal_of_normal(const Eigen::SparseMatrix<double>& L, int rows) {
  // diag(L^T L)_j = sum_i L_ij^2 (column j's squared norm).
  double sum = 0;
  for (int j = 0; j < L.outerSize(); ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(L, j); it; ++it)
      sum += it.value() * it.value();
  return rows > 0 ? sum / rows : 0.0;
}

Result<std::unique_ptr<Model>> prepare_vgl(const MethodSpec&, const OptionReader& r,
                                           const Mesh& mesh, const MethodOptions&,
                                           const ModelInputs&) {
  VglOptions o;
  DEFORM_ASSIGN_OR_RETURN(o.solver, read_solver(r));
  DEFORM_ASSIGN_OR_RETURN(o.spacing, r.get_double("lattice_spacing", 0.002, false, 0.5));
  DEFORM_ASSIGN_OR_RETURN(o.shell_offset, r.get_double("shell_offset", 0.0, true, 2.0));
  DEFORM_ASSIGN_OR_RETURN(const int weights, r.get_enum("edge_weights"));
  DEFORM_ASSIGN_OR_RETURN(o.graph_weight, r.get_double("graph_weight", 0.0, true, 1e6));
  DEFORM_ASSIGN_OR_RETURN(o.iterations, r.get_int("iterations", 1, 100000));
  DEFORM_ASSIGN_OR_RETURN(
      o.tolerance, r.get_double("tolerance", 0.0, false, std::numeric_limits<double>::infinity()));
  o.edge_weights = weights == 0 ? GraphEdgeWeights::Uniform : GraphEdgeWeights::InverseDistance;
  return make_vgl_model(std::get<TriangleMesh>(mesh), o);
}

}  // namespace

Result<std::unique_ptr<Model>> make_vgl_model(const TriangleMesh& mesh, const VglOptions& options) {
  if (!(options.spacing > 0) || !std::isfinite(options.spacing)) {
    return invalid_argument("lattice_spacing must be finite and > 0 (got " +
                            std::to_string(options.spacing) + ")");
  }
  if (!(options.graph_weight > 0) || !std::isfinite(options.graph_weight)) {
    return invalid_argument("graph_weight must be finite and > 0 (got " +
                            std::to_string(options.graph_weight) + ")");
  }
  if (options.iterations < 1) {
    return invalid_argument("iterations must be >= 1 (got " + std::to_string(options.iterations) +
                            ")");
  }
  if (!(options.tolerance >= 0)) {
    return invalid_argument("tolerance must be >= 0 (got " + std::to_string(options.tolerance) +
                            ")");
  }
  const auto start = Clock::now();
  auto d = std::make_shared<VglData>();
  d->options = options;
  d->n = mesh.vertex_count();
  DEFORM_ASSIGN_OR_RETURN(const Eigen::SparseMatrix<double> Ls, cotan_laplacian(mesh));
  const double diagonal = bounding_box(mesh.V).diagonal();
  d->diagonal = diagonal;
  InnerGraphOptions g;
  g.spacing = options.spacing * diagonal;
  g.offset = options.shell_offset;
  g.weights = options.edge_weights;
  const auto t_graph = Clock::now();
  DEFORM_ASSIGN_OR_RETURN(d->graph, volumetric_graph(mesh, g));
  const double graph_ms = ms_since(t_graph);
  d->N = static_cast<int>(d->graph.P.rows());
  const int n = d->n, N = d->N;

  const Eigen::SparseMatrix<double> Lg = graph_laplacian(d->graph);
  const double ds = mean_diagonal_of_normal(Ls, n), dg = mean_diagonal_of_normal(Lg, N);
  d->beta = dg > 0 ? options.graph_weight * ds / dg : 0.0;
  const double sb = std::sqrt(d->beta);
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(to_size(Ls.nonZeros() + Lg.nonZeros()));
  for (int j = 0; j < Ls.outerSize(); ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(Ls, j); it; ++it)
      t.emplace_back(static_cast<int>(it.row()), static_cast<int>(it.col()), it.value());
  for (int j = 0; j < Lg.outerSize(); ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(Lg, j); it; ++it)
      t.emplace_back(n + static_cast<int>(it.row()), static_cast<int>(it.col()), sb * it.value());
  d->M.resize(n + N, N);
  d->M.setFromTriplets(t.begin(), t.end());
  d->Mrows = d->M;
  d->Delta = d->M * d->graph.P;
  d->rest_energy = d->Delta.squaredNorm();
  d->A = Eigen::SparseMatrix<double>(d->M.transpose()) * d->M;
  d->A.makeCompressed();
  d->components = connected_components(n, mesh.F);
  d->figures = {
      {"graph_points", static_cast<double>(N)},
      {"surface_points", static_cast<double>(n)},
      {"shell_points", static_cast<double>(d->graph.shell)},
      {"lattice_points", static_cast<double>(d->graph.lattice)},
      {"inner_edges", static_cast<double>(d->graph.inner_edges())},
      {"lattice_spacing", g.spacing},
      {"graph_build_ms", graph_ms},
      {"model_ms", ms_since(start)},
  };
  return std::unique_ptr<Model>(new VglModel(std::move(d)));
}

MethodSpec vgl_method_spec() {
  MethodSpec m{
      "vgl",
      "Volumetric graph Laplacian (Zhou et al. 2005): the Laplacian energy of the surface and of "
      "a graph inside it (an inner shell and a lattice, joined to the surface), solved with the "
      "constraints; details rotate by local/global rotation fits warm-started across solves "
      "(rigid motions of the handles are exact); resists the volume loss and folds of surface "
      "Laplacian editing on large bends; closed surfaces only",
      true,
      true,
      false,
      {
          {"lattice_spacing",
           "double",
           "0.03",
           {},
           "spacing of the inner lattice and size of the shell's clusters, as a fraction of the "
           "bounding-box diagonal, 0.002 to 0.5 (smaller: more inner points)"},
          {"shell_offset",
           "double",
           "0.5",
           {},
           "inward offset of the inner shell, in lattice spacings, > 0 and <= 2"},
          {"edge_weights",
           "enum",
           "uniform",
           {"uniform", "inverse_distance"},
           "weights of the graph Laplacian's edges: 1, or spacing / edge length"},
          {"graph_weight",
           "double",
           "3",
           {},
           "weight of the graph term relative to the surface term (per row, after normalizing "
           "by the mean diagonals), > 0 and <= 1e6 (the inner points are determined by the "
           "graph term alone)"},
          {"iterations",
           "int",
           "1",
           {},
           "local/global iterations per solve (rotations are warm-started across solves, and "
           "refinement iterates on when the handles stop), 1 to 100000; SolveOptions."
           "max_iterations overrides"},
          {"tolerance",
           "double",
           "1e-4",
           {},
           "stop when |E_(k-1) - E_k| <= tolerance * E_(k-1); 0 disables; >= 0"},
          solver_option(),
          ordering_option(),
          threads_option(),
      }};
  m.prepare = prepare_vgl;
  m.peak_bytes_per_vertex = 3700;  // default lattice_spacing; the graph grows as its inverse cube
  m.free_components = true;
  m.mesh_requirements = {"closed"};
  return m;
}

}  // namespace deform
