#include "ffd/harmonic.h"

#include <Eigen/Geometry>
#include <Eigen/SparseCore>
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <new>
#include <string>
#include <utility>
#include <vector>

#include "common/index.h"
#include "common/timing.h"
#include "linalg/sparse_cholesky.h"
#include "linalg/worker_pool.h"

namespace deform {
namespace {

constexpr double kMaxGridNodes = 16777216.0;  // 2^24
constexpr int kNodeBlock = 4096;

// An inside node whose nearest crossing of the cage along a grid line is closer than this
// fraction of a cell lies on the cage (to rounding): it is fixed to the hat functions at its
// closest cage point rather than made an unknown whose stencil would divide by that distance.
constexpr double kOnCage = 1e-6;

// Relative tolerances of the crossing search: barycentric coordinates (of the crossing in the
// cage triangle or edge) and the crossing's position along the segment, as a fraction of h.
constexpr double kCoordinateSlack = 1e-10;
constexpr double kSegmentSlack = 1e-9;

// Node codes: >= 0 the node's unknown (row of the system); kOutside; or fixed(f) <= -2, the
// node's value being fixed_hats[f] (nodes on the cage, outside corners of cells with points).
constexpr int kOutside = -1;
int fixed_code(int f) {
  return -2 - f;
}
int fixed_index(int code) {
  return -2 - code;
}

// The cage's hat functions at a point on it: weights on up to three cage vertices (a triangle's
// barycentric coordinates; 2-D: an edge's two linear ones), id -1 for an unused slot.
struct Hat {
  std::array<int, 3> v{-1, -1, -1};
  std::array<double, 3> w{0, 0, 0};
};

// The cage's boundary elements (triangles; 2-D: polygon edges, third id -1) and their
// bounding boxes.
struct Surface {
  const Cage* cage = nullptr;
  std::vector<std::array<int, 3>> elements;
  std::vector<Eigen::Vector3d> lo, hi;

  Eigen::Vector3d vertex(int v) const { return cage->V.row(v).transpose(); }
};

Surface make_surface(const Cage& cage) {
  Surface s;
  s.cage = &cage;
  if (cage.planar()) {
    const std::size_t n = cage.polygon.size();
    for (std::size_t i = 0; i < n; ++i)
      s.elements.push_back({cage.polygon[i], cage.polygon[(i + 1) % n], -1});
  } else {
    for (Eigen::Index f = 0; f < cage.F.rows(); ++f)
      s.elements.push_back({cage.F(f, 0), cage.F(f, 1), cage.F(f, 2)});
  }
  for (const std::array<int, 3>& e : s.elements) {
    Eigen::Vector3d lo = s.vertex(e[0]).cwiseMin(s.vertex(e[1]));
    Eigen::Vector3d hi = s.vertex(e[0]).cwiseMax(s.vertex(e[1]));
    if (e[2] >= 0) {
      lo = lo.cwiseMin(s.vertex(e[2]));
      hi = hi.cwiseMax(s.vertex(e[2]));
    }
    s.lo.push_back(lo);
    s.hi.push_back(hi);
  }
  return s;
}

// The regular grid: n[a] nodes along axis a at origin + h * i (a planar cage: n[2] = 1 at the
// cage's z), node (i, j, k) numbered i + n0 (j + n1 k).
struct Grid {
  int dims = 3;
  double h = 0;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  std::array<int, 3> n{1, 1, 1};

