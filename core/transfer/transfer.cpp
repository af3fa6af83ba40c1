#include "transfer/transfer.h"

#include <Eigen/LU>
#include <Eigen/SparseCore>
#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <tuple>
#include <variant>

#include "common/index.h"
#include "common/timing.h"
#include "deform/constraint_split.h"
#include "deform/method_options.h"
#include "deform/rotation_fit.h"
#include "deform/solve_common.h"
#include "laplacian/mesh_checks.h"
#include "mesh/components.h"
#include "mesh/triangle_shape.h"
#include "transfer/triangle_frames.h"

namespace deform {
namespace {

const std::string kMethodName = "transfer";

// The anti-inversion (TransferDeformer::solve): at most this many corrective solves per pose,
// each over the folded triangles and the triangles within kCorrectionRings rings of them (rings
// of triangles sharing a vertex). Two rings give the local step enough unfolded neighbours to
// take its rotation from; with one, a fold can move to a neighbour and need more rounds.
constexpr int kMaxCorrections = 4;
constexpr int kCorrectionRings = 2;
// A folded target triangle whose gradient differs from its sources' mean by less than this
// (relative to 1 + the mean's norm; exact fits are within rounding of it) copies their fold.
constexpr double kExactFit = 1e-6;

// Per vertex v of n, the triangles of `tris` at v: list[first[v] .. first[v + 1]).
void vertex_triangles(const std::vector<std::array<int, 3>>& tris, int n, std::vector<int>& first,
                      std::vector<int>& list) {
  first.assign(to_size(n) + 1, 0);
  for (const auto& f : tris)
    for (int v : f) ++first[to_size(v) + 1];
  for (int v = 0; v < n; ++v) first[to_size(v) + 1] += first[to_size(v)];
  list.resize(3 * tris.size());
  std::vector<int> fill(first.begin(), first.end() - 1);
  for (std::size_t i = 0; i < tris.size(); ++i)
    for (int v : tris[i]) list[to_size(fill[to_size(v)]++)] = static_cast<int>(i);
}

// The unit normal of triangle f of X (zero when it has no area).
Eigen::Vector3d unit_normal(const Eigen::MatrixX3d& X, const std::array<int, 3>& f) {
  const Eigen::Vector3d a = X.row(f[0]).transpose();
  const Eigen::Vector3d n = (Eigen::Vector3d(X.row(f[1]).transpose()) - a)
                                .cross(Eigen::Vector3d(X.row(f[2]).transpose()) - a);
  const double len = n.norm();
  return len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
}

// The unit normals at X of triangles `f` (zero for one without area), and per vertex the sum of
// those of the triangles at it (both contiguous: this runs after every solve).
void normals_at_vertices(const Eigen::MatrixX3d& X, const std::vector<std::array<int, 3>>& f,
                         std::vector<Eigen::Vector3d>& normal,
                         std::vector<Eigen::Vector3d>& vertex_sum) {
  normal.resize(f.size());
  vertex_sum.assign(to_size(X.rows()), Eigen::Vector3d::Zero());
  for (std::size_t i = 0; i < f.size(); ++i) {
    const Eigen::Vector3d n = unit_normal(X, f[i]);
    normal[i] = n;
    for (int v : f[i]) vertex_sum[to_size(v)] += n;
  }
}

// How triangle i agrees with the triangles around it (sharing a vertex; one sharing an edge
// counts twice): its unit normal dotted with the sum of theirs, from normals_at_vertices.
inline double agreement(const std::array<int, 3>& f, std::size_t i,
                        const std::vector<Eigen::Vector3d>& normal,
                        const std::vector<Eigen::Vector3d>& vertex_sum) {
  const Eigen::Vector3d around = vertex_sum[to_size(f[0])] + vertex_sum[to_size(f[1])] +
                                 vertex_sum[to_size(f[2])] - 3 * normal[i];
  return normal[i].dot(around);
}

// A source triangle that some pair uses: its corners and the inverse of its rest frame.
struct SourceTriangle {
  std::array<int, 3> f;
  Eigen::Matrix3d Vinv;
};

// A target triangle that some pair covers.
//   G  its gradient operator (rows: corners 1..3 and the normal vertex)
//   E  the reduced operator after eliminating the normal vertex: E = G_top - c g4^T,
//      c_j = (g_j . g4) / |g4|^2; the triangle adds k E E^T to K and E Sigma^T to b
//   c, g4s = g4 / |g4|^2: the optimal normal vertex y4 = g4s (Sigma / k)^T - sum_j c_j y_j
struct TargetTriangle {
  std::array<int, 3> f;
  Eigen::Matrix<double, 4, 3> G;
  Eigen::Matrix3d E;
  Eigen::Vector3d c;
  Eigen::RowVector3d g4s;
  int first = 0, end = 0;  // its source triangles: pair_source[first .. end)
};

struct TransferData {
  TransferOptions options;
  int n = 0;              // target vertices
  int source_n = 0;       // source vertices
  Eigen::MatrixX3d rest;  // target rest positions
  Eigen::RowVector3d source_mean = Eigen::RowVector3d::Zero();
  std::vector<SourceTriangle> sources;  // the source triangles in some pair
  std::vector<TargetTriangle> targets;  // the covered target triangles
  std::vector<int> pair_source;         // per pair, by target triangle: an index into sources
  // Per covered target triangle, compact for the passes after every solve: its corners, and
  // whether at rest its normal agrees with those around it (agreement() > 0; find_folded).
  std::vector<std::array<int, 3>> corners;
  std::vector<char> rest_smooth;
  std::vector<int> at_first, at;  // per target vertex v: the covered triangles (indices
                                  // into targets) at v, at[at_first[v] .. at_first[v + 1])
  Eigen::SparseMatrix<double> K;  // #V x #V, full storage
  Components components;          // of the covered target triangles
  std::map<std::string, double> figures;

