#include "shape_matching/shape_matching.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SparseCore>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "common/index.h"
#include "common/timing.h"
#include "deform/method_options.h"
#include "deform/rotation_fit.h"
#include "deform/solve_common.h"
#include "laplacian/mass_matrix.h"
#include "shape_matching/clusters.h"

namespace deform {
namespace {

const std::string kMethodName = "shape_matching";

// At most this many substeps per solve (a Drive::Time interval of 10^6 nominal steps).
constexpr double kMaxSubsteps = 1e6;
// Eigenvalues of A_qq (and of the quadratic Ã_qq, in the scaled basis) below this fraction of
// the largest are treated as zero by the pseudo-inverse: directions the cluster does not span.
constexpr double kRankTolerance = 1e-10;
// The implicit scheme's Jacobi iteration on the clusters' centroid velocities: at most this many
// sweeps, stopping when a sweep changes them by less than kJacobiTolerance of their size.
constexpr int kJacobiSweeps = 400;
constexpr double kJacobiTolerance = 1e-15;

using Matrix9d = Eigen::Matrix<double, 9, 9>;
using Matrix39d = Eigen::Matrix<double, 3, 9>;

// One cluster's rest data; its members are entries [begin, end) of the flat member arrays.
struct Cluster {
  Eigen::Index begin = 0, end = 0;
  double W = 0;                   // sum of the members' weights
  Eigen::Matrix3d Aqq_pinv;       // (sum w q q^T)^+
  Eigen::Matrix3d N;              // I - Aqq^+ Aqq
  double s = 1;                   // rms radius (quadratic basis scale)
  std::array<double, 6> mean6{};  // quadratic: weighted means of the quadratic monomials
  Matrix9d A9_pinv;               // quadratic: (sum w q̃ q̃^T)^+
  Matrix9d N9;                    // quadratic: I - A9^+ A9
};

// Points are stored in an internal order: with several clusters, cluster by cluster (each point
// where its first cluster lists it), so that a cluster's members are contiguous in memory but
// for its overlap. Every per-point array below is in that order; the API's (the file's) order
// is to_external[internal] (identity, and `permuted` false, for one cluster).
struct ShapeMatchingData {
  ShapeMatchingOptions options;
  Eigen::Index n = 0;
  bool permuted = false;
  std::vector<int> to_external, to_internal;
  Eigen::MatrixX3d P;          // rest positions
  Eigen::VectorXd m;           // masses, sum 1
  Eigen::VectorXd m_external;  // the same in the API's order (when permuted)
  Eigen::VectorXd inv_k;       // 1 / (number of clusters holding the point)
  std::vector<Cluster> clusters;
  std::vector<int> member;  // point id of each member
  std::vector<double> w;    // m / k of each member
  std::vector<double> q;    // 3 per member: rest offset from the cluster's centroid
  double diagonal = 1;
  double h0 = 1.0 / 240;
  double omega2 = 0;  // alpha / h0^2

  std::size_t memory_bytes() const {
    return sizeof(*this) +
           to_size(P.size() + m.size() + m_external.size() + inv_k.size()) * sizeof(double) +
           (to_external.capacity() + to_internal.capacity()) * sizeof(int) +
           clusters.capacity() * sizeof(Cluster) + member.capacity() * sizeof(int) +
           (w.capacity() + q.capacity()) * sizeof(double);
  }
};

// Rows of `from` (API order) into `to` (internal order), and back.
void rows_to_internal(const ShapeMatchingData& d, const Eigen::MatrixX3d& from,
                      Eigen::MatrixX3d& to) {
  for (Eigen::Index i = 0; i < d.n; ++i) to.row(i) = from.row(d.to_external[to_size(i)]);
}
void rows_to_external(const ShapeMatchingData& d, const Eigen::MatrixX3d& from,
                      Eigen::MatrixX3d& to) {
  for (Eigen::Index i = 0; i < d.n; ++i) to.row(d.to_external[to_size(i)]) = from.row(i);
}

class ShapeMatchingState final : public SolveState {
 public:
  const void* owner = nullptr;
  const ShapeMatchingData* data = nullptr;
  Eigen::Index n = 0;
  bool started = false;
  double time = 0;
  Eigen::MatrixX3d X, V;    // the simulation (internal order)
  Eigen::MatrixX3d Xe, Ve;  // the same in the API's order, when the data is permuted
  // Goals of the current X (valid when goals_valid: reused by the next substep).
  Eigen::MatrixX3d G;
  bool goals_valid = false;
  std::vector<double> R;  // 9 per cluster, row-major: the last fit (warm start)
  // Scratch: RK4's stage and slope sums, the implicit scheme's per-point terms.
  Eigen::MatrixX3d Xs, Vs, SX, SV, Acc;
  Eigen::MatrixX3d H0;               // handle positions at the solve's start
  Eigen::MatrixX3d Vc, Vc_next, Bc;  // implicit: per cluster (K x 3)

