#include "deform/lse.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "common/index.h"
#include "common/timing.h"
#include "deform/constraint_split.h"
#include "deform/solve_common.h"
#include "laplacian/adjacency.h"
#include "laplacian/cotan_laplacian.h"
#include "laplacian/mesh_checks.h"
#include "laplacian/uniform_laplacian.h"
#include "linalg/huge_pages.h"
#include "linalg/ordering.h"
#include "linalg/worker_pool.h"
#include "mesh/components.h"

namespace deform {
namespace {

const std::string kMethodName = "lse";

// Below this ratio of the smallest to the largest spread, a point set counts as collinear: for
// the rest 1-ring fits (pseudo-inverse of K_i) and for the constraint check.
constexpr double kCollinear = 1e-12;

// Everything that depends on the mesh only; shared (immutably) by the Model and its Deformers.
struct LseData {
  LseOptions options;
  int n = 0;
  Eigen::MatrixX3d V;  // rest positions (the constraint check)
  // Closed 1-rings: ring[ring_ptr[i] .. ring_ptr[i+1]) = {i} and its neighbours, sorted; entry p
  // holds the block M_{i, ring[p]} in Mb[9p .. 9p+9) (row-major).
  std::vector<int> ring_ptr;
  LargeVector<int> ring;
  LargeVector<double> Mb;
  // A = M^T M, lower block triangle in compressed block columns: column j holds the block rows
  // a_row[a_ptr[j] .. a_ptr[j+1]) (sorted ascending, the first is j itself), the block A_kj of
  // entry q in Ab[9q .. 9q+9) (row-major). The 2-ring pattern.
  std::vector<int> a_ptr;
  LargeVector<int> a_row;
  LargeVector<double> Ab;
  double delta_norm2 = 0;
  std::vector<int> elimination;  // fill-reducing vertex order of the 2-ring graph (may be empty)
  Components components;