  std::size_t memory_bytes() const {
    return sizeof(*this) + to_size(rest.size()) * sizeof(double) +
           sources.capacity() * sizeof(SourceTriangle) +
           targets.capacity() * sizeof(TargetTriangle) + pair_source.capacity() * sizeof(int) +
           (at_first.capacity() + at.capacity() + 3 * corners.capacity()) * sizeof(int) +
           rest_smooth.capacity() + to_size(K.nonZeros()) * (sizeof(double) + sizeof(int)) +
           to_size(K.outerSize() + 1) * sizeof(int) + components.label.capacity() * sizeof(int);
  }
};

class TransferState final : public SolveState {
 public:
  const void* owner = nullptr;
  std::vector<Eigen::Matrix3d> S;  // per source triangle of the data
  Eigen::MatrixX3d b;              // #V x 3 right-hand side
  Eigen::MatrixX3d T;              // targets of every constrained vertex (handles and pins)
  Eigen::MatrixX3d B;              // unconstrained rows, then the solution
  CholeskyWorkspace ws;
  // The anti-inversion, per target triangle: its unit normal at the solution, the gradient b
  // holds for it while it is in the corrected region, whether it is, and its ring distance
  // from a folded triangle (-1 outside the current search).
  std::vector<Eigen::Vector3d> normal;
  std::vector<Eigen::Vector3d> vertex_normal;  // per target vertex: its triangles' normals' sum
  std::vector<Eigen::Matrix3d> held;
  std::vector<char> in_region;
  std::vector<int> depth;
  std::vector<int> folded, region, queue;  // lists of target triangles (indices into targets)
  std::vector<Eigen::Matrix3d> next;       // per region triangle: its new gradient
};

class TransferDeformer final : public Deformer {
 public:
  TransferDeformer(std::shared_ptr<const TransferData> data, std::vector<int> constrained,
                   ConstraintSplit split, std::vector<int> handle_row, std::vector<char> follows,
                   Coupling coupling, std::optional<SparseCholesky> solver)
      : data_(std::move(data)),
        constrained_(std::move(constrained)),
        split_(std::move(split)),
        handle_row_(std::move(handle_row)),
        follows_(std::move(follows)),
        coupling_(std::move(coupling)),
        solver_(std::move(solver)) {
    const TransferData& d = *data_;
    rest_centroid_ = Eigen::MatrixX3d::Zero(d.components.count, 3);
    size_.assign(to_size(d.components.count), 0);
    for (int v = 0; v < d.n; ++v) {
      const int c = d.components.label[to_size(v)];
      rest_centroid_.row(c) += d.rest.row(v);
      ++size_[to_size(c)];
    }
    for (int c = 0; c < d.components.count; ++c) rest_centroid_.row(c) /= size_[to_size(c)];
  }