  bool save_simulation(SimulationFrame* out) const override;
  Status load_simulation(const SimulationFrame& in) override;
};

// Pseudo-inverse of a symmetric PSD matrix and the projector on its null space.
template <int D>
void symmetric_pinv(const Eigen::Matrix<double, D, D>& A, Eigen::Matrix<double, D, D>& pinv,
                    Eigen::Matrix<double, D, D>& null_projector) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, D, D>> es(A);
  const auto& l = es.eigenvalues();
  const auto& U = es.eigenvectors();
  const double top = std::max(0.0, l.maxCoeff());
  pinv.setZero();
  null_projector.setZero();
  for (int k = 0; k < D; ++k) {
    if (top > 0 && l[k] > kRankTolerance * top) {
      pinv += U.col(k) * U.col(k).transpose() / l[k];
    } else {
      null_projector += U.col(k) * U.col(k).transpose();
    }
  }
}

// The quadratic monomials (u_x^2, u_y^2, u_z^2, u_x u_y, u_y u_z, u_z u_x) of u = q * is,
// minus their weighted means mu over the cluster (the quadratic part of the basis q̃).
inline void quadratic_terms(const double* q, double is, const double* mu, double t[6]) {
  const double u0 = q[0] * is, u1 = q[1] * is, u2 = q[2] * is;
  t[0] = u0 * u0 - mu[0], t[1] = u1 * u1 - mu[1], t[2] = u2 * u2 - mu[2];
  t[3] = u0 * u1 - mu[3], t[4] = u1 * u2 - mu[4], t[5] = u2 * u0 - mu[5];
}

class ShapeMatchingDeformer final : public Deformer {
 public:
  ShapeMatchingDeformer(std::shared_ptr<const ShapeMatchingData> data, std::vector<int> constrained)
      : data_(std::move(data)), constrained_(std::move(constrained)) {
    const ShapeMatchingData& d = *data_;
    is_handle_.assign(to_size(d.n), 0);
    for (int v : constrained_) {
      handles_.push_back(d.to_internal[to_size(v)]);
      is_handle_[to_size(handles_.back())] = 1;
    }
    for (Eigen::Index i = 0; i < d.n; ++i)
      if (!is_handle_[to_size(i)]) free_.push_back(static_cast<int>(i));
    // Each member's share of its cluster's centroid velocity in the implicit step: 1 / k of
    // its point, 0 for a handle (whose velocity is prescribed).
    spread_.resize(d.member.size());
    for (std::size_t j = 0; j < d.member.size(); ++j) {
      const int i = d.member[j];
      spread_[j] = is_handle_[to_size(i)] ? 0.0 : d.inv_k[i];
    }
    // The implicit scheme's coupling of cluster centroid velocities through the free points
    // they share: B_cd = sum over free i in c and d of w_i / k_i / W_c (rows sum to <= 1).
    const Eigen::Index K = to_index(d.clusters.size());
    std::vector<std::vector<int>> of_point(to_size(d.n));
    for (Eigen::Index c = 0; c < K; ++c)
      for (Eigen::Index j = d.clusters[to_size(c)].begin; j < d.clusters[to_size(c)].end; ++j)
        of_point[to_size(d.member[to_size(j)])].push_back(static_cast<int>(c));
    std::vector<Eigen::Triplet<double>> t;
    for (int i : free_) {
      const auto& cs = of_point[to_size(i)];
      const double wi = d.m[i] * d.inv_k[i] * d.inv_k[i];
      for (int c : cs)
        for (int e : cs) t.emplace_back(c, e, wi / d.clusters[to_size(c)].W);
    }
    B_.resize(K, K);
    B_.setFromTriplets(t.begin(), t.end());
    B_.makeCompressed();
  }

  const std::vector<int>& constrained() const override { return constrained_; }
  int vertex_count() const override { return static_cast<int>(data_->n); }
  bool iterative() const override { return false; }
  std::size_t memory_bytes() const override {
    return sizeof(*this) + data_->memory_bytes() +
           (constrained_.capacity() + handles_.capacity() + free_.capacity()) * sizeof(int) +
           is_handle_.capacity() + spread_.capacity() * sizeof(double) +
           to_size(B_.nonZeros()) * (sizeof(double) + sizeof(int));
  }

  std::unique_ptr<SolveState> make_state() const override {
    const ShapeMatchingData& d = *data_;
    auto s = std::make_unique<ShapeMatchingState>();
    s->owner = this;
    s->data = &d;
    s->n = d.n;
    s->X = d.P;
    s->V.setZero(d.n, 3);
    if (d.permuted) {
      s->Xe.resize(d.n, 3);
      rows_to_external(d, d.P, s->Xe);
      s->Ve.setZero(d.n, 3);
    }
    s->G.setZero(d.n, 3);
    s->R.assign(9 * d.clusters.size(), 0.0);
    for (std::size_t c = 0; c < d.clusters.size(); ++c)
      s->R[9 * c] = s->R[9 * c + 4] = s->R[9 * c + 8] = 1.0;
    for (Eigen::MatrixX3d* M : {&s->Acc, &s->Xs, &s->Vs, &s->SX, &s->SV}) M->setZero(d.n, 3);
    s->H0.setZero(to_index(constrained_.size()), 3);
    const Eigen::Index K = to_index(d.clusters.size());
    s->Vc.setZero(K, 3);
    s->Vc_next.setZero(K, 3);
    s->Bc.setZero(K, 3);
    return s;
  }

