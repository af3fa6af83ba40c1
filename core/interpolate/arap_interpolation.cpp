#include "interpolate/arap_interpolation.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SparseCore>
#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>

#include "common/index.h"
#include "common/timing.h"
#include "deform/constraint_split.h"
#include "deform/method_options.h"
#include "deform/rotation_fit.h"
#include "deform/solve_common.h"
#include "laplacian/mesh_checks.h"
#include "linalg/worker_pool.h"
#include "mesh/components.h"
#include "mesh/triangle_shape.h"
#include "transfer/triangle_frames.h"

namespace deform {

namespace {
const std::string kMethodName = "interpolate";
constexpr double kPi = 3.14159265358979323846;
// A tet carries no frame when |volume| <= this times its longest edge cubed.
constexpr double kFlatTet = 1e-14;
// Elements or vertices per block of the parallel loops (parallel_blocks, worker_pool.h).
constexpr int kBlock = 2048;
}  // namespace

struct ArapInterpolation::Data {
  InterpolationOptions options;
  int n = 0;
  int corners = 3;  // 3: triangles, 4: tets
  Eigen::Index elements = 0;
  std::vector<int> ids;  // corners per element
  // The corner slots (e * corners + k) of each vertex's kept elements, ascending:
  // incidence[incidence_start[v] .. incidence_start[v + 1]).
  std::vector<int> incidence_start, incidence;
  std::vector<char> kept;      // per element: has a frame
  std::vector<double> weight;  // rest area / volume (0 when not kept)
  // Per element and corner k: vol g_k and vol S g_k (g_k the gradient of corner k's hat
  // function), 3 doubles each, corners per element.
  std::vector<double> h, s;
  std::vector<double> grad;                   // g_k, same layout (the energy)
  std::vector<double> S;                      // 9 per element, row-major
  std::vector<double> normal;                 // triangles: unit rest normal, 3 per element
  std::vector<double> axis;                   // 3 per element
  std::vector<double> angle;                  // phi_e
  Eigen::MatrixX3d P, Q;                      // the two poses
  Components components;                      // of the kept elements
  std::vector<int> pinned;                    // per component, its smallest vertex
  std::vector<Eigen::Vector3d> mean0, mean1;  // per component, its vertex mean in each pose
  std::vector<int> size;                      // per component
  ConstraintSplit split;
  Coupling coupling;
  std::optional<SparseCholesky> solver;  // none when every vertex is pinned
  double norm = 1;
  int flipped = 0, long_way = 0, skipped = 0;
  double max_angle = 0, precompute_ms = 0, factorize_ms = 0;

