// make_cage of controls.h: validates an uploaded triangle mesh as a cage, planar (one disk whose
// boundary is a simple counter-clockwise polygon through every vertex) or 3-D (a closed,
// edge-manifold, consistently and outward oriented surface without degenerate triangles or
// self-intersections).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>
#include <tuple>
#include <vector>

#include "common/index.h"
#include "ffd/controls.h"
#include "mesh/validate.h"

namespace deform {
namespace {

using Vec3 = Eigen::Vector3d;
using Vec2 = Eigen::Vector2d;

std::string str(Eigen::Index i) {
  return std::to_string(i);
}

// Appended piece by piece: GCC 12 reports a false -Wrestrict for "(" + std::string.
std::string edge_name(int a, int b) {
  std::string s = str(a) + ", " + str(b) + ")";
  s.insert(s.begin(), '(');
  return s;
}

std::string triangle_name(const Eigen::MatrixX3i& F, Eigen::Index f) {
  return "triangle " + str(f) + " (" + str(F(f, 0)) + ", " + str(F(f, 1)) + ", " + str(F(f, 2)) +
         ")";
}

// Ids in range, three distinct ids per triangle, finite positions.
Status check_elements(const TriangleMesh& mesh) {
  const Eigen::Index n = mesh.V.rows();
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!mesh.V.row(i).allFinite())
      return invalid_argument("cage vertex " + str(i) + " is not finite");
  }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      if (mesh.F(f, k) < 0 || mesh.F(f, k) >= n) {
        return invalid_argument("cage " + triangle_name(mesh.F, f) + " references vertex " +
                                str(mesh.F(f, k)) + " but the cage has " + str(n) + " vertices");
      }
    }
    if (mesh.F(f, 0) == mesh.F(f, 1) || mesh.F(f, 1) == mesh.F(f, 2) ||
        mesh.F(f, 2) == mesh.F(f, 0)) {
      return invalid_argument("cage " + triangle_name(mesh.F, f) + " repeats a vertex");
    }
  }
  return Status::ok();
}

// Every vertex is used by some triangle.
Status check_referenced(const TriangleMesh& mesh) {
  std::vector<char> used(to_size(mesh.V.rows()), 0);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) used[to_size(mesh.F(f, k))] = 1;
  for (std::size_t i = 0; i < used.size(); ++i) {
    if (!used[i]) return invalid_argument("cage vertex " + str(to_index(i)) + " is in no triangle");
  }
  return Status::ok();
}

// One use of an undirected edge lo < hi by a triangle, traversed lo -> hi when `forward`.
struct HalfEdge {
  int lo, hi;
  int face;
  bool forward;
};

// All half-edges, sorted by edge then face: the uses of one edge are consecutive.
std::vector<HalfEdge> half_edges(const Eigen::MatrixX3i& F) {
  std::vector<HalfEdge> h;
  h.reserve(3 * to_size(F.rows()));
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      h.push_back({std::min(a, b), std::max(a, b), static_cast<int>(f), a < b});
    }
  }
  std::sort(h.begin(), h.end(), [](const HalfEdge& x, const HalfEdge& y) {
    return std::tie(x.lo, x.hi, x.face) < std::tie(y.lo, y.hi, y.face);
  });
  return h;
}

// Calls fn(first, count) for each run of half-edges of one edge.
template <class Fn>
void for_each_edge(const std::vector<HalfEdge>& h, Fn&& fn) {
  for (std::size_t i = 0; i < h.size();) {
    std::size_t j = i + 1;
    while (j < h.size() && h[j].lo == h[i].lo && h[j].hi == h[i].hi) ++j;
    fn(i, j - i);
    i = j;
  }
}

