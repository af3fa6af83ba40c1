#include "register/registration.h"

#include <Eigen/Geometry>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>

#include "common/index.h"
#include "common/timing.h"
#include "deform/method_options.h"
#include "deform/rotation_fit.h"
#include "deform/solve_common.h"
#include "laplacian/adjacency.h"
#include "laplacian/mesh_checks.h"
#include "laplacian/uniform_laplacian.h"
#include "linalg/ordering.h"
#include "linalg/worker_pool.h"
#include "register/closest_point.h"

namespace deform {

namespace {
const std::string kMethodName = "register";
constexpr double kPi = 3.14159265358979323846;
// The weight (relative to lambda) of the Tikhonov term to x^{k-1} that laplacian and arap
// carry (header).
constexpr double kKeepDefinite = 1e-8;
// A change of the (normalized) total below this is rounding: it converges too.
constexpr double kEnergyFloor = 1e-14;
using Reg = RegistrationOptions::Regularizer;
using Match = RegistrationOptions::Matching;
}  // namespace

struct Registration::Data {
  RegistrationOptions o;
  int n = 0;
  double diag = 1;
  Eigen::MatrixX3d X0;
  Eigen::MatrixX3i F;
  Eigen::MatrixX3d T;  // target positions
  std::optional<TriangleBvh> bvh;
  Markers markers;
  VertexAdjacency adjacency;
  Eigen::SparseMatrix<double> K;  // the regularizer's matrix, full storage, #V x #V
  Eigen::SparseMatrix<double> U;  // laplacian: the umbrella operator
  Eigen::MatrixX3d delta;         // laplacian: U x0
  Eigen::MatrixX3d Ktr;           // laplacian: U^T U x0 (the right-hand side / lambda)
  // matching=closest: the vertices along a Morton curve through the rest pose, the first order
  // of each state's closest-point queries (RegistrationState::query_order): consecutive queries
  // then meet the same boxes and triangles, which stay in cache.
  std::vector<int> query_order;
  // arap, point to point: the fill-reducing order of the mesh graph (the system's pattern),
  // computed once instead of at every factorization; empty otherwise.
  std::vector<int> order;

  std::size_t memory_bytes() const {
    auto sparse = [](const Eigen::SparseMatrix<double>& A) {
      return to_size(A.nonZeros()) * (sizeof(double) + sizeof(int)) +
             to_size(A.outerSize() + 1) * sizeof(int);
    };
    return sizeof(*this) +
           to_size(X0.size() + T.size() + delta.size() + Ktr.size()) * sizeof(double) +
           to_size(F.size()) * sizeof(int) + (bvh ? bvh->memory_bytes() : 0) +
           markers.size() * sizeof(std::pair<int, int>) +
           (adjacency.offsets.size() + adjacency.neighbors.size() + order.size() +
            query_order.size()) *
               sizeof(int) +
           sparse(K) + sparse(U);
  }
};

namespace {

using Data = Registration::Data;

Status check_options(const RegistrationOptions& o) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!positive(o.stiffness))
    return invalid_argument("stiffness must be finite and > 0 (got " + std::to_string(o.stiffness) +
                            ")");
  if (!positive(o.stiffness_final)) {
    return invalid_argument("stiffness_final must be finite and > 0 (got " +
                            std::to_string(o.stiffness_final) + ")");
  }
  if (o.stages < 1)
    return invalid_argument("stages must be >= 1 (got " + std::to_string(o.stages) + ")");
  if (o.stage_iterations < 1) {
    return invalid_argument("stage_iterations must be >= 1 (got " +
                            std::to_string(o.stage_iterations) + ")");
  }
  if (!(o.max_distance >= 0) || !std::isfinite(o.max_distance)) {
    return invalid_argument("max_distance must be finite and >= 0 (got " +
                            std::to_string(o.max_distance) + ")");
  }
  if (!(o.max_normal_angle > 0 && o.max_normal_angle <= 180)) {
    return invalid_argument("max_normal_angle must be in (0, 180] degrees (got " +
                            std::to_string(o.max_normal_angle) + ")");
  }
  if (!positive(o.marker_weight)) {
    return invalid_argument("marker_weight must be finite and > 0 (got " +
                            std::to_string(o.marker_weight) + ")");
  }
  if (!(o.tolerance >= 0) || !std::isfinite(o.tolerance))
    return invalid_argument("tolerance must be finite and >= 0 (got " +
                            std::to_string(o.tolerance) + ")");
  return Status::ok();
}

