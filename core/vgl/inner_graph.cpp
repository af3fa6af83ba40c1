#include "vgl/inner_graph.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <unordered_map>
#include <utility>

#include "common/index.h"

namespace deform {
namespace {

// A neighbourhood whose second-largest spread is below this fraction of the largest is taken as
// collinear: its rotation fit is not unique.
constexpr double kCollinear = 1e-6;
// Shell and lattice points within this many spacings of a shell point are joined to it.
constexpr double kShellRadius = 1.5;
// Surface vertices joined to each shell point (few: each shell point's row of the graph
// Laplacian couples its neighbours in the normal equations, so the factor's fill grows with
// the square of its degree).
constexpr std::size_t kShellLinks = 3;

int find_root(std::vector<int>& parent, int v) {
  while (parent[v] != v) v = parent[v] = parent[parent[v]];
  return v;
}

// Signed crossings of a ray in +x with a closed triangle surface, through a grid of bins over
// (y, z): bin (a, b) lists the triangles whose (y, z) bounding box meets it.
class RayCrossings {
 public:
  explicit RayCrossings(const TriangleMesh& mesh) : V_(mesh.V), F_(mesh.F) {
    const BoundingBox box = bounding_box(mesh.V);
    lo_ = box.min.tail<2>();
    const Eigen::Vector2d extent = (box.max - box.min).tail<2>();
    bins_ = std::max(1, static_cast<int>(std::sqrt(static_cast<double>(F_.rows()) / 2)));
    cell_ =
        Eigen::Vector2d(std::max(extent.x(), 1e-300) / bins_, std::max(extent.y(), 1e-300) / bins_);
    start_.assign(to_size(bins_) * to_size(bins_) + 1, 0);
    for (int pass = 0; pass < 2; ++pass) {
      if (pass == 1) {
        std::partial_sum(start_.begin(), start_.end(), start_.begin());
        tri_.resize(to_size(start_.back()));
      }
      std::vector<int> fill(start_.begin(), start_.end() - 1);
      for (Eigen::Index f = 0; f < F_.rows(); ++f) {
        Eigen::Vector2d mn = V_.row(F_(f, 0)).tail<2>().transpose(), mx = mn;
        for (int k = 1; k < 3; ++k) {
          mn = mn.cwiseMin(V_.row(F_(f, k)).tail<2>().transpose());
          mx = mx.cwiseMax(V_.row(F_(f, k)).tail<2>().transpose());
        }
        const int a0 = bin(mn.x(), 0), a1 = bin(mx.x(), 0);
        const int b0 = bin(mn.y(), 1), b1 = bin(mx.y(), 1);
        for (int a = a0; a <= a1; ++a)
          for (int b = b0; b <= b1; ++b) {
            const std::size_t slot = to_size(a) * to_size(bins_) + to_size(b);
            if (pass == 0) {
              ++start_[slot + 1];
            } else {
              tri_[to_size(fill[slot]++)] = static_cast<int>(f);
            }
          }
      }
    }
  }

  // Winding number of the surface around q along +x: the signed crossings beyond q.x.
  int winding(const Eigen::Vector3d& q) const {
    const double qy = q.y(), qz = q.z();
    if (qy < lo_.x() || qz < lo_.y()) return 0;
    const int a = static_cast<int>((qy - lo_.x()) / cell_.x());
    const int b = static_cast<int>((qz - lo_.y()) / cell_.y());
    if (a >= bins_ || b >= bins_) return 0;
    const std::size_t slot = to_size(a) * to_size(bins_) + to_size(b);
    int w = 0;
    for (int k = start_[slot]; k < start_[slot + 1]; ++k) {
      const int f = tri_[to_size(k)];
      const Eigen::Vector3d p0 = V_.row(F_(f, 0)), p1 = V_.row(F_(f, 1)), p2 = V_.row(F_(f, 2));
      // Edge functions in the (y, z) plane: all of one sign when the ray meets the triangle.
      auto edge = [&](const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
        return (v.y() - u.y()) * (qz - u.z()) - (v.z() - u.z()) * (qy - u.y());
      };
      const double e0 = edge(p1, p2), e1 = edge(p2, p0), e2 = edge(p0, p1);
      const bool positive = e0 > 0 && e1 > 0 && e2 > 0;
      const bool negative = e0 < 0 && e1 < 0 && e2 < 0;
      if (!positive && !negative) continue;
      const double x = (e0 * p0.x() + e1 * p1.x() + e2 * p2.x()) / (e0 + e1 + e2);
      if (x > q.x()) w += positive ? 1 : -1;
    }
    return w;
  }
  bool inside(const Eigen::Vector3d& q) const { return winding(q) != 0; }