  const std::vector<int>& constrained() const override { return constrained_; }
  int vertex_count() const override { return data_->n; }
  bool iterative() const override { return false; }
  std::unique_ptr<SolveState> make_state() const override {
    auto s = std::make_unique<TransferState>();
    s->owner = this;
    s->S.assign(data_->sources.size(), Eigen::Matrix3d::Zero());
    s->normal.assign(data_->targets.size(), Eigen::Vector3d::Zero());
    s->held.assign(data_->targets.size(), Eigen::Matrix3d::Zero());
    s->in_region.assign(data_->targets.size(), 0);
    s->depth.assign(data_->targets.size(), -1);
    s->b.setZero(data_->n, 3);
    s->T.setZero(to_index(split_.constrained.size()), 3);
    s->B.setZero(to_index(split_.unconstrained.size()), 3);
    if (solver_) s->ws = solver_->make_workspace();
    return s;
  }
  std::size_t memory_bytes() const override {
    return sizeof(*this) + data_->memory_bytes() + split_.memory_bytes() +
           coupling_.memory_bytes() + (solver_ ? solver_->memory_bytes() : 0) +
           (constrained_.capacity() + handle_row_.capacity()) * sizeof(int);
  }

  Result<SolveReport> solve(const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                            const SolveOptions& options, SolveState& state) const override {
    const auto start = Clock::now();
    const TransferData& d = *data_;
    auto* st = detail::own_state<TransferState>(state, this);
    if (!st) return detail::foreign_state();
    const Drive& drive = options.drive;
    if (drive.kind != Drive::Kind::Pose || !drive.pose)
      return invalid_argument(
          "transfer is driven by source poses: the solve needs a drive of "
          "kind pose (a whole source pose)");
    const Eigen::MatrixX3d& P = *drive.pose;
    if (P.rows() != d.source_n)
      return invalid_argument("the pose has " + std::to_string(P.rows()) +
                              " vertices; the source has " + std::to_string(d.source_n));
    for (Eigen::Index v = 0; v < P.rows(); ++v) {
      if (!P.row(v).allFinite())
        return invalid_argument("vertex " + std::to_string(v) + " of the pose is not finite");
    }
    DEFORM_RETURN_IF_ERROR(check_solve_inputs(targets, X));

    // The source's deformation gradients, and the right-hand side b = sum_t E_t Sigma_t^T.
    auto t0 = Clock::now();
    for (std::size_t s = 0; s < d.sources.size(); ++s) {
      const SourceTriangle& tri = d.sources[s];
      st->S[s] = triangle_frame(P.row(tri.f[0]), P.row(tri.f[1]), P.row(tri.f[2])) * tri.Vinv;
    }
    st->b.setZero();
    for (const TargetTriangle& t : d.targets) {
      Eigen::Matrix3d sigma = Eigen::Matrix3d::Zero();
      for (int p = t.first; p < t.end; ++p) sigma += st->S[to_size(d.pair_source[to_size(p)])];
      const Eigen::Matrix3d r = t.E * sigma.transpose();  // rows: corners
      for (int k = 0; k < 3; ++k) st->b.row(t.f[to_size(k)]) += r.row(k);
    }
    double local_ms = ms_since(t0);

    double global_ms = 0;
    DEFORM_RETURN_IF_ERROR(back_substitute(targets, P, X, *st, options, global_ms, local_ms));

    // Anti-inversion. The least-squares fit can turn a target triangle over where its sources'
    // gradients disagree with its neighbours' (a squashed source triangle whose gradient many
    // target triangles copy; a region the correspondence maps across a crease of the source).
    // While some target triangle is folded (find_folded), the triangles within
    // kCorrectionRings rings of the folded ones join a corrected region, each region triangle's
    // Sigma_t is replaced in b by k_t R_t, R_t the rotation closest to the sum of the current
    // gradients of the triangles around it (an ARAP-like local step: the region takes the
    // orientation of its surroundings and its rest shape), and the same factorization solves
    // again: only b changes, by a pass over the region. When nothing folds, nothing changes;
    // this covers every pose that some target pose reproduces exactly (the rest pose, rigid
    // motions and similarities, self-transfer: transfer.h): an exact fit folds a target
    // triangle only where it copies a fold of its sources, and find_folded keeps those.
    // Rotations rather than the sources' stretch: a squashed source gradient is what folds the
    // fit. The step is rotation-equivariant (fit_rotation(R M) = R fit_rotation(M)), so it
    // commutes with a rigid motion of the source.
    t0 = Clock::now();
    int solves = 1;
    find_folded(X, *st);
    for (int round = 0; round < kMaxCorrections && !st->folded.empty(); ++round) {
      correct_region(X, *st);
      local_ms += ms_since(t0);
      DEFORM_RETURN_IF_ERROR(back_substitute(targets, P, X, *st, options, global_ms, local_ms));
      ++solves;
      t0 = Clock::now();
      find_folded(X, *st);
    }
    for (int i : st->region) st->in_region[to_size(i)] = 0;
    st->region.clear();
    local_ms += ms_since(t0);

    // E at the solution, against the source's gradients (after corrections too): per target
    // triangle, the optimal normal vertex and Q_t, then
    // sum_s ||Q_t - S_s||^2 = k ||Q_t||^2 - 2 <Q_t, Sigma> + sum_s ||S_s||^2.
    t0 = Clock::now();
    double energy = 0;
    for (const TargetTriangle& t : d.targets) {
      Eigen::Matrix3d sigma = Eigen::Matrix3d::Zero();
      double s2 = 0;
      for (int p = t.first; p < t.end; ++p) {
        const Eigen::Matrix3d& S = st->S[to_size(d.pair_source[to_size(p)])];
        sigma += S;
        s2 += S.squaredNorm();
      }
      const double k = t.end - t.first;
      Eigen::Matrix<double, 4, 3> Y;
      for (int j = 0; j < 3; ++j) Y.row(j) = X.row(t.f[to_size(j)]);
      Y.row(3) = t.g4s * (sigma / k).transpose() - t.c.transpose() * Y.topRows<3>();
      const Eigen::Matrix3d Q = Y.transpose() * t.G;
      energy += k * Q.squaredNorm() - 2 * (Q.array() * sigma.array()).sum() + s2;
    }
    local_ms += ms_since(t0);
    if (!std::isfinite(energy)) return numerical_failure("the transfer energy is not finite");

    // Rounding can leave an exact fit's energy a little below zero.
    SolveReport report = detail::direct_report(global_ms, std::max(0.0, energy),
                                               static_cast<double>(d.pair_source.size()), start);
    report.local_ms = local_ms;
    report.iterations = solves;
    return report;
  }