  Result<SolveReport> solve(const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                            const SolveOptions& options, SolveState& state) const override {
    const auto start = Clock::now();
    const ShapeMatchingData& d = *data_;
    auto* st = detail::own_state<ShapeMatchingState>(state, this);
    if (!st) return detail::foreign_state();
    DEFORM_RETURN_IF_ERROR(check_solve_inputs(targets, X));

    double T = d.options.time_step;
    if (options.drive.kind == Drive::Kind::Time) {
      T = options.drive.parameter;
      if (!(T >= 0) || !std::isfinite(T)) {
        return invalid_argument("drive 'time': " + std::to_string(T) +
                                " is not a finite, non-negative number of seconds");
      }
      if (T / d.h0 > kMaxSubsteps) {
        return invalid_argument("drive 'time': " + std::to_string(T) + " s would take more than " +
                                std::to_string(kMaxSubsteps) + " substeps of " +
                                std::to_string(d.h0) + " s");
      }
    }
    const Eigen::Index steps =
        T > 0 ? std::max<Eigen::Index>(1,
                                       static_cast<Eigen::Index>(std::ceil(T / d.h0 * (1 - 1e-12))))
              : 0;
    if (!st->started) {
      for (Eigen::Index i = 0; i < d.n; ++i) {
        if (!X.row(i).allFinite()) {
          return invalid_argument("X row " + std::to_string(i) +
                                  " (the initial positions of the simulation) is not finite");
        }
      }
      rows_to_internal(d, X, st->X);
      st->V.setZero();
      st->started = true;
      st->goals_valid = false;
    }
    for (std::size_t k = 0; k < constrained_.size(); ++k)
      st->H0.row(to_index(k)) = st->X.row(handles_[k]);

    SolveReport report;
    report.stop_reason = StopReason::Direct;
    report.converged = true;
    report.energies.reserve(std::min<std::size_t>(kEnergyHistory, to_size(steps)));
    double local_ms = 0, global_ms = 0;
    const double h = steps > 0 ? T / static_cast<double>(steps) : 0;
    const double t0 = st->time;
    Eigen::Index done = 0;
    for (; done < steps; ++done) {
      if (done > 0 && options.should_stop && options.should_stop()) {
        report.stop_reason = StopReason::Cancelled;
        report.converged = false;
        break;
      }
      const double f0 = static_cast<double>(done) / static_cast<double>(steps);
      const double f1 = static_cast<double>(done + 1) / static_cast<double>(steps);
      auto tl = Clock::now();
      if (!st->goals_valid) goals(st->X, *st);
      local_ms += ms_since(tl);
      if (done > 0) record_energy(goal_energy(*st), report);
      tl = Clock::now();
      const double stage_matches = local_ms;  // RK4's stage matches count as local time
      step(targets, h, f0, f1, T, *st, local_ms);
      if (d.options.ground_y) collide(*st);
      st->goals_valid = false;
      global_ms += ms_since(tl) - (local_ms - stage_matches);
      st->time = t0 + h * static_cast<double>(done + 1);
    }
    if (done == steps) {
      // The handles on their targets exactly (also for T = 0).
      for (std::size_t k = 0; k < constrained_.size(); ++k)
        st->X.row(handles_[k]) = targets.row(to_index(k));
      st->time = t0 + T;
      if (T == 0) st->goals_valid = false;
    }
    auto tl = Clock::now();
    goals(st->X, *st);
    local_ms += ms_since(tl);
    const double e = goal_energy(*st);
    record_energy(e, report);
    rows_to_external(d, st->X, X);
    if (d.permuted) {
      st->Xe = X;
      rows_to_external(d, st->V, st->Ve);
    }
    if (!X.allFinite() || !st->V.allFinite() || !std::isfinite(e)) {
      return numerical_failure(
          "the shape matching simulation diverged (non-finite positions or velocities after " +
          std::to_string(done) + " substeps of " + std::to_string(h) +
          " s); make a new solve state or set_simulation_state to restart it");
    }
    report.iterations = static_cast<int>(done);
    report.energy = report.energies.back();
    report.local_ms = local_ms;
    report.global_ms = global_ms;
    report.total_ms = ms_since(start);
    return report;
  }

 private:
  static void record_energy(double e, SolveReport& report) {
    if (report.energies.size() < kEnergyHistory) {
      report.energies.push_back(e);
    } else {
      report.energies.back() = e;
    }
  }

  // sum m |x - g|^2 / (M d^2) with the goals in st.G (M = 1).
  double goal_energy(const ShapeMatchingState& st) const {
    const ShapeMatchingData& d = *data_;
    double e = 0;
    for (Eigen::Index i = 0; i < d.n; ++i) {
      const double dx = st.X(i, 0) - st.G(i, 0), dy = st.X(i, 1) - st.G(i, 1),
                   dz = st.X(i, 2) - st.G(i, 2);
      e += d.m[i] * (dx * dx + dy * dy + dz * dz);
    }
    return e / (d.diagonal * d.diagonal);
  }