  std::size_t memory_bytes() const {
    const std::size_t doubles = weight.size() + h.size() + s.size() + grad.size() + S.size() +
                                normal.size() + axis.size() + angle.size() +
                                to_size(P.size() + Q.size()) + 3 * (mean0.size() + mean1.size());
    const std::size_t ints = ids.size() + incidence_start.size() + incidence.size() +
                             components.label.size() + pinned.size() + size.size();
    return sizeof(*this) + doubles * sizeof(double) + ints * sizeof(int) + kept.size() +
           split.memory_bytes() + coupling.memory_bytes() + (solver ? solver->memory_bytes() : 0);
  }
};

namespace {

using Data = ArapInterpolation::Data;

// An element's edge matrix: corner k - corner 0 for k = 1..corners-1; a triangle's third column
// is Sumner's scaled normal (transfer/triangle_frames.h; zero for a degenerate triangle).
Eigen::Matrix3d edge_matrix(const Eigen::MatrixX3d& V, const int* f, int corners) {
  if (corners == 3) return triangle_frame(V.row(f[0]), V.row(f[1]), V.row(f[2]));
  Eigen::Matrix3d E;
  for (int k = 1; k < 4; ++k) E.col(k - 1) = (V.row(f[k]) - V.row(f[0])).transpose();
  return E;
}

bool has_frame(const Eigen::MatrixX3d& V, const int* f, int corners) {
  if (corners == 3) return !weightless_triangle(V.row(f[0]), V.row(f[1]), V.row(f[2]));
  double longest = 0;
  for (int a = 0; a < 4; ++a)
    for (int b = a + 1; b < 4; ++b) longest = std::max(longest, (V.row(f[a]) - V.row(f[b])).norm());
  const Eigen::Matrix3d E = edge_matrix(V, f, 4);
  return std::abs(E.determinant()) / 6 > kFlatTet * longest * longest * longest;
}

// Pairs of kept elements sharing a facet (tets: a triangle, triangles: an edge), as adjacency
// lists.
std::vector<std::vector<int>> dual_graph(const Data& d) {
  const int facet = d.corners - 1;
  std::vector<std::pair<std::array<int, 3>, int>> keys;
  keys.reserve(to_size(d.elements) * to_size(d.corners));
  for (Eigen::Index e = 0; e < d.elements; ++e) {
    if (!d.kept[e]) continue;
    const int* f = &d.ids[to_size(e * d.corners)];
    for (int skip = 0; skip < d.corners; ++skip) {
      std::array<int, 3> key{-1, -1, -1};
      int m = 0;
      for (int k = 0; k < d.corners; ++k)
        if (k != skip) key[m++] = f[k];
      // Sorted by hand (two or three entries; std::sort on a prefix trips GCC's bounds
      // analysis here).
      if (key[0] > key[1]) std::swap(key[0], key[1]);
      if (facet == 3) {
        if (key[1] > key[2]) std::swap(key[1], key[2]);
        if (key[0] > key[1]) std::swap(key[0], key[1]);
      }
      keys.emplace_back(key, static_cast<int>(e));
    }
  }
  std::sort(keys.begin(), keys.end());
  std::vector<std::vector<int>> adj(to_size(d.elements));
  for (std::size_t i = 0; i < keys.size();) {
    std::size_t j = i;
    while (j < keys.size() && keys[j].first == keys[i].first) ++j;
    for (std::size_t a = i; a < j; ++a)
      for (std::size_t b = a + 1; b < j; ++b) {
        adj[keys[a].second].push_back(keys[b].second);
        adj[keys[b].second].push_back(keys[a].second);
      }
    i = j;
  }
  return adj;
}

// The continuity rule (header): each element's quaternion sign, breadth first from the
// smallest rotation of each component of the dual graph; fills d.axis and d.angle.
void choose_rotation_paths(const std::vector<Eigen::Quaterniond>& q, Data& d) {
  const std::vector<std::vector<int>> adj = dual_graph(d);
  std::vector<int> order;
  for (Eigen::Index e = 0; e < d.elements; ++e)
    if (d.kept[e]) order.push_back(static_cast<int>(e));
  // Smallest angle first: the largest |w|.
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return std::abs(q[a].w()) > std::abs(q[b].w()); });
  std::vector<Eigen::Vector4d> chosen(to_size(d.elements), Eigen::Vector4d::Zero());
  std::vector<char> seen(to_size(d.elements), 0);
  std::deque<int> queue;
  for (int root : order) {
    if (seen[root]) continue;
    seen[root] = 1;
    chosen[root] = q[root].coeffs();  // (x, y, z, w)
    if (chosen[root][3] < 0) chosen[root] = -chosen[root];
    queue.push_back(root);
    while (!queue.empty()) {
      const int e = queue.front();
      queue.pop_front();
      for (int nb : adj[e]) {
        if (seen[nb]) continue;
        seen[nb] = 1;
        chosen[nb] = q[nb].coeffs();
        if (chosen[nb].dot(chosen[e]) < 0) chosen[nb] = -chosen[nb];
        queue.push_back(nb);
      }
    }
  }
  d.axis.assign(3 * to_size(d.elements), 0.0);
  d.angle.assign(to_size(d.elements), 0.0);
  for (int e : order) {
    const Eigen::Vector3d v = chosen[e].head<3>();
    const double w = chosen[e][3];
    const double sn = v.norm();
    const double phi = 2 * std::atan2(sn, w);
    const Eigen::Vector3d a = sn > 0 ? Eigen::Vector3d(v / sn) : Eigen::Vector3d::UnitZ();
    for (int c = 0; c < 3; ++c) d.axis[3 * to_size(e) + to_size(c)] = a[c];
    d.angle[e] = phi;
    d.long_way += phi > kPi;
    d.max_angle = std::max(d.max_angle, phi);
  }
}

