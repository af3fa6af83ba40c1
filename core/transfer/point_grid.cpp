#include "transfer/point_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/index.h"

namespace deform {
namespace {

// Points per cell aimed at, and the most cells along one axis.
constexpr double kPointsPerCell = 2.0;
constexpr int kMaxCellsPerAxis = 1024;

}  // namespace

PointGrid::PointGrid(const Eigen::MatrixX3d& points) : points_(points) {
  const Eigen::Index n = points_.rows();
  if (n > 0) {
    min_ = points_.colwise().minCoeff().transpose();
    max_ = points_.colwise().maxCoeff().transpose();
  }
  const Eigen::Vector3d extent = max_ - min_;
  const double longest = extent.maxCoeff();
  if (longest > 0) {
    // Cells of equal volume sharing the box; a flat side counts as 1e-3 of the longest, so
    // that a planar set is gridded in its plane.
    const Eigen::Vector3d sides = extent.cwiseMax(1e-3 * longest);
    const double cells = std::max(1.0, static_cast<double>(n) / kPointsPerCell);
    h_ = std::cbrt(sides.prod() / cells);
    for (int a = 0; a < 3; ++a) {
      const double d = std::ceil(extent[a] / h_);
      dims_[a] = static_cast<int>(std::clamp(d, 1.0, static_cast<double>(kMaxCellsPerAxis)));
    }
    // A capped axis: widen the cells so that the grid still covers the box.
    h_ = std::max({h_, extent[0] / dims_[0], extent[1] / dims_[1], extent[2] / dims_[2]});
  }
  const std::size_t cell_count = to_size(dims_.cast<Eigen::Index>().prod());
  start_.assign(cell_count + 1, 0);
  std::vector<int> cell(to_size(n));
  for (Eigen::Index p = 0; p < n; ++p) {
    const Eigen::Vector3i c = cell_of(points_.row(p).transpose());
    cell[to_size(p)] = cell_index(c[0], c[1], c[2]);
    ++start_[to_size(cell[to_size(p)]) + 1];
  }
  for (std::size_t c = 0; c < cell_count; ++c) start_[c + 1] += start_[c];
  ids_.resize(to_size(n));
  std::vector<int> next(start_.begin(), start_.end() - 1);
  for (Eigen::Index p = 0; p < n; ++p)
    ids_[to_size(next[to_size(cell[to_size(p)])]++)] = static_cast<int>(p);
}

Eigen::Vector3i PointGrid::cell_of(const Eigen::Vector3d& p) const {
  Eigen::Vector3i c;
  for (int a = 0; a < 3; ++a) {
    const double t = std::floor((p[a] - min_[a]) / h_);
    c[a] = static_cast<int>(std::clamp(t, 0.0, static_cast<double>(dims_[a] - 1)));
  }
  return c;
}

int PointGrid::nearest(const Eigen::Vector3d& q, const std::function<bool(int)>& accept,
                       double* distance2) const {
  if (points_.rows() == 0) return -1;
  // Distances to unvisited cells are bounded from the query clamped into the box: clamping
  // (the projection onto a convex set) moves no point of the box farther away.
  const Eigen::Vector3d qc = q.cwiseMax(min_).cwiseMin(max_);
  const Eigen::Vector3i c0 = cell_of(qc);
  int best = -1;
  double best_d2 = std::numeric_limits<double>::infinity();

  auto visit = [&](int i, int j, int k) {
    if (i < 0 || j < 0 || k < 0 || i >= dims_[0] || j >= dims_[1] || k >= dims_[2]) return;
    // Skip a cell whose box is farther than the best so far.
    const Eigen::Vector3d lo = min_ + h_ * Eigen::Vector3d(i, j, k);
    const Eigen::Vector3d gap =
        (lo - q).cwiseMax(q - lo - Eigen::Vector3d::Constant(h_)).cwiseMax(0.0);
    if (gap.squaredNorm() > best_d2) return;
    const int c = cell_index(i, j, k);
    for (int s = start_[to_size(c)]; s < start_[to_size(c) + 1]; ++s) {
      const int id = ids_[to_size(s)];
      const double d2 = (points_.row(id).transpose() - q).squaredNorm();
      if (d2 > best_d2 || (d2 == best_d2 && id > best)) continue;
      if (accept && !accept(id)) continue;
      best = id;
      best_d2 = d2;
    }
  };

  const int rmax = dims_.maxCoeff();
  for (int r = 0; r <= rmax; ++r) {
    // The shell of cells at Chebyshev distance exactly r from c0: two full faces in k, and the
    // ring in (i, j) for the layers between.
    for (int dk = -r; dk <= r; ++dk) {
      const int k = c0[2] + dk;
      if (k < 0 || k >= dims_[2]) continue;
      if (dk == -r || dk == r) {
        for (int dj = -r; dj <= r; ++dj)
          for (int di = -r; di <= r; ++di) visit(c0[0] + di, c0[1] + dj, k);
        continue;
      }
      for (int di = -r; di <= r; ++di) {
        visit(c0[0] + di, c0[1] - r, k);
        if (r > 0) visit(c0[0] + di, c0[1] + r, k);
      }
      for (int dj = -r + 1; dj <= r - 1; ++dj) {
        visit(c0[0] - r, c0[1] + dj, k);
        visit(c0[0] + r, c0[1] + dj, k);
      }
    }
    // Every cell not visited yet is more than r cells from c0 along some axis, so at least
    // r * h from qc, hence from q.
    const double bound = r * h_;
    if (best >= 0 && best_d2 < bound * bound) break;  // strict: a tie may have a smaller id
  }
  if (best >= 0 && distance2) *distance2 = best_d2;
  return best;
}

std::size_t PointGrid::memory_bytes() const {
  return sizeof(*this) + to_size(points_.size()) * sizeof(double) +
         (start_.capacity() + ids_.capacity()) * sizeof(int);
}

}  // namespace deform