// One matched pair of an outer iteration.
struct Pair {
  int i;
  Eigen::Vector3d c;
  Eigen::Vector3d n;  // plane pairs: the target's unit normal
  double w;
  bool plane;
  bool held;  // a rejected closest point: the vertex held at its incoming position
};

// Vertices per block of the parallel loops (parallel_blocks, worker_pool.h).
constexpr int kBlock = 1024;

// The rows of V ordered along a Morton (Z-order) curve through their bounding box, 21 bits a
// coordinate.
std::vector<int> morton_order(const Eigen::MatrixX3d& V) {
  const BoundingBox box = bounding_box(V);
  const double extent = (box.max - box.min).maxCoeff();
  const double scale = extent > 0 ? 2097151.0 / extent : 0.0;
  std::vector<std::pair<std::uint64_t, int>> keyed(to_size(V.rows()));
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    std::uint64_t key = 0;
    for (int a = 0; a < 3; ++a) {
      const auto q =
          static_cast<std::uint64_t>(std::clamp((V(i, a) - box.min[a]) * scale, 0.0, 2097151.0));
      for (int b = 0; b < 21; ++b) key |= ((q >> b) & 1u) << (3 * b + a);
    }
    keyed[to_size(i)] = {key, static_cast<int>(i)};
  }
  std::sort(keyed.begin(), keyed.end());
  std::vector<int> order(keyed.size());
  for (std::size_t k = 0; k < keyed.size(); ++k) order[k] = keyed[k].second;
  return order;
}

}  // namespace

Registration::Registration(std::unique_ptr<const Data> data) : data_(std::move(data)) {}
Registration::Registration(Registration&&) noexcept = default;
Registration& Registration::operator=(Registration&&) noexcept = default;
Registration::~Registration() = default;

Result<Registration> Registration::precompute(const TriangleMesh& mesh, const TriangleMesh& target,
                                              const Markers* markers,
                                              const RegistrationOptions& o) {
  DEFORM_RETURN_IF_ERROR(check_options(o));
  DEFORM_RETURN_IF_ERROR(check_triangles(mesh.V, mesh.F));
  {
    const Status s = check_triangles(target.V, target.F);
    if (!s.is_ok()) return s.with_context("target");
  }
  if (mesh.vertex_count() == 0) return invalid_argument("register needs a mesh with vertices");
  if (target.vertex_count() == 0) return invalid_argument("the target has no vertices");
  if (o.matching == Match::Pairs && target.vertex_count() != mesh.vertex_count()) {
    return invalid_argument("matching=pairs maps vertex i to target vertex i: the target has " +
                            std::to_string(target.vertex_count()) + " vertices, the mesh " +
                            std::to_string(mesh.vertex_count()) +
                            " (use matching=closest or markers for another vertex count)");
  }
  if (o.matching == Match::Markers && (!markers || markers->empty()))
    return invalid_argument("matching=markers needs marker pairs (the input 'markers')");
  if (markers) {
    for (std::size_t k = 0; k < markers->size(); ++k) {
      const auto [i, j] = (*markers)[k];
      if (i < 0 || i >= mesh.vertex_count() || j < 0 || j >= target.vertex_count()) {
        return invalid_argument("marker pair " + std::to_string(k) + " (" + std::to_string(i) +
                                " " + std::to_string(j) + ") is out of range: the mesh has " +
                                std::to_string(mesh.vertex_count()) + " vertices, the target " +
                                std::to_string(target.vertex_count()));
      }
    }
  }
  auto d = std::make_unique<Data>();
  d->o = o;
  d->n = mesh.vertex_count();
  d->X0 = mesh.V;
  d->F = mesh.F;
  d->T = target.V;
  d->diag = bounding_box(mesh.V).diagonal();
  if (!(d->diag > 0)) d->diag = 1;
  if (markers) d->markers = *markers;
  if (o.matching == Match::Closest) {
    auto bvh = TriangleBvh::build(target);
    if (!bvh.is_ok()) return bvh.status().with_context("matching=closest: the target");
    d->bvh.emplace(std::move(bvh).value());
    d->query_order = morton_order(d->X0);
  }
  d->adjacency = vertex_adjacency(d->n, mesh.F);
  switch (o.regularizer) {
    case Reg::TikhonovInitial:
    case Reg::TikhonovPrevious: {
      d->K.resize(d->n, d->n);
      d->K.setIdentity();
      break;
    }
    case Reg::Laplacian: {
      d->U = umbrella_operator(d->adjacency);
      d->K = Eigen::SparseMatrix<double>(d->U.transpose()) * d->U;
      d->delta = d->U * d->X0;
      d->Ktr = d->U.transpose() * d->delta;
      break;
    }
    case Reg::Arap: {
      d->K = 2 * uniform_laplacian(d->adjacency);
      if (!o.point_to_plane && o.solver.backend != CholeskyBackend::Eigen) {
        auto order = fill_reducing_order(d->adjacency, o.solver.ordering);
        if (!order.is_ok()) return order.status().with_context("register: ordering");
        d->order = std::move(order).value();
      }
      break;
    }
  }
  d->K.makeCompressed();
  return Registration(std::unique_ptr<const Data>(std::move(d)));
}

