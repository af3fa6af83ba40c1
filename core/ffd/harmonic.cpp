// Placeholder while this unit is written (replaced in this branch of work).
#include "ffd/harmonic.h"

#include "ffd/controls.h"
namespace deform {
Result<Coordinates> harmonic_coordinates(const Cage&, const Eigen::MatrixX3d&,
                                         const HarmonicOptions&) {
  return unimplemented("harmonic");
}
}  // namespace deform
