// Placeholder while this unit is written (replaced in this branch of work).
#include "ffd/wachspress.h"

#include "ffd/controls.h"
namespace deform {
Result<Coordinates> wachspress_coordinates(const Cage&, const Eigen::MatrixX3d&, int) {
  return unimplemented("wachspress");
}
}  // namespace deform
