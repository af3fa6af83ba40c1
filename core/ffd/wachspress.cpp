// Wachspress coordinates (wachspress.h) of convex polygons and convex polyhedra with
// triangulated faces.
//
// A cage's triangles are first merged into the polytope's faces (neighbours whose dihedral
// angle is flat within kFlat of the diagonal), whose corners are the cage vertices where three
// or more faces meet; a cage vertex inside a face or along an edge of the polytope is not one
// and gets weight 0. For a polygon the corners are the vertices that are not collinear with
// their neighbours.
//
// Inside, in 2-D (Wachspress 1975; Floater's survey, Acta Numerica 2015, (10)):
//   w_k = C_k / (A_{k-1}(x) A_k(x)),
// C_k the area of the corner triangle (c_{k-1}, c_k, c_{k+1}), A_k(x) that of (x, c_k, c_{k+1}).
// In 3-D, with the faces' outward unit normals n_f and x's distances h_f(x) to their planes, for
// a corner v whose faces are f_1 .. f_m in counter-clockwise order seen from outside (Ju, Liepa
// & Warren 2007 for simplicial polytopes; Floater's survey (19)): the fan over the polar dual
// face of v,
//   w_v = sum_{j=2}^{m-1} det(n_1, n_j, n_{j+1}) / (h_1 h_j h_{j+1}),
// which is det(n_1, n_2, n_3) / (h_1 h_2 h_3) at a corner of three faces (Warren 1996). On the
// boundary (within kSnap of the diagonal) a point takes the coordinates of the face it is on,
// in that face's plane: the 2-D formula over the face's corners, linear along its edges.
#include "ffd/wachspress.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "common/index.h"
#include "ffd/coordinate_rows.h"