  Eigen::Index count() const { return Eigen::Index{n[0]} * n[1] * n[2]; }
  Eigen::Index stride(int a) const {
    return a == 0 ? 1 : a == 1 ? Eigen::Index{n[0]} : Eigen::Index{n[0]} * n[1];
  }
  Eigen::Index node(const std::array<int, 3>& ijk) const {
    return ijk[0] + n[0] * (ijk[1] + Eigen::Index{n[1]} * ijk[2]);
  }
  std::array<int, 3> ijk(Eigen::Index node) const {
    const int i = static_cast<int>(node % n[0]);
    const Eigen::Index jk = node / n[0];
    return {i, static_cast<int>(jk % n[1]), static_cast<int>(jk / n[1])};
  }
  Eigen::Vector3d position(Eigen::Index node) const {
    const std::array<int, 3> c = ijk(node);
    return origin + h * Eigen::Vector3d(c[0], c[1], c[2]);
  }
  // The neighbour in direction d (axis d / 2, backwards for even d), or -1 past the grid.
  Eigen::Index neighbour(Eigen::Index node, int d) const {
    const int a = d / 2, step = d % 2 ? 1 : -1;
    const int i = ijk(node)[a] + step;
    return i < 0 || i >= n[a] ? -1 : node + step * stride(a);
  }
};

// resolution cells of h along the longest side of the cage's box; along the others as many as
// cover it; one more on every side, centred on the box (so the outermost nodes lie outside).
Result<Grid> make_grid(const Cage& cage, int resolution) {
  const BoundingBox box = bounding_box(cage.V);
  Grid g;
  g.dims = cage.planar() ? 2 : 3;
  const Eigen::Vector3d extent = box.max - box.min;
  const double longest = extent.head(g.dims).maxCoeff();
  if (!(longest > 0)) return invalid_argument("the cage has no extent");
  g.h = longest / resolution;
  g.origin = box.min;
  double nodes = 1;
  for (int a = 0; a < g.dims; ++a) {
    const int cells = std::max(1, static_cast<int>(std::ceil(extent[a] / g.h - 1e-9)));
    g.n[a] = cells + 3;
    g.origin[a] = 0.5 * (box.min[a] + box.max[a]) - 0.5 * (cells + 2) * g.h;
    nodes *= cells + 3;
  }
  if (nodes > kMaxGridNodes) {
    return resource_exhausted(
        "the harmonic coordinates' grid at resolution " + std::to_string(resolution) +
        " would have " + std::to_string(static_cast<long long>(nodes)) + " nodes (" +
        std::to_string(g.n[0]) + " x " + std::to_string(g.n[1]) + " x " + std::to_string(g.n[2]) +
        "), over the limit of 2^24; lower the resolution");
  }
  return g;
}

// parallel_blocks for blocks that allocate: pool tasks must not throw, so an allocation failure
// is caught in its block and returned as ResourceExhausted.
template <class Fn>
Status guarded_blocks(WorkerPool* pool, Eigen::Index count, int block, const char* what, Fn&& fn) {
  std::atomic<bool> failed{false};
  parallel_blocks(pool, static_cast<int>(count), block, [&](int b, int begin, int end) {
    try {
      fn(b, begin, end);
    } catch (const std::bad_alloc&) {
      failed = true;
    }
  });
  if (failed) return resource_exhausted(std::string("out of memory ") + what);
  return Status::ok();
}

// ---- Closest points and crossings on the cage

// The point of triangle (a, b, c) closest to p, as its barycentric coordinates (Ericson,
// "Real-Time Collision Detection" 5.1.5: the Voronoi regions of the vertices, edges and face).
Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                    const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  const double denom = 1 / (va + vb + vc);
  return {1 - (vb + vc) * denom, vb * denom, vc * denom};
}

// The point of segment (a, b) closest to p, as its two linear coordinates (third 0).
Eigen::Vector3d closest_on_segment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                   const Eigen::Vector3d& b) {
  const Eigen::Vector2d ab = (b - a).head<2>();
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).head<2>().dot(ab) / len2, 0.0, 1.0) : 0.0;
  return {1 - t, t, 0};
}

Hat make_hat(const std::array<int, 3>& e, const Eigen::Vector3d& l) {
  Hat hat;
  const Eigen::Vector3d w = l.cwiseMax(0.0);
  const double sum = w.sum();
  for (int k = 0; k < 3; ++k) {
    hat.v[k] = e[k];
    hat.w[k] = e[k] < 0 ? 0 : w[k] / sum;
  }
  return hat;
}

