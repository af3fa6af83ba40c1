#include "register/closest_point.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "common/index.h"
#include "laplacian/mesh_checks.h"

namespace deform {

Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                    const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};  // vertex a's region
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};  // vertex b's
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {  // edge ab's
    const double v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};  // vertex c's
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {  // edge ac's
    const double w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) {  // edge bc's
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  const double denom = va + vb + vc;   // the face's region
  if (!(denom > 0)) return {1, 0, 0};  // collinear corners that no edge test caught
  return {va / denom, vb / denom, vc / denom};
}

namespace {

constexpr int kLeafSize = 4;
constexpr int kBins = 16;
// Below this depth of the hierarchy splits are chosen by the surface-area heuristic; from it on
// by the median, which halves the triangles per level: the depth stays below the traversal's
// stack (128 entries) for any triangle count an int holds.
constexpr int kMedianDepth = 64;
// A point whose certificate no longer holds gets a new one reaching this many times its move
// since the last beyond its answer (a longer reach costs a wider search).
constexpr double kReach = 4;

// The float nearest to x on the side of -infinity (round_down) or +infinity (round_up): boxes
// in floats that still contain every point of their triangles.
float round_down(double x) {
  float f = static_cast<float>(x);
  if (static_cast<double>(f) > x) f = std::nextafter(f, -std::numeric_limits<float>::infinity());
  return f;
}
float round_up(double x) {
  float f = static_cast<float>(x);
  if (static_cast<double>(f) < x) f = std::nextafter(f, std::numeric_limits<float>::infinity());
  return f;
}

struct Box {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  void grow(const Box& b) { lo = lo.cwiseMin(b.lo), hi = hi.cwiseMax(b.hi); }
  void grow(const Eigen::Vector3d& p) { lo = lo.cwiseMin(p), hi = hi.cwiseMax(p); }
  double area() const {
    const Eigen::Vector3d e = hi - lo;
    return 2 * (e.x() * e.y() + e.y() * e.z() + e.z() * e.x());
  }
};

}  // namespace