namespace deform {
namespace {

// A point within kSnap times the cage's diagonal of a face (or polygon edge) is on it; farther
// on the outer side, it is outside the cage.
constexpr double kSnap = 1e-12;
// Cage vertices within kFlat times the diagonal of a plane (or line) count as on it.
constexpr double kFlat = 1e-10;

std::string str(Eigen::Index i) {
  return std::to_string(i);
}

// ---------------------------------------------------------------------------------------------
// Convex polygons: a 2-D cage, or a face of a 3-D one

// Corners in counter-clockwise order about `normal` (unit), their cage vertex ids and twice the
// area of each corner's triangle (c_{k-1}, c_k, c_{k+1}).
struct Polygon {
  std::vector<int> ids;
  std::vector<Eigen::Vector3d> p;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  std::vector<double> corner;
};

// Twice the signed area of triangle (a, b, c) seen along `normal`.
double area2(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
             const Eigen::Vector3d& normal) {
  return (b - a).cross(c - a).dot(normal);
}

void set_corner_areas(Polygon& poly) {
  const std::size_t m = poly.p.size();
  poly.corner.resize(m);
  for (std::size_t k = 0; k < m; ++k)
    poly.corner[k] = area2(poly.p[(k + m - 1) % m], poly.p[k], poly.p[(k + 1) % m], poly.normal);
}

// The signed distance of x to the line of edge (a, b), positive on the polygon's side.
double edge_distance(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& x,
                     const Eigen::Vector3d& normal) {
  return area2(x, a, b, normal) / (b - a).norm();
}

// Adds x's Wachspress coordinates into w (indexed by cage vertex id). A point within `snap` of
// an edge's line (or beyond it) interpolates linearly along the edge, clamped to its ends.
void polygon_row(const Polygon& poly, const Eigen::Vector3d& x, double snap, double* w) {
  const std::size_t m = poly.p.size();
  std::size_t nearest = 0;
  double least = std::numeric_limits<double>::infinity();
  for (std::size_t j = 0; j < m; ++j) {
    const double d = edge_distance(poly.p[j], poly.p[(j + 1) % m], x, poly.normal);
    if (d < least) least = d, nearest = j;
  }
  if (least <= snap) {
    const Eigen::Vector3d& a = poly.p[nearest];
    const Eigen::Vector3d& b = poly.p[(nearest + 1) % m];
    const double t = std::clamp((x - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
    w[poly.ids[nearest]] += 1 - t;
    w[poly.ids[(nearest + 1) % m]] += t;
    return;
  }
  std::vector<double> A(m);
  for (std::size_t j = 0; j < m; ++j) A[j] = area2(x, poly.p[j], poly.p[(j + 1) % m], poly.normal);
  double total = 0;
  std::vector<double> wk(m);
  for (std::size_t k = 0; k < m; ++k) {
    wk[k] = poly.corner[k] / (A[(k + m - 1) % m] * A[k]);
    total += wk[k];
  }
  for (std::size_t k = 0; k < m; ++k) w[poly.ids[k]] += wk[k] / total;
}

// The corners of a planar cage's polygon: InvalidArgument naming a reflex vertex; vertices
// collinear with their neighbours are left out.
Result<Polygon> planar_polygon(const Cage& cage, double diagonal) {
  Polygon poly;
  const std::size_t n = cage.polygon.size();
  auto at = [&](std::size_t k) -> Eigen::Vector3d {
    Eigen::Vector3d p = cage.V.row(cage.polygon[k % n]).transpose();
    p.z() = 0;
    return p;
  };
  for (std::size_t k = 0; k < n; ++k) {
    const Eigen::Vector3d a = at(k + n - 1), b = at(k), c = at(k + 1);
    const double offset = area2(a, b, c, poly.normal) / (c - a).norm();  // b's, from line ac
    if (offset < -kFlat * diagonal) {
      return invalid_argument("the cage is not convex: its polygon's vertex " +
                              str(cage.polygon[k]) +
                              " is reflex; wachspress coordinates need a convex cage");
    }
    if (offset <= kFlat * diagonal) continue;  // on its neighbours' line: not a corner
    poly.ids.push_back(cage.polygon[k]);
    poly.p.push_back(b);
  }
  set_corner_areas(poly);
  return poly;
}

// ---------------------------------------------------------------------------------------------
// Convex polyhedra

struct Face {
  Eigen::Vector3d normal;  // outward, unit
  double offset = 0;       // the plane: normal . p = offset
  Polygon polygon;         // its corners, counter-clockwise seen from outside
};

// A corner of the polytope: its faces in counter-clockwise order seen from outside, and the
// fan's determinants det(n_1, n_j, n_{j+1}), j = 2 .. m - 1.
struct Fan {
  int vertex = 0;
  std::vector<int> faces;
  std::vector<double> det;
};

struct Polytope {
  std::vector<Face> faces;
  std::vector<Fan> fans;
  double diagonal = 1;
};

// The directed edge (a -> b) of each triangle, and which triangle holds it.
using EdgeOwners = std::map<std::pair<int, int>, int>;

EdgeOwners edge_owners(const Eigen::MatrixX3i& F) {
  EdgeOwners owner;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) owner[{F(f, k), F(f, (k + 1) % 3)}] = static_cast<int>(f);
  return owner;
}

// Union-find over triangles.
int root(std::vector<int>& parent, int f) {
  while (parent[to_size(f)] != f) f = parent[to_size(f)] = parent[to_size(parent[to_size(f)])];
  return f;
}

Eigen::Vector3d corner(const Cage& c, Eigen::Index f, int k) {
  return c.V.row(c.F(f, k)).transpose();
}

Eigen::Vector3d unit_normal(const Cage& c, Eigen::Index f) {
  return (corner(c, f, 1) - corner(c, f, 0)).cross(corner(c, f, 2) - corner(c, f, 0)).normalized();
}

// Each triangle's face (an index): neighbours across flat edges are one face. InvalidArgument
// naming a reflex edge.
Result<std::vector<int>> merge_faces(const Cage& c, const EdgeOwners& owner, double tol) {
  std::vector<int> parent(to_size(c.F.rows()));
  std::iota(parent.begin(), parent.end(), 0);
  for (const auto& [edge, f] : owner) {
    const auto [a, b] = edge;
    if (a > b) continue;  // each edge once
    const int g = owner.at({b, a});
    auto third = [&](int t) {
      for (int k = 0; k < 3; ++k)
        if (c.F(t, k) != a && c.F(t, k) != b) return corner(c, t, k);
      return corner(c, t, 0);
    };
    const Eigen::Vector3d pa = c.V.row(a).transpose();
    // Heights of each triangle's third corner over the other's plane: negative where convex.
    const double up =
        std::max(unit_normal(c, f).dot(third(g) - pa), unit_normal(c, g).dot(third(f) - pa));
    if (up > tol) {
      return invalid_argument("the cage is not convex: its edge (" + str(a) + ", " + str(b) +
                              ") is reflex (a dihedral angle above 180 degrees); wachspress "
                              "coordinates need a convex cage");
    }
    if (up >= -tol) parent[to_size(root(parent, f))] = root(parent, g);
  }
  std::map<int, int> id;
  std::vector<int> face(parent.size());
  for (std::size_t f = 0; f < parent.size(); ++f)
    face[f] = id.try_emplace(root(parent, static_cast<int>(f)), static_cast<int>(id.size()))
                  .first->second;
  return face;
}

// Each face's plane (area-weighted normal, mean offset). InvalidArgument when the cage is not
// convex after all (a vertex above a face's plane: several components, a pinched vertex).
Result<std::vector<Face>> face_planes(const Cage& c, const std::vector<int>& face, int count,
                                      double tol) {
  std::vector<Face> faces(to_size(count));
  std::vector<Eigen::Vector3d> sum(to_size(count), Eigen::Vector3d::Zero());
  for (Eigen::Index f = 0; f < c.F.rows(); ++f)
    sum[to_size(face[to_size(f)])] +=
        (corner(c, f, 1) - corner(c, f, 0)).cross(corner(c, f, 2) - corner(c, f, 0));
  std::vector<double> offset_sum(to_size(count), 0.0), corners(to_size(count), 0.0);
  for (std::size_t g = 0; g < faces.size(); ++g) faces[g].normal = sum[g].normalized();
  for (Eigen::Index f = 0; f < c.F.rows(); ++f) {
    const std::size_t g = to_size(face[to_size(f)]);
    for (int k = 0; k < 3; ++k) offset_sum[g] += faces[g].normal.dot(corner(c, f, k));
    corners[g] += 3;
  }
  for (std::size_t g = 0; g < faces.size(); ++g) faces[g].offset = offset_sum[g] / corners[g];
  for (Eigen::Index f = 0; f < c.F.rows(); ++f) {
    const Face& plane = faces[to_size(face[to_size(f)])];
    for (Eigen::Index v = 0; v < c.V.rows(); ++v) {
      if (plane.normal.dot(c.V.row(v).transpose()) - plane.offset > tol) {
        return invalid_argument("the cage is not convex: its vertex " + str(v) +
                                " lies outside the plane of its triangle " + str(f) +
                                "; wachspress coordinates need a convex cage");
      }
    }
  }
  return faces;
}

// The faces around each vertex, counter-clockwise seen from outside: from triangle (v, a, b)
// to the one holding the directed edge (v, b), merged faces counted once.
std::vector<std::vector<int>> faces_around(const Cage& c, const EdgeOwners& owner,
                                           const std::vector<int>& face) {
  std::vector<std::vector<int>> around(to_size(c.V.rows()));
  std::vector<int> start(to_size(c.V.rows()), -1);
  for (Eigen::Index f = c.F.rows() - 1; f >= 0; --f)
    for (int k = 0; k < 3; ++k) start[to_size(c.F(f, k))] = static_cast<int>(f);
  for (std::size_t v = 0; v < around.size(); ++v) {
    int f = start[v];
    do {
      const int g = face[to_size(f)];
      if (around[v].empty() || around[v].back() != g) around[v].push_back(g);
      int k = 0;
      while (c.F(f, k) != static_cast<int>(v)) ++k;
      f = owner.at({static_cast<int>(v), c.F(f, (k + 2) % 3)});
    } while (f != start[v]);
    while (around[v].size() > 1 && around[v].back() == around[v].front()) around[v].pop_back();
  }
  return around;
}

// Face g's corners, counter-clockwise seen from outside: the loop of its triangles' edges
// whose other side is another face, polytope corners only.
Polygon face_polygon(const Cage& c, const EdgeOwners& owner, const std::vector<int>& face, int g,
                     const std::vector<char>& is_corner, const Eigen::Vector3d& normal) {
  std::map<int, int> next;
  for (const auto& [edge, f] : owner)
    if (face[to_size(f)] == g && face[to_size(owner.at({edge.second, edge.first}))] != g)
      next[edge.first] = edge.second;
  Polygon poly;
  poly.normal = normal;
  if (next.empty()) return poly;
  const int first = next.begin()->first;
  int v = first;
  do {
    if (is_corner[to_size(v)]) {
      poly.ids.push_back(v);
      poly.p.push_back(c.V.row(v).transpose());
    }
    v = next[v];
  } while (v != first && poly.ids.size() <= next.size());
  set_corner_areas(poly);
  return poly;
}

Result<Polytope> polytope(const Cage& c) {
  Polytope P;
  P.diagonal = bounding_box(c.V).diagonal();
  const double tol = kFlat * P.diagonal;
  const EdgeOwners owner = edge_owners(c.F);
  DEFORM_ASSIGN_OR_RETURN(const std::vector<int> face, merge_faces(c, owner, tol));
  const int count = *std::max_element(face.begin(), face.end()) + 1;
  DEFORM_ASSIGN_OR_RETURN(P.faces, face_planes(c, face, count, tol));
  const std::vector<std::vector<int>> around = faces_around(c, owner, face);
  std::vector<char> is_corner(around.size());
  for (std::size_t v = 0; v < around.size(); ++v) {
    is_corner[v] = around[v].size() >= 3;
    if (!is_corner[v]) continue;
    Fan fan{static_cast<int>(v), around[v], {}};
    const Eigen::Vector3d& n1 = P.faces[to_size(fan.faces[0])].normal;
    for (std::size_t j = 1; j + 1 < fan.faces.size(); ++j) {
      fan.det.push_back(n1.dot(
          P.faces[to_size(fan.faces[j])].normal.cross(P.faces[to_size(fan.faces[j + 1])].normal)));
    }
    P.fans.push_back(std::move(fan));
  }
  for (int g = 0; g < count; ++g) {
    Face& f = P.faces[to_size(g)];
    f.polygon = face_polygon(c, owner, face, g, is_corner, f.normal);
  }
  return P;
}

// x's distances to the faces' planes as fractions of the diagonal (positive inside).
void heights(const Polytope& P, const Eigen::Vector3d& x, std::vector<double>& h) {
  for (std::size_t g = 0; g < P.faces.size(); ++g)
    h[g] = (P.faces[g].offset - P.faces[g].normal.dot(x)) / P.diagonal;
}

void polytope_row(const Polytope& P, const Eigen::Vector3d& x, std::vector<double>& h, double* w) {
  heights(P, x, h);
  const auto nearest = std::min_element(h.begin(), h.end());
  if (*nearest <= kSnap) {
    polygon_row(P.faces[to_size(nearest - h.begin())].polygon, x, kSnap * P.diagonal, w);
    return;
  }
  for (double& hg : h) hg = 1 / hg;
  double total = 0;
  for (const Fan& fan : P.fans) {
    const double h1 = h[to_size(fan.faces[0])];
    double wv = 0;
    for (std::size_t j = 0; j < fan.det.size(); ++j)
      wv += fan.det[j] * h1 * h[to_size(fan.faces[j + 1])] * h[to_size(fan.faces[j + 2])];
    w[fan.vertex] = wv;
    total += wv;
  }
  for (const Fan& fan : P.fans) w[fan.vertex] /= total;
}

// The first point outside the cage by more than the snap distance, or -1.
Eigen::Index first_outside(const Polytope& P, const Eigen::MatrixX3d& points) {
  std::vector<double> h(P.faces.size());
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    heights(P, points.row(i).transpose(), h);
    if (*std::min_element(h.begin(), h.end()) < -kSnap) return i;
  }
  return -1;
}

Eigen::Index first_outside(const Polygon& poly, const Eigen::MatrixX3d& points, double snap) {
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const Eigen::Vector3d x(points(i, 0), points(i, 1), 0);
    for (std::size_t j = 0; j < poly.p.size(); ++j)
      if (edge_distance(poly.p[j], poly.p[(j + 1) % poly.p.size()], x, poly.normal) < -snap)
        return i;
  }
  return -1;
}

Eigen::MatrixXd rows_3d(const Polytope& P, const Eigen::MatrixX3d& points, Eigen::Index controls,
                        int threads) {
  return coordinate_rows(points.rows(), controls, threads, [&](int begin, int end, double* rows) {
    std::vector<double> h(P.faces.size());
    for (int i = begin; i < end; ++i)
      polytope_row(P, points.row(i).transpose(), h, rows + (i - begin) * controls);
  });
}

Eigen::MatrixXd rows_2d(const Polygon& poly, double snap, const Eigen::MatrixX3d& points,
                        Eigen::Index controls, int threads) {
  return coordinate_rows(points.rows(), controls, threads, [&](int begin, int end, double* rows) {
    for (int i = begin; i < end; ++i) {
      const Eigen::Vector3d x(points(i, 0), points(i, 1), 0);
      polygon_row(poly, x, snap, rows + (i - begin) * controls);
    }
  });
}

}  // namespace