// R(angle) about the unit axis a (Rodrigues).
Eigen::Matrix3d axis_rotation(const double* a, double angle) {
  const double c = std::cos(angle), s = std::sin(angle), k = 1 - c;
  Eigen::Matrix3d R;
  R << c + k * a[0] * a[0], k * a[0] * a[1] - s * a[2], k * a[0] * a[2] + s * a[1],
      k * a[1] * a[0] + s * a[2], c + k * a[1] * a[1], k * a[1] * a[2] - s * a[0],
      k * a[2] * a[0] - s * a[1], k * a[2] * a[1] + s * a[0], c + k * a[2] * a[2];
  return R;
}

template <class Elements>
Status check_elements(const Eigen::MatrixX3d& V, const Elements& F);
template <>
Status check_elements(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F) {
  return check_triangles(V, F);
}
template <>
Status check_elements(const Eigen::MatrixX3d& V, const Eigen::MatrixX4i& T) {
  return check_tets(V, T);
}

template <class Elements>
Result<std::unique_ptr<Data>> build(const Eigen::MatrixX3d& P, const Elements& F,
                                    const Eigen::MatrixX3d& Q, const InterpolationOptions& o) {
  const auto start = Clock::now();
  DEFORM_RETURN_IF_ERROR(check_elements(P, F));
  if (P.rows() == 0) return invalid_argument("interpolate needs a mesh with vertices");
  if (Q.rows() != P.rows()) {
    return invalid_argument("pose 1 has " + std::to_string(Q.rows()) +
                            " vertices, the mesh (pose 0) " + std::to_string(P.rows()) +
                            ": the poses must share their vertices");
  }
  for (Eigen::Index v = 0; v < Q.rows(); ++v) {
    if (!Q.row(v).allFinite())
      return invalid_argument("pose 1: vertex " + std::to_string(v) + " is not finite");
  }
  auto d = std::make_unique<Data>();
  d->options = o;
  d->n = static_cast<int>(P.rows());
  d->corners = static_cast<int>(F.cols());
  d->elements = F.rows();
  d->P = P;
  d->Q = Q;
  const int c = d->corners;
  const std::size_t m = to_size(d->elements);
  d->ids.resize(m * to_size(c));
  for (Eigen::Index e = 0; e < d->elements; ++e)
    for (int k = 0; k < c; ++k) d->ids[to_size(e * c + k)] = F(e, k);
  d->kept.assign(m, 0);
  d->weight.assign(m, 0.0);
  d->h.assign(m * to_size(c) * 3, 0.0);
  d->s.assign(d->h.size(), 0.0);
  d->grad.assign(d->h.size(), 0.0);
  d->S.assign(9 * m, 0.0);
  if (c == 3) d->normal.assign(3 * m, 0.0);
  std::vector<Eigen::Quaterniond> quats(m, Eigen::Quaterniond::Identity());
  std::vector<Eigen::Triplet<double>> K;
  K.reserve(m * to_size(c * c));
  double norm = 0;
  Elements kept_elements(F.rows(), F.cols());
  Eigen::Index kept_count = 0;
  for (Eigen::Index e = 0; e < d->elements; ++e) {
    const int* f = &d->ids[to_size(e * c)];
    if (!has_frame(P, f, c)) {
      ++d->skipped;
      continue;
    }
    d->kept[e] = 1;
    kept_elements.row(kept_count++) = F.row(e);
    const Eigen::Matrix3d Pe = edge_matrix(P, f, c);
    const Eigen::Matrix3d Pinv = Pe.inverse();
    const Eigen::Matrix3d A = edge_matrix(Q, f, c) * Pinv;
    double vol = 0;
    if (c == 3) {
      const Eigen::Vector3d cr = Pe.col(0).cross(Pe.col(1));
      vol = cr.norm() / 2;
      const Eigen::Vector3d nh = cr.normalized();
      for (int a = 0; a < 3; ++a) d->normal[3 * to_size(e) + to_size(a)] = nh[a];
    } else {
      vol = std::abs(Pe.determinant()) / 6;
    }
    d->weight[e] = vol;
    norm += vol * (c == 3 ? 2 : 3);
    if (!(A.determinant() > 0)) ++d->flipped;
    const Eigen::Matrix3d R = fit_rotation(A);
    Eigen::Matrix3d Se = R.transpose() * A;
    Se = (0.5 * (Se + Se.transpose())).eval();
    quats[e] = Eigen::Quaterniond(R).normalized();
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) d->S[9 * to_size(e) + to_size(3 * a + b)] = Se(a, b);
    // Corner gradients: rows of P^{-1} for corners 1.., minus their sum for corner 0 (rows 1
    // and 2 of a triangle's P^{-1} lie in its plane: the normal column is orthogonal).
    std::array<Eigen::Vector3d, 4> g;
    g[0].setZero();
    for (int k = 1; k < c; ++k) {
      g[to_size(k)] = Pinv.row(k - 1).transpose();
      g[0] -= g[to_size(k)];
    }
    for (int k = 0; k < c; ++k) {
      const Eigen::Vector3d hk = vol * g[to_size(k)], sk = Se * hk;
      for (int a = 0; a < 3; ++a) {
        const std::size_t at = 3 * to_size(e * c + k) + to_size(a);
        d->h[at] = hk[a];
        d->s[at] = sk[a];
        d->grad[at] = g[to_size(k)][a];
      }
      for (int l = 0; l < c; ++l)
        K.emplace_back(f[k], f[l], vol * g[to_size(k)].dot(g[to_size(l)]));
    }
  }
  d->norm = norm > 0 ? norm : 1.0;
  d->incidence_start.assign(to_size(d->n) + 1, 0);
  for (Eigen::Index e = 0; e < d->elements; ++e)
    if (d->kept[e])
      for (int k = 0; k < c; ++k) ++d->incidence_start[to_size(d->ids[to_size(e * c + k)]) + 1];
  for (int v = 0; v < d->n; ++v)
    d->incidence_start[to_size(v) + 1] += d->incidence_start[to_size(v)];
  d->incidence.resize(to_size(d->incidence_start[to_size(d->n)]));
  {
    std::vector<int> fill(d->incidence_start.begin(), d->incidence_start.end() - 1);
    for (Eigen::Index e = 0; e < d->elements; ++e)
      if (d->kept[e])
        for (int k = 0; k < c; ++k)
          d->incidence[to_size(fill[to_size(d->ids[to_size(e * c + k)])]++)] =
              static_cast<int>(e * c + k);
  }
  kept_elements.conservativeResize(kept_count, F.cols());
  d->components = connected_components(d->n, kept_elements);
  choose_rotation_paths(quats, *d);

  const int nc = d->components.count;
  d->pinned.assign(to_size(nc), -1);
  d->size.assign(to_size(nc), 0);
  d->mean0.assign(to_size(nc), Eigen::Vector3d::Zero());
  d->mean1.assign(to_size(nc), Eigen::Vector3d::Zero());
  for (int v = 0; v < d->n; ++v) {
    const int l = d->components.label[to_size(v)];
    if (d->pinned[to_size(l)] < 0) d->pinned[to_size(l)] = v;
    ++d->size[to_size(l)];
    d->mean0[to_size(l)] += P.row(v).transpose();
    d->mean1[to_size(l)] += Q.row(v).transpose();
  }
  for (int l = 0; l < nc; ++l) {
    d->mean0[to_size(l)] /= d->size[to_size(l)];
    d->mean1[to_size(l)] /= d->size[to_size(l)];
  }
  // pinned is ascending: components are numbered by their smallest vertex.
  d->split = split_constraints(d->n, d->pinned);
  if (!d->split.unconstrained.empty()) {
    Eigen::SparseMatrix<double> L(d->n, d->n), Luu;
    L.setFromTriplets(K.begin(), K.end());
    split_matrix(L, d->split, Luu, d->coupling);
    const auto t0 = Clock::now();
    auto solver = SparseCholesky::factorize(Luu, o.solver);
    if (!solver.is_ok())
      return solver.status().with_context("interpolate: factorizing the normal equations");
    d->factorize_ms = ms_since(t0);
    d->solver.emplace(std::move(solver).value());
  }
  d->precompute_ms = ms_since(start);
  return d;
}

}  // namespace