Result<TriangleBvh> TriangleBvh::build(const TriangleMesh& mesh) {
  DEFORM_RETURN_IF_ERROR(check_triangles(mesh.V, mesh.F));
  if (mesh.F.rows() == 0)
    return invalid_argument("closest points need a mesh with triangles (this one has none)");
  TriangleBvh t;
  const Eigen::Index m = mesh.F.rows();
  t.faces_ = m;
  t.normals_.resize(to_size(m));
  std::vector<Eigen::Vector3d> centroid(to_size(m));
  std::vector<Box> box(to_size(m));
  for (Eigen::Index f = 0; f < m; ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double l = n.norm();
    t.normals_[f] = l > 0 ? Eigen::Vector3d(n / l) : Eigen::Vector3d::Zero();
    centroid[f] = (a + b + c) / 3;
    box[f].grow(a), box[f].grow(b), box[f].grow(c);
  }
  t.order_.resize(to_size(m));
  for (Eigen::Index f = 0; f < m; ++f) t.order_[f] = static_cast<int>(f);

  // Depth-first: a node's first child is built right after it; its second child's index is
  // written into it when that child is built (`parent`).
  struct Pending {
    int first, count, parent, depth;
  };
  std::vector<Pending> stack;
  t.nodes_.reserve(to_size(2 * m / kLeafSize + 2));
  stack.push_back({0, static_cast<int>(m), -1, 0});
  while (!stack.empty()) {
    const Pending job = stack.back();
    stack.pop_back();
    const int index = static_cast<int>(t.nodes_.size());
    if (job.parent >= 0) t.nodes_[to_size(job.parent)].offset = index;
    Box bounds, cbounds;
    for (int k = job.first; k < job.first + job.count; ++k) {
      const int f = t.order_[to_size(k)];
      bounds.grow(box[to_size(f)]);
      cbounds.grow(centroid[to_size(f)]);
    }
    Node node;
    for (int a = 0; a < 3; ++a)
      node.lo[a] = round_down(bounds.lo[a]), node.hi[a] = round_up(bounds.hi[a]);
    if (job.count <= kLeafSize) {
      node.offset = job.first, node.count = job.count;
      t.nodes_.push_back(node);
      continue;
    }
    node.offset = -1, node.count = 0;
    t.nodes_.push_back(node);

    auto begin = t.order_.begin() + job.first, end = begin + job.count;
    int split = -1;  // the first triangle of the second child, when the heuristic gives one
    if (job.depth < kMedianDepth) {
      // Binned surface-area heuristic: the cheapest boundary between bins along any axis.
      double best_cost = std::numeric_limits<double>::infinity();
      int best_axis = -1, best_bin = 0;
      for (int axis = 0; axis < 3; ++axis) {
        const double extent = cbounds.hi[axis] - cbounds.lo[axis];
        if (!(extent > 0)) continue;
        const double scale = kBins / extent;
        auto bin_of = [&](int f) {
          return std::min(
              kBins - 1, static_cast<int>((centroid[to_size(f)][axis] - cbounds.lo[axis]) * scale));
        };
        std::array<Box, kBins> bins;
        std::array<int, kBins> counts{};
        for (auto it = begin; it != end; ++it) {
          const int b = bin_of(*it);
          bins[to_size(b)].grow(box[to_size(*it)]);
          ++counts[to_size(b)];
        }
        std::array<double, kBins> left_cost{};
        Box acc;
        int n = 0;
        for (int b = 0; b + 1 < kBins; ++b) {
          acc.grow(bins[to_size(b)]);
          n += counts[to_size(b)];
          left_cost[to_size(b)] = n > 0 ? acc.area() * n : 0;
        }
        acc = Box();
        n = 0;
        for (int b = kBins - 1; b > 0; --b) {
          acc.grow(bins[to_size(b)]);
          n += counts[to_size(b)];
          if (n == 0 || n == job.count) continue;
          const double cost = left_cost[to_size(b - 1)] + acc.area() * n;
          if (cost < best_cost) best_cost = cost, best_axis = axis, best_bin = b;
        }
      }
      if (best_axis >= 0) {
        const double scale = kBins / (cbounds.hi[best_axis] - cbounds.lo[best_axis]);
        const auto mid = std::partition(begin, end, [&](int f) {
          return std::min(kBins - 1, static_cast<int>(
                                         (centroid[to_size(f)][best_axis] - cbounds.lo[best_axis]) *
                                         scale)) < best_bin;
        });
        if (mid != begin && mid != end) split = job.first + static_cast<int>(mid - begin);
      }
    }
    if (split < 0) {  // the median along the centroids' longest axis
      int axis = 0;
      (cbounds.hi - cbounds.lo).maxCoeff(&axis);
      const int half = job.count / 2;
      std::nth_element(begin, begin + half, end, [&](int x, int y) {
        return centroid[to_size(x)][axis] < centroid[to_size(y)][axis];
      });
      split = job.first + half;
    }
    stack.push_back({split, job.first + job.count - split, index, job.depth + 1});
    stack.push_back({job.first, split - job.first, -1, job.depth + 1});
  }

  t.slot_.resize(to_size(m));
  t.tris_.resize(to_size(m));
  t.corner_ids_.resize(to_size(m));
  for (Eigen::Index k = 0; k < m; ++k) {
    const int f = t.order_[to_size(k)];
    t.slot_[to_size(f)] = static_cast<int>(k);
    t.corner_ids_[to_size(k)] = mesh.F.row(f).transpose();
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    Tri& tri = t.tris_[to_size(k)];
    tri.a = a, tri.ab = b - a, tri.ac = c - a;
    const Eigen::Vector3d centre = tri.a + (tri.ab + tri.ac) / 3;
    // Rounded up: the sphere holds the corners despite the rounding of its centre and radius.
    tri.radius = std::sqrt(std::max({(a - centre).squaredNorm(), (b - centre).squaredNorm(),
                                     (c - centre).squaredNorm()})) *
                     (1 + 1e-12) +
                 1e-300;
  }
  // The triangles around each vertex, then each triangle's ring from its corners' lists.
  const Eigen::Index nv = mesh.V.rows();
  std::vector<int> offsets(to_size(nv + 1), 0), around(to_size(3 * m));
  for (Eigen::Index k = 0; k < m; ++k)
    for (int c = 0; c < 3; ++c) ++offsets[to_size(t.corner_ids_[to_size(k)][c] + 1)];
  for (Eigen::Index v = 0; v < nv; ++v) offsets[to_size(v + 1)] += offsets[to_size(v)];
  std::vector<int> fill(offsets.begin(), offsets.end() - 1);
  for (Eigen::Index k = 0; k < m; ++k)
    for (int c = 0; c < 3; ++c)
      around[to_size(fill[to_size(t.corner_ids_[to_size(k)][c])]++)] = static_cast<int>(k);
  t.ring_offsets_.reserve(to_size(m + 1));
  t.ring_slots_.reserve(to_size(13 * m));
  t.ring_offsets_.push_back(0);
  for (Eigen::Index k = 0; k < m; ++k) {
    const Eigen::Vector3i& ck = t.corner_ids_[to_size(k)];
    t.ring_slots_.push_back(static_cast<int>(k));
    for (int c = 0; c < 3; ++c) {
      for (int q = offsets[to_size(ck[c])]; q < offsets[to_size(ck[c]) + 1]; ++q) {
        const int s = around[to_size(q)];
        if (s == k) continue;
        // Once: a triangle with an earlier corner of k was listed with that corner.
        const Eigen::Vector3i& o = t.corner_ids_[to_size(s)];
        bool seen = false;
        for (int j = 0; j < c; ++j) seen = seen || o[0] == ck[j] || o[1] == ck[j] || o[2] == ck[j];
        if (!seen) t.ring_slots_.push_back(s);
      }
    }
    t.ring_offsets_.push_back(static_cast<int>(t.ring_slots_.size()));
  }
  t.ring_slots_.shrink_to_fit();
  return t;
}