 private:
  int bin(double v, int axis) const {
    const int b = static_cast<int>((v - lo_[axis]) / cell_[axis]);
    return std::clamp(b, 0, bins_ - 1);
  }

  const Eigen::MatrixX3d& V_;
  const Eigen::MatrixX3i& F_;
  Eigen::Vector2d lo_, cell_;
  int bins_ = 1;
  std::vector<int> start_, tri_;
};

// Grid cell of a point, packed into one key (21 bits per axis, offset so that the cells of
// points a little outside the box stay non-negative).
long long cell_key(const Eigen::Vector3i& c) {
  const long long o = 1 << 20;
  return ((c.x() + o) << 42) | ((c.y() + o) << 21) | (c.z() + o);
}

// Symmetric CSR adjacency (sorted, unique) and per-entry weights from an undirected edge list.
void build_adjacency(int count, std::vector<std::pair<int, int>> edges, const Eigen::MatrixX3d& P,
                     GraphEdgeWeights weights, double h, VolumetricGraph& g) {
  for (auto& e : edges)
    if (e.first > e.second) std::swap(e.first, e.second);
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  VertexAdjacency& a = g.adjacency;
  a.offsets.assign(to_size(count) + 1, 0);
  for (const auto& [i, j] : edges) ++a.offsets[i + 1], ++a.offsets[j + 1];
  std::partial_sum(a.offsets.begin(), a.offsets.end(), a.offsets.begin());
  a.neighbors.resize(to_size(a.offsets[count]));
  std::vector<int> fill(a.offsets.begin(), a.offsets.end() - 1);
  for (const auto& [i, j] : edges) {
    a.neighbors[to_size(fill[i]++)] = j;
    a.neighbors[to_size(fill[j]++)] = i;
  }
  g.w.resize(a.neighbors.size());
  for (int i = 0; i < count; ++i) {
    std::sort(a.neighbors.begin() + a.offsets[i], a.neighbors.begin() + a.offsets[i + 1]);
    for (int p = a.offsets[i]; p < a.offsets[i + 1]; ++p) {
      const double len = (P.row(i) - P.row(a.neighbors[to_size(p)])).norm();
      g.w[to_size(p)] = weights == GraphEdgeWeights::Uniform ? 1.0 : h / std::max(len, 1e-300);
    }
  }
}

// Whether the edge vectors from point i to its neighbours span a plane (a unique rotation fit).
bool spans_plane(const Eigen::MatrixX3d& P, int i, const std::vector<int>& nbrs) {
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (int j : nbrs) {
    const Eigen::Vector3d e = (P.row(j) - P.row(i)).transpose();
    C += e * e.transpose();
  }
  const Eigen::Vector3d ev =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(C, Eigen::EigenvaluesOnly).eigenvalues();
  return ev[2] > 0 && ev[1] > kCollinear * ev[2];
}

}  // namespace

int VolumetricGraph::inner_edges() const {
  int count = 0;
  for (int i = surface; i < adjacency.vertex_count(); ++i) {
    for (int p = adjacency.offsets[i]; p < adjacency.offsets[i + 1]; ++p) {
      const int j = adjacency.neighbors[to_size(p)];
      count += j < surface || j > i;  // each inner-inner edge once, each surface-inner edge once
    }
  }
  return count;
}

std::vector<BoundaryLoop> boundary_loops(const TriangleMesh& mesh) {
  std::vector<std::pair<int, int>> edges;
  edges.reserve(3 * to_size(mesh.F.rows()));
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = mesh.F(f, k), b = mesh.F(f, (k + 1) % 3);
      edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  }
  std::sort(edges.begin(), edges.end());
  const int n = mesh.vertex_count();
  std::vector<int> parent(to_size(n));
  std::iota(parent.begin(), parent.end(), 0);
  std::vector<char> on_boundary(to_size(n), 0);
  for (std::size_t k = 0; k < edges.size();) {
    std::size_t e = k;
    while (e < edges.size() && edges[e] == edges[k]) ++e;
    if (e - k == 1) {
      const auto [a, b] = edges[k];
      on_boundary[to_size(a)] = on_boundary[to_size(b)] = 1;
      parent[to_size(find_root(parent, a))] = find_root(parent, b);
    }
    k = e;
  }
  std::unordered_map<int, int> loop_of_root;
  std::vector<BoundaryLoop> loops;
  for (int v = 0; v < n; ++v) {
    if (!on_boundary[to_size(v)]) continue;
    const int r = find_root(parent, v);
    auto [it, added] = loop_of_root.emplace(r, static_cast<int>(loops.size()));
    if (added) loops.push_back({0, v});  // ascending v: the first seen is the smallest
    ++loops[to_size(it->second)].vertices;
  }
  return loops;
}