RegistrationState Registration::make_state() const {
  RegistrationState s;
  s.owner = data_.get();
  if (data_->bvh) {
    s.query_order = data_->query_order;
    s.tracks.assign(to_size(data_->n), ClosestTrack{});
  }
  return s;
}

double Registration::stiffness(int k) const {
  const RegistrationOptions& o = data_->o;
  if (o.stages == 1) return o.stiffness;
  const int s = std::min(k / o.stage_iterations, o.stages - 1);
  if (s == o.stages - 1) return o.stiffness_final;
  return o.stiffness * std::pow(o.stiffness_final / o.stiffness, double(s) / (o.stages - 1));
}

int Registration::schedule_length() const {
  return data_->o.stages * data_->o.stage_iterations;
}
int Registration::vertex_count() const {
  return data_->n;
}
const RegistrationOptions& Registration::options() const {
  return data_->o;
}
std::size_t Registration::memory_bytes() const {
  return sizeof(*this) + data_->memory_bytes();
}

Result<RegistrationStep> Registration::step(Eigen::MatrixX3d& X, RegistrationState& st,
                                            WorkerPool* pool) const {
  const auto start = Clock::now();
  const Data& d = *data_;
  const RegistrationOptions& o = d.o;
  if (st.owner != data_.get())
    return invalid_argument("the registration state was not made by this registration");
  if (X.rows() != d.n) {
    return invalid_argument("positions: " + std::to_string(X.rows()) + " rows for " +
                            std::to_string(d.n) + " vertices");
  }
  for (Eigen::Index v = 0; v < X.rows(); ++v)
    if (!X.row(v).allFinite())
      return invalid_argument("positions: vertex " + std::to_string(v) + " is not finite");
  const int n = d.n;
  RegistrationStep out;
  out.iteration = st.iterations;
  const double lambda = stiffness(st.iterations);
  out.stiffness = lambda;

  // Matching: the pairs of this iteration, from the incoming positions.
  std::vector<Pair> pairs;
  pairs.reserve(to_size(n) + d.markers.size());
  if (o.matching == Match::Pairs) {
    for (int i = 0; i < n; ++i)
      pairs.push_back({i, d.T.row(i), Eigen::Vector3d::Zero(), 1.0, false, false});
  } else if (o.matching == Match::Closest) {
    const bool by_angle = o.max_normal_angle < 180;
    const double min_cos = std::cos(o.max_normal_angle * kPi / 180);
    const Eigen::MatrixX3d N = by_angle ? vertex_normals(X, d.F) : Eigen::MatrixX3d();
    const double max2 = o.max_distance > 0 ? std::pow(o.max_distance * d.diag, 2)
                                           : std::numeric_limits<double>::infinity();
    std::vector<SurfacePoint> found(to_size(n));
    // The queries alone, in the state's order (their triangles then come from cache); what
    // each answer is checked against (the vertex normals) is read afterwards in vertex order.
    parallel_blocks(pool, n, kBlock, [&](int, int begin, int end) {
      for (int k = begin; k < end; ++k) {
        // The positions a few queries ahead, scattered in X by vertex id, are fetched early.
        constexpr int kAhead = 8;
        if (k + kAhead < end) {
          const int ahead = st.query_order[to_size(k + kAhead)];
          for (int c = 0; c < 3; ++c) __builtin_prefetch(&X(ahead, c));
        }
        const int i = st.query_order[to_size(k)];
        found[to_size(i)] = d.bvh->closest(X.row(i).transpose(), st.tracks[to_size(k)]);
      }
    });
    if (st.iterations == 0) {
      // From now on in the memory order of the triangles found (each answer moves little
      // between iterations), the tracks with their vertices.
      std::vector<int> by(to_size(n));
      for (int k = 0; k < n; ++k) by[to_size(k)] = k;
      std::stable_sort(by.begin(), by.end(), [&](int x, int y) {
        return d.bvh->memory_rank(st.tracks[to_size(x)].last) <
               d.bvh->memory_rank(st.tracks[to_size(y)].last);
      });
      std::vector<int> order(to_size(n));
      std::vector<ClosestTrack> tracks(to_size(n));
      for (int k = 0; k < n; ++k) {
        order[to_size(k)] = st.query_order[to_size(by[to_size(k)])];
        tracks[to_size(k)] = st.tracks[to_size(by[to_size(k)])];
      }
      st.query_order = std::move(order);
      st.tracks = std::move(tracks);
    }
    for (int i = 0; i < n; ++i) {
      const SurfacePoint& sp = found[to_size(i)];
      const Eigen::Vector3d nt = d.bvh->face_normal(sp.face);
      bool reject = sp.distance2 > max2;
      if (by_angle && !reject) {
        const Eigen::Vector3d nv = N.row(i);
        reject = nv.squaredNorm() > 0 && nt.squaredNorm() > 0 && nv.dot(nt) < min_cos;
      }
      if (reject) {
        // Held where it is, with the weight of a match (header).
        ++out.rejected;
        pairs.push_back({i, X.row(i), Eigen::Vector3d::Zero(), 1.0, false, true});
        continue;
      }
      pairs.push_back({i, sp.point, nt, 1.0, o.point_to_plane && nt.squaredNorm() > 0, false});
    }
  }
  for (const auto& [i, j] : d.markers)
    pairs.push_back({i, d.T.row(j), Eigen::Vector3d::Zero(), o.marker_weight, false, false});
  out.matched = static_cast<int>(pairs.size()) - out.rejected;

  // The regularizer's right-hand side (divided by lambda) and, for arap, the local step.
  Eigen::MatrixX3d r(n, 3);
  std::vector<Eigen::Matrix3d> R;
  const bool keep_definite = o.regularizer == Reg::Laplacian || o.regularizer == Reg::Arap;
  const VertexAdjacency& a = d.adjacency;
  switch (o.regularizer) {
    case Reg::TikhonovInitial: r = d.X0; break;
    case Reg::TikhonovPrevious: r = X; break;
    case Reg::Laplacian: r = d.Ktr; break;
    case Reg::Arap: {
      R.resize(to_size(n));
      parallel_blocks(pool, n, kBlock, [&](int, int begin, int end) {
        for (int i = begin; i < end; ++i) {
          Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
          for (int p = a.offsets[to_size(i)]; p < a.offsets[to_size(i) + 1]; ++p) {
            const int j = a.neighbors[to_size(p)];
            S += (X.row(i) - X.row(j)).transpose() * (d.X0.row(i) - d.X0.row(j));
          }
          R[to_size(i)] = fit_rotation(S);
        }
      });
      parallel_blocks(pool, n, kBlock, [&](int, int begin, int end) {
        for (int i = begin; i < end; ++i) {
          Eigen::Vector3d b = Eigen::Vector3d::Zero();
          for (int p = a.offsets[to_size(i)]; p < a.offsets[to_size(i) + 1]; ++p) {
            const int j = a.neighbors[to_size(p)];
            b += (R[to_size(i)] + R[to_size(j)]) * (d.X0.row(i) - d.X0.row(j)).transpose();
          }
          r.row(i) = b.transpose();
        }
      });
      break;
    }
  }
  double local_ms = ms_since(start);

  // The system (lambda K + M) x = lambda r + M c, and its solve.
  const auto t0 = Clock::now();
  const double eps = keep_definite ? kKeepDefinite * lambda : 0.0;
  Eigen::MatrixX3d B = lambda * r + eps * X;
  Eigen::MatrixX3d Xn(n, 3);
  if (!o.point_to_plane) {
    std::vector<double> mu(to_size(n), 0.0);
    for (const Pair& q : pairs) {
      mu[to_size(q.i)] += q.w;
      B.row(q.i) += q.w * q.c.transpose();
    }
    const bool reuse = st.factor && st.factor_stiffness == lambda && st.factor_weights == mu;
    if (!reuse) {
      Eigen::SparseMatrix<double> A = lambda * d.K;
      for (int i = 0; i < n; ++i) A.coeffRef(i, i) += mu[to_size(i)] + eps;
      auto f = SparseCholesky::factorize(A, o.solver, d.order.empty() ? nullptr : &d.order);
      if (!f.is_ok())
        return f.status().with_context("register: outer iteration " +
                                       std::to_string(out.iteration));
      st.factor.emplace(std::move(f).value());
      st.workspace = st.factor->make_workspace();
      st.factor_stiffness = lambda;
      st.factor_weights = std::move(mu);
      out.refactorized = true;
    }
    DEFORM_RETURN_IF_ERROR(st.factor->solve(B, Xn, st.workspace));
  } else {
    // Interleaved unknowns 3 i + a; column 0 of the solver's right-hand side.
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(to_size(3 * d.K.nonZeros() + 9 * n));
    for (int col = 0; col < n; ++col)
      for (Eigen::SparseMatrix<double>::InnerIterator it(d.K, col); it; ++it)
        for (int a = 0; a < 3; ++a)
          trip.emplace_back(3 * it.row() + a, 3 * col + a, lambda * it.value());
    Eigen::MatrixX3d B3 = Eigen::MatrixX3d::Zero(3 * n, 3);
    for (int i = 0; i < n; ++i)
      for (int a = 0; a < 3; ++a) {
        trip.emplace_back(3 * i + a, 3 * i + a, eps);
        B3(3 * i + a, 0) = B(i, a);
      }
    for (const Pair& q : pairs) {
      if (q.plane) {
        const Eigen::Matrix3d Nn = q.w * q.n * q.n.transpose();
        const Eigen::Vector3d rhs = Nn * q.c;
        for (int a = 0; a < 3; ++a) {
          B3(3 * q.i + a, 0) += rhs[a];
          for (int b = 0; b < 3; ++b) trip.emplace_back(3 * q.i + a, 3 * q.i + b, Nn(a, b));
        }
      } else {
        for (int a = 0; a < 3; ++a) {
          B3(3 * q.i + a, 0) += q.w * q.c[a];
          trip.emplace_back(3 * q.i + a, 3 * q.i + a, q.w);
        }
      }
    }
    Eigen::SparseMatrix<double> A(3 * n, 3 * n);
    A.setFromTriplets(trip.begin(), trip.end());
    auto f = SparseCholesky::factorize(A, o.solver);
    if (!f.is_ok())
      return f.status().with_context("register: outer iteration " + std::to_string(out.iteration));
    st.factor.emplace(std::move(f).value());
    st.workspace = st.factor->make_workspace();
    st.factor_stiffness = -1;  // never reused: the normals change every iteration
    st.factor_weights.clear();
    out.refactorized = true;
    DEFORM_RETURN_IF_ERROR(st.factor->solve(B3, B3, st.workspace));
    for (int i = 0; i < n; ++i)
      for (int a = 0; a < 3; ++a) Xn(i, a) = B3(3 * i + a, 0);
  }
  const double global_ms = ms_since(t0);
  if (!Xn.allFinite())
    return numerical_failure("register: the positions after outer iteration " +
                             std::to_string(out.iteration) + " are not finite");

  // The energy terms at the new positions.
  const auto t1 = Clock::now();
  double matching = 0, distance = 0;
  for (const Pair& q : pairs) {
    const Eigen::Vector3d e = Xn.row(q.i).transpose() - q.c;
    const double m = q.plane ? std::abs(e.dot(q.n)) : e.norm();
    matching += q.w * m * m;
    if (!q.held) distance += m;
  }
  double reg = 0;
  switch (o.regularizer) {
    case Reg::TikhonovInitial:
    case Reg::TikhonovPrevious: reg = (Xn - r).squaredNorm(); break;
    case Reg::Laplacian: reg = (d.U * Xn - d.delta).squaredNorm(); break;
    case Reg::Arap: {
      // Partial sums per block, added in block order: the same total for any thread count.
      std::vector<double> partial(to_size((n + kBlock - 1) / kBlock), 0.0);
      parallel_blocks(pool, n, kBlock, [&](int, int begin, int end) {
        double e = 0;
        for (int i = begin; i < end; ++i)
          for (int p = a.offsets[to_size(i)]; p < a.offsets[to_size(i) + 1]; ++p) {
            const int j = a.neighbors[to_size(p)];
            e += ((Xn.row(i) - Xn.row(j)).transpose() -
                  R[to_size(i)] * (d.X0.row(i) - d.X0.row(j)).transpose())
                     .squaredNorm();
          }
        partial[to_size(begin / kBlock)] = e;
      });
      for (double e : partial) reg += e;
      break;
    }
  }
  local_ms += ms_since(t1);
  const double norm = n * d.diag * d.diag;
  out.matching = matching / norm;
  out.regularizer = lambda * reg / norm;
  out.total = out.matching + out.regularizer;
  out.mean_distance = out.matched == 0 ? 0 : distance / out.matched / d.diag;
  if (!std::isfinite(out.total))
    return numerical_failure("register: the energy of outer iteration " +
                             std::to_string(out.iteration) + " is not finite");
  X = std::move(Xn);
  ++st.iterations;
  out.ms = ms_since(start);
  out.local_ms = local_ms;
  out.global_ms = global_ms;
  st.history.push_back(out);
  return out;
}

