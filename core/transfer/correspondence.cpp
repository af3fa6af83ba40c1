#include "transfer/correspondence.h"

#include <Eigen/Geometry>
#include <Eigen/SparseCore>
#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <tuple>

#include "common/index.h"
#include "common/timing.h"
#include "deform/constraint_split.h"
#include "laplacian/mesh_checks.h"
#include "mesh/components.h"
#include "mesh/triangle_shape.h"
#include "transfer/point_grid.h"
#include "transfer/triangle_frames.h"

namespace deform {
namespace {

// The triangles that carry a frame in the rest pose.
std::vector<int> kept_triangles(const TriangleMesh& m) {
  std::vector<int> kept;
  kept.reserve(to_size(m.F.rows()));
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    if (!weightless_triangle(m.V.row(m.F(f, 0)), m.V.row(m.F(f, 1)), m.V.row(m.F(f, 2))))
      kept.push_back(static_cast<int>(f));
  }
  return kept;
}

Eigen::MatrixX3i rows_of(const Eigen::MatrixX3i& F, const std::vector<int>& ids) {
  Eigen::MatrixX3i out(to_index(ids.size()), 3);
  for (std::size_t i = 0; i < ids.size(); ++i) out.row(to_index(i)) = F.row(ids[i]);
  return out;
}

// Centroids and unit normals (zero for a collapsed triangle) of triangles F of X.
void centroids_normals(const Eigen::MatrixX3d& X, const Eigen::MatrixX3i& F, Eigen::MatrixX3d& C,
                       Eigen::MatrixX3d& N) {
  C.resize(F.rows(), 3);
  N.resize(F.rows(), 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = X.row(F(f, 0)), b = X.row(F(f, 1)), c = X.row(F(f, 2));
    C.row(f) = ((a + b + c) / 3).transpose();
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double len = n.norm();
    N.row(f) = len > 0 ? Eigen::RowVector3d(n.transpose() / len) : Eigen::RowVector3d::Zero();
  }
}

// Pairs (i, j), i < j, of rows of F sharing an edge (every pair around a non-manifold edge).
std::vector<std::pair<int, int>> edge_adjacent(const Eigen::MatrixX3i& F) {
  std::vector<std::tuple<int, int, int>> edges;  // (smaller vertex, larger vertex, triangle)
  edges.reserve(3 * to_size(F.rows()));
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      edges.emplace_back(std::min(a, b), std::max(a, b), static_cast<int>(f));
    }
  }
  std::sort(edges.begin(), edges.end());
  std::vector<std::pair<int, int>> adjacent;
  for (std::size_t s = 0; s < edges.size();) {
    std::size_t e = s + 1;
    while (e < edges.size() && std::get<0>(edges[e]) == std::get<0>(edges[s]) &&
           std::get<1>(edges[e]) == std::get<1>(edges[s]))
      ++e;
    for (std::size_t i = s; i < e; ++i)
      for (std::size_t j = i + 1; j < e; ++j)
        adjacent.emplace_back(std::get<2>(edges[i]), std::get<2>(edges[j]));
    s = e;
  }
  std::sort(adjacent.begin(), adjacent.end());
  adjacent.erase(std::unique(adjacent.begin(), adjacent.end()), adjacent.end());
  return adjacent;
}

Status check_options(const CorrespondenceOptions& o) {
  if (!(o.smoothness_weight > 0) || !std::isfinite(o.smoothness_weight))
    return invalid_argument("smoothness_weight must be finite and > 0");
  if (!(o.identity_weight >= 0) || !std::isfinite(o.identity_weight))
    return invalid_argument("identity_weight must be finite and >= 0");
  if (!(o.closest_weight > 0) || !std::isfinite(o.closest_weight))
    return invalid_argument("closest_weight must be finite and > 0");
  if (o.closest_steps < 0 || o.closest_steps > 100)
    return invalid_argument("closest_steps must be in [0, 100] (got " +
                            std::to_string(o.closest_steps) + ")");
  return Status::ok();
}