Result<Coordinates> wachspress_coordinates(const Cage& cage, const Eigen::MatrixX3d& points,
                                           int threads) {
  DEFORM_RETURN_IF_ERROR(check_finite_points(points));
  const double diagonal = bounding_box(cage.V).diagonal();
  Coordinates c;
  if (cage.planar()) {
    DEFORM_ASSIGN_OR_RETURN(const Polygon poly, planar_polygon(cage, diagonal));
    if (first_outside(poly, points, kSnap * diagonal) >= 0)
      DEFORM_RETURN_IF_ERROR(check_encloses(cage, points, "wachspress"));
    c.W = rows_2d(poly, kSnap * diagonal, points, cage.V.rows(), threads);
  } else {
    DEFORM_ASSIGN_OR_RETURN(const Polytope P, polytope(cage));
    if (first_outside(P, points) >= 0)
      DEFORM_RETURN_IF_ERROR(check_encloses(cage, points, "wachspress"));
    c.W = rows_3d(P, points, cage.V.rows(), threads);
  }
  const double mesh_diagonal = bounding_box(points).diagonal();
  const CoordinateErrors e =
      coordinate_errors(c.W, points, cage.V, mesh_diagonal > 0 ? mesh_diagonal : diagonal);
  c.figures["linear_precision_error"] = e.linear_precision;
  c.figures["partition_of_unity_error"] = e.partition_of_unity;
  return c;
}

}  // namespace deform