// Inlined (as test_face): the queries call them for every triangle they meet.
[[gnu::always_inline]] inline double TriangleBvh::face_distance2(const Eigen::Vector3d& p, int slot,
                                                                 double& v, double& w) const {
  // closest_on_triangle's Voronoi regions from two products with the query: p - b = ap - ab
  // and p - c = ap - ac, so ab.(p - b) = d1 - ab.ab and so on.
  const Tri& t = tris_[to_size(slot)];
  const Eigen::Vector3d ap = p - t.a;
  const double d1 = t.ab.dot(ap), d2 = t.ac.dot(ap);
  const double abab = t.ab.dot(t.ab), abac = t.ab.dot(t.ac), acac = t.ac.dot(t.ac);
  v = 0, w = 0;
  auto distance2 = [&] { return (ap - v * t.ab - w * t.ac).squaredNorm(); };
  if (d1 <= 0 && d2 <= 0) return ap.squaredNorm();  // vertex a's region
  const double d3 = d1 - abab, d4 = d2 - abac;
  if (d3 >= 0 && d4 <= d3) return v = 1, distance2();  // vertex b's
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return v = d1 / (d1 - d3), distance2();  // edge ab's
  const double d5 = d1 - abac, d6 = d2 - acac;
  if (d6 >= 0 && d5 <= d6) return w = 1, distance2();  // vertex c's
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return w = d2 / (d2 - d6), distance2();  // edge ac's
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) {  // edge bc's
    w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    v = 1 - w;
    return distance2();
  }
  const double denom = va + vb + vc;          // the face's region
  if (!(denom > 0)) return ap.squaredNorm();  // collinear corners that no edge test caught
  v = vb / denom, w = vc / denom;
  return distance2();
}

[[gnu::always_inline]] inline bool TriangleBvh::shares_corner(int slot, int other) const {
  const Eigen::Vector3i& a = corner_ids_[to_size(slot)];
  const Eigen::Vector3i& b = corner_ids_[to_size(other)];
  for (int i = 0; i < 3; ++i)
    if (a[i] == b[0] || a[i] == b[1] || a[i] == b[2]) return true;
  return false;
}

[[gnu::always_inline]] inline void TriangleBvh::test_face(const Eigen::Vector3d& p, int slot,
                                                          Best& best) const {
  if (slot == best.slot) return;
  const Tri& t = tris_[to_size(slot)];
  // The bounding sphere: |p - centre| - radius is a lower bound of the distance.
  const double reach = t.radius + best.dist;
  if ((p - t.a - (t.ab + t.ac) / 3).squaredNorm() >= reach * reach) return;
  double v, w;
  const double d2 = face_distance2(p, slot, v, w);
  if (d2 < best.d2) best = {d2, std::sqrt(d2), slot, v, w};
}

[[gnu::always_inline]] inline void TriangleBvh::test_face(const Eigen::Vector3d& p, int slot,
                                                          Best& best, Clear& clear) const {
  // The ring's triangles were tested before the search: only the others matter.
  if (shares_corner(clear.ring, slot)) return;
  const Tri& t = tris_[to_size(slot)];
  const double reach = t.radius + std::max(best.dist, clear.dist);
  if ((p - t.a - (t.ab + t.ac) / 3).squaredNorm() >= reach * reach) return;
  double v, w;
  const double d2 = face_distance2(p, slot, v, w);
  if (d2 < best.d2) best = {d2, std::sqrt(d2), slot, v, w};
  if (d2 < clear.d2) clear.d2 = d2, clear.dist = std::sqrt(d2);
}

void TriangleBvh::test_ring(const Eigen::Vector3d& p, int slot, Best& best) const {
  for (int q = ring_offsets_[to_size(slot)]; q < ring_offsets_[to_size(slot) + 1]; ++q)
    test_face(p, ring_slots_[to_size(q)], best);
}

