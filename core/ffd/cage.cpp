// Placeholder while this unit is written (replaced in this branch of work).
#include "ffd/controls.h"
namespace deform {
Result<Cage> make_cage(const TriangleMesh&) {
  return unimplemented("make_cage");
}
}  // namespace deform