Result<Eigen::MatrixX3d> register_shape(const TriangleMesh& mesh, const TriangleMesh& target,
                                        const Registration::Markers* markers, int iterations,
                                        const RegistrationOptions& options,
                                        std::vector<RegistrationStep>* history) {
  DEFORM_ASSIGN_OR_RETURN(const Registration reg,
                          Registration::precompute(mesh, target, markers, options));
  RegistrationState st = reg.make_state();
  Eigen::MatrixX3d X = mesh.V;
  for (int k = 0; k < iterations; ++k) {
    auto s = reg.step(X, st);
    if (!s.is_ok()) return s.status();
  }
  if (history) *history = st.history;
  return X;
}

// ---------------------------------------------------------------------------------------------
// The registry's Model and Deformer.

namespace {

class RegistrationSolveState final : public SolveState {
 public:
  explicit RegistrationSolveState(RegistrationState s) : st(std::move(s)) {}
  const void* owner = nullptr;
  RegistrationState st;
  StatePool pool;
};

class RegistrationDeformer final : public Deformer {
 public:
  explicit RegistrationDeformer(std::shared_ptr<const Registration> reg) : reg_(std::move(reg)) {}
  const std::vector<int>& constrained() const override { return none_; }
  int vertex_count() const override { return reg_->vertex_count(); }
  bool iterative() const override { return true; }
  std::unique_ptr<SolveState> make_state() const override {
    auto s = std::make_unique<RegistrationSolveState>(reg_->make_state());
    s->owner = this;
    return s;
  }
  std::size_t memory_bytes() const override { return sizeof(*this); }

