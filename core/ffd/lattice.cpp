// Placeholder while this unit is written (replaced in this branch of work).
#include "ffd/lattice.h"

#include "ffd/controls.h"
namespace deform {
Result<std::array<Eigen::Vector3d, 2>> lattice_box(const LatticeSpec&, const Eigen::MatrixX3d&) {
  return unimplemented("lattice");
}
Eigen::MatrixX3d lattice_points(const std::array<int, 3>&, const std::array<Eigen::Vector3d, 2>&) {
  return {};
}
Result<Coordinates> lattice_coordinates(const std::array<int, 3>&,
                                        const std::array<Eigen::Vector3d, 2>&,
                                        const Eigen::MatrixX3d&, int) {
  return unimplemented("lattice");
}
}  // namespace deform