// The hat functions at the cage point closest to x.
Hat hat_at_closest(const Surface& s, const Eigen::Vector3d& x) {
  double best = std::numeric_limits<double>::infinity();
  Hat hat;
  for (const std::array<int, 3>& e : s.elements) {
    const Eigen::Vector3d a = s.vertex(e[0]), b = s.vertex(e[1]);
    const bool edge = e[2] < 0;
    const Eigen::Vector3d c = edge ? a : s.vertex(e[2]);
    const Eigen::Vector3d l = edge ? closest_on_segment(x, a, b) : closest_on_triangle(x, a, b, c);
    const Eigen::Vector3d q = l[0] * a + l[1] * b + l[2] * c;
    const double d = edge ? (q - x).head<2>().squaredNorm() : (q - x).squaredNorm();
    if (d < best) {
      best = d;
      hat = make_hat(e, l);
    }
  }
  return hat;
}

// Where the grid line through x along `axis` meets element e: its coordinates in e and the
// position along the axis; false when it misses (or runs parallel to) e. The element is
// projected along the axis (3-D: a triangle in the other two coordinates; 2-D: a segment in
// the other one).
bool line_meets(const Surface& s, const std::array<int, 3>& e, const Eigen::Vector3d& x, int axis,
                Eigen::Vector3d& l, double& along) {
  const Eigen::Vector3d a = s.vertex(e[0]), b = s.vertex(e[1]);
  if (e[2] < 0) {  // 2-D: the other axis
    const int o = 1 - axis;
    const double den = b[o] - a[o];
    if (den == 0) return false;
    const double t = (x[o] - a[o]) / den;
    if (t < -kCoordinateSlack || t > 1 + kCoordinateSlack) return false;
    l = Eigen::Vector3d(1 - t, t, 0);
    along = a[axis] + t * (b[axis] - a[axis]);
    return true;
  }
  const Eigen::Vector3d c = s.vertex(e[2]);
  const int u = (axis + 1) % 3, v = (axis + 2) % 3;
  auto orient = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& q, const Eigen::Vector3d& r) {
    return (q[u] - p[u]) * (r[v] - p[v]) - (q[v] - p[v]) * (r[u] - p[u]);
  };
  const double area = orient(a, b, c);
  const double scale = (b - a).squaredNorm() + (c - a).squaredNorm();
  if (std::abs(area) <= 1e-14 * scale) return false;  // parallel to the line
  l = Eigen::Vector3d(orient(x, b, c), orient(a, x, c), orient(a, b, x)) / area;
  if (l.minCoeff() < -kCoordinateSlack) return false;
  along = l[0] * a[axis] + l[1] * b[axis] + l[2] * c[axis];
  return true;
}

// The cage's first and last crossings of the grid edge from x to x + h e_axis, as fractions of
// h in [0, 1] with the hat functions there. Both sides of an edge ask with the same x and axis,
// so they agree on whether it is cut and where.
struct Hits {
  bool found = false;
  double first = 0, last = 0;
  Hat first_hat, last_hat;
};

Hits edge_hits(const Surface& s, const Grid& g, const Eigen::Vector3d& x, int axis) {
  Hits hits;
  const double reach = (1 + kSegmentSlack) * g.h, slack = kSegmentSlack * g.h;
  Eigen::Vector3d l;
  double along = 0;
  for (std::size_t k = 0; k < s.elements.size(); ++k) {
    bool outside = s.hi[k][axis] < x[axis] - slack || s.lo[k][axis] > x[axis] + reach;
    for (int o = 0; o < g.dims; ++o) {
      if (o != axis) outside = outside || s.hi[k][o] < x[o] - slack || s.lo[k][o] > x[o] + slack;
    }
    if (outside || !line_meets(s, s.elements[k], x, axis, l, along)) continue;
    const double t = (along - x[axis]) / g.h;
    if (t < -kSegmentSlack || t > 1 + kSegmentSlack) continue;
    const double tc = std::clamp(t, 0.0, 1.0);
    if (!hits.found || tc < hits.first) {
      hits.first = tc;
      hits.first_hat = make_hat(s.elements[k], l);
    }
    if (!hits.found || tc > hits.last) {
      hits.last = tc;
      hits.last_hat = make_hat(s.elements[k], l);
    }
    hits.found = true;
  }
  return hits;
}

