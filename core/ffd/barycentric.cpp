#include "ffd/barycentric.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <new>
#include <string>
#include <vector>

#include "common/index.h"
#include "linalg/worker_pool.h"

namespace deform {
namespace {

constexpr int kPointBlock = 256;

// Triangles (fourth id -1) or tetrahedra of cage vertex ids.
using Simplices = std::vector<std::array<int, 4>>;

// A point lies in an element when its smallest barycentric coordinate is at least
// -kLocateTolerance (shared faces, points on the cage); a point in none by more than
// kLostTolerance means the decomposition does not cover the cage, a bug reported as Internal.
constexpr double kLocateTolerance = 1e-12;
constexpr double kLostTolerance = 1e-6;

// A triangle (2-D, v[3] = -1) or tetrahedron of cage vertex ids, with the inverse of its edge
// matrix: the coordinates of p are (1 - sum(l), l) for l = inv (p - origin). In 2-D inv's third
// row and column are zero, so z is ignored.
struct Element {
  std::array<int, 4> v{-1, -1, -1, -1};
  Eigen::Matrix3d inv = Eigen::Matrix3d::Zero();
  Eigen::Vector3d origin, lo, hi;  // first corner; bounding box
};

Eigen::Vector2d xy(const Cage& cage, int v) {
  return cage.V.row(v).head<2>().transpose();
}

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Twice the signed area of (a, b, c): positive when counter-clockwise.
double orient2(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  return cross2(b - a, c - a);
}

// Whether (prev, v, next) of the remaining polygon `ring` is an ear: v strictly convex and no
// other vertex of the ring in the closed triangle (which makes prev-next a diagonal: a vertex
// on that segment, collinear or not, blocks it, so no triangle gets a T-junction).
bool is_ear(const Cage& cage, const std::vector<int>& ring, std::size_t i, double eps) {
  const std::size_t n = ring.size();
  const int ia = ring[(i + n - 1) % n], ib = ring[i], ic = ring[(i + 1) % n];
  const Eigen::Vector2d a = xy(cage, ia), b = xy(cage, ib), c = xy(cage, ic);
  if (orient2(a, b, c) <= eps) return false;
  for (int iv : ring) {
    if (iv == ia || iv == ib || iv == ic) continue;
    const Eigen::Vector2d p = xy(cage, iv);
    if (orient2(a, b, p) >= -eps && orient2(b, c, p) >= -eps && orient2(c, a, p) >= -eps)
      return false;
  }
  return true;
}

// Ear clipping of the counter-clockwise polygon: n - 2 counter-clockwise triangles. Every simple
// polygon has an ear (Meisters' two-ears theorem holds with collinear vertices too), so failing
// to find one means the polygon is not simple (or not counter-clockwise).
Result<Simplices> ear_clip(const Cage& cage) {
  std::vector<int> ring = cage.polygon;
  const double diag = bounding_box(cage.V).diagonal();
  const double eps = 1e-14 * diag * diag;
  double area = 0;
  for (std::size_t i = 0; i < ring.size(); ++i)
    area += cross2(xy(cage, ring[i]), xy(cage, ring[(i + 1) % ring.size()]));
  if (ring.size() < 3 || area <= eps)
    return invalid_argument("the polygon cage is not counter-clockwise with a positive area");
  Simplices triangles;
  while (ring.size() > 3) {
    std::size_t ear = 0;
    while (ear < ring.size() && !is_ear(cage, ring, ear, eps)) ++ear;
    if (ear == ring.size()) {
      return invalid_argument("the polygon cage could not be triangulated (no ear among its " +
                              std::to_string(ring.size()) +
                              " remaining vertices): it is not a simple polygon");
    }
    const std::size_t n = ring.size();
    triangles.push_back({ring[(ear + n - 1) % n], ring[ear], ring[(ear + 1) % n], -1});
    ring.erase(ring.begin() + to_index(ear));
  }
  if (orient2(xy(cage, ring[0]), xy(cage, ring[1]), xy(cage, ring[2])) <= eps)
    return invalid_argument("the polygon cage could not be triangulated: it is not simple");
  triangles.push_back({ring[0], ring[1], ring[2], -1});
  return triangles;
}

// The tetrahedra (apex, a, b, c) over the cage triangles not incident to `apex`, when every one
// that is not flat (a triangle coplanar with the apex) is positively oriented, i.e. faces away
// from the apex: then the cage is star-shaped with respect to the apex and the tetrahedra tile
// its interior (their signed volumes sum to the cage's, each point's count being its winding
// number). Empty otherwise.
Simplices apex_cone(const Cage& cage, int apex) {
  Simplices tets;
  const Eigen::Vector3d o = cage.V.row(apex).transpose();
  for (Eigen::Index f = 0; f < cage.F.rows(); ++f) {
    const int a = cage.F(f, 0), b = cage.F(f, 1), c = cage.F(f, 2);
    if (a == apex || b == apex || c == apex) continue;
    const Eigen::Vector3d ea = cage.V.row(a).transpose() - o;
    const Eigen::Vector3d eb = cage.V.row(b).transpose() - o;
    const Eigen::Vector3d ec = cage.V.row(c).transpose() - o;
    const double volume6 = ea.dot(eb.cross(ec));
    if (std::abs(volume6) <= 1e-10 * ea.norm() * eb.norm() * ec.norm()) continue;  // flat
    if (volume6 < 0) return {};
    tets.push_back({apex, a, b, c});
  }
  return tets;
}

Result<Simplices> star_tetrahedra(const Cage& cage) {
  for (int apex = 0; apex < cage.point_count(); ++apex) {
    Simplices tets = apex_cone(cage, apex);
    if (!tets.empty()) return tets;
  }
  return invalid_argument(
      "the cage is not star-shaped from any of its vertices (no vertex sees every cage triangle "
      "from inside), so barycentric coordinates cannot tetrahedralize it from one vertex; use "
      "mvc or harmonic coordinates for this cage");
}

std::vector<Element> make_elements(const Cage& cage, const Simplices& simplices) {
  std::vector<Element> elements(simplices.size());
  for (std::size_t e = 0; e < simplices.size(); ++e) {
    Element& el = elements[e];
    el.v = simplices[e];
    el.origin = cage.V.row(el.v[0]).transpose();
    el.lo = el.hi = el.origin;
    const int corners = el.v[3] < 0 ? 3 : 4;
    Eigen::Matrix3d edges = Eigen::Matrix3d::Identity();
    for (int k = 1; k < corners; ++k) {
      const Eigen::Vector3d x = cage.V.row(el.v[k]).transpose();
      el.lo = el.lo.cwiseMin(x);
      el.hi = el.hi.cwiseMax(x);
      edges.col(k - 1) = x - el.origin;
    }
    if (corners == 4) {
      el.inv = edges.inverse();
    } else {
      el.inv.topLeftCorner<2, 2>() = edges.topLeftCorner<2, 2>().inverse();
    }
  }
  return elements;
}

// Barycentric coordinates of p in e (the fourth is 0 for a triangle).
Eigen::Vector4d lambdas(const Element& e, const Eigen::Vector3d& p) {
  const Eigen::Vector3d l = e.inv * (p - e.origin);
  return Eigen::Vector4d(1 - l.sum(), l.x(), l.y(), l.z());
}

double smallest(const Element& e, const Eigen::Vector4d& l) {
  return e.v[3] < 0 ? l.head<3>().minCoeff() : l.minCoeff();
}

// The element that holds p (the largest smallest coordinate among those whose box, grown by
// `slack`, holds it; all of them when none does) and p's coordinates in it.
std::pair<const Element*, Eigen::Vector4d> locate(const std::vector<Element>& elements,
                                                  const Eigen::Vector3d& p, double slack,
                                                  bool planar) {
  const Element* best = nullptr;
  Eigen::Vector4d best_l = Eigen::Vector4d::Zero();
  double best_min = -std::numeric_limits<double>::infinity();
  const int dims = planar ? 2 : 3;
  for (bool filter : {true, false}) {
    for (const Element& e : elements) {
      if (filter && ((p.head(dims) - e.lo.head(dims)).minCoeff() < -slack ||
                     (e.hi.head(dims) - p.head(dims)).minCoeff() < -slack))
        continue;
      const Eigen::Vector4d l = lambdas(e, p);
      const double m = smallest(e, l);
      if (m > best_min) {
        best = &e;
        best_l = l;
        best_min = m;
      }
      if (m >= 0) return {best, best_l};
    }
    if (best_min >= -kLocateTolerance) break;
  }
  return {best, best_l};
}

}  // namespace

Result<Coordinates> barycentric_coordinates(const Cage& cage, const Eigen::MatrixX3d& points,
                                            int threads) {
  DEFORM_RETURN_IF_ERROR(check_encloses(cage, points, "barycentric"));
  DEFORM_ASSIGN_OR_RETURN(const Simplices simplices,
                          cage.planar() ? ear_clip(cage) : star_tetrahedra(cage));
  const std::vector<Element> elements = make_elements(cage, simplices);
  const int n = static_cast<int>(points.rows());
  Coordinates c;
  try {
    c.W.setZero(n, cage.point_count());
  } catch (const std::bad_alloc&) {
    return resource_exhausted("out of memory for the barycentric weights (" + std::to_string(n) +
                              " x " + std::to_string(cage.point_count()) + ")");
  }
  const double slack = 1e-9 * bounding_box(cage.V).diagonal();
  std::unique_ptr<WorkerPool> pool;
  if (WorkerPool::resolve(threads) > 1 && parallel_worthwhile(n, kPointBlock))
    pool = std::make_unique<WorkerPool>(threads);
  std::vector<int> lost(to_size((n + kPointBlock - 1) / kPointBlock), -1);
  parallel_blocks(pool.get(), n, kPointBlock, [&](int b, int begin, int end) {
    for (int i = begin; i < end; ++i) {
      const auto [e, l] = locate(elements, points.row(i).transpose(), slack, cage.planar());
      if (smallest(*e, l) < -kLostTolerance && lost[b] < 0) lost[b] = i;
      // Within the tolerance a point on the cage may come out a hair outside: clamp.
      const Eigen::Vector4d w = l.cwiseMax(0.0);
      const double sum = e->v[3] < 0 ? w.head<3>().sum() : w.sum();
      for (int k = 0; k < 4 && e->v[k] >= 0; ++k) c.W(i, e->v[k]) = w[k] / sum;
    }
  });
  for (int i : lost) {
    if (i >= 0) {
      return internal_error("barycentric: mesh vertex " + std::to_string(i) +
                            " is inside the cage but in none of its " +
                            std::to_string(elements.size()) + " elements");
    }
  }
  c.figures["elements"] = static_cast<double>(elements.size());
  return c;
}

}  // namespace deform