std::vector<char> inside_closed_surface(const TriangleMesh& mesh, const Eigen::MatrixX3d& points) {
  const RayCrossings rays(mesh);
  std::vector<char> inside(to_size(points.rows()));
  for (Eigen::Index i = 0; i < points.rows(); ++i)
    inside[to_size(i)] = rays.inside(points.row(i).transpose());
  return inside;
}

Result<VolumetricGraph> volumetric_graph(const TriangleMesh& mesh,
                                         const InnerGraphOptions& options) {
  const double h = options.spacing;
  if (!(h > 0) || !std::isfinite(h)) {
    return invalid_argument("the lattice spacing must be finite and > 0 (got " + std::to_string(h) +
                            ")");
  }
  if (!(options.offset > 0 && options.offset <= 2)) {
    return invalid_argument("the shell offset must be in (0, 2] spacings (got " +
                            std::to_string(options.offset) + ")");
  }
  const std::vector<BoundaryLoop> loops = boundary_loops(mesh);
  if (!loops.empty()) {
    std::string list;
    for (std::size_t k = 0; k < loops.size() && k < 10; ++k) {
      list += (k ? "; " : "") + std::to_string(loops[k].vertices) + " vertices from vertex " +
              std::to_string(loops[k].first);
    }
    if (loops.size() > 10) list += "; and " + std::to_string(loops.size() - 10) + " more";
    return invalid_argument(
        "method 'vgl' builds its graph inside a closed surface, and this mesh has " +
        std::to_string(loops.size()) + " boundary loop" + (loops.size() > 1 ? "s" : "") + " (" +
        list + "): close the holes (fill them) or use a surface method (laplacian, lse, arap)");
  }
  const int n = mesh.vertex_count();
  const BoundingBox box = bounding_box(mesh.V);
  const RayCrossings rays(mesh);

  // Area-weighted vertex normals, oriented outward by the sign of the enclosed volume.
  Eigen::MatrixX3d N = Eigen::MatrixX3d::Zero(n, 3);
  double volume6 = 0;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    const Eigen::Vector3d nf = (b - a).cross(c - a);
    volume6 += a.dot(b.cross(c));
    for (int k = 0; k < 3; ++k) N.row(mesh.F(f, k)) += nf.transpose();
  }
  const double outward = volume6 >= 0 ? 1.0 : -1.0;

  // Inner shell: one point per grid cell of surface vertices.
  auto cell_of = [&](const Eigen::Vector3d& p) {
    return Eigen::Vector3i(static_cast<int>(std::floor((p.x() - box.min.x()) / h)),
                           static_cast<int>(std::floor((p.y() - box.min.y()) / h)),
                           static_cast<int>(std::floor((p.z() - box.min.z()) / h)));
  };
  std::unordered_map<long long, int> cluster_of_cell;
  std::vector<int> cluster(to_size(n));
  std::vector<Eigen::Vector3d> csum, cnormal;
  std::vector<Eigen::Vector3i> ccell;
  std::vector<int> ccount;
  for (int v = 0; v < n; ++v) {
    const Eigen::Vector3d p = mesh.V.row(v).transpose();
    const Eigen::Vector3i c = cell_of(p);
    auto [it, added] = cluster_of_cell.emplace(cell_key(c), static_cast<int>(csum.size()));
    if (added) {
      csum.emplace_back(Eigen::Vector3d::Zero());
      cnormal.emplace_back(Eigen::Vector3d::Zero());
      ccell.push_back(c);
      ccount.push_back(0);
    }
    const int k = it->second;
    cluster[to_size(v)] = k;
    csum[to_size(k)] += p;
    cnormal[to_size(k)] += N.row(v).transpose();
    ++ccount[to_size(k)];
  }
  // Points: the surface, then candidate shell points (one per cluster), then lattice nodes.
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(to_size(n) + csum.size());
  for (int v = 0; v < n; ++v) pts.emplace_back(mesh.V.row(v).transpose());
  std::vector<int> shell_of_cluster(csum.size(), -1);
  for (std::size_t k = 0; k < csum.size(); ++k) {
    const double len = cnormal[k].norm();
    if (!(len > 0)) continue;
    const Eigen::Vector3d s =
        csum[k] / ccount[k] - (outward * options.offset * h / len) * cnormal[k];
    if (!rays.inside(s)) continue;
    shell_of_cluster[k] = static_cast<int>(pts.size());
    pts.push_back(s);
  }
  const int shell_end = static_cast<int>(pts.size());
  // Lattice: nodes o + h (i, j, k), o offset from the box corner by irrational fractions of h.
  const Eigen::Vector3d o =
      box.min + h * Eigen::Vector3d(0.5 + 0.0141421356, 0.5 + 0.0173205081, 0.5 + 0.0223606798);
  Eigen::Vector3i dims;
  for (int a = 0; a < 3; ++a)
    dims[a] = std::max(1, static_cast<int>(std::ceil((box.max[a] - o[a]) / h)));
  const long long nodes = static_cast<long long>(dims.x()) * dims.y() * dims.z();
  if (nodes > 50'000'000) {
    return invalid_argument("the lattice spacing " + std::to_string(h) + " gives " +
                            std::to_string(nodes) +
                            " lattice nodes over the bounding box (at most 5e7): use a larger one");
  }
  std::vector<int> node_point(static_cast<std::size_t>(nodes), -1);
  auto node_index = [&](int i, int j, int k) {
    return (static_cast<std::size_t>(k) * to_size(dims.y()) + to_size(j)) * to_size(dims.x()) +
           to_size(i);
  };
  for (int k = 0; k < dims.z(); ++k)
    for (int j = 0; j < dims.y(); ++j)
      for (int i = 0; i < dims.x(); ++i) {
        const Eigen::Vector3d q = o + h * Eigen::Vector3d(i, j, k);
        if (!rays.inside(q)) continue;
        node_point[node_index(i, j, k)] = static_cast<int>(pts.size());
        pts.push_back(q);
      }
  const int total = static_cast<int>(pts.size());

  // Inner edges, each kept when its midpoint is inside.
  std::vector<std::pair<int, int>> inner;
  auto try_edge = [&](int a, int b) {
    if (rays.inside(0.5 * (pts[to_size(a)] + pts[to_size(b)]))) inner.emplace_back(a, b);
  };
  // Each shell point's links to the surface: the kShellLinks vertices of its cluster nearest to
  // its cluster's centroid.
  {
    std::vector<std::vector<std::pair<double, int>>> members(csum.size());
    for (int v = 0; v < n; ++v) {
      const std::size_t k = to_size(cluster[to_size(v)]);
      if (shell_of_cluster[k] < 0) continue;
      members[k].emplace_back((pts[to_size(v)] - csum[k] / ccount[k]).squaredNorm(), v);
    }
    for (std::size_t k = 0; k < csum.size(); ++k) {
      auto& m = members[k];
      const std::size_t keep = std::min<std::size_t>(m.size(), kShellLinks);
      std::partial_sort(m.begin(), m.begin() + static_cast<std::ptrdiff_t>(keep), m.end());
      for (std::size_t q = 0; q < keep; ++q) try_edge(m[q].second, shell_of_cluster[k]);
    }
  }
  for (int k = 0; k < dims.z(); ++k)
    for (int j = 0; j < dims.y(); ++j)
      for (int i = 0; i < dims.x(); ++i) {
        const int a = node_point[node_index(i, j, k)];
        if (a < 0) continue;
        if (i + 1 < dims.x() && node_point[node_index(i + 1, j, k)] >= 0)
          try_edge(a, node_point[node_index(i + 1, j, k)]);
        if (j + 1 < dims.y() && node_point[node_index(i, j + 1, k)] >= 0)
          try_edge(a, node_point[node_index(i, j + 1, k)]);
        if (k + 1 < dims.z() && node_point[node_index(i, j, k + 1)] >= 0)
          try_edge(a, node_point[node_index(i, j, k + 1)]);
      }
  const double r2 = kShellRadius * kShellRadius * h * h;
  for (std::size_t c = 0; c < csum.size(); ++c) {
    const int s = shell_of_cluster[c];
    if (s < 0) continue;
    const Eigen::Vector3d& ps = pts[to_size(s)];
    // Shell points of the 26 neighbouring cells (and of its own: none, one per cell).
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const auto it = cluster_of_cell.find(cell_key(ccell[c] + Eigen::Vector3i(dx, dy, dz)));
          if (it == cluster_of_cell.end()) continue;
          const int t = shell_of_cluster[to_size(it->second)];
          if (t > s && (pts[to_size(t)] - ps).squaredNorm() <= r2) try_edge(s, t);
        }
    // Lattice nodes within the radius.
    const Eigen::Vector3d rel = (ps - o) / h;
    for (int k = static_cast<int>(std::floor(rel.z() - kShellRadius));
         k <= static_cast<int>(std::ceil(rel.z() + kShellRadius)); ++k)
      for (int j = static_cast<int>(std::floor(rel.y() - kShellRadius));
           j <= static_cast<int>(std::ceil(rel.y() + kShellRadius)); ++j)
        for (int i = static_cast<int>(std::floor(rel.x() - kShellRadius));
             i <= static_cast<int>(std::ceil(rel.x() + kShellRadius)); ++i) {
          if (i < 0 || j < 0 || k < 0 || i >= dims.x() || j >= dims.y() || k >= dims.z()) continue;
          const int t = node_point[node_index(i, j, k)];
          if (t >= 0 && (pts[to_size(t)] - ps).squaredNorm() <= r2) try_edge(s, t);
        }
  }

  // Pruning: inner points without a unique rotation fit, then those the surface cannot reach.
  Eigen::MatrixX3d P(total, 3);
  for (int i = 0; i < total; ++i) P.row(i) = pts[to_size(i)].transpose();
  std::vector<char> alive(to_size(total), 1);
  std::vector<std::vector<int>> nbrs(to_size(total));
  for (bool changed = true; changed;) {
    changed = false;
    for (auto& l : nbrs) l.clear();
    for (const auto& [a, b] : inner) {
      if (!alive[to_size(a)] || !alive[to_size(b)]) continue;
      nbrs[to_size(a)].push_back(b);
      nbrs[to_size(b)].push_back(a);
    }
    for (int i = n; i < total; ++i) {
      if (alive[to_size(i)] && !spans_plane(P, i, nbrs[to_size(i)])) {
        alive[to_size(i)] = 0;
        changed = true;
      }
    }
  }
  std::vector<char> reached(to_size(total), 0);
  std::vector<int> queue;
  for (int v = 0; v < n; ++v) reached[to_size(v)] = 1, queue.push_back(v);
  for (std::size_t q = 0; q < queue.size(); ++q) {
    for (int j : nbrs[to_size(queue[q])]) {
      if (alive[to_size(j)] && !reached[to_size(j)]) reached[to_size(j)] = 1, queue.push_back(j);
    }
  }
  // Renumbering: surface ids stay, kept shell points then kept lattice points.
  std::vector<int> id(to_size(total), -1);
  VolumetricGraph g;
  g.surface = n;
  int next = n;
  for (int i = 0; i < total; ++i) {
    if (i < n) {
      id[to_size(i)] = i;
    } else if (alive[to_size(i)] && reached[to_size(i)]) {
      id[to_size(i)] = next++;
      (i < shell_end ? g.shell : g.lattice) += 1;
    }
  }
  g.P.resize(next, 3);
  for (int i = 0; i < total; ++i)
    if (id[to_size(i)] >= 0) g.P.row(id[to_size(i)]) = P.row(i);
  std::vector<std::pair<int, int>> edges;
  const VertexAdjacency surface = vertex_adjacency(n, mesh.F);
  for (int i = 0; i < n; ++i)
    for (int p = surface.offsets[i]; p < surface.offsets[i + 1]; ++p)
      if (surface.neighbors[to_size(p)] > i) edges.emplace_back(i, surface.neighbors[to_size(p)]);
  for (const auto& [a, b] : inner)
    if (id[to_size(a)] >= 0 && id[to_size(b)] >= 0)
      edges.emplace_back(id[to_size(a)], id[to_size(b)]);
  build_adjacency(next, std::move(edges), g.P, options.weights, h, g);
  return g;
}

}  // namespace deform
