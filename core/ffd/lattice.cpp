#include "ffd/lattice.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <new>
#include <string>

#include "common/index.h"
#include "linalg/worker_pool.h"

namespace deform {
namespace {

// Points per block of the weight computation: the block's Bernstein values (3 x 17 columns of
// 512 doubles, 200 KiB at most) stay in cache while every lattice column is written.
constexpr int kPointBlock = 512;

// With no padding a flat axis would make a degenerate box: every axis spans at least this
// fraction of the points' diagonal (twice the default padding, so the default pads a flat axis
// by exactly `padding` x diagonal on each side, as every other axis).
constexpr double kMinExtent = 0.1;

const char* const kAxis[] = {"x", "y", "z"};

Status check_degree(const std::array<int, 3>& degree) {
  for (int a = 0; a < 3; ++a) {
    if (degree[a] < 1 || degree[a] > kMaxLatticeDegree) {
      return invalid_argument("lattice degree along " + std::string(kAxis[a]) + " is " +
                              std::to_string(degree[a]) + "; it must be 1 to " +
                              std::to_string(kMaxLatticeDegree));
    }
  }
  return Status::ok();
}

Status check_box(const std::array<Eigen::Vector3d, 2>& box) {
  if (!box[0].allFinite() || !box[1].allFinite())
    return invalid_argument("lattice box corners must be finite");
  for (int a = 0; a < 3; ++a) {
    if (!(box[1][a] > box[0][a])) {
      return invalid_argument("lattice box max " + std::string(kAxis[a]) + " (" +
                              std::to_string(box[1][a]) + ") must exceed its min (" +
                              std::to_string(box[0][a]) + ")");
    }
  }
  return Status::ok();
}

// B_0^n(s) .. B_n^n(s) into b[0..n], by raising the degree one step at a time
// (B_i^k = (1 - s) B_i^{k-1} + s B_{i-1}^{k-1}): stable for any s, inside [0, 1] or not, and
// sums to one up to rounding.
void bernstein(int n, double s, double* b) {
  b[0] = 1;
  for (int k = 1; k <= n; ++k) {
    b[k] = s * b[k - 1];
    for (int i = k - 1; i > 0; --i) b[i] = (1 - s) * b[i] + s * b[i - 1];
    b[0] *= 1 - s;
  }
}

// The weights of points [begin, end) into their rows of W; returns how many lie outside the box.
int block_weights(const std::array<int, 3>& degree, const std::array<Eigen::Vector3d, 2>& box,
                  const Eigen::MatrixX3d& points, int begin, int end, Eigen::MatrixXd& W) {
  const Eigen::Index len = end - begin;
  // basis[a]: len x (degree + 1), the Bernstein values of each point along axis a.
  std::array<Eigen::MatrixXd, 3> basis;
  double b[kMaxLatticeDegree + 1];
  int outside = 0;
  for (int a = 0; a < 3; ++a) basis[a].resize(len, degree[a] + 1);
  for (Eigen::Index r = 0; r < len; ++r) {
    const Eigen::Vector3d p = points.row(begin + r).transpose();
    bool out = false;
    for (int a = 0; a < 3; ++a) {
      const double s = (p[a] - box[0][a]) / (box[1][a] - box[0][a]);
      out = out || s < 0 || s > 1;
      bernstein(degree[a], s, b);
      for (int i = 0; i <= degree[a]; ++i) basis[a](r, i) = b[i];
    }
    outside += out ? 1 : 0;
  }
  Eigen::Index column = 0;
  for (int k = 0; k <= degree[2]; ++k) {
    for (int j = 0; j <= degree[1]; ++j) {
      for (int i = 0; i <= degree[0]; ++i, ++column) {
        W.col(column).segment(begin, len) =
            basis[0].col(i).cwiseProduct(basis[1].col(j)).cwiseProduct(basis[2].col(k));
      }
    }
  }
  return outside;
}

}  // namespace

Result<std::array<Eigen::Vector3d, 2>> lattice_box(const LatticeSpec& spec,
                                                   const Eigen::MatrixX3d& points) {
  DEFORM_RETURN_IF_ERROR(check_degree(spec.degree));
  if (spec.box) {
    DEFORM_RETURN_IF_ERROR(check_box(*spec.box));
    return *spec.box;
  }
  if (!std::isfinite(spec.padding) || spec.padding < 0) {
    return invalid_argument("lattice padding is " + std::to_string(spec.padding) +
                            "; it must be finite and non-negative");
  }
  const BoundingBox bb = bounding_box(points);
  // A single point (or none) has no diagonal: its box is then a unit one around it.
  const double scale = bb.diagonal() > 0 ? bb.diagonal() : 1.0;
  std::array<Eigen::Vector3d, 2> box;
  for (int a = 0; a < 3; ++a) {
    double lo = bb.min[a] - spec.padding * scale, hi = bb.max[a] + spec.padding * scale;
    if (hi - lo < kMinExtent * scale) {
      const double mid = 0.5 * (bb.min[a] + bb.max[a]);
      lo = mid - 0.5 * kMinExtent * scale;
      hi = mid + 0.5 * kMinExtent * scale;
    }
    box[0][a] = lo;
    box[1][a] = hi;
  }
  DEFORM_RETURN_IF_ERROR(check_box(box));  // non-finite points
  return box;
}

Eigen::MatrixX3d lattice_points(const std::array<int, 3>& degree,
                                const std::array<Eigen::Vector3d, 2>& box) {
  const Eigen::Index count = lattice_point_count(degree);
  Eigen::MatrixX3d P(count, 3);
  const Eigen::Vector3d extent = box[1] - box[0];
  Eigen::Index row = 0;
  for (int k = 0; k <= degree[2]; ++k) {
    for (int j = 0; j <= degree[1]; ++j) {
      for (int i = 0; i <= degree[0]; ++i, ++row) {
        const Eigen::Vector3d f(double(i) / degree[0], double(j) / degree[1],
                                double(k) / degree[2]);
        P.row(row) = (box[0] + extent.cwiseProduct(f)).transpose();
      }
    }
  }
  return P;
}

Result<Coordinates> lattice_coordinates(const std::array<int, 3>& degree,
                                        const std::array<Eigen::Vector3d, 2>& box,
                                        const Eigen::MatrixX3d& points, int threads) {
  DEFORM_RETURN_IF_ERROR(check_degree(degree));
  DEFORM_RETURN_IF_ERROR(check_box(box));
  const int n = static_cast<int>(points.rows());
  const Eigen::Index controls = lattice_point_count(degree);
  Coordinates c;
  try {
    c.W.resize(n, controls);
  } catch (const std::bad_alloc&) {
    return resource_exhausted("out of memory for the lattice weights (" + std::to_string(n) +
                              " x " + std::to_string(controls) + ")");
  }
  std::unique_ptr<WorkerPool> pool;
  if (WorkerPool::resolve(threads) > 1 && parallel_worthwhile(n, kPointBlock))
    pool = std::make_unique<WorkerPool>(threads);
  std::vector<int> outside(to_size((n + kPointBlock - 1) / kPointBlock));
  parallel_blocks(pool.get(), n, kPointBlock, [&](int b, int begin, int end) {
    outside[b] = block_weights(degree, box, points, begin, end, c.W);
  });
  int total = 0;
  for (int o : outside) total += o;
  c.figures["points_outside_box"] = total;
  return c;
}

}  // namespace deform