// Edge-manifold (at most two triangles per edge), consistently oriented (two triangles
// traverse their edge in opposite directions) and, when `closed`, no edge in one triangle only.
Status check_edges(const std::vector<HalfEdge>& h, bool closed) {
  Status status;
  for_each_edge(h, [&](std::size_t i, std::size_t count) {
    if (!status.is_ok()) return;
    const HalfEdge& e = h[i];
    if (count > 2) {
      std::string faces;
      for (std::size_t k = 0; k < count; ++k) {
        if (k) faces += ", ";
        faces += str(h[i + k].face);
      }
      status = invalid_argument("cage edge " + edge_name(e.lo, e.hi) + " is shared by " +
                                str(to_index(count)) + " triangles (" + faces +
                                "): a cage must be edge-manifold");
    } else if (count == 1 && closed) {
      status = invalid_argument("cage edge " + edge_name(e.lo, e.hi) + " is open: only triangle " +
                                str(e.face) + " uses it (a 3-D cage must be closed)");
    } else if (count == 2 && e.forward == h[i + 1].forward) {
      const int from = e.forward ? e.lo : e.hi, to = e.forward ? e.hi : e.lo;
      status =
          invalid_argument("cage triangles " + str(e.face) + " and " + str(h[i + 1].face) +
                           " both traverse edge " + edge_name(from, to) + " from " + str(from) +
                           " to " + str(to) + ": the cage is not consistently oriented");
    }
  });
  return status;
}

// ---------------------------------------------------------------------------------------------
// Planar cages

Vec2 xy(const Eigen::MatrixX3d& V, int i) {
  return V.row(i).head<2>().transpose();
}

double cross2(const Vec2& a, const Vec2& b) {
  return a.x() * b.y() - a.y() * b.x();
}

double orient2d(const Vec2& a, const Vec2& b, const Vec2& c) {
  return cross2(b - a, c - a);
}

// Whether the closed bounding boxes of segments ab and cd overlap.
bool boxes_overlap(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  return std::max(a.x(), b.x()) >= std::min(c.x(), d.x()) &&
         std::max(c.x(), d.x()) >= std::min(a.x(), b.x()) &&
         std::max(a.y(), b.y()) >= std::min(c.y(), d.y()) &&
         std::max(c.y(), d.y()) >= std::min(a.y(), b.y());
}

// Whether p, collinear with segment ab, lies on it.
bool within(const Vec2& a, const Vec2& b, const Vec2& p) {
  return p.x() >= std::min(a.x(), b.x()) && p.x() <= std::max(a.x(), b.x()) &&
         p.y() >= std::min(a.y(), b.y()) && p.y() <= std::max(a.y(), b.y());
}

// Whether the closed segments ab and cd share a point. The box test first keeps disjoint
// collinear segments (the sides of a polygon with points along its edges) apart exactly.
bool segments_meet(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  if (!boxes_overlap(a, b, c, d)) return false;
  const double o1 = orient2d(a, b, c), o2 = orient2d(a, b, d);
  const double o3 = orient2d(c, d, a), o4 = orient2d(c, d, b);
  if (((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0)))
    return true;
  return (o1 == 0 && within(a, b, c)) || (o2 == 0 && within(a, b, d)) ||
         (o3 == 0 && within(c, d, a)) || (o4 == 0 && within(c, d, b));
}

// The boundary of a disk of triangles as one loop through every vertex, starting at vertex 0,
// in the direction the triangles traverse it.
Result<std::vector<int>> boundary_loop(const TriangleMesh& mesh, const std::vector<HalfEdge>& h) {
  const std::size_t n = to_size(mesh.V.rows());
  std::vector<int> next(n, -1), incoming(n, 0);
  Status status;
  std::size_t edges = 0;
  for_each_edge(h, [&](std::size_t i, std::size_t count) {
    ++edges;
    if (count != 1 || !status.is_ok()) return;
    const int from = h[i].forward ? h[i].lo : h[i].hi, to = h[i].forward ? h[i].hi : h[i].lo;
    if (next[to_size(from)] >= 0 || incoming[to_size(to)]++ > 0) {
      status = invalid_argument("the boundary of the planar cage passes through vertex " +
                                str(next[to_size(from)] >= 0 ? from : to) +
                                " twice: its triangles must form one disk");
    }
    next[to_size(from)] = to;
  });
  DEFORM_RETURN_IF_ERROR(status);
  for (std::size_t i = 0; i < n; ++i) {
    if (next[i] < 0) {
      return invalid_argument("planar cage vertex " + str(to_index(i)) +
                              " is not on the boundary: every vertex of a planar cage must be a "
                              "corner of its polygon");
    }
  }
  std::vector<int> loop{0};
  while (next[to_size(loop.back())] != 0 && loop.size() < n)
    loop.push_back(next[to_size(loop.back())]);
  if (loop.size() < n) {
    return invalid_argument(
        "the boundary of the planar cage has more than one loop (the loop "
        "through vertex 0 has " +
        str(to_index(loop.size())) + " of its " + str(to_index(n)) +
        " vertices): its triangles must form one disk");
  }
  const Eigen::Index euler = mesh.V.rows() - to_index(edges) + mesh.F.rows();
  if (euler != 1) {
    return invalid_argument(
        "the triangles of the planar cage do not form a disk (Euler "
        "characteristic " +
        str(euler) + ", a disk has 1)");
  }
  return loop;
}