  // The goals of positions Y into st.G (each point's mean over its clusters); updates st.R.
  void goals(const Eigen::MatrixX3d& Y, ShapeMatchingState& st) const {
    const ShapeMatchingData& d = *data_;
    const double* x = Y.col(0).data();
    const double* y = Y.col(1).data();
    const double* z = Y.col(2).data();
    double* gx = st.G.col(0).data();
    double* gy = st.G.col(1).data();
    double* gz = st.G.col(2).data();
    const bool single = d.clusters.size() == 1;
    if (!single) st.G.setZero();
    const MatchMode mode = d.options.mode;
    const double beta = d.options.beta;
    for (std::size_t c = 0; c < d.clusters.size(); ++c) {
      const Cluster& cl = d.clusters[c];
      const int* ids = d.member.data();
      const double* w = d.w.data();
      const double* q = d.q.data();
      // Centroid and A_pq = sum w x q^T (sum w q = 0: no centring of x needed).
      double sx = 0, sy = 0, sz = 0;
      double S[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
      for (Eigen::Index j = cl.begin; j < cl.end; ++j) {
        const int i = ids[j];
        const double wx = w[j] * x[i], wy = w[j] * y[i], wz = w[j] * z[i];
        const double* qj = q + 3 * j;
        sx += wx, sy += wy, sz += wz;
        S[0] += wx * qj[0], S[1] += wx * qj[1], S[2] += wx * qj[2];
        S[3] += wy * qj[0], S[4] += wy * qj[1], S[5] += wy * qj[2];
        S[6] += wz * qj[0], S[7] += wz * qj[1], S[8] += wz * qj[2];
      }
      const double cx = sx / cl.W, cy = sy / cl.W, cz = sz / cl.W;
      double* R = st.R.data() + 9 * c;
      refit_rotation(S, R);
      const Eigen::Matrix3d Rm = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(R);
      if (mode == MatchMode::Quadratic) {
        // The basis q̃ = (u, centred quadratic monomials of u), u = q / s, formed on the fly
        // (cheaper than reading 9 stored values per member): its linear block of Ã_pq is S / s.
        const double is = 1 / cl.s;
        const double* mu = cl.mean6.data();
        double A6[18] = {};  // Ã_pq's quadratic columns, row-major 3 x 6
        for (Eigen::Index j = cl.begin; j < cl.end; ++j) {
          const int i = ids[j];
          const double wx = w[j] * x[i], wy = w[j] * y[i], wz = w[j] * z[i];
          double t[6];
          quadratic_terms(q + 3 * j, is, mu, t);
          for (int k = 0; k < 6; ++k) {
            A6[k] += wx * t[k];
            A6[6 + k] += wy * t[k];
            A6[12 + k] += wz * t[k];
          }
        }
        Matrix39d Apq;
        Apq.leftCols<3>() = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(S) * is;
        Apq.rightCols<6>() = Eigen::Map<const Eigen::Matrix<double, 3, 6, Eigen::RowMajor>>(A6);
        Matrix39d Rt = Matrix39d::Zero();
        Rt.leftCols<3>() = cl.s * Rm;
        const Matrix39d A = Apq * cl.A9_pinv + Rt * cl.N9;
        const Matrix39d Tq = beta * A + (1 - beta) * Rt;
        // Tq's linear block applied to u = q / s folded into one 3 x 3 on q.
        const Eigen::Matrix3d L = Tq.leftCols<3>() * is;
        const Eigen::Matrix<double, 3, 6> Q = Tq.rightCols<6>();
        for (Eigen::Index j = cl.begin; j < cl.end; ++j) {
          const int i = ids[j];
          const double* qj = q + 3 * j;
          double t[6];
          quadratic_terms(qj, is, mu, t);
          double g[3];
          for (int r = 0; r < 3; ++r) {
            g[r] = L(r, 0) * qj[0] + L(r, 1) * qj[1] + L(r, 2) * qj[2] + Q(r, 0) * t[0] +
                   Q(r, 1) * t[1] + Q(r, 2) * t[2] + Q(r, 3) * t[3] + Q(r, 4) * t[4] +
                   Q(r, 5) * t[5];
          }
          accumulate(single, i, g[0] + cx, g[1] + cy, g[2] + cz, gx, gy, gz, d);
        }
        continue;
      }
      Eigen::Matrix3d Tm = Rm;
      if (mode == MatchMode::Linear) {
        const Eigen::Matrix3d Apq =
            Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(S);
        Eigen::Matrix3d A = Apq * cl.Aqq_pinv + Rm * cl.N;
        const double det = A.determinant();
        if (det > 0 && std::isfinite(det)) Tm = beta * (A / std::cbrt(det)) + (1 - beta) * Rm;
      }
      const double t00 = Tm(0, 0), t01 = Tm(0, 1), t02 = Tm(0, 2);
      const double t10 = Tm(1, 0), t11 = Tm(1, 1), t12 = Tm(1, 2);
      const double t20 = Tm(2, 0), t21 = Tm(2, 1), t22 = Tm(2, 2);
      for (Eigen::Index j = cl.begin; j < cl.end; ++j) {
        const int i = ids[j];
        const double* qj = q + 3 * j;
        accumulate(single, i, t00 * qj[0] + t01 * qj[1] + t02 * qj[2] + cx,
                   t10 * qj[0] + t11 * qj[1] + t12 * qj[2] + cy,
                   t20 * qj[0] + t21 * qj[1] + t22 * qj[2] + cz, gx, gy, gz, d);
      }
    }
    st.goals_valid = true;
  }

  static inline void accumulate(bool single, int i, double ax, double ay, double az, double* gx,
                                double* gy, double* gz, const ShapeMatchingData& d) {
    if (single) {
      gx[i] = ax, gy[i] = ay, gz[i] = az;
    } else {
      const double f = d.inv_k[i];
      gx[i] += f * ax, gy[i] += f * ay, gz[i] += f * az;
    }
  }

  // The handles at fraction f of the solve's interval (linear from H0 to the targets).
  void place_handles(const Eigen::MatrixX3d& targets, const Eigen::MatrixX3d& H0, double f,
                     Eigen::MatrixX3d& Y) const {
    for (std::size_t k = 0; k < constrained_.size(); ++k) {
      const Eigen::Index r = to_index(k);
      const int v = handles_[k];
      for (int a = 0; a < 3; ++a) Y(v, a) = (1 - f) * H0(r, a) + f * targets(r, a);
    }
  }

  // One substep of length h from fraction f0 to f1 of the interval of length T; st.G holds the
  // goals of st.X (handles at f0). The explicit schemes run one fused pass over the points per
  // goal evaluation (per coordinate column, contiguous): the step is memory-bound, so every
  // extra pass over #P x 3 arrays would cost as much as the arithmetic. Handles' rows are
  // computed like the others and overwritten at the end.
  void step(const Eigen::MatrixX3d& targets, double h, double f0, double f1, double T,
            ShapeMatchingState& st, double& local_ms) const {
    const ShapeMatchingData& d = *data_;
    const Eigen::Index n = d.n;
    const double w2 = d.omega2, c = d.options.damping;
    // The acceleration of coordinate a of a point at (x, v) with goal g.
    auto accel = [&](int a, double g, double x, double v) {
      return w2 * (g - x) - c * v - (a == 1 ? d.options.gravity : 0.0);
    };
    switch (d.options.integrator) {
      case Integrator::ExplicitEuler:
        for (int a = 0; a < 3; ++a) {
          double* x = st.X.col(a).data();
          double* v = st.V.col(a).data();
          const double* g = st.G.col(a).data();
          for (Eigen::Index i = 0; i < n; ++i) {
            const double acc = accel(a, g[i], x[i], v[i]);
            x[i] += h * v[i];
            v[i] += h * acc;
          }
        }
        break;
      case Integrator::SymplecticEuler:
        for (int a = 0; a < 3; ++a) {
          double* x = st.X.col(a).data();
          double* v = st.V.col(a).data();
          const double* g = st.G.col(a).data();
          for (Eigen::Index i = 0; i < n; ++i) {
            v[i] += h * accel(a, g[i], x[i], v[i]);
            x[i] += h * v[i];
          }
        }
        break;
      case Integrator::Rk4: {
        // Stages k = 1..4 at (Xs, Vs): stage 1 at (X, V) (whose goals are in G); the position
        // slope of a stage is its velocity. SX, SV sum the slopes with weights 1, 2, 2, 1;
        // X and V stay the step's start until the last stage.
        const double fm = 0.5 * (f0 + f1);
        const double next[3] = {0.5 * h, 0.5 * h, h};  // offset of stages 2, 3, 4
        const double frac[3] = {fm, fm, f1};
        for (int a = 0; a < 3; ++a) {
          const double* x = st.X.col(a).data();
          const double* v = st.V.col(a).data();
          const double* g = st.G.col(a).data();
          double* xs = st.Xs.col(a).data();
          double* vs = st.Vs.col(a).data();
          double* sx = st.SX.col(a).data();
          double* sv = st.SV.col(a).data();
          for (Eigen::Index i = 0; i < n; ++i) {
            const double acc = accel(a, g[i], x[i], v[i]);
            sx[i] = v[i], sv[i] = acc;
            xs[i] = x[i] + next[0] * v[i];
            vs[i] = v[i] + next[0] * acc;
          }
        }
        for (int k = 0; k < 3; ++k) {
          place_handles(targets, st.H0, frac[k], st.Xs);
          const auto tl = Clock::now();
          goals(st.Xs, st);
          local_ms += ms_since(tl);
          const bool last = k == 2;
          for (int a = 0; a < 3; ++a) {
            double* x = st.X.col(a).data();
            double* v = st.V.col(a).data();
            const double* g = st.G.col(a).data();
            double* xs = st.Xs.col(a).data();
            double* vs = st.Vs.col(a).data();
            double* sx = st.SX.col(a).data();
            double* sv = st.SV.col(a).data();
            if (last) {
              for (Eigen::Index i = 0; i < n; ++i) {
                const double acc = accel(a, g[i], xs[i], vs[i]);
                x[i] += (h / 6) * (sx[i] + vs[i]);
                v[i] += (h / 6) * (sv[i] + acc);
              }
            } else {
              const double o = next[k + 1];
              for (Eigen::Index i = 0; i < n; ++i) {
                const double slope_x = vs[i];
                const double acc = accel(a, g[i], xs[i], slope_x);
                sx[i] += 2 * slope_x, sv[i] += 2 * acc;
                xs[i] = x[i] + o * slope_x;
                vs[i] = v[i] + o * acc;
              }
            }
          }
        }
        break;
      }
      case Integrator::ImplicitEuler: implicit_step(targets, h, f0, f1, st); break;
    }
    // Handles: kinematic.
    place_handles(targets, st.H0, f1, st.X);
    if (T > 0) {
      for (std::size_t k = 0; k < constrained_.size(); ++k)
        st.V.row(handles_[k]) = (targets.row(to_index(k)) - st.H0.row(to_index(k))) / T;
    }
  }

  // Backward Euler with the match frozen and the centroids following (shape_matching.h).
  void implicit_step(const Eigen::MatrixX3d& targets, double h, double f0, double f1,
                     ShapeMatchingState& st) const {
    const ShapeMatchingData& d = *data_;
    const double w2 = d.omega2;
    const double D = 1 + h * d.options.damping + h * h * w2;
    const double s = h * h * w2 / D;
    // r = (v + h omega^2 (g - x) + h gravity) / D for every row (handles' rows unused); in Acc.
    const double inv_d = 1 / D;  // one division, not one per entry
    st.Acc.noalias() = inv_d * (st.V + (h * w2) * (st.G - st.X));
    if (d.options.gravity != 0) st.Acc.col(1).array() -= h * d.options.gravity * inv_d;
    // Handle velocities over this substep, into their rows of Acc (they enter the cluster
    // means as known values).
    const double df = f1 - f0;
    for (std::size_t k = 0; k < constrained_.size(); ++k) {
      const Eigen::Index r = to_index(k);
      st.Acc.row(handles_[k]) = (targets.row(r) - st.H0.row(r)) * (df / h);
    }
    // b_c = sum_members w r / W_c (free points' r, handles' velocities).
    const Eigen::Index K = to_index(d.clusters.size());
    const int* member = d.member.data();
    for (Eigen::Index c = 0; c < K; ++c) {
      const Cluster& cl = d.clusters[to_size(c)];
      for (int a = 0; a < 3; ++a) {
        const double* r = st.Acc.col(a).data();
        double b = 0;
        for (Eigen::Index j = cl.begin; j < cl.end; ++j) b += d.w[to_size(j)] * r[member[j]];
        st.Bc(c, a) = b / cl.W;
      }
    }
    // V' = b + s B V' (B: free points shared between clusters); Jacobi from b.
    st.Vc = st.Bc;
    for (int sweep = 0; sweep < kJacobiSweeps; ++sweep) {
      st.Vc_next.noalias() = B_ * st.Vc;
      st.Vc_next = st.Bc + s * st.Vc_next;
      const double change = (st.Vc_next - st.Vc).cwiseAbs().maxCoeff();
      const double size = st.Vc_next.cwiseAbs().maxCoeff();
      st.Vc.swap(st.Vc_next);
      if (!(change > kJacobiTolerance * size)) break;
    }
    // v' = r + s mean over the point's clusters of V'; x' = x + h v' (free points).
    const bool single = K == 1;
    if (single) {
      st.Acc.rowwise() += s * st.Vc.row(0);
    } else {
      for (Eigen::Index c = 0; c < K; ++c) {
        const Cluster& cl = d.clusters[to_size(c)];
        for (int a = 0; a < 3; ++a) {
          double* r = st.Acc.col(a).data();
          const double sv = s * st.Vc(c, a);
          for (Eigen::Index j = cl.begin; j < cl.end; ++j) r[member[j]] += spread_[to_size(j)] * sv;
        }
      }
    }
    for (int a = 0; a < 3; ++a) {
      const double* r = st.Acc.col(a).data();
      double* x = st.X.col(a).data();
      double* v = st.V.col(a).data();
      for (int i : free_) v[i] = r[i], x[i] += h * r[i];
    }
  }

  // The ground plane: unconstrained points below it put on it, with restitution and friction.
  void collide(ShapeMatchingState& st) const {
    const ShapeMatchingData& d = *data_;
    const double y0 = *d.options.ground_y;
    const double e = d.options.restitution, mu = d.options.friction;
    for (int i : free_) {
      if (!(st.X(i, 1) < y0)) continue;
      st.X(i, 1) = y0;
      const double vn = st.V(i, 1);
      if (vn >= 0) continue;
      st.V(i, 1) = -e * vn;
      const double vt = std::hypot(st.V(i, 0), st.V(i, 2));
      if (vt > 0) {
        const double keep = std::max(0.0, 1 - mu * (1 + e) * (-vn) / vt);
        st.V(i, 0) *= keep;
        st.V(i, 2) *= keep;
      }
    }
  }

  std::shared_ptr<const ShapeMatchingData> data_;
  std::vector<int> constrained_;  // API ids, sorted (the rows of targets)
  std::vector<int> handles_;      // the same points' internal ids, in that order
  std::vector<int> free_;         // internal ids of the unconstrained points
  std::vector<double> spread_;    // per cluster member (implicit step, above)
  std::vector<char> is_handle_;
  Eigen::SparseMatrix<double, Eigen::RowMajor> B_;
};

class ShapeMatchingModel final : public Model {
 public:
  explicit ShapeMatchingModel(std::shared_ptr<const ShapeMatchingData> data)
      : data_(std::move(data)) {}
  const std::string& method() const override { return kMethodName; }
  int vertex_count() const override { return static_cast<int>(data_->n); }
  std::size_t memory_bytes() const override { return sizeof(*this) + data_->memory_bytes(); }
  std::map<std::string, double> precompute_figures() const override {
    std::size_t members = data_->member.size();
    return {{"clusters", static_cast<double>(data_->clusters.size())},
            {"cluster_members", static_cast<double>(members)},
            {"substep_s", data_->h0}};
  }