 private:
  // b into the unconstrained rows, one back-substitution with the handles' targets and the pins'
  // rest positions, then the translation of the components without handles.
  Status back_substitute(const Eigen::MatrixX3d& targets, const Eigen::MatrixX3d& P,
                         Eigen::MatrixX3d& X, TransferState& st, const SolveOptions& options,
                         double& global_ms, double& local_ms) const {
    const TransferData& d = *data_;
    auto t0 = Clock::now();
    for (std::size_t k = 0; k < split_.constrained.size(); ++k) {
      const int h = handle_row_[k];
      st.T.row(to_index(k)) = h >= 0 ? targets.row(h) : d.rest.row(split_.constrained[k]);
    }
    for (std::size_t r = 0; r < split_.unconstrained.size(); ++r)
      st.B.row(to_index(r)) = st.b.row(split_.unconstrained[r]);
    if (solver_) {
      coupling_.subtract_from(st.T, st.B);
      DEFORM_RETURN_IF_ERROR(solver_->solve(st.B, st.B, st.ws, options.pool));
    }
    for (std::size_t r = 0; r < split_.unconstrained.size(); ++r)
      X.row(split_.unconstrained[r]) = st.B.row(to_index(r));
    for (std::size_t k = 0; k < split_.constrained.size(); ++k)
      X.row(split_.constrained[k]) = st.T.row(to_index(k));
    global_ms += ms_since(t0);

    // Components without handles: their centroid moves by the source's mean displacement.
    t0 = Clock::now();
    if (std::find(follows_.begin(), follows_.end(), 1) != follows_.end()) {
      const Eigen::RowVector3d shift = P.colwise().mean() - d.source_mean;
      Eigen::MatrixX3d centroid = Eigen::MatrixX3d::Zero(d.components.count, 3);
      for (int v = 0; v < d.n; ++v) centroid.row(d.components.label[to_size(v)]) += X.row(v);
      for (int c = 0; c < d.components.count; ++c)
        centroid.row(c) = rest_centroid_.row(c) + shift - centroid.row(c) / size_[to_size(c)];
      for (int v = 0; v < d.n; ++v) {
        const int c = d.components.label[to_size(v)];
        if (follows_[to_size(c)]) X.row(v) += centroid.row(c);
      }
    }
    local_ms += ms_since(t0);
    if (!X.allFinite()) return numerical_failure("the transferred pose is not finite");
    return Status::ok();
  }