  std::size_t memory_bytes() const {
    auto bytes = [](const auto& v) { return v.capacity() * sizeof(v[0]); };
    return sizeof(*this) + to_size(V.size()) * sizeof(double) + bytes(ring_ptr) + bytes(ring) +
           bytes(Mb) + bytes(a_ptr) + bytes(a_row) + bytes(Ab) + bytes(elimination) +
           bytes(components.label);
  }
};

// Entry p's 3x3 block (row-major) in an array of blocks: the 9 values from 9 p.
template <class Blocks>
auto block_at(Blocks& blocks, Eigen::Index p) {
  return blocks.data() + 9 * p;
}

// Is the point set (rows of V listed in ids) collinear, or a single point?
bool collinear(const Eigen::MatrixX3d& V, const std::vector<int>& ids) {
  if (ids.size() < 3) return true;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (int v : ids) c += V.row(v).transpose();
  c /= static_cast<double>(ids.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (int v : ids) {
    const Eigen::Vector3d q = V.row(v).transpose() - c;
    C += q * q.transpose();
  }
  const Eigen::Vector3d ev =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(C, Eigen::EigenvaluesOnly)
          .eigenvalues();  // ascending
  return !(ev[1] > kCollinear * ev[2]);
}

// [v]_x, the cross-product matrix: [v]_x w = v x w.
Eigen::Matrix3d cross_matrix(const Eigen::Vector3d& v) {
  Eigen::Matrix3d X;
  X << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return X;
}

// Closed 1-rings from the adjacency: each vertex's sorted neighbours with the vertex itself put
// in its sorted place, so that ring i holds the columns of M's block row i in order.
void build_closed_rings(int n, const VertexAdjacency& adjacency, LseData& d) {
  d.ring_ptr.assign(to_size(n) + 1, 0);
  for (int i = 0; i < n; ++i) d.ring_ptr[i + 1] = d.ring_ptr[i] + adjacency.degree(i) + 1;
  const std::size_t entries = to_size(d.ring_ptr[n]);
  d.ring.resize(entries);
  for (int i = 0; i < n; ++i) {
    int out = d.ring_ptr[i];
    bool placed = false;
    for (int p = adjacency.offsets[i]; p < adjacency.offsets[i + 1]; ++p) {
      const int j = adjacency.neighbors[p];
      if (!placed && j > i) d.ring[out++] = i, placed = true;
      d.ring[out++] = j;
    }
    if (!placed) d.ring[out++] = i;
  }
}

// K_i^+, the (pseudo-)inverse of the rest ring's fit matrix K = s2 I - C: the inverse where the
// ring spans a plane or more, the least-norm one where it is collinear (the rotation about its
// line is undetermined), zero for a ring that is a single point (s2 = 0).
Eigen::Matrix3d ring_fit_inverse(const Eigen::Matrix3d& C, double s2) {
  const Eigen::Matrix3d K = s2 * Eigen::Matrix3d::Identity() - C;
  Eigen::Matrix3d Kinv = Eigen::Matrix3d::Zero();
  if (!(s2 > 0)) return Kinv;
  if (K.determinant() > kCollinear * s2 * s2 * s2) return K.inverse();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(K);
  for (int k = 0; k < 3; ++k) {
    const double lambda = es.eigenvalues()[k];
    if (lambda > kCollinear * s2)
      Kinv += es.eigenvectors().col(k) * es.eigenvectors().col(k).transpose() / lambda;
  }
  return Kinv;
}

// The blocks M_ij = L_ij I - delta_i q_j^T / sum |q|^2 + [delta_i]_x K_i^+ [q_j]_x of every
// ring, where q_j is ring i's rest vertex j about the ring's centroid: M x is the Laplacian of x
// minus the best similarity transform of the rest Laplacian, linearized (LSE's energy).
void build_ring_blocks(const Eigen::MatrixX3d& V,
                       const Eigen::SparseMatrix<double, Eigen::RowMajor>& Lr,
                       const Eigen::MatrixX3d& delta, LseData& d) {
  d.Mb.resize(9 * d.ring.size());
  for (int i = 0; i < d.n; ++i) {
    const int begin = d.ring_ptr[i];
    const int end = d.ring_ptr[i + 1];
    const int m = end - begin;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int p = begin; p < end; ++p) c += V.row(d.ring[p]).transpose();
    c /= m;
    double s2 = 0;
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (int p = begin; p < end; ++p) {
      const Eigen::Vector3d q = V.row(d.ring[p]).transpose() - c;
      s2 += q.squaredNorm();
      C += q * q.transpose();
    }
    const Eigen::Matrix3d Kinv = ring_fit_inverse(C, s2);
    const Eigen::Vector3d di = delta.row(i).transpose();
    const Eigen::Matrix3d DK = cross_matrix(di) * Kinv;
    Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(Lr, i);
    for (int p = begin; p < end; ++p) {
      const int j = d.ring[p];
      while (it && it.col() < j) ++it;
      const double lij = (it && it.col() == j) ? it.value() : 0.0;
      const Eigen::Vector3d q = V.row(j).transpose() - c;
      Eigen::Matrix3d B = lij * Eigen::Matrix3d::Identity();
      if (s2 > 0) B += -di * q.transpose() / s2 + DK * cross_matrix(q);
      for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k) block_at(d.Mb, p)[3 * r + k] = B(r, k);
    }
  }
}

// Pattern of A = M^T M's lower block triangle: column j has the rows k >= j that share a ring
// with j. Two passes over the rings: one counts each column's rows, one lists and sorts them.
void build_two_ring_pattern(LseData& d) {
  const int n = d.n;
  std::vector<int> mark(to_size(n), -1);
  d.a_ptr.assign(to_size(n) + 1, 0);
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) {
      for (int j = 0; j < n; ++j) d.a_ptr[j + 1] += d.a_ptr[j];
      d.a_row.resize(to_size(d.a_ptr[n]));
      std::fill(mark.begin(), mark.end(), -1);
    }
    for (int j = 0; j < n; ++j) {
      int count = 0;
      const int start = pass == 1 ? d.a_ptr[j] : 0;
      for (int q = d.ring_ptr[j]; q < d.ring_ptr[j + 1]; ++q) {
        const int i = d.ring[q];
        for (int p = d.ring_ptr[i]; p < d.ring_ptr[i + 1]; ++p) {
          const int k = d.ring[p];
          if (k < j || mark[k] == j) continue;
          mark[k] = j;
          if (pass == 1) d.a_row[start + count] = k;
          ++count;
        }
      }
      if (pass == 0) {
        d.a_ptr[j + 1] = count;
      } else {
        std::sort(d.a_row.begin() + start, d.a_row.begin() + start + count);
      }
    }
  }
}