  Result<std::unique_ptr<Deformer>> factorize(const std::vector<int>& constrained) const override {
    for (std::size_t k = 0; k < constrained.size(); ++k) {
      const int v = constrained[k];
      if (v < 0 || v >= data_->n) {
        return invalid_argument("constrained vertex " + std::to_string(v) +
                                " is out of range [0, " + std::to_string(data_->n) + ")");
      }
      if (k > 0 && v <= constrained[k - 1]) {
        return invalid_argument("constrained vertices must be sorted and unique (" +
                                std::to_string(constrained[k - 1]) + " then " + std::to_string(v) +
                                ")");
      }
    }
    return std::unique_ptr<Deformer>(new ShapeMatchingDeformer(data_, constrained));
  }

 private:
  std::shared_ptr<const ShapeMatchingData> data_;
};

Status check_options(const ShapeMatchingOptions& o) {
  auto bad = [](const std::string& name, double v, const std::string& range) {
    return invalid_argument("shape matching option '" + name + "': " + std::to_string(v) +
                            " is out of range " + range);
  };
  if (!(o.time_step > 0) || !std::isfinite(o.time_step))
    return bad("time_step", o.time_step, "(0, inf)");
  if (o.substeps < 1) return bad("substeps", o.substeps, "[1, inf)");
  if (!(o.alpha > 0 && o.alpha <= 1)) return bad("alpha", o.alpha, "(0, 1]");
  if (!(o.beta >= 0 && o.beta <= 1)) return bad("beta", o.beta, "[0, 1]");
  if (o.clusters < 1) return bad("clusters", o.clusters, "[1, inf)");
  if (!(o.cluster_overlap >= 0) || !std::isfinite(o.cluster_overlap))
    return bad("cluster_overlap", o.cluster_overlap, "[0, inf)");
  if (!(o.damping >= 0) || !std::isfinite(o.damping)) return bad("damping", o.damping, "[0, inf)");
  if (!std::isfinite(o.gravity)) return bad("gravity", o.gravity, "(-inf, inf)");
  if (o.ground_y && !std::isfinite(*o.ground_y)) return bad("ground_y", *o.ground_y, "(-inf, inf)");
  if (!(o.restitution >= 0 && o.restitution <= 1))
    return bad("restitution", o.restitution, "[0, 1]");
  if (!(o.friction >= 0) || !std::isfinite(o.friction))
    return bad("friction", o.friction, "[0, inf)");
  return Status::ok();
}

Result<std::unique_ptr<Model>> prepare_shape_matching(const MethodSpec&, const OptionReader& r,
                                                      const Mesh& mesh, const MethodOptions&,
                                                      const ModelInputs&) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  ShapeMatchingOptions o;
  DEFORM_ASSIGN_OR_RETURN(const int integrator, r.get_enum("integrator"));
  o.integrator = static_cast<Integrator>(integrator);  // choices in enum order
  DEFORM_ASSIGN_OR_RETURN(o.time_step, r.get_double("time_step", 0.0, true, 1.0));
  DEFORM_ASSIGN_OR_RETURN(o.substeps, r.get_int("substeps", 1, 1000));
  DEFORM_ASSIGN_OR_RETURN(o.alpha, r.get_double("alpha", 0.0, true, 1.0));
  DEFORM_ASSIGN_OR_RETURN(o.beta, r.get_double("beta", 0.0, false, 1.0));
  DEFORM_ASSIGN_OR_RETURN(const int mode, r.get_enum("mode"));
  o.mode = static_cast<MatchMode>(mode);
  DEFORM_ASSIGN_OR_RETURN(o.clusters, r.get_int("clusters", 1, 4096));
  DEFORM_ASSIGN_OR_RETURN(o.cluster_overlap, r.get_double("cluster_overlap", 0.0, false, 10.0));
  DEFORM_ASSIGN_OR_RETURN(const int masses, r.get_enum("masses"));
  DEFORM_ASSIGN_OR_RETURN(o.damping, r.get_double("damping", 0.0, false, 1e4));
  DEFORM_ASSIGN_OR_RETURN(o.gravity, r.get_double("gravity", -1e6, false, 1e6));
  DEFORM_ASSIGN_OR_RETURN(const bool ground, r.get_bool("ground"));
  DEFORM_ASSIGN_OR_RETURN(const double offset, r.get_double("ground_offset", -1e6, false, 1e6));
  DEFORM_ASSIGN_OR_RETURN(o.restitution, r.get_double("restitution", 0.0, false, 1.0));
  DEFORM_ASSIGN_OR_RETURN(o.friction, r.get_double("friction", 0.0, false, kInf));
  const Eigen::MatrixX3d& P = positions(mesh);
  if (ground && P.rows() > 0) {
    const BoundingBox box = bounding_box(P);
    o.ground_y = box.min.y() - offset * box.diagonal();
  }
  DEFORM_ASSIGN_OR_RETURN(const Eigen::VectorXd m,
                          shape_matching_masses(mesh, static_cast<MassModel>(masses)));
  return make_shape_matching_model(P, m, o);
}

}  // namespace