  // st.folded: the folded target triangles at X. A triangle is folded when its normal points
  // against those around it (agreement() < 0) while at rest it did not (rest_smooth), unless it
  // reproduces its sources' mean gradient to rounding: such a fold is the source's own, copied
  // (self-transfer of a pose with folds stays exact).
  void find_folded(const Eigen::MatrixX3d& X, TransferState& st) const {
    const TransferData& d = *data_;
    normals_at_vertices(X, d.corners, st.normal, st.vertex_normal);
    st.folded.clear();
    for (std::size_t i = 0; i < d.corners.size(); ++i) {
      if (!d.rest_smooth[i] || agreement(d.corners[i], i, st.normal, st.vertex_normal) >= 0)
        continue;
      const TargetTriangle& t = d.targets[i];
      Eigen::Matrix3d mean = Eigen::Matrix3d::Zero();
      for (int p = t.first; p < t.end; ++p) mean += st.S[to_size(d.pair_source[to_size(p)])];
      mean /= t.end - t.first;
      const Eigen::Matrix3d Q =
          triangle_frame(X.row(t.f[0]), X.row(t.f[1]), X.row(t.f[2])) * t.G.bottomRows<3>();
      if ((Q - mean).norm() > kExactFit * (1 + mean.norm()))
        st.folded.push_back(static_cast<int>(i));
    }
  }

  // One corrective round: the triangles within kCorrectionRings rings of the folded ones join
  // the region; every region triangle's rotation R_t is fitted to the sum of the current
  // gradients Q_j at X of the triangles around it (all fits from the same X), and b takes
  // k_t R_t in place of what it held for the triangle (its sources' sum Sigma_t on joining,
  // else the previous round's k_t R_t).
  void correct_region(const Eigen::MatrixX3d& X, TransferState& st) const {
    const TransferData& d = *data_;
    st.queue.assign(st.folded.begin(), st.folded.end());
    for (int i : st.queue) st.depth[to_size(i)] = 0;
    for (std::size_t q = 0; q < st.queue.size(); ++q) {
      const int i = st.queue[to_size(q)];
      const int next = st.depth[to_size(i)] + 1;
      if (next > kCorrectionRings) continue;
      for (int v : d.targets[to_size(i)].f)
        for (int a = d.at_first[to_size(v)]; a < d.at_first[to_size(v) + 1]; ++a) {
          const int j = d.at[to_size(a)];
          if (st.depth[to_size(j)] >= 0) continue;
          st.depth[to_size(j)] = next;
          st.queue.push_back(j);
        }
    }
    for (int i : st.queue) {
      st.depth[to_size(i)] = -1;
      if (st.in_region[to_size(i)]) continue;
      st.in_region[to_size(i)] = 1;
      st.region.push_back(i);
      // What b holds for it so far: its sources' sum.
      const TargetTriangle& t = d.targets[to_size(i)];
      Eigen::Matrix3d sigma = Eigen::Matrix3d::Zero();
      for (int p = t.first; p < t.end; ++p) sigma += st.S[to_size(d.pair_source[to_size(p)])];
      st.held[to_size(i)] = sigma;
    }
    // Q_j = V~_j V_j^-1; the last three rows of G are the rest frame's inverse.
    auto gradient = [&](int j) {
      const TargetTriangle& t = d.targets[to_size(j)];
      return Eigen::Matrix3d(triangle_frame(X.row(t.f[0]), X.row(t.f[1]), X.row(t.f[2])) *
                             t.G.bottomRows<3>());
    };
    st.next.resize(st.region.size());
    for (std::size_t r = 0; r < st.region.size(); ++r) {
      const int i = st.region[r];
      const TargetTriangle& t = d.targets[to_size(i)];
      Eigen::Matrix3d around = Eigen::Matrix3d::Zero();
      for (int v : t.f)
        for (int a = d.at_first[to_size(v)]; a < d.at_first[to_size(v) + 1]; ++a) {
          const int j = d.at[to_size(a)];
          if (j != i) around += gradient(j);
        }
      st.next[r] = (t.end - t.first) * fit_rotation(around);
    }
    for (std::size_t r = 0; r < st.region.size(); ++r) {
      const int i = st.region[r];
      const TargetTriangle& t = d.targets[to_size(i)];
      const Eigen::Matrix3d delta = t.E * (st.next[r] - st.held[to_size(i)]).transpose();
      for (int k = 0; k < 3; ++k) st.b.row(t.f[to_size(k)]) += delta.row(k);
      st.held[to_size(i)] = st.next[r];
    }
  }