Status check_markers(const TriangleMesh& source, const TriangleMesh& target,
                     const std::vector<std::pair<int, int>>& markers) {
  if (markers.empty())
    return invalid_argument(
        "the correspondence of meshes of different connectivity needs "
        "markers (target vertex, source vertex pairs); none were given");
  std::vector<int> marked(to_size(source.vertex_count()), -1);
  for (std::size_t k = 0; k < markers.size(); ++k) {
    const auto [t, s] = markers[k];
    if (t < 0 || t >= target.vertex_count())
      return invalid_argument("marker " + std::to_string(k) + ": target vertex " +
                              std::to_string(t) + " is out of range [0, " +
                              std::to_string(target.vertex_count()) + ")");
    if (s < 0 || s >= source.vertex_count())
      return invalid_argument("marker " + std::to_string(k) + ": source vertex " +
                              std::to_string(s) + " is out of range [0, " +
                              std::to_string(source.vertex_count()) + ")");
    if (marked[to_size(s)] >= 0)
      return invalid_argument("marker " + std::to_string(k) + ": source vertex " +
                              std::to_string(s) + " is already marked by marker " +
                              std::to_string(marked[to_size(s)]));
    marked[to_size(s)] = static_cast<int>(k);
  }
  return Status::ok();
}

}  // namespace

Result<TriangleCorrespondence> identical_correspondence(const TriangleMesh& source,
                                                        const TriangleMesh& target) {
  if (source.F.rows() != target.F.rows() || source.F != target.F)
    return invalid_argument("one-to-one correspondence needs the same triangles in both meshes");
  TriangleCorrespondence out;
  const std::vector<int> ks = kept_triangles(source), kt = kept_triangles(target);
  std::size_t j = 0;
  for (int f : ks) {
    while (j < kt.size() && kt[j] < f) ++j;
    if (j < kt.size() && kt[j] == f) out.pairs.emplace_back(f, f);
  }
  return out;
}

