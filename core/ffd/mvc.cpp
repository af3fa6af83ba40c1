// Mean value coordinates (mvc.h): 3-D for closed triangle cages (Ju, Schaefer & Warren 2005),
// 2-D for polygon cages (Floater 2003).
//
// 3-D, per point x with u_j the unit vectors towards the cage vertices and d_j their distances,
// per triangle (corners 0, 1, 2; theta_k the angle at x subtended by the edge opposite corner
// k, h their half sum), the paper's
//   c_k = 2 sin(h) sin(h - theta_k) / (sin theta_{k+1} sin theta_{k-1}) - 1,
//   w_k = (theta_k - c_{k+1} theta_{k-1} - c_{k-1} theta_{k+1}) / (d_k sin theta_{k+1} s_{k-1}),
// summed over triangles and normalized. Evaluated to keep full precision everywhere (the
// paper's literal formula loses digits in proportion to 1 / distance from the plane of any
// triangle that x sees nearly edge-on: 1e-10 of the diagonal at 1e-5 from the plane of a
// cube's face, outside the face):
//  - theta per cage edge (each is shared by two triangles) from the half angle, whose sine and
//    cosine are |u_a - u_b| / 2 and |u_a + u_b| / 2 (asin of the smaller of them and of the
//    two's difference; 2 asin(l / 2) alone loses half the digits near pi, on a cage edge);
//    sin theta, cos theta, sin h and cos h then follow without trigonometry;
//  - det(u_0, u_1, u_2) = (p_0 - x) . n / (d_0 d_1 d_2) with the triangle's normal n, and the
//    paper's s_k = det / (sin theta_{k+1} sin theta_{k-1}) (its sign(det) sqrt(1 - c_k^2)
//    loses precision as c_k nears +-1), so that w_k = sin theta_k (...) / (d_k det);
//  - the four factors of the spherical Heron formula, det^2 = 4 sin h prod_k sin(h - theta_k):
//    the smallest is where the angle sums cancel (h near theta_k when x nears the triangle's
//    plane outside it, h near pi over it) and is recomputed from det and the other three; from
//    them 1 + c_k = 2 cos^2(alpha_k / 2) and 1 - c_k = 2 sin^2(alpha_k / 2) (alpha_k the
//    spherical angle at corner k, by the half-angle formulas) and the gaps h - theta_k, so that
//    the numerator is summed without cancellation (numerator()).
// The paper's special cases: x within kSnap of a cage vertex takes its weight; where the
// spherical triangle is flat (some |s_k| below kFlat: x in the triangle's plane to rounding),
// x lies on the triangle within kSnap (its barycentric coordinates, as the paper's
// pi - h < eps), over it but not on it (the formula, exact there), or in its plane outside it
// (skipped, as the paper's |s_k| <= eps).
//
// The formula is written once for one point (T = double) and for kLanes points in lockstep
// (T = Lanes, Eigen packets): the fast path runs points in lanes and leaves those on a vertex
// or in some triangle's flat band to the one-point path, which treats the special cases. The
// 43k armadillo in its 98-vertex, 192-triangle cage: 0.31 s on one thread, 0.17 s on two
// (bench/bench_ffd.cpp, BM_Mvc); the precise formula costs about a fifth more than the literal
// one.
#include "ffd/mvc.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <numbers>
#include <utility>
#include <vector>

#include "common/index.h"
#include "ffd/coordinate_rows.h"