  std::shared_ptr<const TransferData> data_;
  std::vector<int> constrained_;  // the caller's handles
  ConstraintSplit split_;         // handles and internal pins
  std::vector<int> handle_row_;   // per constrained row of split_: its row in targets, or -1 (pin)
  std::vector<char> follows_;     // per component: no handle (pinned, then translated)
  Coupling coupling_;
  std::optional<SparseCholesky> solver_;  // none when every vertex is constrained or pinned
  Eigen::MatrixX3d rest_centroid_;        // per component
  std::vector<int> size_;                 // per component
};

class TransferModel final : public Model {
 public:
  explicit TransferModel(std::shared_ptr<const TransferData> data) : data_(std::move(data)) {}
  const std::string& method() const override { return kMethodName; }
  int vertex_count() const override { return data_->n; }
  std::size_t memory_bytes() const override { return sizeof(*this) + data_->memory_bytes(); }
  std::map<std::string, double> precompute_figures() const override { return data_->figures; }

  Result<std::unique_ptr<Deformer>> factorize(const std::vector<int>& constrained) const override {
    const TransferData& d = *data_;
    for (std::size_t k = 0; k < constrained.size(); ++k) {
      const int v = constrained[k];
      if (v < 0 || v >= d.n)
        return invalid_argument("constrained vertex " + std::to_string(v) +
                                " is out of range [0, " + std::to_string(d.n) + ")");
      if (k > 0 && v <= constrained[k - 1])
        return invalid_argument("constrained vertices must be sorted and unique (" +
                                std::to_string(constrained[k - 1]) + " then " + std::to_string(v) +
                                ")");
    }
    if (d.n > 0 && to_index(constrained.size()) == d.n)
      return invalid_argument("every vertex is constrained: nothing is left to transfer");
    // A component without a handle: its smallest vertex pinned (translated afterwards).
    std::vector<char> follows(to_size(d.components.count), 1);
    for (int v : constrained) follows[to_size(d.components.label[to_size(v)])] = 0;
    std::vector<char> pinned(follows);
    std::vector<int> all;
    std::vector<int> handle_row;
    std::size_t h = 0;
    for (int v = 0; v < d.n; ++v) {
      const int c = d.components.label[to_size(v)];
      const bool handle = h < constrained.size() && constrained[h] == v;
      if (handle) {
        all.push_back(v);
        handle_row.push_back(static_cast<int>(h++));
      } else if (pinned[to_size(c)]) {
        all.push_back(v);
        handle_row.push_back(-1);
        pinned[to_size(c)] = 0;
      }
    }
    ConstraintSplit split = split_constraints(d.n, all);
    Eigen::SparseMatrix<double> Auu;
    Coupling coupling;
    split_matrix(d.K, split, Auu, coupling);
    std::optional<SparseCholesky> solver;
    if (!split.unconstrained.empty()) {
      DEFORM_ASSIGN_OR_RETURN(SparseCholesky s, SparseCholesky::factorize(Auu, d.options.solver));
      solver.emplace(std::move(s));
    }
    return std::unique_ptr<Deformer>(new TransferDeformer(data_, constrained, std::move(split),
                                                          std::move(handle_row), std::move(follows),
                                                          std::move(coupling), std::move(solver)));
  }

