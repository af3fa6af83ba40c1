// Placeholder while this unit is written (replaced in this branch of work).
#include "ffd/controls.h"
#include "ffd/barycentric.h"
namespace deform {
Result<Coordinates> barycentric_coordinates(const Cage&, const Eigen::MatrixX3d&, int) { return unimplemented("barycentric"); }
}  // namespace deform