// The 2-ring graph as the ordering wants it: both directions, neighbours sorted, no diagonal
// (A's lower pattern without its diagonal entries, mirrored).
VertexAdjacency two_ring_graph(const LseData& d) {
  const int n = d.n;
  VertexAdjacency two_ring;
  two_ring.offsets.assign(to_size(n) + 1, 0);
  for (int j = 0; j < n; ++j) {
    for (int q = d.a_ptr[j] + 1; q < d.a_ptr[j + 1]; ++q) {
      ++two_ring.offsets[j + 1];
      ++two_ring.offsets[d.a_row[q] + 1];
    }
  }
  for (int j = 0; j < n; ++j) two_ring.offsets[j + 1] += two_ring.offsets[j];
  two_ring.neighbors.resize(to_size(two_ring.offsets[n]));
  std::vector<int> fill(two_ring.offsets.begin(), two_ring.offsets.end() - 1);
  for (int j = 0; j < n; ++j) {
    for (int q = d.a_ptr[j] + 1; q < d.a_ptr[j + 1]; ++q) {
      const int k = d.a_row[q];
      two_ring.neighbors[fill[j]++] = k;
      two_ring.neighbors[fill[k]++] = j;
    }
  }
  return two_ring;
}

// Values: A_kj = sum over the rings i containing j and k of M_ik^T M_ij.
void sum_normal_blocks(LseData& d) {
  d.Ab.resize(9 * d.a_row.size());
  std::vector<int> pos(to_size(d.n), -1);
  for (int j = 0; j < d.n; ++j) {
    const int a0 = d.a_ptr[j], a1 = d.a_ptr[j + 1];
    for (int q = a0; q < a1; ++q) pos[d.a_row[q]] = q;
    for (int q = d.ring_ptr[j]; q < d.ring_ptr[j + 1]; ++q) {
      const int i = d.ring[q];
      const int begin = d.ring_ptr[i];
      const int end = d.ring_ptr[i + 1];
      // The entry of j in ring i (rings are sorted and symmetric).
      const int pij = static_cast<int>(
          std::lower_bound(d.ring.begin() + begin, d.ring.begin() + end, j) - d.ring.begin());
      const double* Mij = block_at(d.Mb, pij);
      for (int p = begin; p < end; ++p) {
        const int k = d.ring[p];
        if (k < j) continue;
        const double* Mik = block_at(d.Mb, p);
        double* Akj = block_at(d.Ab, pos[k]);
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b)
            Akj[3 * a + b] += Mik[a] * Mij[b] + Mik[3 + a] * Mij[3 + b] + Mik[6 + a] * Mij[6 + b];
      }
    }
  }
}

// Everything LSE needs from the mesh: the Laplacian and its rest coordinates delta, the rings'
// blocks of M, the pattern and values of A = M^T M, its fill-reducing order, the components.
Result<std::shared_ptr<LseData>> precompute(const TriangleMesh& mesh, const LseOptions& options) {
  auto d = std::make_shared<LseData>();
  d->options = options;
  d->n = mesh.vertex_count();
  const int n = d->n;
  Eigen::SparseMatrix<double> L;
  if (options.weights == LaplacianWeights::Cotan) {
    DEFORM_ASSIGN_OR_RETURN(L, cotan_laplacian(mesh));  // checks ids, finiteness, degeneracy
  } else {
    DEFORM_RETURN_IF_ERROR(check_triangles(mesh.V, mesh.F));
  }
  const VertexAdjacency adjacency = vertex_adjacency(n, mesh.F);
  if (options.weights == LaplacianWeights::Uniform) L = umbrella_operator(adjacency);
  const Eigen::SparseMatrix<double, Eigen::RowMajor> Lr = L;
  d->V = mesh.V;
  const Eigen::MatrixX3d delta = L * mesh.V;
  d->delta_norm2 = delta.squaredNorm();

  build_closed_rings(n, adjacency, *d);
  build_ring_blocks(mesh.V, Lr, delta, *d);
  build_two_ring_pattern(*d);
  // The fill-reducing order of the 2-ring graph, on a second thread (PendingOrder) while the
  // values of A are summed.
  PendingOrder elimination;
  if (options.solver.backend != CholeskyBackend::Eigen && n > 0) {
    elimination.start(std::make_shared<const VertexAdjacency>(two_ring_graph(*d)),
                      options.solver.ordering, options.solver.threads == 1);
  }
  sum_normal_blocks(*d);
  d->components = connected_components(n, mesh.F);
  DEFORM_ASSIGN_OR_RETURN(d->elimination, elimination.take());
  return d;
}