ArapInterpolation::ArapInterpolation(std::unique_ptr<const Data> data) : data_(std::move(data)) {}
ArapInterpolation::ArapInterpolation(ArapInterpolation&&) noexcept = default;
ArapInterpolation& ArapInterpolation::operator=(ArapInterpolation&&) noexcept = default;
ArapInterpolation::~ArapInterpolation() = default;

Result<ArapInterpolation> ArapInterpolation::precompute(const Mesh& pose0,
                                                        const Eigen::MatrixX3d& pose1,
                                                        const InterpolationOptions& options) {
  Result<std::unique_ptr<Data>> d = std::visit(
      [&](const auto& m) {
        if constexpr (std::is_same_v<std::decay_t<decltype(m)>, TetMesh>) {
          return build(m.V, m.T, pose1, options);
        } else {
          return build(m.V, m.F, pose1, options);
        }
      },
      pose0);
  if (!d.is_ok()) return d.status();
  return ArapInterpolation(std::unique_ptr<const Data>(std::move(d).value()));
}

InterpolationScratch ArapInterpolation::make_scratch() const {
  InterpolationScratch s;
  s.owner = data_.get();
  s.b.setZero(data_->n, 3);
  s.free.setZero(to_index(data_->split.unconstrained.size()), 3);
  s.pinned.setZero(to_index(data_->split.constrained.size()), 3);
  s.rotations.assign(9 * to_size(data_->elements), 0.0);
  s.corners.assign(data_->h.size(), 0.0);
  if (data_->solver) s.workspace = data_->solver->make_workspace();
  return s;
}