Result<Eigen::VectorXd> shape_matching_masses(const Mesh& mesh, MassModel model) {
  const Eigen::Index n = vertex_count(mesh);
  if (n == 0) return invalid_argument("shape matching needs at least one point");
  Eigen::VectorXd m;
  if (model == MassModel::Uniform) {
    m.setConstant(n, 1.0 / static_cast<double>(n));
    return m;
  }
  if (const auto* t = std::get_if<TetMesh>(&mesh)) {
    if (t->T.rows() == 0)
      return invalid_argument("masses=area needs tetrahedra; this mesh has none");
    DEFORM_ASSIGN_OR_RETURN(m, mass_matrix(*t));
  } else {
    const auto& s = std::get<TriangleMesh>(mesh);
    if (s.F.rows() == 0) {
      return invalid_argument(
          "masses=area needs faces; this is a point cloud (use masses=uniform)");
    }
    DEFORM_ASSIGN_OR_RETURN(m, mass_matrix(s, MassMatrixType::Barycentric));
  }
  const double mean = m.mean();
  if (!(mean > 0) || !std::isfinite(mean))
    return invalid_argument("masses=area: the mesh has no area (every face is degenerate)");
  m = m.cwiseMax(1e-3 * mean);
  return Eigen::VectorXd(m / m.sum());
}