// ---- Inside nodes

// Nodes of the cells that the cage may touch: the cells in each element's bounding box that
// its plane (2-D: line) passes through. Every other node is "far": no grid edge at it crosses
// the cage.
std::vector<char> near_nodes(const Surface& s, const Grid& g) {
  std::vector<char> near(to_size(g.count()), 0);
  const double slack = 1e-9 * g.h;
  for (std::size_t k = 0; k < s.elements.size(); ++k) {
    const std::array<int, 3>& e = s.elements[k];
    const Eigen::Vector3d a = s.vertex(e[0]), b = s.vertex(e[1]);
    const Eigen::Vector3d normal = e[2] < 0 ? Eigen::Vector3d(a.y() - b.y(), b.x() - a.x(), 0)
                                            : Eigen::Vector3d((b - a).cross(s.vertex(e[2]) - a));
    std::array<int, 3> first{0, 0, 0}, last{0, 0, 0};
    for (int a = 0; a < g.dims; ++a) {
      const auto cell = [&](double x) {
        return std::clamp(static_cast<int>(std::floor((x - g.origin[a]) / g.h)), 0, g.n[a] - 2);
      };
      first[a] = cell(s.lo[k][a] - slack);
      last[a] = cell(s.hi[k][a] + slack);
    }
    double reach = slack * normal.norm();
    for (int a = 0; a < g.dims; ++a) reach += 0.5 * g.h * std::abs(normal[a]);
    for (int z = first[2]; z <= last[2]; ++z) {
      for (int y = first[1]; y <= last[1]; ++y) {
        for (int x = first[0]; x <= last[0]; ++x) {
          const Eigen::Index cell = g.node({x, y, z});
          Eigen::Vector3d centre = g.position(cell);
          for (int a = 0; a < g.dims; ++a) centre[a] += 0.5 * g.h;
          if (std::abs(normal.dot(centre - a)) > reach) continue;
          for (int c = 0; c < (1 << g.dims); ++c) {
            near[cell + (c & 1) + ((c >> 1) & 1) * g.stride(1) + ((c >> 2) & 1) * g.stride(2)] = 1;
          }
        }
      }
    }
  }
  return near;
}

struct Classes {
  std::vector<char> inside;  // per node: inside the cage (inside_cage)
  std::vector<char> near;    // per node: a corner of a cell the cage may touch
};

// Winding numbers at the near nodes, then their labels spread to the far ones through grid
// edges (which cannot cross the cage there).
Result<Classes> classify_nodes(const Surface& s, const Grid& g, WorkerPool* pool) {
  Classes classes;
  classes.near = near_nodes(s, g);
  std::vector<Eigen::Index> queue;
  for (Eigen::Index v = 0; v < g.count(); ++v)
    if (classes.near[v]) queue.push_back(v);
  std::vector<signed char> label(to_size(g.count()), -1);
  auto winding = [&](int, int begin, int end) {
    Eigen::MatrixX3d x(end - begin, 3);
    for (int r = begin; r < end; ++r) x.row(r - begin) = g.position(queue[r]).transpose();
    const std::vector<char> in = inside_cage(*s.cage, x);
    for (int r = begin; r < end; ++r) label[queue[r]] = in[r - begin];
  };
  DEFORM_RETURN_IF_ERROR(
      guarded_blocks(pool, to_index(queue.size()), kNodeBlock, "classifying the grid", winding));
  for (std::size_t q = 0; q < queue.size(); ++q) {
    const Eigen::Index v = queue[q];
    for (int d = 0; d < 2 * g.dims; ++d) {
      const Eigen::Index w = g.neighbour(v, d);
      if (w < 0 || label[w] >= 0) continue;
      label[w] = label[v];
      queue.push_back(w);
    }
  }
  classes.inside.assign(label.begin(), label.end());
  return classes;
}

// ---- The system

// How an inside node's stencil meets its neighbour in one direction.
enum class Edge : char {
  Linked,  // the neighbour is inside and the edge does not cross the cage
  Cut,     // the cage crosses the edge at t (a fraction of h) with hat functions `hat`
  Missed,  // the neighbour is outside but no crossing was found (rounding on a grazing line)
};