 private:
  std::shared_ptr<const TransferData> data_;
};

Result<std::unique_ptr<Model>> prepare_transfer(const MethodSpec&, const OptionReader& r,
                                                const Mesh& mesh, const MethodOptions&,
                                                const ModelInputs& inputs) {
  const TriangleMesh* target = std::get_if<TriangleMesh>(&mesh);
  if (!target) return invalid_argument("method 'transfer' takes a triangle mesh as its target");
  if (!inputs.source_rest)
    return invalid_argument(
        "method 'transfer' needs the source's reference mesh: the "
        "auxiliary input 'source_rest'");
  const TriangleMesh& source = *inputs.source_rest;
  TransferOptions o;
  DEFORM_ASSIGN_OR_RETURN(o.solver, read_solver(r));
  CorrespondenceOptions co;
  co.solver = o.solver;
  DEFORM_ASSIGN_OR_RETURN(const int mode, r.get_enum("correspondence"));
  DEFORM_ASSIGN_OR_RETURN(co.smoothness_weight, r.get_double("smoothness_weight", 0, true, 1e12));
  DEFORM_ASSIGN_OR_RETURN(co.identity_weight, r.get_double("identity_weight", 0, false, 1e12));
  DEFORM_ASSIGN_OR_RETURN(co.closest_weight, r.get_double("closest_weight", 0, true, 1e12));
  DEFORM_ASSIGN_OR_RETURN(co.closest_steps, r.get_int("closest_steps", 0, 100));
  const bool identical = source.F.rows() == target->F.rows() && source.F == target->F;
  if (mode == 0 && identical) {
    DEFORM_ASSIGN_OR_RETURN(TriangleCorrespondence c, identical_correspondence(source, *target));
    return make_transfer_model(*target, source, std::move(c), o);
  }
  if (!inputs.markers || inputs.markers->empty())
    return invalid_argument(
        std::string("method 'transfer' needs markers, pairs (target vertex, source vertex), ") +
        (identical ? "with correspondence=markers"
                   : "when the source and the target have different triangles"));
  DEFORM_ASSIGN_OR_RETURN(TriangleCorrespondence c,
                          marker_correspondence(source, *target, *inputs.markers, co));
  return make_transfer_model(*target, source, std::move(c), o);
}

}  // namespace

Result<std::unique_ptr<Model>> make_transfer_model(const TriangleMesh& target,
                                                   const TriangleMesh& source_rest,
                                                   TriangleCorrespondence correspondence,
                                                   const TransferOptions& options) {
  DEFORM_RETURN_IF_ERROR(check_triangles(target.V, target.F).with_context("target"));
  DEFORM_RETURN_IF_ERROR(check_triangles(source_rest.V, source_rest.F).with_context("source"));
  auto& pairs = correspondence.pairs;
  if (pairs.empty()) return invalid_argument("the triangle correspondence has no pairs");
  auto d = std::make_shared<TransferData>();
  d->options = options;
  d->n = target.vertex_count();
  d->source_n = source_rest.vertex_count();
  d->rest = target.V;
  d->source_mean = source_rest.V.colwise().mean();

  auto corners = [](const TriangleMesh& m, int f) {
    return std::array<Eigen::Vector3d, 3>{m.V.row(m.F(f, 0)).transpose(),
                                          m.V.row(m.F(f, 1)).transpose(),
                                          m.V.row(m.F(f, 2)).transpose()};
  };
  std::sort(pairs.begin(), pairs.end(), [](const auto& a, const auto& b) {
    return std::tie(a.second, a.first) < std::tie(b.second, b.first);
  });
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  std::vector<int> source_index(to_size(source_rest.face_count()), -1);
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const auto [s, t] = pairs[p];
    if (s < 0 || s >= source_rest.face_count() || t < 0 || t >= target.face_count())
      return invalid_argument("pair " + std::to_string(p) + " (" + std::to_string(s) + ", " +
                              std::to_string(t) + ") names a triangle out of range");
    const auto cs = corners(source_rest, s);
    if (weightless_triangle(cs[0], cs[1], cs[2]))
      return invalid_argument("pair " + std::to_string(p) + ": source triangle " +
                              std::to_string(s) + " is weightless (no frame)");
    if (source_index[to_size(s)] < 0) {
      source_index[to_size(s)] = static_cast<int>(d->sources.size());
      SourceTriangle tri;
      for (int k = 0; k < 3; ++k) tri.f[to_size(k)] = source_rest.F(s, k);
      tri.Vinv = triangle_frame(cs[0], cs[1], cs[2]).inverse();
      d->sources.push_back(tri);
    }
    if (p == 0 || pairs[p - 1].second != t) {
      const auto ct = corners(target, t);
      if (weightless_triangle(ct[0], ct[1], ct[2]))
        return invalid_argument("pair " + std::to_string(p) + ": target triangle " +
                                std::to_string(t) + " is weightless (no frame)");
      TargetTriangle tri;
      for (int k = 0; k < 3; ++k) tri.f[to_size(k)] = target.F(t, k);
      tri.G = gradient_operator(triangle_frame(ct[0], ct[1], ct[2]));
      const Eigen::RowVector3d g4 = tri.G.row(3);
      const double g44 = g4.squaredNorm();
      for (int j = 0; j < 3; ++j) tri.c[j] = tri.G.row(j).dot(g4) / g44;
      tri.E = tri.G.topRows<3>() - tri.c * g4;
      tri.g4s = g4 / g44;
      tri.first = static_cast<int>(p);
      d->targets.push_back(tri);
    }
    d->targets.back().end = static_cast<int>(p) + 1;
    d->pair_source.push_back(source_index[to_size(s)]);
  }