// Twice the signed area of the polygon (positive when counter-clockwise seen from +z).
double twice_area(const Eigen::MatrixX3d& V, const std::vector<int>& polygon) {
  double sum = 0;
  for (std::size_t i = 0; i < polygon.size(); ++i)
    sum += cross2(xy(V, polygon[i]), xy(V, polygon[(i + 1) % polygon.size()]));
  return sum;
}

// A simple polygon: no edge meets another except adjacent ones at their common vertex.
Status check_simple(const Eigen::MatrixX3d& V, const std::vector<int>& p) {
  const std::size_t n = p.size();
  auto at = [&](std::size_t i) { return xy(V, p[i % n]); };
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2 a = at(i), b = at(i + 1), c = at(i + 2);
    if (a == b) {
      return invalid_argument("planar cage vertices " + str(p[i]) + " and " + str(p[(i + 1) % n]) +
                              " coincide");
    }
    // Adjacent edges meet beyond their vertex only when the second turns straight back.
    if (std::abs(orient2d(a, b, c)) <= 1e-12 * (b - a).norm() * (c - b).norm() &&
        (b - a).dot(c - b) < 0) {
      return invalid_argument("planar cage edges " + edge_name(p[i], p[(i + 1) % n]) + " and " +
                              edge_name(p[(i + 1) % n], p[(i + 2) % n]) +
                              " overlap: the polygon is not simple");
    }
    for (std::size_t j = i + 2; j < n; ++j) {
      if (i == 0 && j == n - 1) continue;  // adjacent through vertex 0
      if (segments_meet(a, b, at(j), at(j + 1))) {
        return invalid_argument("planar cage edges " + edge_name(p[i], p[(i + 1) % n]) + " and " +
                                edge_name(p[j], p[(j + 1) % n]) +
                                " intersect: the polygon is not simple");
      }
    }
  }
  return Status::ok();
}

Result<Cage> planar_cage(const TriangleMesh& mesh) {
  const std::vector<HalfEdge> h = half_edges(mesh.F);
  DEFORM_RETURN_IF_ERROR(check_edges(h, false));
  DEFORM_ASSIGN_OR_RETURN(std::vector<int> polygon, boundary_loop(mesh, h));
  const double area2 = twice_area(mesh.V, polygon);
  const double diagonal = bounding_box(mesh.V).diagonal();
  if (std::abs(area2) <= kDegenerateRelativeArea * diagonal * diagonal)
    return invalid_argument("the planar cage's polygon has no area");
  if (area2 < 0) {
    return invalid_argument(
        "the planar cage is clockwise seen from +z (its triangles and "
        "polygon must run counter-clockwise)");
  }
  DEFORM_RETURN_IF_ERROR(check_simple(mesh.V, polygon));
  return Cage{mesh.V, mesh.F, std::move(polygon)};
}

// ---------------------------------------------------------------------------------------------
// 3-D cages

Vec3 corner(const TriangleMesh& m, Eigen::Index f, int k) {
  return m.V.row(m.F(f, k)).transpose();
}

double orient3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  return (b - a).cross(c - a).dot(d - a);
}

Status check_nondegenerate(const TriangleMesh& mesh, double diagonal) {
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Vec3 a = corner(mesh, f, 0), b = corner(mesh, f, 1), c = corner(mesh, f, 2);
    if (0.5 * (b - a).cross(c - a).norm() <= kDegenerateRelativeArea * diagonal * diagonal)
      return invalid_argument("cage " + triangle_name(mesh.F, f) + " is degenerate (zero area)");
  }
  return Status::ok();
}