// An inside node whose stencil meets the cage in some direction.
struct BoundaryNode {
  Eigen::Index node = 0;
  std::array<Edge, 6> edge{};
  std::array<double, 6> t{};
  std::array<Hat, 6> hat{};

  bool on_cage() const {
    for (std::size_t d = 0; d < 6; ++d)
      if (edge[d] == Edge::Cut && t[d] < kOnCage) return true;
    return false;
  }
};

// The stencil of inside node v: each edge to an outside neighbour is cut at its nearest
// crossing, and so is an edge to an inside one that the cage crosses (a gap narrower than a
// cell, such as a notch's tip: without it the stencil would reach across the gap). Whether it is
// a boundary node at all (some edge not Linked).
bool node_edges(const Surface& s, const Grid& g, const Classes& classes, Eigen::Index v,
                BoundaryNode& bn) {
  bool boundary = false;
  bn.node = v;
  for (int d = 0; d < 2 * g.dims; ++d) {
    const Eigen::Index w = g.neighbour(v, d);
    const bool w_inside = classes.inside[w];
    bn.edge[d] = Edge::Linked;
    if (w_inside && !(classes.near[v] && classes.near[w])) continue;
    const bool forward = d % 2 == 1;  // the edge is searched from its lower end
    const Hits hits = edge_hits(s, g, g.position(forward ? v : w), d / 2);
    if (!hits.found) {
      if (!w_inside) bn.edge[d] = Edge::Missed;
    } else {
      bn.edge[d] = Edge::Cut;
      bn.t[d] = forward ? hits.first : 1 - hits.last;
      bn.hat[d] = forward ? hits.first_hat : hits.last_hat;
    }
    boundary = boundary || bn.edge[d] != Edge::Linked;
  }
  return boundary;
}

// The boundary nodes, in node order.
Result<std::vector<BoundaryNode>> boundary_nodes(const Surface& s, const Grid& g,
                                                 const Classes& classes, WorkerPool* pool) {
  const int blocks = static_cast<int>((g.count() + kNodeBlock - 1) / kNodeBlock);
  std::vector<std::vector<BoundaryNode>> found(to_size(blocks));
  auto search = [&](int b, int begin, int end) {
    for (Eigen::Index v = begin; v < end; ++v) {
      BoundaryNode bn;
      if (classes.inside[v] && node_edges(s, g, classes, v, bn)) found[b].push_back(bn);
    }
  };
  DEFORM_RETURN_IF_ERROR(
      guarded_blocks(pool, g.count(), kNodeBlock, "finding the cage's crossings", search));
  std::vector<BoundaryNode> all;
  for (std::vector<BoundaryNode>& f : found) all.insert(all.end(), f.begin(), f.end());
  return all;
}

// One term of a right-hand side: row += coef * hat (the value of cage vertex j's hat function
// at a crossing or fixed node, times its stencil coefficient).
struct Link {
  int row = 0;
  double coef = 0;
  Hat hat;
};

struct System {
  Eigen::SparseMatrix<double> A;  // lower triangle
  std::vector<Link> links;
  int fallbacks = 0;  // Missed edges: the outside neighbour's closest cage point used instead
};

