// Placeholder while this unit is written (replaced in this branch of work).
#include "ffd/controls.h"
#include "ffd/mvc.h"
namespace deform {
Result<Coordinates> mean_value_coordinates(const Cage&, const Eigen::MatrixX3d&, int) { return unimplemented("mvc"); }
}  // namespace deform