Status check_outward(const TriangleMesh& mesh, double diagonal) {
  double volume6 = 0;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    volume6 += corner(mesh, f, 0).dot(corner(mesh, f, 1).cross(corner(mesh, f, 2)));
  if (std::abs(volume6) <= 6 * kDegenerateRelativeVolume * diagonal * diagonal * diagonal)
    return invalid_argument("the cage encloses no volume");
  if (volume6 < 0) {
    return invalid_argument("the cage is inward-facing (negative signed volume " +
                            std::to_string(volume6 / 6) +
                            "): flip its triangles so that they run counter-clockwise seen from "
                            "outside");
  }
  return Status::ok();
}

// A triangle of the self-intersection test: corners, plane and bounding box.
struct Tri {
  Vec3 p[3];
  Vec3 unit_normal;
  Vec3 lo, hi;
};

// The 2-D coordinates of x in the plane most parallel to the triangle (its normal's largest
// component dropped).
Vec2 project(const Vec3& x, const Vec3& normal) {
  int drop = 0;
  normal.cwiseAbs().maxCoeff(&drop);
  return {x((drop + 1) % 3), x((drop + 2) % 3)};
}

// Whether segment pq, in the plane of t, meets t (closed).
bool coplanar_segment_meets(const Vec3& p3, const Vec3& q3, const Tri& t) {
  const Vec2 p = project(p3, t.unit_normal), q = project(q3, t.unit_normal);
  const Vec2 a = project(t.p[0], t.unit_normal), b = project(t.p[1], t.unit_normal),
             c = project(t.p[2], t.unit_normal);
  const double s = orient2d(a, b, c) > 0 ? 1 : -1;
  auto inside = [&](const Vec2& x) {
    return s * orient2d(a, b, x) >= 0 && s * orient2d(b, c, x) >= 0 && s * orient2d(c, a, x) >= 0;
  };
  return inside(p) || inside(q) || segments_meet(p, q, a, b) || segments_meet(p, q, b, c) ||
         segments_meet(p, q, c, a);
}

// Whether the closed segment pq meets the closed triangle t. An endpoint within `tol` of t's
// plane counts as on it, so that triangles of one flat face are compared in that plane.
bool segment_meets(const Vec3& p, const Vec3& q, const Tri& t, double tol) {
  double dp = (p - t.p[0]).dot(t.unit_normal), dq = (q - t.p[0]).dot(t.unit_normal);
  if (std::abs(dp) <= tol) dp = 0;
  if (std::abs(dq) <= tol) dq = 0;
  if ((dp > 0 && dq > 0) || (dp < 0 && dq < 0)) return false;
  if (dp == 0 && dq == 0) return coplanar_segment_meets(p, q, t);
  // The line pq crosses the plane inside the segment: inside t when it passes all three edges
  // on the same side.
  const double s1 = orient3d(p, q, t.p[0], t.p[1]), s2 = orient3d(p, q, t.p[1], t.p[2]),
               s3 = orient3d(p, q, t.p[2], t.p[0]);
  return (s1 >= 0 && s2 >= 0 && s3 >= 0) || (s1 <= 0 && s2 <= 0 && s3 <= 0);
}

// Whether triangles s and t, which share `shared` corners (listed first in sa, ta), meet
// anywhere else. No shared corner: an edge of one meets the other. One (v): the intersection
// beyond v would end on the edge opposite v of one of them. Two (an edge): they can only fold
// onto each other, coplanar with both third corners on the same side of the edge.
bool triangles_meet(const Tri& s, const Tri& t, int shared, double tol) {
  if (shared == 0) {
    for (int k = 0; k < 3; ++k) {
      if (segment_meets(s.p[k], s.p[(k + 1) % 3], t, tol) ||
          segment_meets(t.p[k], t.p[(k + 1) % 3], s, tol))
        return true;
    }
    return false;
  }
  if (shared == 1)
    return segment_meets(s.p[1], s.p[2], t, tol) || segment_meets(t.p[1], t.p[2], s, tol);
  if (std::abs((t.p[2] - s.p[0]).dot(s.unit_normal)) > tol) return false;
  const Vec3 e = s.p[1] - s.p[0];
  return e.cross(s.p[2] - s.p[0]).dot(e.cross(t.p[2] - s.p[0])) > 0;
}

