#include "deform/deformer.h"

#include <string>

namespace deform {

Status Deformer::check_solve_inputs(const Eigen::MatrixX3d& targets,
                                    const Eigen::MatrixX3d& X) const {
  const std::vector<int>& c = constrained();
  const Eigen::Index nc = static_cast<Eigen::Index>(c.size());
  if (targets.rows() != nc) {
    return invalid_argument("targets has " + std::to_string(targets.rows()) + " rows; " +
                            std::to_string(nc) + " vertices are constrained");
  }
  if (X.rows() != vertex_count()) {
    return invalid_argument("X has " + std::to_string(X.rows()) + " rows; the mesh has " +
                            std::to_string(vertex_count()) + " vertices");
  }
  for (Eigen::Index k = 0; k < nc; ++k) {
    if (!targets.row(k).allFinite()) {
      return invalid_argument("target " + std::to_string(k) + " (vertex " + std::to_string(c[k]) +
                              ") is not finite");
    }
  }
  return Status::ok();
}

const char* control_kind_name(ControlKind k) {
  switch (k) {
    case ControlKind::Vertices: return "vertices";
    case ControlKind::Cage: return "cage";
    case ControlKind::Lattice: return "lattice";
  }
  return "unknown";
}

const char* stop_reason_name(StopReason r) {
  switch (r) {
    case StopReason::Direct: return "direct";
    case StopReason::Converged: return "converged";
    case StopReason::MaxIterations: return "max_iterations";
    case StopReason::Cancelled: return "cancelled";
  }
  return "unknown";
}

}  // namespace deform