  Result<SolveReport> solve(const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                            const SolveOptions& options, SolveState& state) const override {
    const auto start = Clock::now();
    auto* s = detail::own_state<RegistrationSolveState>(state, this);
    if (!s) return detail::foreign_state();
    DEFORM_RETURN_IF_ERROR(check_solve_inputs(targets, X));
    const double p = options.drive.parameter;
    if (options.drive.kind != Drive::Kind::Parameter || !(p >= 1 && p <= 100000) ||
        std::floor(p) != p) {
      return invalid_argument(
          "method 'register' is driven by the parameter: the number of outer iterations to "
          "run, a whole number from 1 to 100000");
    }
    const int count = static_cast<int>(p);
    SolveReport report;
    report.stop_reason = StopReason::MaxIterations;
    const double tol = reg_->options().tolerance;
    for (int k = 0; k < count; ++k) {
      WorkerPool* pool =
          s->pool.get(options.threads, parallel_worthwhile(vertex_count(), kBlock), options.pool);
      DEFORM_ASSIGN_OR_RETURN(const RegistrationStep step, reg_->step(X, s->st, pool));
      report.iterations = k + 1;
      report.local_ms += step.local_ms;
      report.global_ms += step.global_ms;
      // Bounded like every report: past kEnergyHistory the newest iteration replaces the last.
      if (report.energies.size() + 4 > kEnergyHistory)
        report.energies.resize(report.energies.size() - 4);
      for (double e : {step.matching, step.regularizer, step.mean_distance, step.total})
        report.energies.push_back(e);
      report.energy = step.total;
      const auto& h = s->st.history;
      const bool past = s->st.iterations >= reg_->schedule_length();
      const double change = h.size() >= 2 ? std::abs(h[h.size() - 2].total - step.total) : 0;
      if (past && h.size() >= 2 && h[h.size() - 2].stiffness == step.stiffness &&
          (change <= tol * h[h.size() - 2].total || change <= kEnergyFloor)) {
        report.converged = true;
        report.stop_reason = StopReason::Converged;
        break;
      }
      if (k + 1 < count && options.should_stop && options.should_stop()) {
        report.stop_reason = StopReason::Cancelled;
        break;
      }
    }
    report.total_ms = ms_since(start);
    return report;
  }

