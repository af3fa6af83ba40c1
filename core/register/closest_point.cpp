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

Result<TriangleBvh> TriangleBvh::build(const TriangleMesh& mesh) {
  DEFORM_RETURN_IF_ERROR(check_triangles(mesh.V, mesh.F));
  if (mesh.F.rows() == 0)
    return invalid_argument("closest points need a mesh with triangles (this one has none)");
  TriangleBvh t;
  const Eigen::Index m = mesh.F.rows();
  t.faces_ = m;
  t.normals_.resize(to_size(m));
  std::vector<Eigen::Vector3d> centroid(to_size(m));
  for (Eigen::Index f = 0; f < m; ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double l = n.norm();
    t.normals_[f] = l > 0 ? Eigen::Vector3d(n / l) : Eigen::Vector3d::Zero();
    centroid[f] = (a + b + c) / 3;
  }
  t.order_.resize(to_size(m));
  for (Eigen::Index f = 0; f < m; ++f) t.order_[f] = static_cast<int>(f);
  // Iterative build: a stack of (node, first, count).
  struct Pending {
    int node, first, count;
  };
  std::vector<Pending> stack;
  t.nodes_.reserve(to_size(m));
  t.nodes_.push_back({});
  stack.push_back({0, 0, static_cast<int>(m)});
  while (!stack.empty()) {
    const Pending job = stack.back();
    stack.pop_back();
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d hi = -lo, clo = lo, chi = hi;
    for (int k = job.first; k < job.first + job.count; ++k) {
      const int f = t.order_[to_size(k)];
      for (int c = 0; c < 3; ++c) {
        const Eigen::Vector3d v = mesh.V.row(mesh.F(f, c));
        lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
      }
      clo = clo.cwiseMin(centroid[to_size(f)]), chi = chi.cwiseMax(centroid[to_size(f)]);
    }
    Node& node = t.nodes_[to_size(job.node)];
    node.lo = lo, node.hi = hi;
    if (job.count <= 4) {
      node.first = job.first, node.count = job.count;
      continue;
    }
    int axis = 0;
    (chi - clo).maxCoeff(&axis);
    const int half = job.count / 2;
    auto begin = t.order_.begin() + job.first;
    std::nth_element(begin, begin + half, begin + job.count, [&](int x, int y) {
      return centroid[to_size(x)][axis] < centroid[to_size(y)][axis];
    });
    const int left = static_cast<int>(t.nodes_.size());
    t.nodes_.push_back({});
    t.nodes_.push_back({});
    t.nodes_[to_size(job.node)].left = left;
    t.nodes_[to_size(job.node)].right = left + 1;
    stack.push_back({left, job.first, half});
    stack.push_back({left + 1, job.first + half, job.count - half});
  }
  t.slot_.resize(to_size(m));
  t.corners_.resize(to_size(m));
  for (Eigen::Index k = 0; k < m; ++k) {
    const int f = t.order_[to_size(k)];
    t.slot_[to_size(f)] = static_cast<int>(k);
    Corners& c = t.corners_[to_size(k)];
    c.a = mesh.V.row(mesh.F(f, 0)), c.b = mesh.V.row(mesh.F(f, 1)), c.c = mesh.V.row(mesh.F(f, 2));
    c.centre = centroid[to_size(f)];
    c.radius = std::sqrt(std::max({(c.a - c.centre).squaredNorm(), (c.b - c.centre).squaredNorm(),
                                   (c.c - c.centre).squaredNorm()}));
  }
  return t;
}

void TriangleBvh::test_face(const Eigen::Vector3d& p, int slot, SurfacePoint& best) const {
  const Corners& t = corners_[to_size(slot)];
  const double gap = (p - t.centre).norm() - t.radius;  // a lower bound of the distance
  if (gap > 0 && gap * gap >= best.distance2) return;
  const Eigen::Vector3d l = closest_on_triangle(p, t.a, t.b, t.c);
  const Eigen::Vector3d q = l[0] * t.a + l[1] * t.b + l[2] * t.c;
  const double d = (q - p).squaredNorm();
  if (d < best.distance2) best = {q, order_[to_size(slot)], l, d};
}

void TriangleBvh::search(const Eigen::Vector3d& p, SurfacePoint& best) const {
  auto box_distance2 = [&](const Node& n) {
    return (p - p.cwiseMax(n.lo).cwiseMin(n.hi)).squaredNorm();
  };
  std::array<int, 128> stack;  // depth <= log2(#F) + 1 per level pushed: ample
  int top = 0;
  stack[to_size(top++)] = 0;
  while (top > 0) {
    const Node& n = nodes_[to_size(stack[to_size(--top)])];
    if (box_distance2(n) >= best.distance2) continue;
    if (n.left < 0) {
      for (int k = n.first; k < n.first + n.count; ++k) test_face(p, k, best);
      continue;
    }
    const double dl = box_distance2(nodes_[to_size(n.left)]);
    const double dr = box_distance2(nodes_[to_size(n.right)]);
    // The nearer child is searched first: pushed last.
    if (dl < dr) {
      stack[to_size(top++)] = n.right;
      stack[to_size(top++)] = n.left;
    } else {
      stack[to_size(top++)] = n.left;
      stack[to_size(top++)] = n.right;
    }
  }
}

SurfacePoint TriangleBvh::closest(const Eigen::Vector3d& p) const {
  return closest(p, -1);
}

SurfacePoint TriangleBvh::closest(const Eigen::Vector3d& p, int hint) const {
  SurfacePoint best;
  if (hint >= 0 && hint < faces_) test_face(p, slot_[to_size(hint)], best);
  search(p, best);
  return best;
}

std::size_t TriangleBvh::memory_bytes() const {
  return sizeof(*this) + normals_.size() * sizeof(Eigen::Vector3d) +
         (order_.size() + slot_.size()) * sizeof(int) + corners_.size() * sizeof(Corners) +
         nodes_.size() * sizeof(Node);
}

}  // namespace deform