Result<SolveReport> ArapInterpolation::shape(double t, Eigen::MatrixX3d& X,
                                             InterpolationScratch& scratch,
                                             WorkerPool* pool) const {
  const auto start = Clock::now();
  const Data& d = *data_;
  if (scratch.owner != data_.get())
    return invalid_argument("the interpolation scratch was not made by this interpolation");
  if (!std::isfinite(t)) return invalid_argument("the interpolation parameter t is not finite");
  const int c = d.corners;

  // Local pass: each element's interpolated map applied to its corner gradients,
  // b_i = sum_e vol_e A_e(t) g_{e,i} = sum_e R_e(t) ((1 - t) h + t s): per element into the
  // corner table, then gathered per vertex in element order (the sums do not depend on the
  // thread count).
  auto t0 = Clock::now();
  parallel_blocks(pool, static_cast<int>(d.elements), kBlock, [&](int, int begin, int end) {
    for (Eigen::Index e = begin; e < end; ++e) {
      if (!d.kept[e]) continue;
      const Eigen::Matrix3d R = axis_rotation(&d.axis[3 * to_size(e)], t * d.angle[e]);
      Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(&scratch.rotations[9 * to_size(e)]) =
          R;
      for (int k = 0; k < c; ++k) {
        const std::size_t at = 3 * to_size(e * c + k);
        const Eigen::Vector3d v((1 - t) * d.h[at] + t * d.s[at],
                                (1 - t) * d.h[at + 1] + t * d.s[at + 1],
                                (1 - t) * d.h[at + 2] + t * d.s[at + 2]);
        Eigen::Map<Eigen::Vector3d>(&scratch.corners[at]) = R * v;
      }
    }
  });
  scratch.b.resize(d.n, 3);
  parallel_blocks(pool, d.n, kBlock, [&](int, int begin, int end) {
    for (int v = begin; v < end; ++v) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (int q = d.incidence_start[to_size(v)]; q < d.incidence_start[to_size(v) + 1]; ++q)
        sum += Eigen::Map<const Eigen::Vector3d>(&scratch.corners[3 * to_size(d.incidence[q])]);
      scratch.b.row(v) = sum.transpose();
    }
  });
  double local_ms = ms_since(t0);

  // Global: the pinned vertices on their straight paths, the others from the normal equations.
  t0 = Clock::now();
  X.resize(d.n, 3);
  for (std::size_t k = 0; k < d.split.constrained.size(); ++k) {
    const int v = d.split.constrained[k];
    scratch.pinned.row(to_index(k)) = (1 - t) * d.P.row(v) + t * d.Q.row(v);
  }
  if (d.solver) {
    for (std::size_t r = 0; r < d.split.unconstrained.size(); ++r)
      scratch.free.row(to_index(r)) = scratch.b.row(d.split.unconstrained[r]);
    d.coupling.subtract_from(scratch.pinned, scratch.free);
    DEFORM_RETURN_IF_ERROR(d.solver->solve(scratch.free, scratch.free, scratch.workspace, pool));
  }
  for (std::size_t r = 0; r < d.split.unconstrained.size(); ++r)
    X.row(d.split.unconstrained[r]) = scratch.free.row(to_index(r));
  for (std::size_t k = 0; k < d.split.constrained.size(); ++k)
    X.row(d.split.constrained[k]) = scratch.pinned.row(to_index(k));
  const double global_ms = ms_since(t0);
  if (d.options.anchor == InterpolationOptions::Anchor::Centroid) {
    std::vector<Eigen::Vector3d> shift(to_size(d.components.count), Eigen::Vector3d::Zero());
    for (int v = 0; v < d.n; ++v) shift[to_size(d.components.label[to_size(v)])] -= X.row(v);
    for (int l = 0; l < d.components.count; ++l) {
      shift[to_size(l)] = shift[to_size(l)] / d.size[to_size(l)] + (1 - t) * d.mean0[to_size(l)] +
                          t * d.mean1[to_size(l)];
    }
    for (int v = 0; v < d.n; ++v)
      X.row(v) += shift[to_size(d.components.label[to_size(v)])].transpose();
  }
  if (!X.allFinite()) return numerical_failure("the interpolated shape is not finite");

  // The energy E(x(t)) (header), per block of elements, the blocks added in order.
  t0 = Clock::now();
  const int blocks = static_cast<int>((d.elements + kBlock - 1) / kBlock);
  scratch.partial.assign(to_size(blocks), 0.0);
  parallel_blocks(pool, static_cast<int>(d.elements), kBlock, [&](int b, int begin, int end) {
    double sum = 0;
    for (Eigen::Index e = begin; e < end; ++e) {
      if (!d.kept[e]) continue;
      Eigen::Matrix3d G = Eigen::Matrix3d::Zero();
      for (int k = 0; k < c; ++k) {
        const std::size_t at = 3 * to_size(e * c + k);
        G += X.row(d.ids[to_size(e * c + k)]).transpose() *
             Eigen::RowVector3d(d.grad[at], d.grad[at + 1], d.grad[at + 2]);
      }
      const Eigen::Matrix3d Se =
          Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(&d.S[9 * to_size(e)]);
      Eigen::Matrix3d M = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(
                              &scratch.rotations[9 * to_size(e)]) *
                          ((1 - t) * Eigen::Matrix3d::Identity() + t * Se);
      if (c == 3) {
        const Eigen::Vector3d nh(d.normal[3 * to_size(e)], d.normal[3 * to_size(e) + 1],
                                 d.normal[3 * to_size(e) + 2]);
        M -= (M * nh) * nh.transpose();
      }
      sum += d.weight[e] * (G - M).squaredNorm();
    }
    scratch.partial[to_size(b)] = sum;
  });
  double energy = 0;
  for (double p : scratch.partial) energy += p;
  local_ms += ms_since(t0);
  if (!std::isfinite(energy)) return numerical_failure("the interpolation energy is not finite");
  SolveReport report = detail::direct_report(global_ms, energy, d.norm, start);
  report.local_ms = local_ms;
  return report;
}