 private:
  std::shared_ptr<const Registration> reg_;
  std::vector<int> none_;
};

class RegistrationModel final : public Model {
 public:
  explicit RegistrationModel(std::shared_ptr<const Registration> reg) : reg_(std::move(reg)) {}
  const std::string& method() const override { return kMethodName; }
  int vertex_count() const override { return reg_->vertex_count(); }
  std::size_t memory_bytes() const override { return sizeof(*this) + reg_->memory_bytes(); }
  Result<std::unique_ptr<Deformer>> factorize(const std::vector<int>& constrained) const override {
    if (!constrained.empty()) {
      return invalid_argument("method 'register' takes no constrained vertices (got " +
                              std::to_string(constrained.size()) + ", the first " +
                              std::to_string(constrained.front()) +
                              "): the fit follows its matching terms; remove the groups");
    }
    return std::unique_ptr<Deformer>(new RegistrationDeformer(reg_));
  }

 private:
  std::shared_ptr<const Registration> reg_;
};

Result<std::unique_ptr<Model>> prepare_register(const MethodSpec&, const OptionReader& r,
                                                const Mesh& mesh, const MethodOptions&,
                                                const ModelInputs& inputs) {
  if (!inputs.target) {
    return invalid_argument(
        "method 'register' needs the shape to fit: upload it as the auxiliary input 'target'");
  }
  RegistrationOptions o;
  DEFORM_ASSIGN_OR_RETURN(o.solver, read_solver(r));
  DEFORM_ASSIGN_OR_RETURN(const int matching, r.get_enum("matching"));
  DEFORM_ASSIGN_OR_RETURN(const int regularizer, r.get_enum("regularizer"));
  o.matching = static_cast<Match>(matching);  // choices in enum order
  o.regularizer = static_cast<Reg>(regularizer);
  DEFORM_ASSIGN_OR_RETURN(o.point_to_plane, r.get_bool("point_to_plane"));
  constexpr double kInf = std::numeric_limits<double>::infinity();
  DEFORM_ASSIGN_OR_RETURN(o.stiffness, r.get_double("stiffness", 0.0, true, kInf));
  DEFORM_ASSIGN_OR_RETURN(o.stiffness_final, r.get_double("stiffness_final", 0.0, true, kInf));
  DEFORM_ASSIGN_OR_RETURN(o.stages, r.get_int("stages", 1, 1000));
  DEFORM_ASSIGN_OR_RETURN(o.stage_iterations, r.get_int("stage_iterations", 1, 100000));
  DEFORM_ASSIGN_OR_RETURN(o.max_distance, r.get_double("max_distance", 0.0, false, kInf));
  DEFORM_ASSIGN_OR_RETURN(o.max_normal_angle, r.get_double("max_normal_angle", 0.0, true, 180));
  DEFORM_ASSIGN_OR_RETURN(o.marker_weight, r.get_double("marker_weight", 0.0, true, kInf));
  DEFORM_ASSIGN_OR_RETURN(o.tolerance, r.get_double("tolerance", 0.0, false, kInf));
  return make_registration_model(std::get<TriangleMesh>(mesh), *inputs.target, inputs.markers, o);
}

}  // namespace