namespace deform {
namespace {

constexpr double kPi = std::numbers::pi;
// A point within kSnap times the cage's diagonal of a cage vertex, edge or triangle is on it.
constexpr double kSnap = 1e-12;
// A spherical triangle with an angle whose sine is below kFlat is flat (see above).
constexpr double kFlat = 1e-14;

// ---------------------------------------------------------------------------------------------
// One point or kLanes of them

constexpr int kLanes = 8;
using Lanes = Eigen::Array<double, kLanes, 1>;
double root(double x) {
  return std::sqrt(x);
}
Lanes root(const Lanes& x) {
  return x.sqrt();
}
double magnitude(double x) {
  return std::abs(x);
}
Lanes magnitude(const Lanes& x) {
  return x.abs();
}
double smaller(double a, double b) {
  return std::min(a, b);
}
Lanes smaller(const Lanes& a, const Lanes& b) {
  return a.min(b);
}

// x <= y ? a : b, lane by lane. In pairs of GCC/Clang vector lanes: Eigen's select() goes
// through a bool array one lane at a time, and the compiler leaves loops of ?: unvectorized
// (this compiles to compares and blends).
typedef double LanePair __attribute__((vector_size(16)));
double pick_le(double x, double y, double a, double b) {
  return x <= y ? a : b;
}
Lanes pick_le(const Lanes& x, const Lanes& y, const Lanes& a, const Lanes& b) {
  static_assert(kLanes % 2 == 0);
  Lanes r;
  for (int i = 0; i < kLanes; i += 2) {
    LanePair xv, yv, av, bv;
    std::memcpy(&xv, x.data() + i, sizeof xv);
    std::memcpy(&yv, y.data() + i, sizeof yv);
    std::memcpy(&av, a.data() + i, sizeof av);
    std::memcpy(&bv, b.data() + i, sizeof bv);
    const LanePair rv = xv <= yv ? av : bv;
    std::memcpy(r.data() + i, &rv, sizeof rv);
  }
  return r;
}

// asin(y) for |y| <= 0.5 to about an ulp: fdlibm's rational approximation (e_asin.c, the
// branch |y| < 0.5), inline so that the edge loop pays no call into libm.
template <class T>
T asin_small(const T& y) {
  constexpr double p0 = 1.66666666666666657415e-01, p1 = -3.25565818622400915405e-01,
                   p2 = 2.01212532134862925881e-01, p3 = -4.00555345006794114027e-02,
                   p4 = 7.91534994289814532176e-04, p5 = 3.47933107596021167570e-05;
  constexpr double q1 = -2.40339491173441421878e+00, q2 = 2.02094576023350569471e+00,
                   q3 = -6.88283971605453293030e-01, q4 = 7.70381505559019352791e-02;
  const T t = y * y;
  const T p = t * (p0 + t * (p1 + t * (p2 + t * (p3 + t * (p4 + t * p5)))));
  const T q = 1 + t * (q1 + t * (q2 + t * (q3 + t * q4)));
  return y + y * (p / q);
}

// asin(y) for |y| <= 0.0101 to rounding: its Taylor series to y^9 (the next term is
// 0.022 y^11), no division.
template <class T>
T asin_series(const T& y) {
  const T t = y * y;
  return y + y * t * (1.0 / 6 + t * (3.0 / 40 + t * (5.0 / 112 + t * (35.0 / 1152))));
}

// The angle phi in [0, pi/2] whose sine and cosine are hs and hc: asin of whichever of hs, hc
// and sin(phi - pi/4) = (hs - hc) / sqrt 2 is smallest (at most sin(pi/8)), so that the
// result keeps full precision at 0, pi/4 and pi/2 alike.
template <class T>
T half_angle(const T& hs, const T& hc) {
  const T small(0.38268343236508977);  // sin(pi / 8)
  const T y =
      pick_le(hs, small, hs, pick_le(hc, small, hc, T((hs - hc) * (0.5 * std::numbers::sqrt2))));
  const T a = asin_small(y);
  return pick_le(hs, small, a, pick_le(hc, small, T(0.5 * kPi - a), T(0.25 * kPi + a)));
}

// ---------------------------------------------------------------------------------------------
// 3-D (Ju, Schaefer & Warren 2005)

struct Triangle3 {
  std::array<std::size_t, 3> v;     // corners
  std::array<std::size_t, 3> edge;  // edge opposite each corner
  Eigen::Vector3d normal;           // (p1 - p0) x (p2 - p0)
};

struct Cage3 {
  Eigen::MatrixX3d V;
  std::vector<std::array<std::size_t, 2>> edges;
  std::vector<Triangle3> triangles;
  double snap = 0;  // kSnap times the cage's diagonal
};

Cage3 solid_cage(const Cage& cage) {
  Cage3 c;
  c.V = cage.V;
  c.snap = kSnap * bounding_box(cage.V).diagonal();
  std::map<std::pair<int, int>, std::size_t> ids;
  for (Eigen::Index f = 0; f < cage.F.rows(); ++f) {
    Triangle3 t;
    for (int k = 0; k < 3; ++k) t.v[k] = to_size(cage.F(f, k));
    for (int k = 0; k < 3; ++k) {
      const auto key = std::minmax(cage.F(f, (k + 1) % 3), cage.F(f, (k + 2) % 3));
      auto [it, added] = ids.try_emplace(key, c.edges.size());
      if (added) c.edges.push_back({to_size(key.first), to_size(key.second)});
      t.edge[k] = it->second;
    }
    const Eigen::Vector3d p0 = c.V.row(cage.F(f, 0)), p1 = c.V.row(cage.F(f, 1)),
                          p2 = c.V.row(cage.F(f, 2));
    t.normal = (p1 - p0).cross(p2 - p0);
    c.triangles.push_back(t);
  }
  return c;
}

// What the formula needs of one point (or of kLanes points).
template <class T>
struct Work3 {
  std::vector<T> ux, uy, uz, inv_d;        // per cage vertex: unit vector to it, 1 / distance
  std::vector<T> theta, sin, cos, hs, hc;  // per cage edge: its angle at x, and of half of it
  std::vector<T> w;                        // per cage vertex: the weight summed so far
  explicit Work3(const Cage3& c)
      : ux(to_size(c.V.rows())),
        uy(ux.size()),
        uz(ux.size()),
        inv_d(ux.size()),
        theta(c.edges.size()),
        sin(theta.size()),
        cos(theta.size()),
        hs(theta.size()),
        hc(theta.size()),
        w(ux.size()) {}
};

// Unit vectors and inverse distances to the cage vertices, zero weights; returns the least
// distance to a vertex minus the snap distance (x is on a vertex where it is <= 0, and its
// values are then not used).
template <class T>
T vertices(const Cage3& c, const std::array<T, 3>& x, Work3<T>& s) {
  T least(std::numeric_limits<double>::infinity());
  for (Eigen::Index j = 0; j < c.V.rows(); ++j) {
    const std::size_t v = to_size(j);
    const T dx = c.V(j, 0) - x[0], dy = c.V(j, 1) - x[1], dz = c.V(j, 2) - x[2];
    const T d = root(T(dx * dx + dy * dy + dz * dz));
    least = smaller(least, d);
    s.inv_d[v] = 1 / d;
    s.ux[v] = dx * s.inv_d[v];
    s.uy[v] = dy * s.inv_d[v];
    s.uz[v] = dz * s.inv_d[v];
    s.w[v] = T(0.0);
  }
  return least - c.snap;
}

template <class T>
void edge_angles(const Cage3& c, Work3<T>& s) {
  for (std::size_t e = 0; e < c.edges.size(); ++e) {
    const std::size_t a = c.edges[e][0], b = c.edges[e][1];
    const T mx = s.ux[a] - s.ux[b], my = s.uy[a] - s.uy[b], mz = s.uz[a] - s.uz[b];
    const T px = s.ux[a] + s.ux[b], py = s.uy[a] + s.uy[b], pz = s.uz[a] + s.uz[b];
    s.hs[e] = 0.5 * root(T(mx * mx + my * my + mz * mz));
    s.hc[e] = 0.5 * root(T(px * px + py * py + pz * pz));
    s.theta[e] = 2 * half_angle(s.hs[e], s.hc[e]);
    s.sin[e] = 2 * s.hs[e] * s.hc[e];
    s.cos[e] = (s.hc[e] - s.hs[e]) * (s.hc[e] + s.hs[e]);
  }
}

// det(u_0, u_1, u_2) = (p_0 - x) . n / (d_0 d_1 d_2).
template <class T>
T triangle_det(const Triangle3& t, const Work3<T>& s) {
  const std::size_t v0 = t.v[0];
  return (t.normal.x() * s.ux[v0] + t.normal.y() * s.uy[v0] + t.normal.z() * s.uz[v0]) *
         s.inv_d[t.v[1]] * s.inv_d[t.v[2]];
}

// The spherical triangle is flat (see the top of the file) where this is <= 0;
// P = prod_k sin theta_k.
template <class T>
T flatness(const Triangle3& t, const T& det, const T& P, const Work3<T>& s) {
  const T least_sin = smaller(smaller(s.sin[t.edge[0]], s.sin[t.edge[1]]), s.sin[t.edge[2]]);
  return magnitude(det) * least_sin - kFlat * P;
}

// The spherical triangle's quantities with full relative precision: h, and per corner k the
// sign sigma_k of c_k, rest_k = 1 - |c_k| and gap_k = h - theta_k. Of the four factors of the
// spherical Heron formula, sin h and sin(h - theta_k), the smallest (where the angle sums
// cancel) is recomputed from det and the other three; from them the half-angle formulas
// 1 + c_k = 2 sin h sin(h - theta_k) sin theta_k / P and
// 1 - c_k = 2 sin(h - theta_{k+1}) sin(h - theta_{k-1}) sin theta_k / P, and a small gap (below
// 0.01) as asin of its sine.
template <class T>
struct Spherical {
  T h;
  T sigma[3], rest[3], gap[3];
};

template <class T>
Spherical<T> spherical(const Triangle3& t, const T& det, const T& P, const Work3<T>& s) {
  const std::size_t e[3] = {t.edge[0], t.edge[1], t.edge[2]};
  Spherical<T> q;
  q.h = 0.5 * (s.theta[e[0]] + s.theta[e[1]] + s.theta[e[2]]);
  const T s01 = s.hs[e[0]] * s.hc[e[1]] + s.hc[e[0]] * s.hs[e[1]];  // sin and cos of
  const T c01 = s.hc[e[0]] * s.hc[e[1]] - s.hs[e[0]] * s.hs[e[1]];  // (theta_0 + theta_1) / 2
  const T sin_h = s01 * s.hc[e[2]] + c01 * s.hs[e[2]];
  const T cos_h = c01 * s.hc[e[2]] - s01 * s.hs[e[2]];
  T f[4] = {sin_h, {}, {}, {}};  // the Heron factors
  for (int k = 0; k < 3; ++k) f[k + 1] = sin_h * s.cos[e[k]] - cos_h * s.sin[e[k]];
  const T least = smaller(smaller(f[0], f[1]), smaller(f[2], f[3]));
  const T others =
      pick_le(f[0], least, T(f[1] * f[2] * f[3]),
              pick_le(f[1], least, T(f[0] * f[2] * f[3]),
                      pick_le(f[2], least, T(f[0] * f[1] * f[3]), T(f[0] * f[1] * f[2]))));
  const T exact = pick_le(others, T(0.0), least, T(det * det / (4 * others)));
  for (T& g : f) g = pick_le(g, least, exact, g);
  const T two_over_P = 2 / P;
  for (int k = 0; k < 3; ++k) {
    const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
    const T& sin_k = s.sin[e[k]];
    const T plus = two_over_P * f[0] * f[k + 1] * sin_k;
    const T minus = two_over_P * f[k1 + 1] * f[k2 + 1] * sin_k;
    q.sigma[k] = pick_le(minus, plus, T(1.0), T(-1.0));
    q.rest[k] = smaller(plus, minus);
    const T gap = q.h - s.theta[e[k]];
    q.gap[k] = pick_le(T(0.01), gap, gap, asin_series(f[k + 1]));
  }
  return q;
}

// The paper's theta_k - c_{k+1} theta_{k-1} - c_{k-1} theta_{k+1} without cancellation: with
// c_j = sigma_j (1 - rest_j) and theta_k = gap_{k+1} + gap_{k-1} (and so on), it is
// (1 - sigma_{k+1}) gap_{k+1} + (1 - sigma_{k-1}) gap_{k-1} - (sigma_{k+1} + sigma_{k-1}) gap_k
// (terms of one sign: -2 gap_k, 2 gap_j or 2 h) plus the rests' terms.
template <class T>
T numerator(const Spherical<T>& q, const Triangle3& t, const Work3<T>& s, int k) {
  const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
  const T lead = (1 - q.sigma[k1]) * q.gap[k1] + (1 - q.sigma[k2]) * q.gap[k2] -
                 (q.sigma[k1] + q.sigma[k2]) * q.gap[k];
  return lead + q.sigma[k1] * q.rest[k1] * s.theta[t.edge[k2]] +
         q.sigma[k2] * q.rest[k2] * s.theta[t.edge[k1]];
}

// Adds triangle t's weights (x off its flat band).
template <class T>
void add_triangle(const Triangle3& t, const T& det, const T& P, Work3<T>& s) {
  const Spherical<T> q = spherical(t, det, P, s);
  const T inv_det = 1 / det;
  for (int k = 0; k < 3; ++k)
    s.w[t.v[k]] += s.sin[t.edge[k]] * numerator(q, t, s, k) * s.inv_d[t.v[k]] * inv_det;
}

// Where x is with respect to triangle t, for x in its flat band: over it (its projection in
// the triangle), on it (also within the snap distance of its plane), its barycentric
// coordinates there.
struct Flat {
  bool inside;
  bool on;
  std::array<double, 3> b;
};
Flat flat_case(const Cage3& c, const Triangle3& t, const Eigen::Vector3d& x) {
  Flat r{true, false, {}};
  const double n2 = t.normal.squaredNorm();
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d a = c.V.row(to_index(t.v[(k + 1) % 3])).transpose() - x;
    const Eigen::Vector3d b = c.V.row(to_index(t.v[(k + 2) % 3])).transpose() - x;
    r.b[k] = a.cross(b).dot(t.normal) / n2;
    if (r.b[k] < -kSnap) r.inside = false;
  }
  const double height = (c.V.row(to_index(t.v[0])).transpose() - x).dot(t.normal) / std::sqrt(n2);
  r.on = r.inside && std::abs(height) <= c.snap;
  return r;
}

// One point's row, with the special cases.
void mvc_row_3d(const Cage3& c, const Eigen::Vector3d& x, Work3<double>& s, double* w) {
  const Eigen::Index n = c.V.rows();
  if (vertices<double>(c, {x.x(), x.y(), x.z()}, s) <= 0) {
    for (Eigen::Index j = 0; j < n; ++j)
      if ((c.V.row(j).transpose() - x).norm() <= c.snap) {
        w[j] = 1;
        return;
      }
  }
  edge_angles(c, s);
  for (const Triangle3& t : c.triangles) {
    const double det = triangle_det(t, s);
    const double P = s.sin[t.edge[0]] * s.sin[t.edge[1]] * s.sin[t.edge[2]];
    if (flatness(t, det, P, s) <= 0) {
      const Flat f = flat_case(c, t, x);
      if (f.on) {
        double sum = 0;
        for (int k = 0; k < 3; ++k) sum += std::max(f.b[k], 0.0);
        for (int k = 0; k < 3; ++k) w[t.v[k]] = std::max(f.b[k], 0.0) / sum;
        return;
      }
      if (!f.inside || det == 0) continue;  // in its plane outside it: skipped
    }
    add_triangle(t, det, P, s);
  }
  double total = 0;
  for (double wj : s.w) total += wj;
  for (Eigen::Index j = 0; j < n; ++j) w[j] = s.w[to_size(j)] / total;
}

// The rows of points [begin, end) into `rows`, kLanes points at a time (the last group padded
// with copies of its last point); a lane on a vertex or in a triangle's flat band is redone by
// mvc_row_3d.
void mvc_block_3d(const Cage3& c, const Eigen::MatrixX3d& points, int begin, int end,
                  double* rows) {
  const Eigen::Index n = c.V.rows();
  Work3<Lanes> s(c);
  Work3<double> one(c);
  for (int i0 = begin; i0 < end; i0 += kLanes) {
    const int m = std::min(kLanes, end - i0);
    std::array<Lanes, 3> x;
    for (int k = 0; k < 3; ++k)
      for (int p = 0; p < kLanes; ++p) x[k](p) = points(i0 + std::min(p, m - 1), k);
    Lanes margin = vertices(c, x, s);  // a lane is careful where it is not > 0
    edge_angles(c, s);
    for (const Triangle3& t : c.triangles) {
      const Lanes det = triangle_det(t, s);
      const Lanes P = s.sin[t.edge[0]] * s.sin[t.edge[1]] * s.sin[t.edge[2]];
      margin = margin.min(flatness(t, det, P, s));
      add_triangle(t, det, P, s);
    }
    Lanes total = Lanes::Zero();
    for (const Lanes& w : s.w) total += w;
    const Lanes inv_total = total.inverse();
    for (int p = 0; p < m; ++p) {
      double* row = rows + (i0 - begin + p) * n;
      if (!(margin(p) > 0) || !std::isfinite(inv_total(p))) {
        mvc_row_3d(c, points.row(i0 + p).transpose(), one, row);
        continue;
      }
      for (Eigen::Index j = 0; j < n; ++j) row[j] = s.w[to_size(j)](p) * inv_total(p);
    }
  }
}

Eigen::MatrixXd mvc_3d(const Cage& cage, const Eigen::MatrixX3d& points, int threads) {
  const Cage3 c = solid_cage(cage);
  return coordinate_rows(points.rows(), c.V.rows(), threads, [&](int begin, int end, double* rows) {
    mvc_block_3d(c, points, begin, end, rows);
  });
}

// ---------------------------------------------------------------------------------------------
// 2-D (Floater 2003): w_k = (tan(alpha_{k-1} / 2) + tan(alpha_k / 2)) / r_k, alpha_k the signed
// angle at x from corner k to corner k+1, tan(alpha / 2) = cross / (r_k r_{k+1} + dot), or
// (r_k r_{k+1} - dot) / cross when the angle is obtuse (no cancellation either way).

struct Scratch2 {
  std::vector<Eigen::Vector2d> s;
  std::vector<double> r, tan_half;
};

void mvc_row_2d(const Cage& cage, double snap, const Eigen::Vector2d& x, Scratch2& sc, double* w) {
  const std::size_t n = cage.polygon.size();
  for (std::size_t k = 0; k < n; ++k) {
    sc.s[k] = cage.V.row(cage.polygon[k]).head<2>().transpose() - x;
    sc.r[k] = sc.s[k].norm();
    if (sc.r[k] <= snap) {
      w[cage.polygon[k]] = 1;
      return;
    }
  }
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t k1 = (k + 1) % n;
    const Eigen::Vector2d& a = sc.s[k];
    const Eigen::Vector2d& b = sc.s[k1];
    const double cross = a.x() * b.y() - a.y() * b.x(), dot = a.dot(b), rr = sc.r[k] * sc.r[k1];
    if (dot <= 0 && std::abs(cross) <= snap * (a - b).norm()) {  // on the edge: linear
      w[cage.polygon[k]] = sc.r[k1] / (sc.r[k] + sc.r[k1]);
      w[cage.polygon[k1]] = sc.r[k] / (sc.r[k] + sc.r[k1]);
      return;
    }
    sc.tan_half[k] = dot >= 0 ? cross / (rr + dot) : (rr - dot) / cross;
  }
  double total = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double wk = (sc.tan_half[(k + n - 1) % n] + sc.tan_half[k]) / sc.r[k];
    w[cage.polygon[k]] = wk;
    total += wk;
  }
  for (std::size_t k = 0; k < n; ++k) w[cage.polygon[k]] /= total;
}

