#include "shape_matching/clusters.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "common/index.h"

namespace deform {
namespace {

constexpr int kLloydRounds = 8;

// Index of the centre nearest to p (ties: the lower index) and the squared distance.
Eigen::Index nearest_centre(const Eigen::Vector3d& p, const std::vector<Eigen::Vector3d>& z,
                            double& d2) {
  Eigen::Index best = 0;
  d2 = std::numeric_limits<double>::infinity();
  for (std::size_t c = 0; c < z.size(); ++c) {
    const double e = (p - z[c]).squaredNorm();
    if (e < d2) d2 = e, best = to_index(c);
  }
  return best;
}

}  // namespace

Result<std::vector<std::vector<int>>> overlapping_clusters(const Eigen::MatrixX3d& P,
                                                           const Eigen::VectorXd& m, int count,
                                                           double overlap) {
  const Eigen::Index n = P.rows();
  if (count < 1)
    return invalid_argument("clusters must be >= 1 (got " + std::to_string(count) + ")");
  if (!(overlap >= 0) || !std::isfinite(overlap)) {
    return invalid_argument("cluster overlap must be finite and >= 0 (got " +
                            std::to_string(overlap) + ")");
  }
  if (m.size() != n) {
    return invalid_argument("masses has " + std::to_string(m.size()) + " entries for " +
                            std::to_string(n) + " points");
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!P.row(i).allFinite())
      return invalid_argument("point " + std::to_string(i) + " is not finite");
  }
  std::vector<std::vector<int>> clusters;
  if (n == 0) return clusters;
  if (count == 1 || n == 1) {
    clusters.emplace_back(to_size(n));
    for (Eigen::Index i = 0; i < n; ++i) clusters[0][to_size(i)] = static_cast<int>(i);
    return clusters;
  }
  const Eigen::Index k = std::min<Eigen::Index>(count, n);

  // 1. Farthest-point seeds.
  const Eigen::Vector3d centroid = (P.transpose() * m) / m.sum();
  Eigen::Index first = 0;
  (P.rowwise() - centroid.transpose()).rowwise().squaredNorm().maxCoeff(&first);
  std::vector<Eigen::Vector3d> z{P.row(first).transpose()};
  Eigen::VectorXd d2 = (P.rowwise() - z[0].transpose()).rowwise().squaredNorm();
  while (to_index(z.size()) < k) {
    Eigen::Index far = 0;
    if (!(d2.maxCoeff(&far) > 0)) break;  // fewer distinct positions than clusters
    z.emplace_back(P.row(far).transpose());
    d2 = d2.cwiseMin((P.rowwise() - z.back().transpose()).rowwise().squaredNorm());
  }

  // 2. Lloyd rounds.
  std::vector<Eigen::Index> label(to_size(n), 0);
  for (int round = 0; round <= kLloydRounds; ++round) {
    for (Eigen::Index i = 0; i < n; ++i) {
      double e = 0;
      label[to_size(i)] = nearest_centre(P.row(i).transpose(), z, e);
    }
    if (round == kLloydRounds) break;
    std::vector<Eigen::Vector3d> sum(z.size(), Eigen::Vector3d::Zero());
    std::vector<double> mass(z.size(), 0.0);
    for (Eigen::Index i = 0; i < n; ++i) {
      sum[to_size(label[to_size(i)])] += m[i] * P.row(i).transpose();
      mass[to_size(label[to_size(i)])] += m[i];
    }
    std::vector<Eigen::Vector3d> moved;
    for (std::size_t c = 0; c < z.size(); ++c)
      if (mass[c] > 0) moved.push_back(sum[c] / mass[c]);
    z = std::move(moved);
  }

  // 3. Overlap.
  Eigen::VectorXd dmin(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    double e = 0;
    nearest_centre(P.row(i).transpose(), z, e);
    dmin[i] = std::sqrt(e);
  }
  const double r = dmin.mean();
  clusters.assign(z.size(), {});
  for (Eigen::Index i = 0; i < n; ++i) {
    const double reach = (1 + overlap) * dmin[i] + overlap * r;
    const Eigen::Vector3d p = P.row(i).transpose();
    for (std::size_t c = 0; c < z.size(); ++c) {
      if (c == to_size(label[to_size(i)]) || (p - z[c]).norm() <= reach)
        clusters[c].push_back(static_cast<int>(i));
    }
  }
  clusters.erase(std::remove_if(clusters.begin(), clusters.end(),
                                [](const std::vector<int>& c) { return c.empty(); }),
                 clusters.end());
  std::sort(clusters.begin(), clusters.end(),
            [](const std::vector<int>& a, const std::vector<int>& b) { return a[0] < b[0]; });
  return clusters;
}

}  // namespace deform
