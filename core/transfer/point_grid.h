// Nearest-point queries over a fixed 3-D point set, for the closest-point steps of deformation
// transfer's correspondence phase (transfer/correspondence.h): a uniform grid of cubic cells
// (about two points per cell), searched in growing shells of cells around the query until no
// unvisited cell can hold a closer point. Exact: the answer is the nearest accepted point, the
// same one a brute-force scan finds (ties go to the smaller point id).
#pragma once

#include <Eigen/Core>
#include <functional>
#include <vector>

namespace deform {

class PointGrid {
 public:
  /// Builds the grid over `points` (#P x 3, finite; copied). An empty set is allowed (every
  /// query then finds nothing).
  explicit PointGrid(const Eigen::MatrixX3d& points);

  /// The id of the point nearest to `q` (Euclidean) among those `accept(id)` returns true for,
  /// or -1 when no point is accepted. `accept` may be empty (every point accepted).
  /// @param[out] distance2  the squared distance to it (unchanged when -1 is returned); may be null
  int nearest(const Eigen::Vector3d& q, const std::function<bool(int)>& accept = {},
              double* distance2 = nullptr) const;

  int point_count() const { return static_cast<int>(points_.rows()); }
  std::size_t memory_bytes() const;

 private:
  // Cell coordinates of a point inside the box (clamped to the grid).
  Eigen::Vector3i cell_of(const Eigen::Vector3d& p) const;
  int cell_index(int i, int j, int k) const { return i + dims_[0] * (j + dims_[1] * k); }

  Eigen::MatrixX3d points_;
  Eigen::Vector3d min_ = Eigen::Vector3d::Zero(), max_ = Eigen::Vector3d::Zero();
  double h_ = 1;  // cell side
  Eigen::Vector3i dims_ = Eigen::Vector3i::Ones();
  std::vector<int> start_;  // per cell: its ids are ids_[start_[c] .. start_[c+1])
  std::vector<int> ids_;    // point ids by cell, ascending within a cell
};

}  // namespace deform