Eigen::MatrixXd mvc_2d(const Cage& cage, const Eigen::MatrixX3d& points, int threads) {
  const double snap = kSnap * bounding_box(cage.V).diagonal();
  const Eigen::Index n = cage.V.rows();
  return coordinate_rows(points.rows(), n, threads, [&](int begin, int end, double* rows) {
    Scratch2 sc;
    sc.s.resize(cage.polygon.size());
    sc.r.resize(cage.polygon.size());
    sc.tan_half.resize(cage.polygon.size());
    for (int i = begin; i < end; ++i)
      mvc_row_2d(cage, snap, points.row(i).head<2>().transpose(), sc, rows + (i - begin) * n);
  });
}

}  // namespace

Result<Coordinates> mean_value_coordinates(const Cage& cage, const Eigen::MatrixX3d& points,
                                           int threads) {
  DEFORM_RETURN_IF_ERROR(check_finite_points(points));
  Coordinates c;
  c.W = cage.planar() ? mvc_2d(cage, points, threads) : mvc_3d(cage, points, threads);
  const double diagonal = bounding_box(points).diagonal();
  const CoordinateErrors e = coordinate_errors(c.W, points, cage.V, diagonal > 0 ? diagonal : 1.0);
  c.figures["linear_precision_error"] = e.linear_precision;
  c.figures["partition_of_unity_error"] = e.partition_of_unity;
  return c;
}

}  // namespace deform