// The Laplacian rows of the unknown nodes, scaled by h^2 (so positive definite), per direction:
//   Linked to an unknown      +1 on the diagonal, -1 off it
//   Linked to a fixed node    +1 on the diagonal, a link to its value
//   Cut at t                  +1/t on the diagonal, a link to the crossing's value times 1/t
//                             (Shortley-Weller: exact for linear functions)
//   Missed                    +1 on the diagonal, a link to the hat functions at the outside
//                             neighbour's closest cage point (Joshi et al.'s boundary value)
System assemble(const Surface& s, const Grid& g, const std::vector<int>& code,
                const std::vector<Hat>& fixed_hats, const std::vector<BoundaryNode>& boundary,
                int unknowns) {
  System sys;
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(to_size(unknowns) * to_size(g.dims + 1));
  auto next = boundary.begin();
  for (Eigen::Index v = 0; v < g.count(); ++v) {
    const int row = code[v];
    if (row < 0) continue;
    while (next != boundary.end() && next->node < v) ++next;
    const BoundaryNode* bn = next != boundary.end() && next->node == v ? &*next : nullptr;
    double diagonal = 0;
    for (int d = 0; d < 2 * g.dims; ++d) {
      const Eigen::Index w = g.neighbour(v, d);
      const Edge edge = bn ? bn->edge[d] : Edge::Linked;
      const int c = code[w];
      if (edge == Edge::Cut) {
        diagonal += 1 / bn->t[d];
        sys.links.push_back({row, 1 / bn->t[d], bn->hat[d]});
      } else if (edge == Edge::Missed) {
        ++sys.fallbacks;
        diagonal += 1;
        sys.links.push_back({row, 1.0, hat_at_closest(s, g.position(w))});
      } else if (c >= 0) {
        diagonal += 1;
        if (c < row) entries.emplace_back(row, c, -1.0);
      } else {  // Linked means inside: unknown or fixed
        diagonal += 1;
        sys.links.push_back({row, 1.0, fixed_hats[fixed_index(c)]});
      }
    }
    entries.emplace_back(row, row, diagonal);
  }
  sys.A.resize(unknowns, unknowns);
  sys.A.setFromTriplets(entries.begin(), entries.end());
  return sys;
}

// ---- The points

// Each point's cell corners (node codes; for a planar cage the last four unused, weight 0) and
// their trilinear (bilinear) weights.
struct PointCells {
  std::vector<std::array<int, 8>> code;
  std::vector<std::array<double, 8>> weight;
};

// Locates the points, and gives every outside corner of their cells a fixed value (appended to
// `fixed_nodes`).
PointCells locate_points(const Grid& g, const Eigen::MatrixX3d& points, std::vector<int>& code,
                         std::vector<Eigen::Index>& fixed_nodes) {
  PointCells cells;
  cells.code.resize(to_size(points.rows()));
  cells.weight.resize(to_size(points.rows()));
  for (Eigen::Index p = 0; p < points.rows(); ++p) {
    std::array<int, 3> cell{0, 0, 0};
    Eigen::Vector3d s = Eigen::Vector3d::Zero();
    for (int a = 0; a < g.dims; ++a) {
      const double u = (points(p, a) - g.origin[a]) / g.h;
      cell[a] = std::clamp(static_cast<int>(std::floor(u)), 0, g.n[a] - 2);
      s[a] = std::clamp(u - cell[a], 0.0, 1.0);
    }
    const Eigen::Index base = g.node(cell);
    for (int c = 0; c < 8; ++c) {
      const int i = c & 1, j = (c >> 1) & 1, k = (c >> 2) & 1;
      double w = (i ? s[0] : 1 - s[0]) * (j ? s[1] : 1 - s[1]);
      w *= g.dims == 3 ? (k ? s[2] : 1 - s[2]) : (k ? 0.0 : 1.0);
      cells.weight[p][c] = w;
      cells.code[p][c] = kOutside;
      if (g.dims == 2 && k) continue;
      const Eigen::Index v = base + i + j * g.stride(1) + (g.dims == 3 ? k * g.stride(2) : 0);
      if (code[v] == kOutside) {
        code[v] = fixed_code(static_cast<int>(fixed_nodes.size()));
        fixed_nodes.push_back(v);
      }
      cells.code[p][c] = code[v];
    }
  }
  return cells;
}

// Hat functions at the closest cage points of fixed_nodes[first..], appended to fixed_hats.
Status add_fixed_hats(const Surface& s, const Grid& g, const std::vector<Eigen::Index>& fixed_nodes,
                      std::vector<Hat>& fixed_hats, WorkerPool* pool) {
  const std::size_t first = fixed_hats.size();
  fixed_hats.resize(fixed_nodes.size());
  auto closest = [&](int, int begin, int end) {
    for (std::size_t k = first + to_size(begin); k < first + to_size(end); ++k)
      fixed_hats[k] = hat_at_closest(s, g.position(fixed_nodes[k]));
  };
  return guarded_blocks(pool, to_index(fixed_nodes.size() - first), 256,
                        "finding closest cage points", closest);
}