Result<std::unique_ptr<Model>> make_shape_matching_model(const Eigen::MatrixX3d& P,
                                                         const Eigen::VectorXd& masses,
                                                         const ShapeMatchingOptions& options) {
  DEFORM_RETURN_IF_ERROR(check_options(options));
  const Eigen::Index n = P.rows();
  if (n == 0) return invalid_argument("shape matching needs at least one point");
  if (masses.size() != n) {
    return invalid_argument("masses has " + std::to_string(masses.size()) + " entries for " +
                            std::to_string(n) + " points");
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!P.row(i).allFinite())
      return invalid_argument("point " + std::to_string(i) + " is not finite");
    if (!(masses[i] > 0) || !std::isfinite(masses[i])) {
      return invalid_argument("the mass of point " + std::to_string(i) + " (" +
                              std::to_string(masses[i]) + ") is not finite and > 0");
    }
  }
  auto d = std::make_shared<ShapeMatchingData>();
  d->options = options;
  d->n = n;
  const Eigen::VectorXd m_external = masses / masses.sum();
  const double diagonal = bounding_box(P).diagonal();
  d->diagonal = diagonal > 0 ? diagonal : 1.0;
  d->h0 = options.time_step / options.substeps;
  d->omega2 = options.alpha / (d->h0 * d->h0);

  DEFORM_ASSIGN_OR_RETURN(
      std::vector<std::vector<int>> groups,
      overlapping_clusters(P, m_external, options.clusters, options.cluster_overlap));
  // The internal order (ShapeMatchingData), and the clusters in it.
  d->to_internal.assign(to_size(n), -1);
  for (const auto& g : groups) {
    for (int i : g) {
      if (d->to_internal[to_size(i)] >= 0) continue;
      d->to_internal[to_size(i)] = static_cast<int>(d->to_external.size());
      d->to_external.push_back(i);
    }
  }
  d->permuted = groups.size() > 1;
  for (auto& g : groups) {
    for (int& i : g) i = d->to_internal[to_size(i)];
    std::sort(g.begin(), g.end());
  }
  d->P.resize(n, 3);
  rows_to_internal(*d, P, d->P);
  d->m.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) d->m[i] = m_external[d->to_external[to_size(i)]];
  if (d->permuted) d->m_external = m_external;
  Eigen::VectorXd k = Eigen::VectorXd::Zero(n);
  std::size_t total = 0;
  for (const auto& g : groups) {
    total += g.size();
    for (int i : g) k[i] += 1;
  }
  d->inv_k = k.cwiseInverse();
  d->member.reserve(total);
  d->w.reserve(total);
  d->q.reserve(3 * total);
  for (const auto& g : groups) {
    Cluster cl;
    cl.begin = to_index(d->member.size());
    Eigen::Vector3d c0 = Eigen::Vector3d::Zero();
    for (int i : g) {
      const double w = d->m[i] * d->inv_k[i];
      d->member.push_back(i);
      d->w.push_back(w);
      cl.W += w;
      c0 += w * d->P.row(i).transpose();
    }
    cl.end = to_index(d->member.size());
    c0 /= cl.W;
    Eigen::Matrix3d Aqq = Eigen::Matrix3d::Zero();
    for (Eigen::Index j = cl.begin; j < cl.end; ++j) {
      const Eigen::Vector3d q = d->P.row(d->member[to_size(j)]).transpose() - c0;
      d->q.insert(d->q.end(), {q.x(), q.y(), q.z()});
      Aqq += d->w[to_size(j)] * q * q.transpose();
    }
    symmetric_pinv<3>(Aqq, cl.Aqq_pinv, cl.N);
    cl.s = std::sqrt(Aqq.trace() / cl.W);
    if (!(cl.s > 0)) cl.s = 1;
    if (options.mode == MatchMode::Quadratic) {
      const double is = 1 / cl.s;
      const double zero[6] = {0, 0, 0, 0, 0, 0};
      for (Eigen::Index j = cl.begin; j < cl.end; ++j) {
        double t[6];
        quadratic_terms(d->q.data() + 3 * j, is, zero, t);
        for (int a = 0; a < 6; ++a) cl.mean6[to_size(a)] += d->w[to_size(j)] * t[a] / cl.W;
      }
      Matrix9d A9 = Matrix9d::Zero();
      for (Eigen::Index j = cl.begin; j < cl.end; ++j) {
        const double* qj = d->q.data() + 3 * j;
        Eigen::Matrix<double, 9, 1> t;
        t.head<3>() = Eigen::Vector3d(qj[0], qj[1], qj[2]) * is;
        quadratic_terms(qj, is, cl.mean6.data(), t.data() + 3);
        A9 += d->w[to_size(j)] * t * t.transpose();
      }
      symmetric_pinv<9>(A9, cl.A9_pinv, cl.N9);
    }
    d->clusters.push_back(cl);
  }
  return std::unique_ptr<Model>(new ShapeMatchingModel(std::move(d)));
}

