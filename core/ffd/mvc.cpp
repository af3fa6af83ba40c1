// Placeholder while this unit is written (replaced in this branch of work).
#include "ffd/mvc.h"

#include "ffd/controls.h"
namespace deform {
Result<Coordinates> mean_value_coordinates(const Cage&, const Eigen::MatrixX3d&, int) {
  return unimplemented("mvc");
}
}  // namespace deform