// W's terms from the fixed corners: sum over them of weight * hat.
void add_fixed_terms(const PointCells& cells, const std::vector<Hat>& fixed_hats,
                     Eigen::MatrixXd& W) {
  for (Eigen::Index p = 0; p < W.rows(); ++p) {
    for (int c = 0; c < 8; ++c) {
      const int code = cells.code[p][c];
      if (code >= 0 || code == kOutside) continue;
      const Hat& hat = fixed_hats[fixed_index(code)];
      for (int k = 0; k < 3; ++k)
        if (hat.v[k] >= 0) W(p, hat.v[k]) += cells.weight[p][c] * hat.w[k];
    }
  }
}

// Solves for cage vertices first .. first + 2 (three right-hand sides in one solve) and adds
// their unknown corners' terms to those columns of W.
Status solve_columns(const SparseCholesky& chol, const System& s, const PointCells& cells,
                     int first, Eigen::MatrixXd& W) {
  const int columns = std::min(3, static_cast<int>(W.cols()) - first);
  Eigen::MatrixX3d B = Eigen::MatrixX3d::Zero(chol.rows(), 3);
  for (const Link& link : s.links) {
    for (int k = 0; k < 3; ++k) {
      const int j = link.hat.v[k] - first;
      if (j >= 0 && j < columns) B(link.row, j) += link.coef * link.hat.w[k];
    }
  }
  CholeskyWorkspace ws = chol.make_workspace();
  Eigen::MatrixX3d X;
  DEFORM_RETURN_IF_ERROR(chol.solve(B, X, ws));
  for (Eigen::Index p = 0; p < W.rows(); ++p) {
    for (int c = 0; c < 8; ++c) {
      const int code = cells.code[p][c];
      if (code < 0) continue;
      const double w = cells.weight[p][c];
      for (int j = 0; j < columns; ++j) W(p, first + j) += w * X(code, j);
    }
  }
  return Status::ok();
}

// Every batch of three cage vertices, in parallel (each with its own workspace and columns).
Status solve_all(const SparseCholesky& chol, const System& s, const PointCells& cells,
                 WorkerPool* pool, Eigen::MatrixXd& W) {
  const int batches = static_cast<int>((W.cols() + 2) / 3);
  std::vector<Status> status(to_size(batches));
  auto task = [&](int b) {
    try {
      status[b] = solve_columns(chol, s, cells, 3 * b, W);
    } catch (const std::bad_alloc&) {
      status[b] = resource_exhausted("out of memory solving for the harmonic coordinates");
    }
  };
  if (pool) {
    pool->run(batches, task);
  } else {
    for (int b = 0; b < batches; ++b) task(b);
  }
  for (const Status& st : status) DEFORM_RETURN_IF_ERROR(st);
  return Status::ok();
}

// Node codes: inside nodes on the cage fixed (appended to fixed_nodes), the other inside ones
// unknowns in node order; `unknowns` gets their count.
std::vector<int> number_nodes(const Grid& g, const Classes& classes,
                              const std::vector<BoundaryNode>& boundary,
                              std::vector<Eigen::Index>& fixed_nodes, int& unknowns) {
  std::vector<int> code(to_size(g.count()), kOutside);
  for (const BoundaryNode& bn : boundary) {
    if (!bn.on_cage()) continue;
    code[bn.node] = fixed_code(static_cast<int>(fixed_nodes.size()));
    fixed_nodes.push_back(bn.node);
  }
  unknowns = 0;
  for (Eigen::Index v = 0; v < g.count(); ++v) {
    if (classes.inside[v] && code[v] == kOutside) code[v] = unknowns++;
  }
  return code;
}