// The triangle's corners rotated so that those it shares with `other` come first (in the same
// order in both); returns how many it shares.
int shared_first(const Eigen::MatrixX3i& F, Eigen::Index f, Eigen::Index g, int* fs, int* gs) {
  int n = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (F(f, i) == F(g, j)) fs[n] = i, gs[n++] = j;
  auto fill = [n](int* s) {
    for (int k = 0, m = n; k < 3 && m < 3; ++k)
      if (std::find(s, s + n, k) == s + n) s[m++] = k;
  };
  fill(fs);
  fill(gs);
  return n;
}

Tri make_tri(const TriangleMesh& mesh, Eigen::Index f, const int* order) {
  Tri t;
  for (int k = 0; k < 3; ++k) t.p[k] = corner(mesh, f, order[k]);
  t.unit_normal = (t.p[1] - t.p[0]).cross(t.p[2] - t.p[0]).normalized();
  t.lo = t.p[0].cwiseMin(t.p[1]).cwiseMin(t.p[2]);
  t.hi = t.p[0].cwiseMax(t.p[1]).cwiseMax(t.p[2]);
  return t;
}

// No two triangles meet except where they share corners and edges: a sweep along x over the
// bounding boxes, then the exact-enough tests above for the pairs whose boxes overlap.
Status check_no_self_intersection(const TriangleMesh& mesh, double diagonal) {
  const double tol = 1e-12 * diagonal;
  const Eigen::Index nf = mesh.F.rows();
  const int identity[3] = {0, 1, 2};
  std::vector<Tri> tris;
  std::vector<int> order(to_size(nf));
  for (Eigen::Index f = 0; f < nf; ++f) {
    tris.push_back(make_tri(mesh, f, identity));
    order[to_size(f)] = static_cast<int>(f);
  }
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return tris[a].lo.x() < tris[b].lo.x(); });
  for (std::size_t i = 0; i < order.size(); ++i) {
    const int f = order[i];
    for (std::size_t j = i + 1; j < order.size() && tris[order[j]].lo.x() <= tris[f].hi.x() + tol;
         ++j) {
      const int g = order[j];
      if ((tris[f].lo.array() > tris[g].hi.array() + tol).any() ||
          (tris[g].lo.array() > tris[f].hi.array() + tol).any())
        continue;
      int fs[3], gs[3];
      const int shared = shared_first(mesh.F, f, g, fs, gs);
      if (shared == 3) {
        return invalid_argument("cage triangles " + str(f) + " and " + str(g) +
                                " have the same three vertices");
      }
      if (triangles_meet(make_tri(mesh, f, fs), make_tri(mesh, g, gs), shared, tol)) {
        return invalid_argument(
            "the cage intersects itself: " + triangle_name(mesh.F, std::min(f, g)) + " and " +
            triangle_name(mesh.F, std::max(f, g)) + " meet");
      }
    }
  }
  return Status::ok();
}

Result<Cage> solid_cage(const TriangleMesh& mesh, double diagonal) {
  if (mesh.V.rows() < 4 || mesh.F.rows() < 4) {
    return invalid_argument("a 3-D cage needs at least 4 vertices and 4 triangles (it has " +
                            str(mesh.V.rows()) + " and " + str(mesh.F.rows()) + ")");
  }
  DEFORM_RETURN_IF_ERROR(check_referenced(mesh));
  DEFORM_RETURN_IF_ERROR(check_edges(half_edges(mesh.F), true));
  DEFORM_RETURN_IF_ERROR(check_nondegenerate(mesh, diagonal));
  DEFORM_RETURN_IF_ERROR(check_outward(mesh, diagonal));
  DEFORM_RETURN_IF_ERROR(check_no_self_intersection(mesh, diagonal));
  return Cage{mesh.V, mesh.F, {}};
}

}  // namespace

Result<Cage> make_cage(const TriangleMesh& mesh) {
  if (mesh.V.rows() < 3 || mesh.F.rows() < 1) {
    return invalid_argument("a cage needs at least 3 vertices and one triangle (it has " +
                            str(mesh.V.rows()) + " and " + str(mesh.F.rows()) + ")");
  }
  DEFORM_RETURN_IF_ERROR(check_elements(mesh));
  const BoundingBox box = bounding_box(mesh.V);
  const double diagonal = box.diagonal();
  if (diagonal == 0) return invalid_argument("every vertex of the cage is at the same point");
  if (box.max.z() - box.min.z() <= 1e-12 * diagonal) return planar_cage(mesh);
  return solid_cage(mesh, diagonal);
}

}  // namespace deform