Result<SimulationView> simulation_state(const SolveState& state) {
  const auto* st = dynamic_cast<const ShapeMatchingState*>(&state);
  if (!st) return invalid_argument("the solve state is not a shape matching state");
  const ShapeMatchingData& d = *st->data;
  SimulationView view;
  view.X = d.permuted ? &st->Xe : &st->X;
  view.V = d.permuted ? &st->Ve : &st->V;
  view.masses = d.permuted ? &d.m_external : &d.m;
  view.time = st->time;
  view.started = st->started;
  const Eigen::VectorXd& m = *view.masses;
  for (Eigen::Index i = 0; i < st->n; ++i) {
    const Eigen::Vector3d x = view.X->row(i).transpose(), v = view.V->row(i).transpose();
    view.kinetic_energy += 0.5 * m[i] * v.squaredNorm();
    view.momentum += m[i] * v;
    view.angular_momentum += m[i] * x.cross(v);
  }
  return view;
}

Status set_simulation_state(SolveState& state, const Eigen::MatrixX3d& X, const Eigen::MatrixX3d& V,
                            double time) {
  auto* st = dynamic_cast<ShapeMatchingState*>(&state);
  if (!st) return invalid_argument("the solve state is not a shape matching state");
  if (X.rows() != st->n || V.rows() != st->n) {
    return invalid_argument("set_simulation_state: X has " + std::to_string(X.rows()) +
                            " rows and V " + std::to_string(V.rows()) + "; the simulation has " +
                            std::to_string(st->n) + " points");
  }
  if (!X.allFinite() || !V.allFinite() || !std::isfinite(time))
    return invalid_argument("set_simulation_state: positions, velocities and time must be finite");
  const ShapeMatchingData& d = *st->data;
  rows_to_internal(d, X, st->X);
  rows_to_internal(d, V, st->V);
  if (d.permuted) st->Xe = X, st->Ve = V;
  st->time = time;
  st->started = true;
  st->goals_valid = false;
  return Status::ok();
}

bool ShapeMatchingState::save_simulation(SimulationFrame* out) const {
  if (!started) return false;
  const bool permuted = data->permuted;
  out->X = permuted ? Xe : X;
  out->V = permuted ? Ve : V;
  out->time = time;
  return true;
}

Status ShapeMatchingState::load_simulation(const SimulationFrame& in) {
  return set_simulation_state(*this, in.X, in.V, in.time);
}

MethodSpec shape_matching_spec() {
  MethodSpec m{
      "shape_matching",
      "Meshless deformation based on shape matching (Müller et al. 2005): the vertices move in "
      "time, pulled toward goals from the best rigid (or linear, quadratic) match of the rest "
      "shape to the current points, per overlapping cluster; handles are kinematic; choice of "
      "integrator; driven by time (one frame of time_step seconds per solve otherwise); the "
      "core takes point clouds (meshes without faces), uploads still need triangles or "
      "tetrahedra",
      false,
      true,
      true,
      {
          {"integrator",
           "enum",
           "symplectic_euler",
           {"explicit_euler", "symplectic_euler", "implicit_euler", "rk4"},
           "time integration: symplectic_euler (the paper's), explicit_euler (grows the wobble "
           "unless damping > alpha / substep), implicit_euler (backward Euler on the goal "
           "spring with the match frozen over a step: unconditionally stable, dissipative), rk4 "
           "(classical, fourth order)"},
          {"time_step",
           "double",
           "0.0166666666666667",
           {},
           "seconds of one frame (a solve without a time drive), > 0 and <= 1"},
          {"substeps",
           "int",
           "4",
           {},
           "substeps per frame, 1 to 1000; the nominal substep h0 = time_step / substeps sets the "
           "stiffness omega^2 = alpha / h0^2"},
          {"alpha",
           "double",
           "0.1",
           {},
           "stiffness, > 0 and <= 1: the share of the way to the goal one substep's velocity "
           "covers (1: rigid bodies reach their goal in one symplectic step)"},
          {"beta",
           "double",
           "0.5",
           {},
           "linear and quadratic modes: share of the fitted deformation in the goal (0: rigid "
           "goals), 0 to 1"},
          {"mode",
           "enum",
           "rigid",
           {"rigid", "linear", "quadratic"},
           "goal shapes: rigid (rotation and translation), linear (plus a volume-preserving "
           "linear map, beta-blended), quadratic (plus quadratic terms, beta-blended)"},
          {"clusters",
           "int",
           "1",
           {},
           "overlapping regions, each with its own match (k-means on the rest points, grown by "
           "cluster_overlap), 1 to 4096; 1 = the whole body"},
          {"cluster_overlap",
           "double",
           "0.3",
           {},
           "how far clusters reach into their neighbours, relative to the distance to the "
           "nearest centre, 0 to 10 (0: disjoint regions, which fall apart)"},
          {"masses",
           "enum",
           "uniform",
           {"uniform", "area"},
           "point masses: uniform, or the vertices' lumped areas (volumes for tet meshes); "
           "normalized to a total of 1"},
          {"damping",
           "double",
           "1",
           {},
           "drag on the velocities, 1/s, 0 to 1e4 (also slows rigid motion; 0 conserves "
           "momentum)"},
          {"gravity", "double", "0", {}, "acceleration along -y, mesh units per s^2, -1e6 to 1e6"},
          {"ground", "bool", "false", {}, "a ground plane y = const below the body"},
          {"ground_offset",
           "double",
           "0",
           {},
           "the ground's distance below the lowest rest vertex, in rest bounding-box diagonals, "
           "-1e6 to 1e6"},
          {"restitution",
           "double",
           "0",
           {},
           "ground: share of the normal velocity kept after a contact, 0 to 1"},
          {"friction",
           "double",
           "0.5",
           {},
           "ground: Coulomb friction coefficient of the contact impulse, >= 0"},
      }};
  m.prepare = prepare_shape_matching;
  m.drives = {"targets", "time"};
  m.point_clouds = true;
  return m;
}

}  // namespace deform