Result<TriangleCorrespondence> marker_correspondence(
    const TriangleMesh& source, const TriangleMesh& target,
    const std::vector<std::pair<int, int>>& markers, const CorrespondenceOptions& options) {
  DEFORM_RETURN_IF_ERROR(check_triangles(source.V, source.F).with_context("source"));
  DEFORM_RETURN_IF_ERROR(check_triangles(target.V, target.F).with_context("target"));
  DEFORM_RETURN_IF_ERROR(check_options(options));
  DEFORM_RETURN_IF_ERROR(check_markers(source, target, markers));
  TriangleCorrespondence out;
  auto start = Clock::now();

  const int n = source.vertex_count();
  const std::vector<int> kept = kept_triangles(source);
  const Eigen::MatrixX3i KF = rows_of(source.F, kept);  // kept source triangles
  const Eigen::Index m = KF.rows();
  const Eigen::Index N = n + m;  // unknowns: vertices, then one normal vertex per kept triangle

  // Hard constraints: the markers, and every vertex in no kept triangle (at rest).
  const Components comp = connected_components(n, KF);
  std::vector<char> in_triangle(to_size(n), 0);
  for (Eigen::Index i = 0; i < KF.size(); ++i) in_triangle[to_size(KF.data()[i])] = 1;
  std::vector<Eigen::Index> target_of(to_size(n), -1);  // marker: its target vertex
  std::vector<char> component_marked(to_size(comp.count), 0);
  for (const auto& [t, s] : markers) {
    target_of[to_size(s)] = t;
    component_marked[to_size(comp.label[to_size(s)])] = 1;
  }
  std::vector<int> constrained;
  for (int v = 0; v < n; ++v) {
    if (!in_triangle[to_size(v)] || target_of[to_size(v)] >= 0) {
      constrained.push_back(v);
    } else if (!component_marked[to_size(comp.label[to_size(v)])]) {
      return invalid_argument("the source's connected component of vertex " + std::to_string(v) +
                              " has no marker: its position on the target is undetermined");
    }
  }
  const ConstraintSplit split = split_constraints(static_cast<int>(N), constrained);
  Eigen::MatrixX3d targets(to_index(constrained.size()), 3);
  for (std::size_t k = 0; k < constrained.size(); ++k) {
    const int v = constrained[k];
    targets.row(to_index(k)) =
        target_of[to_size(v)] >= 0 ? target.V.row(target_of[to_size(v)]) : source.V.row(v);
  }

  // Gradient operators of the kept triangles, and the rows of the smoothness and identity
  // terms: row 3 p + c of A_S is column c of Q_i - Q_j for adjacent pair p = (i, j); row 3 i + c
  // of A_I is column c of Q_i.
  std::vector<Eigen::Matrix<double, 4, 3>> G(to_size(m));
  auto corner = [&](Eigen::Index i, int k) -> int {
    return k < 3 ? KF(i, k) : static_cast<int>(n + i);
  };
  for (Eigen::Index i = 0; i < m; ++i)
    G[to_size(i)] = gradient_operator(
        triangle_frame(source.V.row(KF(i, 0)), source.V.row(KF(i, 1)), source.V.row(KF(i, 2))));
  const std::vector<std::pair<int, int>> adjacent = edge_adjacent(KF);
  std::vector<Eigen::Triplet<double>> ts, ti;
  ts.reserve(24 * adjacent.size());
  ti.reserve(12 * to_size(m));
  for (std::size_t p = 0; p < adjacent.size(); ++p) {
    const auto [i, j] = adjacent[p];
    for (int c = 0; c < 3; ++c) {
      const int row = static_cast<int>(3 * p) + c;
      for (int k = 0; k < 4; ++k) {
        ts.emplace_back(row, corner(i, k), G[to_size(i)](k, c));
        ts.emplace_back(row, corner(j, k), -G[to_size(j)](k, c));
      }
    }
  }
  for (Eigen::Index i = 0; i < m; ++i)
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 4; ++k)
        ti.emplace_back(static_cast<int>(3 * i) + c, corner(i, k), G[to_size(i)](k, c));
  Eigen::SparseMatrix<double> AS(to_index(3 * adjacent.size()), N), AI(3 * m, N);
  AS.setFromTriplets(ts.begin(), ts.end());
  AI.setFromTriplets(ti.begin(), ti.end());
  ts = {};
  ti = {};
  const Eigen::SparseMatrix<double> AIt = AI.transpose();
  Eigen::SparseMatrix<double> K0 =
      Eigen::SparseMatrix<double>(AS.transpose() * AS) * options.smoothness_weight +
      Eigen::SparseMatrix<double>(AIt * AI) * options.identity_weight;
  // Identity right-hand side: coordinate r of row 3 i + c is I(r, c).
  Eigen::MatrixX3d CI = Eigen::MatrixX3d::Zero(3 * m, 3);
  for (Eigen::Index i = 0; i < m; ++i)
    for (int c = 0; c < 3; ++c) CI(3 * i + c, c) = 1;
  const Eigen::MatrixX3d b0 = options.identity_weight * (AIt * CI);

  // The working positions of every unknown, from the rest pose.
  Eigen::MatrixX3d x(N, 3);
  x.topRows(n) = source.V;
  for (Eigen::Index i = 0; i < m; ++i)
    x.row(n + i) =
        normal_vertex(source.V.row(KF(i, 0)), source.V.row(KF(i, 1)), source.V.row(KF(i, 2)))
            .transpose();

  const std::vector<int> target_kept = kept_triangles(target);
  const Eigen::MatrixX3i TF = rows_of(target.F, target_kept);
  const Eigen::MatrixX3d target_normals = vertex_normals(target.V, TF);
  const PointGrid target_vertices(target.V);

  Eigen::MatrixX3d closest = Eigen::MatrixX3d::Zero(n, 3);
  std::vector<char> has_closest(to_size(n), 0);
  // The closest compatible target vertex of every unconstrained source vertex of x; returns
  // their mean distance.
  auto find_closest = [&]() {
    const Eigen::MatrixX3d normals = vertex_normals(x.topRows(n), KF);
    double sum = 0;
    int found = 0;
    for (int v = 0; v < n; ++v) {
      has_closest[to_size(v)] = 0;
      if (split.slot[to_size(v)] < 0) continue;
      const Eigen::Vector3d nv = normals.row(v).transpose();
      double d2 = 0;
      const int id = target_vertices.nearest(
          x.row(v).transpose(), [&](int t) { return target_normals.row(t).dot(nv) > 0; }, &d2);
      if (id < 0) continue;
      has_closest[to_size(v)] = 1;
      closest.row(v) = target.V.row(id);
      sum += std::sqrt(d2);
      ++found;
    }
    return found > 0 ? sum / found : 0.0;
  };

  Eigen::SparseMatrix<double> Kuu;
  Coupling coupling;
  Eigen::MatrixX3d B;
  for (int step = 0; step <= options.closest_steps; ++step) {
    double wc = 0;
    Eigen::SparseMatrix<double> K = K0;
    Eigen::MatrixX3d b = b0;
    if (step > 0) {
      const double t = options.closest_steps > 1
                           ? static_cast<double>(step - 1) / (options.closest_steps - 1)
                           : 1.0;
      wc = std::pow(options.closest_weight, t);
      out.closest_distance.push_back(find_closest());
      std::vector<Eigen::Triplet<double>> d;
      for (int v = 0; v < n; ++v) {
        if (!has_closest[to_size(v)]) continue;
        d.emplace_back(v, v, wc);
        b.row(v) += wc * closest.row(v);
      }
      Eigen::SparseMatrix<double> D(N, N);
      D.setFromTriplets(d.begin(), d.end());
      K += D;
    }
    split_matrix(K, split, Kuu, coupling);
    auto solver = SparseCholesky::factorize(Kuu, options.solver);
    if (!solver.is_ok())
      return solver.status().with_context("correspondence step " + std::to_string(step));
    B.resize(to_index(split.unconstrained.size()), 3);
    for (std::size_t r = 0; r < split.unconstrained.size(); ++r)
      B.row(to_index(r)) = b.row(split.unconstrained[r]);
    coupling.subtract_from(targets, B);
    CholeskyWorkspace ws = solver->make_workspace();
    DEFORM_RETURN_IF_ERROR(solver->solve(B, B, ws));
    if (!B.allFinite())
      return numerical_failure("correspondence step " + std::to_string(step) +
                               ": the deformed source is not finite");
    for (std::size_t r = 0; r < split.unconstrained.size(); ++r)
      x.row(split.unconstrained[r]) = B.row(to_index(r));
    for (std::size_t k = 0; k < constrained.size(); ++k)
      x.row(constrained[k]) = targets.row(to_index(k));
  }
  out.closest_distance.push_back(find_closest());
  out.deformed_source = x.topRows(n);
  out.deformation_ms = ms_since(start);

  // Matching: nearest compatible centroids, both ways; the mean edge length of the deformed
  // source sets how much farther a better-oriented triangle may be.
  start = Clock::now();
  Eigen::MatrixX3d sc, sn, tc, tn;
  centroids_normals(out.deformed_source, KF, sc, sn);
  centroids_normals(target.V, TF, tc, tn);
  const PointGrid source_grid(sc), target_grid(tc);
  double edge = 0;
  for (Eigen::Index i = 0; i < m; ++i)
    for (int k = 0; k < 3; ++k)
      edge +=
          (out.deformed_source.row(KF(i, k)) - out.deformed_source.row(KF(i, (k + 1) % 3))).norm();
  edge /= static_cast<double>(std::max<Eigen::Index>(1, 3 * m));
  // The nearest compatible centroid of `grid` (normals within 90 degrees of nq), or the nearest
  // within 45 degrees when that one is off by more and the other is at most `slack` farther
  // (correspondence.h).
  const double cos_strict = std::sqrt(0.5);
  const double slack = 2 * edge;
  auto pick = [&](const PointGrid& grid, const Eigen::MatrixX3d& normals, const Eigen::Vector3d& q,
                  const Eigen::Vector3d& nq) {
    double d2 = 0;
    const int any = grid.nearest(
        q, [&](int t) { return normals.row(t).dot(nq) > 0; }, &d2);
    if (any < 0 || normals.row(any).dot(nq) >= cos_strict) return any;
    double s2 = 0;
    const int strict = grid.nearest(
        q, [&](int t) { return normals.row(t).dot(nq) >= cos_strict; }, &s2);
    if (strict >= 0 && std::sqrt(s2) <= std::sqrt(d2) + slack) return strict;
    return any;
  };
  std::vector<std::pair<int, int>> pairs;
  pairs.reserve(to_size(m + TF.rows()));
  for (Eigen::Index i = 0; i < m; ++i) {
    const int j = pick(target_grid, tn, sc.row(i).transpose(), sn.row(i).transpose());
    if (j >= 0) pairs.emplace_back(kept[to_size(i)], target_kept[to_size(j)]);
  }
  for (Eigen::Index j = 0; j < TF.rows(); ++j) {
    int i = pick(source_grid, sn, tc.row(j).transpose(), tn.row(j).transpose());
    if (i < 0) {
      i = source_grid.nearest(tc.row(j).transpose());
      ++out.normal_fallbacks;
    }
    if (i >= 0) pairs.emplace_back(kept[to_size(i)], target_kept[to_size(j)]);
  }
  std::sort(pairs.begin(), pairs.end(), [](const auto& a, const auto& b) {
    return std::tie(a.second, a.first) < std::tie(b.second, b.first);
  });
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  out.pairs = std::move(pairs);
  out.matching_ms = ms_since(start);
  return out;
}

}  // namespace deform