// ---------------------------------------------------------------------------------------------

// A_uc in compressed block rows: unconstrained slot r couples to the constrained rows (target
// rows) col[ptr[r] .. ptr[r+1]) with the 3x3 blocks val[9k .. 9k+9) (row-major).
struct BlockCoupling {
  std::vector<int> ptr, col;
  std::vector<double> val;
  std::size_t memory_bytes() const {
    return (ptr.capacity() + col.capacity()) * sizeof(int) + val.capacity() * sizeof(double);
  }
};

class LseState final : public SolveState {
 public:
  const void* owner = nullptr;
  Eigen::MatrixX3d B;  // 3 #unconstrained x 3: the right-hand side in column 0, then solution
  CholeskyWorkspace workspace;
  StatePool pool;  // for the two-way triangular solves

  WorkerPool* threads(int requested, WorkerPool* lent = nullptr) {
    return pool.get(requested, true, lent);
  }
};

class LseDeformer final : public Deformer {
 public:
  LseDeformer(std::shared_ptr<const LseData> data, ConstraintSplit split, BlockCoupling coupling,
              SparseCholesky solver)
      : data_(std::move(data)),
        split_(std::move(split)),
        coupling_(std::move(coupling)),
        solver_(std::move(solver)) {}

  const std::vector<int>& constrained() const override { return split_.constrained; }
  int vertex_count() const override { return data_->n; }
  bool iterative() const override { return false; }
  std::unique_ptr<SolveState> make_state() const override {
    auto s = std::make_unique<LseState>();
    s->owner = this;
    s->B.setZero(solver_.rows(), 3);
    s->workspace = solver_.make_workspace();
    return s;
  }
  std::size_t memory_bytes() const override {
    return sizeof(*this) + data_->memory_bytes() + split_.memory_bytes() +
           coupling_.memory_bytes() + solver_.memory_bytes();
  }

  Result<SolveReport> solve(const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                            const SolveOptions& options, SolveState& state) const override {
    const auto start = Clock::now();
    const LseData& d = *data_;
    auto* st = detail::own_state<LseState>(state, this);
    if (!st) return detail::foreign_state();
    DEFORM_RETURN_IF_ERROR(check_solve_inputs(targets, X));
    const Eigen::Index nc = static_cast<Eigen::Index>(split_.constrained.size());
    // b_u = -A_uc t, in column 0 (the other two columns stay zero, and so do their solutions).
    Eigen::MatrixX3d& B = st->B;
    B.setZero();
    const int nu = static_cast<int>(split_.unconstrained.size());
    for (int r = 0; r < nu; ++r) {
      double b[3] = {0, 0, 0};
      for (int k = coupling_.ptr[r]; k < coupling_.ptr[r + 1]; ++k) {
        const double* A = block_at(coupling_.val, k);
        const Eigen::Index c = coupling_.col[k];
        const double t0 = targets(c, 0), t1 = targets(c, 1), t2 = targets(c, 2);
        for (int a = 0; a < 3; ++a) b[a] -= A[3 * a] * t0 + A[3 * a + 1] * t1 + A[3 * a + 2] * t2;
      }
      for (int a = 0; a < 3; ++a) B(3 * r + a, 0) = b[a];
    }
    const auto t0 = Clock::now();
    DEFORM_RETURN_IF_ERROR(
        solver_.solve(B, B, st->workspace, st->threads(options.threads, options.pool)));
    const double global_ms = ms_since(t0);
    for (int r = 0; r < nu; ++r)
      for (int a = 0; a < 3; ++a) X(split_.unconstrained[r], a) = B(3 * r + a, 0);
    for (Eigen::Index k = 0; k < nc; ++k) X.row(split_.constrained[k]) = targets.row(k);
    if (!X.allFinite()) return numerical_failure("the LSE solution is not finite");
    // E = ||M x||^2, ring by ring.
    double e = 0;
    for (int i = 0; i < d.n; ++i) {
      double r[3] = {0, 0, 0};
      for (int p = d.ring_ptr[i]; p < d.ring_ptr[i + 1]; ++p) {
        const double* Mij = block_at(d.Mb, p);
        const Eigen::Index j = d.ring[p];
        const double x0 = X(j, 0), x1 = X(j, 1), x2 = X(j, 2);
        for (int a = 0; a < 3; ++a)
          r[a] += Mij[3 * a] * x0 + Mij[3 * a + 1] * x1 + Mij[3 * a + 2] * x2;
      }
      e += r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    }
    return detail::direct_report(global_ms, e, d.delta_norm2, start);
  }

