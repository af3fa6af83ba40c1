// Placeholder while this unit is written (replaced in this branch of work).
#include "ffd/barycentric.h"

#include "ffd/controls.h"
namespace deform {
Result<Coordinates> barycentric_coordinates(const Cage&, const Eigen::MatrixX3d&, int) {
  return unimplemented("barycentric");
}
}  // namespace deform
