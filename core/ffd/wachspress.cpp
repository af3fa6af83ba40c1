// Placeholder while this unit is written (replaced in this branch of work).
#include "ffd/controls.h"
#include "ffd/wachspress.h"
namespace deform {
Result<Coordinates> wachspress_coordinates(const Cage&, const Eigen::MatrixX3d&, int) { return unimplemented("wachspress"); }
}  // namespace deform
