// Internal to core/ffd: the loop the closed-form coordinate types (mvc, wachspress) share. A
// point's coordinates are computed one row at a time into a small row-major block, which is
// then copied into W's columns (W is column-major, #points x #controls), so that each thread
// writes contiguous runs of its own rows.
#pragma once

#include <sys/mman.h>

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/status.h"
#include "linalg/worker_pool.h"

namespace deform {

/// Points per block of rows: the block's weights (#controls doubles per point) and a point's
/// scratch stay in the second-level cache.
constexpr int kCoordinateBlock = 64;

/// Asks for transparent huge pages under the 2 MiB-aligned part of a fresh (untouched)
/// allocation: on the deployment VM each 4 KiB page's first touch traps to the hypervisor
/// (linalg/huge_pages.h), which for the 34 MB of 43k points x 98 cage vertices cost ~0.1 s,
/// a third of the whole computation. A hint: refused, the memory is only slower to touch.
inline void advise_huge_pages(double* data, std::size_t bytes) {
  constexpr std::uintptr_t kHuge = std::uintptr_t{1} << 21;
  const auto begin = (reinterpret_cast<std::uintptr_t>(data) + kHuge - 1) / kHuge * kHuge;
  const auto end = (reinterpret_cast<std::uintptr_t>(data) + bytes) / kHuge * kHuge;
  if (end > begin) ::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
}

/// W (#points x controls) from fn(begin, end, rows), which fills the rows of points
/// [begin, end) into `rows` (row-major, (end - begin) x controls, zeroed). Parallel over blocks
/// of kCoordinateBlock points on `threads` (0 = all hardware threads); no pool is started for
/// fewer than kMinParallelBlocks blocks.
template <class BlockFn>
Eigen::MatrixXd coordinate_rows(Eigen::Index points, Eigen::Index controls, int threads,
                                BlockFn&& fn) {
  Eigen::MatrixXd W(points, controls);
  advise_huge_pages(W.data(), static_cast<std::size_t>(W.size()) * sizeof(double));
  const int n = static_cast<int>(points);
  std::unique_ptr<WorkerPool> pool;
  if (WorkerPool::resolve(threads) > 1 && parallel_worthwhile(n, kCoordinateBlock))
    pool = std::make_unique<WorkerPool>(threads);
  parallel_blocks(pool.get(), n, kCoordinateBlock, [&](int, int begin, int end) {
    const Eigen::Index len = end - begin;
    std::vector<double> rows(static_cast<std::size_t>(len * controls), 0.0);
    fn(begin, end, rows.data());
    for (Eigen::Index j = 0; j < controls; ++j) {
      double* column = W.col(j).data() + begin;
      for (Eigen::Index i = 0; i < len; ++i)
        column[i] = rows[static_cast<std::size_t>(i * controls + j)];
    }
  });
  return W;
}

/// InvalidArgument naming the first point that is not finite.
inline Status check_finite_points(const Eigen::MatrixX3d& points) {
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    if (!points.row(i).allFinite())
      return invalid_argument("point " + std::to_string(i) + " is not finite");
  }
  return Status::ok();
}

}  // namespace deform