int ArapInterpolation::vertex_count() const {
  return data_->n;
}
int ArapInterpolation::element_count() const {
  return static_cast<int>(data_->elements);
}
const std::vector<double>& ArapInterpolation::rotation_angles() const {
  return data_->angle;
}
std::size_t ArapInterpolation::memory_bytes() const {
  return sizeof(*this) + data_->memory_bytes();
}

std::map<std::string, double> ArapInterpolation::figures() const {
  const Data& d = *data_;
  return {{"elements_flipped", d.flipped},    {"elements_long_way", d.long_way},
          {"elements_skipped", d.skipped},    {"max_angle_degrees", d.max_angle * 180 / kPi},
          {"precompute_ms", d.precompute_ms}, {"factorize_ms", d.factorize_ms}};
}

Result<std::vector<Eigen::MatrixX3d>> interpolate_shapes(const Mesh& pose0,
                                                         const Eigen::MatrixX3d& pose1,
                                                         const std::vector<double>& ts,
                                                         const InterpolationOptions& options) {
  DEFORM_ASSIGN_OR_RETURN(const ArapInterpolation ip,
                          ArapInterpolation::precompute(pose0, pose1, options));
  InterpolationScratch scratch = ip.make_scratch();
  std::vector<Eigen::MatrixX3d> out(ts.size());
  for (std::size_t k = 0; k < ts.size(); ++k) {
    auto r = ip.shape(ts[k], out[k], scratch);
    if (!r.is_ok()) return r.status();
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// The registry's Model and Deformer.

namespace {

class InterpolationState final : public SolveState {
 public:
  explicit InterpolationState(InterpolationScratch s) : scratch(std::move(s)) {}
  const void* owner = nullptr;
  InterpolationScratch scratch;
  StatePool pool;
};

class InterpolationDeformer final : public Deformer {
 public:
  explicit InterpolationDeformer(std::shared_ptr<const ArapInterpolation> ip)
      : ip_(std::move(ip)) {}
  const std::vector<int>& constrained() const override { return none_; }
  int vertex_count() const override { return ip_->vertex_count(); }
  bool iterative() const override { return false; }
  std::unique_ptr<SolveState> make_state() const override {
    auto s = std::make_unique<InterpolationState>(ip_->make_scratch());
    s->owner = this;
    return s;
  }
  std::size_t memory_bytes() const override { return sizeof(*this); }

  Result<SolveReport> solve(const Eigen::MatrixX3d& targets, Eigen::MatrixX3d& X,
                            const SolveOptions& options, SolveState& state) const override {
    auto* st = detail::own_state<InterpolationState>(state, this);
    if (!st) return detail::foreign_state();
    DEFORM_RETURN_IF_ERROR(check_solve_inputs(targets, X));
    if (options.drive.kind != Drive::Kind::Parameter) {
      return invalid_argument(
          "method 'interpolate' is driven by the parameter t (SolveOptions::drive of kind "
          "Parameter): 0 gives the session's mesh, 1 the pose");
    }
    WorkerPool* pool = st->pool.get(
        options.threads, parallel_worthwhile(ip_->element_count(), kBlock), options.pool);
    return ip_->shape(options.drive.parameter, X, st->scratch, pool);
  }

 private:
  std::shared_ptr<const ArapInterpolation> ip_;
  std::vector<int> none_;
};

class InterpolationModel final : public Model {
 public:
  explicit InterpolationModel(std::shared_ptr<const ArapInterpolation> ip) : ip_(std::move(ip)) {}
  const std::string& method() const override { return kMethodName; }
  int vertex_count() const override { return ip_->vertex_count(); }
  std::map<std::string, double> precompute_figures() const override { return ip_->figures(); }
  std::size_t memory_bytes() const override { return sizeof(*this) + ip_->memory_bytes(); }
  Result<std::unique_ptr<Deformer>> factorize(const std::vector<int>& constrained) const override {
    if (!constrained.empty()) {
      return invalid_argument("method 'interpolate' takes no constrained vertices (got " +
                              std::to_string(constrained.size()) + ", the first " +
                              std::to_string(constrained.front()) +
                              "): its shape follows the parameter t alone; remove the groups");
    }
    return std::unique_ptr<Deformer>(new InterpolationDeformer(ip_));
  }

 private:
  std::shared_ptr<const ArapInterpolation> ip_;
};

Result<std::unique_ptr<Model>> prepare_interpolate(const MethodSpec&, const OptionReader& r,
                                                   const Mesh& mesh, const MethodOptions&,
                                                   const ModelInputs& inputs) {
  if (!inputs.pose) {
    return invalid_argument(
        "method 'interpolate' needs the second pose: upload it as the auxiliary input 'pose'");
  }
  if (!is_volume(mesh) && inputs.pose->F.rows() > 0) {
    const Eigen::MatrixX3i& F = std::get<TriangleMesh>(mesh).F;
    const Eigen::MatrixX3i& G = inputs.pose->F;
    if (G.rows() != F.rows()) {
      return invalid_argument("input 'pose' has " + std::to_string(G.rows()) +
                              " triangles, the mesh " + std::to_string(F.rows()) +
                              ": the poses must share their connectivity");
    }
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      if (F.row(f) != G.row(f)) {
        return invalid_argument("input 'pose': triangle " + std::to_string(f) +
                                " differs from the mesh's: the poses must share their "
                                "connectivity");
      }
    }
  }
  InterpolationOptions o;
  DEFORM_ASSIGN_OR_RETURN(o.solver, read_solver(r));
  DEFORM_ASSIGN_OR_RETURN(const int anchor, r.get_enum("anchor"));
  o.anchor =
      anchor == 0 ? InterpolationOptions::Anchor::Centroid : InterpolationOptions::Anchor::Vertex;
  return make_interpolation_model(mesh, inputs.pose->V, o);
}

}  // namespace

Result<std::unique_ptr<Model>> make_interpolation_model(const Mesh& pose0,
                                                        const Eigen::MatrixX3d& pose1,
                                                        const InterpolationOptions& options) {
  DEFORM_ASSIGN_OR_RETURN(ArapInterpolation ip,
                          ArapInterpolation::precompute(pose0, pose1, options));
  return std::unique_ptr<Model>(
      new InterpolationModel(std::make_shared<const ArapInterpolation>(std::move(ip))));
}

MethodSpec interpolate_spec() {
  MethodSpec m{
      kMethodName,
      "As-rigid-as-possible shape interpolation (Alexa, Cohen-Or & Levin 2000) from the "
      "session's mesh (t = 0) to the input 'pose' (t = 1, same vertices and elements): per "
      "element rotation interpolated by angle on the shortest path, kept continuous across "
      "neighbours, stretch linearly; positions by least squares, factorized once, one "
      "back-substitution per t; triangle and tetrahedral meshes; t outside [0, 1] extrapolates",
      false,
      true,
      true,
      {{"anchor",
        "enum",
        "centroid",
        {"centroid", "vertex"},
        "the translation of each connected component: its vertex mean (centroid) or its "
        "smallest vertex id (vertex) moves on the straight path between the poses"},
       solver_option(),
       ordering_option(),
       threads_option()}};
  m.inputs = {"pose"};
  m.drives = {"parameter"};
  m.prepare = prepare_interpolate;
  return m;
}

}  // namespace deform