  // The anti-inversion's neighbourhoods: the covered target triangles at each target vertex,
  // and which of them agree with the triangles around them at rest (one on a sharp crease may
  // not; it is never taken for folded).
  {
    d->corners.resize(d->targets.size());
    for (std::size_t i = 0; i < d->targets.size(); ++i) d->corners[i] = d->targets[i].f;
    vertex_triangles(d->corners, d->n, d->at_first, d->at);
    std::vector<Eigen::Vector3d> n0;
    std::vector<Eigen::Vector3d> sum;
    normals_at_vertices(target.V, d->corners, n0, sum);
    d->rest_smooth.resize(d->targets.size());
    for (std::size_t i = 0; i < d->targets.size(); ++i)
      d->rest_smooth[i] = agreement(d->corners[i], i, n0, sum) > 0 ? 1 : 0;
  }

  // K = sum_t k_t E_t E_t^T over the covered target triangles.
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(9 * d->targets.size());
  Eigen::MatrixX3i covered(to_index(d->targets.size()), 3);
  for (std::size_t i = 0; i < d->targets.size(); ++i) {
    const TargetTriangle& t = d->targets[i];
    const Eigen::Matrix3d H = (t.end - t.first) * (t.E * t.E.transpose());
    for (int a = 0; a < 3; ++a) {
      covered(to_index(i), a) = t.f[to_size(a)];
      for (int b = 0; b < 3; ++b) trip.emplace_back(t.f[to_size(a)], t.f[to_size(b)], H(a, b));
    }
  }
  d->K.resize(d->n, d->n);
  d->K.setFromTriplets(trip.begin(), trip.end());
  d->components = connected_components(d->n, covered);

  std::vector<char> source_paired(to_size(source_rest.face_count()), 0);
  for (const auto& pr : pairs) source_paired[to_size(pr.first)] = 1;
  d->figures = {
      {"pairs", static_cast<double>(pairs.size())},
      {"target_triangles_covered", static_cast<double>(d->targets.size())},
      {"source_triangles_paired", static_cast<double>(d->sources.size())},
      {"normal_fallbacks", static_cast<double>(correspondence.normal_fallbacks)},
      {"correspondence_ms", correspondence.deformation_ms + correspondence.matching_ms},
      {"correspondence_deformation_ms", correspondence.deformation_ms},
      {"correspondence_matching_ms", correspondence.matching_ms},
  };
  if (!correspondence.closest_distance.empty())
    d->figures["closest_distance"] = correspondence.closest_distance.back();
  return std::unique_ptr<Model>(new TransferModel(std::move(d)));
}

MethodSpec transfer_spec() {
  MethodSpec m{
      "transfer",
      "Deformation transfer (Sumner & Popovic 2004): each pose of a source mesh (auxiliary input "
      "source_rest, its reference pose) carried onto the session's mesh (the target, in its "
      "reference pose) through per-triangle deformation gradients; the target's normal "
      "equations factorized once, one back-substitution per pose (and a few more, with the same "
      "factorization, where the fit folds a triangle over: those regions then take the rotation "
      "of their surroundings). Triangles correspond one to "
      "one when both meshes have the same triangles; otherwise through the paper's "
      "correspondence phase from the optional markers (target vertex, source vertex pairs). "
      "Handles are optional; without them each component follows the source's "
      "mean displacement",
      false,
      true,
      false,
      {{"correspondence",
        "enum",
        "auto",
        {"auto", "markers"},
        "auto: one to one when both meshes have the same triangles, else from the markers; "
        "markers: always the correspondence phase from the markers"},
       {"smoothness_weight",
        "double",
        "1",
        {},
        "correspondence phase: weight of the difference of adjacent triangles' deformations, > 0"},
       {"identity_weight",
        "double",
        "0.001",
        {},
        "correspondence phase: weight of each triangle's deformation's distance to the "
        "identity, >= 0"},
       {"closest_weight",
        "double",
        "5000",
        {},
        "correspondence phase: the closest-point weight of the last step (steps rise "
        "geometrically from 1), > 0"},
       {"closest_steps",
        "int",
        "4",
        {},
        "correspondence phase: solves with closest points after the first (markers only), 0 to "
        "100"},
       solver_option(),
       ordering_option(),
       threads_option()}};
  m.inputs = {"source_rest"};
  m.optional_inputs = {"markers"};
  m.drives = {"pose"};
  m.prepare = prepare_transfer;
  return m;
}

}  // namespace deform