Result<Coordinates> compute(const Cage& cage, const Eigen::MatrixX3d& points,
                            const HarmonicOptions& options) {
  DEFORM_ASSIGN_OR_RETURN(const Grid g, make_grid(cage, options.resolution));
  DEFORM_RETURN_IF_ERROR(check_encloses(cage, points, "harmonic"));
  const auto start = Clock::now();
  const Surface s = make_surface(cage);
  std::unique_ptr<WorkerPool> pool;
  if (WorkerPool::resolve(options.threads) > 1)
    pool = std::make_unique<WorkerPool>(options.threads);

  DEFORM_ASSIGN_OR_RETURN(const Classes classes, classify_nodes(s, g, pool.get()));
  DEFORM_ASSIGN_OR_RETURN(const std::vector<BoundaryNode> boundary,
                          boundary_nodes(s, g, classes, pool.get()));
  std::vector<Eigen::Index> fixed_nodes;
  int unknowns = 0;
  std::vector<int> code = number_nodes(g, classes, boundary, fixed_nodes, unknowns);
  std::vector<Hat> fixed_hats;
  DEFORM_RETURN_IF_ERROR(add_fixed_hats(s, g, fixed_nodes, fixed_hats, pool.get()));
  const System system = assemble(s, g, code, fixed_hats, boundary, unknowns);
  const PointCells cells = locate_points(g, points, code, fixed_nodes);
  DEFORM_RETURN_IF_ERROR(add_fixed_hats(s, g, fixed_nodes, fixed_hats, pool.get()));
  const double grid_ms = ms_since(start);

  Coordinates c;
  c.W.setZero(points.rows(), cage.point_count());
  add_fixed_terms(cells, fixed_hats, c.W);
  double factorize_ms = 0, solve_ms = 0, factor_bytes = 0;
  if (unknowns > 0) {
    const auto factorize_start = Clock::now();
    CholeskyOptions o;
    o.threads = options.threads;
    // Nested dissection suits a 3-D grid: on the armadillo's box cage at resolution 64 (160k
    // unknowns) METIS gives half AMD's factor (487 against 960 MB) in half the time (8.5 against
    // 16.7 s), and the same at resolutions 16 and 32.
    o.ordering = CholeskyOrdering::Metis;
    DEFORM_ASSIGN_OR_RETURN(const SparseCholesky chol, SparseCholesky::factorize(system.A, o));
    factorize_ms = ms_since(factorize_start);
    factor_bytes = static_cast<double>(chol.memory_bytes());
    const auto solve_start = Clock::now();
    DEFORM_RETURN_IF_ERROR(solve_all(chol, system, cells, pool.get(), c.W));
    solve_ms = ms_since(solve_start);
  }

  const CoordinateErrors e =
      coordinate_errors(c.W, points, cage.V, bounding_box(cage.V).diagonal());
  c.figures["linear_precision_error"] = e.linear_precision;
  c.figures["partition_of_unity_error"] = e.partition_of_unity;
  c.figures["grid_nodes"] = static_cast<double>(g.count());
  c.figures["interior_nodes"] =
      static_cast<double>(std::count(classes.inside.begin(), classes.inside.end(), 1));
  c.figures["unknowns"] = unknowns;
  c.figures["fixed_nodes"] = static_cast<double>(fixed_nodes.size());
  c.figures["boundary_links"] = static_cast<double>(system.links.size());
  c.figures["crossing_fallbacks"] = system.fallbacks;
  c.figures["factor_bytes"] = factor_bytes;
  c.figures["resolution"] = options.resolution;
  c.figures["grid_ms"] = grid_ms;
  c.figures["factorize_ms"] = factorize_ms;
  c.figures["solve_ms"] = solve_ms;
  return c;
}

}  // namespace

Result<Coordinates> harmonic_coordinates(const Cage& cage, const Eigen::MatrixX3d& points,
                                         const HarmonicOptions& options) {
  if (options.resolution < 4 || options.resolution > 256) {
    return invalid_argument("harmonic resolution is " + std::to_string(options.resolution) +
                            "; it must be 4 to 256 grid cells along the cage's longest side");
  }
  try {
    return compute(cage, points, options);
  } catch (const std::bad_alloc&) {
    return resource_exhausted("out of memory computing harmonic coordinates at resolution " +
                              std::to_string(options.resolution));
  }
}

}  // namespace deform