template <bool kClear>
void TriangleBvh::search(const Eigen::Vector3d& p, Best& best, Clear& clear) const {
  auto box_distance2 = [&](const Node& n) {
    double s = 0;
    for (int a = 0; a < 3; ++a) {
      const double e =
          std::max({static_cast<double>(n.lo[a]) - p[a], p[a] - static_cast<double>(n.hi[a]), 0.0});
      s += e * e;
    }
    return s;
  };
  // Boxes at least this far (squared) hold no triangle the search needs.
  auto bound = [&] { return kClear ? std::max(best.d2, clear.d2) : best.d2; };
  struct Entry {
    int node;
    double distance2;
  };
  std::array<Entry, 128> stack;  // one entry per level at most (build: kMedianDepth)
  int top = 0;
  if (box_distance2(nodes_[0]) >= bound()) return;
  int i = 0;
  for (;;) {
    const Node& n = nodes_[to_size(i)];
    if (n.count > 0) {
      for (int k = n.offset; k < n.offset + n.count; ++k) {
        if constexpr (kClear)
          test_face(p, k, best, clear);
        else
          test_face(p, k, best);
      }
    } else {
      // The nearer child first; the other waits on the stack with its distance.
      int near = i + 1, far = n.offset;
      double dn = box_distance2(nodes_[to_size(near)]), df = box_distance2(nodes_[to_size(far)]);
      if (df < dn) std::swap(near, far), std::swap(dn, df);
      const double b = bound();
      if (dn < b) {
        if (df < b) stack[to_size(top++)] = {far, df};
        i = near;
        continue;
      }
    }
    for (;;) {
      if (top == 0) return;
      const Entry e = stack[to_size(--top)];
      if (e.distance2 < bound()) {
        i = e.node;
        break;
      }
    }
  }
}

SurfacePoint TriangleBvh::answer(const Best& best) const {
  SurfacePoint s;
  if (best.slot < 0) return s;
  const Tri& t = tris_[to_size(best.slot)];
  s.point = t.a + best.v * t.ab + best.w * t.ac;
  s.face = order_[to_size(best.slot)];
  s.barycentric = {std::max(0.0, 1 - best.v - best.w), best.v, best.w};
  s.distance2 = best.d2;
  return s;
}

SurfacePoint TriangleBvh::closest(const Eigen::Vector3d& p) const {
  return closest(p, -1);
}

SurfacePoint TriangleBvh::closest(const Eigen::Vector3d& p, int hint) const {
  Best best;
  Clear none;
  if (hint >= 0 && hint < faces_) test_ring(p, slot_[to_size(hint)], best);
  search<false>(p, best, none);
  return answer(best);
}

SurfacePoint TriangleBvh::closest(const Eigen::Vector3d& p, ClosestTrack& track) const {
  Best best;
  // The margin of the certificate's comparison covers the rounding of the distances.
  constexpr double kMargin = 1 - 1e-12;
  // How far the new certificate needs to reach beyond the answer: unbounded, unless the point
  // is known to move (then a few times its move, what the next queries can use).
  double reach = std::numeric_limits<double>::infinity();
  int guess = -1;  // the slot whose ring is tested before the search: the new certificate's
  const bool known = track.last >= 0 && track.last < faces_;
  if (known && track.ring >= 0 && track.ring < faces_) {
    const double moved = (p - track.origin).norm();
    const int ring = slot_[to_size(track.ring)];
    test_face(p, slot_[to_size(track.last)], best);  // the last answer first: a tight bound
    test_ring(p, ring, best);
    if (best.dist + moved <= track.clearance * kMargin) {
      track.last = order_[to_size(best.slot)];
      return answer(best);
    }
    // The ring's nearest triangle: a guess near the answer, and its ring.
    guess = best.slot;
    if (guess != ring) test_ring(p, guess, best);
    reach = kReach * moved;
  } else if (known) {
    const int last = slot_[to_size(track.last)];
    test_ring(p, last, best);
    guess = best.slot;
    if (guess != last) test_ring(p, guess, best);
  } else {
    Clear none;
    search<false>(p, best, none);  // no guess: the answer first, then the certificate
    guess = best.slot;
  }
  // One search finds the answer (the guess's ring is tested: the other triangles only) and the
  // nearest triangle outside that ring, or that none is nearer than `reach` beyond the best
  // so far (which bounds the search): a new certificate when the answer is in the ring.
  Clear clear;
  clear.ring = guess;
  if (reach < std::numeric_limits<double>::infinity()) {
    clear.dist = best.dist + reach;
    clear.d2 = clear.dist * clear.dist;
  }
  search<true>(p, best, clear);
  track.last = order_[to_size(best.slot)];
  if (shares_corner(guess, best.slot)) {
    track.origin = p;
    track.clearance = clear.dist;
    track.ring = order_[to_size(guess)];
  } else {
    track.ring = -1;
  }
  return answer(best);
}

std::size_t TriangleBvh::memory_bytes() const {
  return sizeof(*this) + normals_.size() * sizeof(Eigen::Vector3d) +
         (order_.size() + slot_.size() + ring_offsets_.size() + ring_slots_.size()) * sizeof(int) +
         tris_.size() * sizeof(Tri) + corner_ids_.size() * sizeof(Eigen::Vector3i) +
         nodes_.size() * sizeof(Node);
}

}  // namespace deform