 private:
  std::shared_ptr<const LseData> data_;
  ConstraintSplit split_;
  BlockCoupling coupling_;
  SparseCholesky solver_;
};

class LseModel final : public Model {
 public:
  explicit LseModel(std::shared_ptr<const LseData> data) : data_(std::move(data)) {}
  const std::string& method() const override { return kMethodName; }
  int vertex_count() const override { return data_->n; }
  std::size_t memory_bytes() const override { return sizeof(*this) + data_->memory_bytes(); }

  Result<std::unique_ptr<Deformer>> factorize(const std::vector<int>& constrained) const override {
    const LseData& d = *data_;
    DEFORM_RETURN_IF_ERROR(check_constraints(d.components, constrained));
    DEFORM_RETURN_IF_ERROR(check_similarity_pinned(constrained));
    ConstraintSplit split = split_constraints(d.n, constrained);
    const int nu = static_cast<int>(split.unconstrained.size());
    const auto slot = [&split](int v) { return split.slot[v]; };

    // A_uu's lower triangle in scalar compressed columns (unknown 3 r + a is coordinate a of
    // unconstrained slot r; slots follow vertex ids, so A's lower block triangle maps to the
    // lower triangle), and A_uc in block rows.
    LargeVector<int> cp(3 * to_size(nu) + 1, 0);
    BlockCoupling coupling;
    coupling.ptr.assign(to_size(nu) + 1, 0);
    for (int j = 0; j < d.n; ++j) {
      const int sj = slot(j);
      int lower = 0;
      for (int q = d.a_ptr[j] + 1; q < d.a_ptr[j + 1]; ++q) {
        const int sk = slot(d.a_row[q]);
        if (sj >= 0 && sk >= 0) ++lower;
        if (sj >= 0 && sk < 0) ++coupling.ptr[sj + 1];
        if (sj < 0 && sk >= 0) ++coupling.ptr[sk + 1];
      }
      if (sj >= 0)
        for (int a = 0; a < 3; ++a)
          cp[3 * sj + a + 1] = (3 - a) + 3 * lower;  // 3 nu + 1 fits an int (CscView)
    }
    for (std::size_t c = 0; c + 1 < cp.size(); ++c) cp[c + 1] += cp[c];
    for (int r = 0; r < nu; ++r) coupling.ptr[r + 1] += coupling.ptr[r];
    LargeVector<int> ci(to_size(cp.back()));
    LargeVector<double> cx(ci.size());
    coupling.col.resize(to_size(coupling.ptr.back()));
    coupling.val.resize(9 * coupling.col.size());
    std::vector<int> cfill(coupling.ptr.begin(), coupling.ptr.end() - 1);
    auto couple = [&](int r, int target_row, const double* block, bool transpose) {
      const int k = cfill[r]++;
      coupling.col[k] = target_row;
      double* out = block_at(coupling.val, k);
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b)
          out[3 * a + b] = transpose ? block[3 * b + a] : block[3 * a + b];
    };
    for (int j = 0; j < d.n; ++j) {
      const int sj = slot(j);
      const int a0 = d.a_ptr[j], a1 = d.a_ptr[j + 1];
      if (sj < 0) {  // constrained column: its unconstrained rows couple to it
        for (int q = a0 + 1; q < a1; ++q) {
          const int sk = slot(d.a_row[q]);
          if (sk >= 0) couple(sk, -1 - sj, block_at(d.Ab, q), false);
        }
        continue;
      }
      int out[3];
      for (int a = 0; a < 3; ++a) out[a] = cp[3 * sj + a];
      const double* D = block_at(d.Ab, a0);  // the diagonal block
      for (int a = 0; a < 3; ++a) {
        for (int b = a; b < 3; ++b) {
          ci[out[a]] = 3 * sj + b;
          cx[out[a]++] = D[3 * b + a];
        }
      }
      for (int q = a0 + 1; q < a1; ++q) {
        const double* Akj = block_at(d.Ab, q);
        const int sk = slot(d.a_row[q]);
        if (sk < 0) {  // A_jk = A_kj^T couples unconstrained j to constrained k
          couple(sj, -1 - sk, Akj, true);
          continue;
        }
        for (int a = 0; a < 3; ++a) {
          for (int b = 0; b < 3; ++b) {
            ci[out[a]] = 3 * sk + b;
            cx[out[a]++] = Akj[3 * b + a];
          }
        }
      }
    }
    // The mesh's order restricted to the unconstrained vertices, 3 unknowns per vertex.
    std::vector<int> order;
    if (!d.elimination.empty()) {
      order.reserve(3 * to_size(nu));
      for (int v : d.elimination) {
        const int s = slot(v);
        if (s >= 0) order.insert(order.end(), {3 * s, 3 * s + 1, 3 * s + 2});
      }
    }
    const CscView view{3 * nu, cp.data(), ci.data(), cx.data()};
    DEFORM_ASSIGN_OR_RETURN(
        SparseCholesky solver,
        SparseCholesky::factorize(view, d.options.solver, order.empty() ? nullptr : &order));
    return std::unique_ptr<Deformer>(
        new LseDeformer(data_, std::move(split), std::move(coupling), std::move(solver)));
  }

 private:
  // Every component needs 3 non-collinear constrained vertices (lse.h).
  Status check_similarity_pinned(const std::vector<int>& constrained) const {
    const LseData& d = *data_;
    std::vector<std::vector<int>> by_component(to_size(d.components.count));
    for (int v : constrained) by_component[d.components.label[v]].push_back(v);
    for (int c = 0; c < d.components.count; ++c) {
      const std::vector<int>& ids = by_component[c];
      if (!collinear(d.V, ids)) continue;
      int first = -1, size = 0;
      for (int v = 0; v < d.n; ++v) {
        if (d.components.label[v] != c) continue;
        if (first < 0) first = v;
        ++size;
      }
      if (static_cast<int>(ids.size()) == size) continue;  // nothing left to solve for
      return invalid_argument(
          "connected component " + std::to_string(c) + " (" + std::to_string(size) +
          (size == 1 ? " vertex" : " vertices") + ", starting at vertex " + std::to_string(first) +
          ") has " + std::to_string(ids.size()) +
          (ids.size() == 1 ? " constrained vertex" : " constrained vertices") +
          (ids.size() >= 2 ? ", all on one line" : "") +
          ": Laplacian surface editing leaves a rotation (or scaling) of it undetermined; "
          "constrain at least 3 non-collinear vertices of every component");
    }
    return Status::ok();
  }

  std::shared_ptr<const LseData> data_;
};

}  // namespace

Result<std::unique_ptr<Model>> make_lse_model(const TriangleMesh& mesh, const LseOptions& options) {
  DEFORM_ASSIGN_OR_RETURN(std::shared_ptr<LseData> data, precompute(mesh, options));
  return std::unique_ptr<Model>(new LseModel(std::move(data)));
}

}  // namespace deform