Result<std::unique_ptr<Model>> make_registration_model(const TriangleMesh& mesh,
                                                       const TriangleMesh& target,
                                                       const Registration::Markers* markers,
                                                       const RegistrationOptions& options) {
  DEFORM_ASSIGN_OR_RETURN(Registration reg,
                          Registration::precompute(mesh, target, markers, options));
  return std::unique_ptr<Model>(
      new RegistrationModel(std::make_shared<const Registration>(std::move(reg))));
}

const std::vector<RegistrationStep>& registration_history(const SolveState& state) {
  static const std::vector<RegistrationStep> kNone;
  const auto* s = dynamic_cast<const RegistrationSolveState*>(&state);
  return s ? s->st.history : kNone;
}

MethodSpec register_spec() {
  MethodSpec m{
      kMethodName,
      "Registration with deformation energies: fits the session's mesh to the input 'target' "
      "(any vertex count) by a matching term (closest points recomputed every outer iteration "
      "with distance and normal-angle rejection, point to point or point to plane; pairs i -> "
      "i; or the input 'markers') plus a regularizer (arap, laplacian, tikhonov to the initial "
      "or the previous positions) weighted by a schedule from stiff to loose; the parameter is "
      "the number of outer iterations a solve runs; energies: matching, regularizer, mean "
      "distance, total per iteration",
      true,
      true,
      false,
      {{"matching",
        "enum",
        "closest",
        {"closest", "pairs", "markers"},
        "closest: closest points on the target's triangles, every outer iteration; pairs: "
        "vertex i -> target vertex i (same count); markers: the input 'markers' only"},
       {"point_to_plane",
        "bool",
        "false",
        {},
        "closest points: penalize the distance along the target's normal only"},
       {"regularizer",
        "enum",
        "arap",
        {"arap", "laplacian", "tikhonov_initial", "tikhonov_previous"},
        "arap (uniform weights), laplacian (the rest's differential coordinates), "
        "tikhonov_initial |x - x0|^2, tikhonov_previous |x - x_prev|^2"},
       {"stiffness", "double", "1", {}, "the regularizer's weight in the first stage, > 0"},
       {"stiffness_final",
        "double",
        "0.01",
        {},
        "the weight of the last stage and after, > 0 (geometric steps in between)"},
       {"stages", "int", "5", {}, "weights in the schedule, 1 to 1000"},
       {"stage_iterations", "int", "4", {}, "outer iterations per weight, 1 to 100000"},
       {"max_distance",
        "double",
        "0.1",
        {},
        "reject closest points farther than this times the mesh's bounding-box diagonal; 0 = "
        "never"},
       {"max_normal_angle",
        "double",
        "90",
        {},
        "reject closest points whose normals differ by more than this many degrees, (0, 180]; "
        "180 = never"},
       {"marker_weight", "double", "1", {}, "weight of each marker pair, > 0"},
       {"tolerance",
        "double",
        "1e-6",
        {},
        "past the schedule, converged when the total changes by at most this relative; >= 0"},
       solver_option(),
       ordering_option(),
       threads_option()}};
  m.inputs = {"target"};
  m.optional_inputs = {"markers"};  // (session vertex, target vertex) pairs
  m.drives = {"parameter"};
  m.prepare = prepare_register;
  return m;
}

}  // namespace deform
