#include "client/viewer/editor_model.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <numbers>

namespace deform::view {

EditorModel::EditorModel(Eigen::MatrixX3d rest)
    : rest_(std::move(rest)), roles_(static_cast<std::size_t>(rest_.rows()), Role::Free) {}

std::vector<int> EditorModel::ids(Role role) const {
  std::vector<int> out;
  for (int i = 0; i < point_count(); ++i)
    if (roles_[i] == role) out.push_back(i);
  return out;
}

std::vector<int> EditorModel::select_box(const Camera& camera, const Eigen::MatrixX3d& current,
                                         double x0, double y0, double x1, double y1) const {
  const double xa = std::min(x0, x1), xb = std::max(x0, x1);
  const double ya = std::min(y0, y1), yb = std::max(y0, y1);
  std::vector<int> out;
  for (Eigen::Index i = 0; i < current.rows(); ++i) {
    const Eigen::Vector3d p = camera.project(current.row(i).transpose());
    if (p.x() >= xa && p.x() <= xb && p.y() >= ya && p.y() <= yb && std::abs(p.z()) <= 1)
      out.push_back(static_cast<int>(i));
  }
  return out;
}

std::vector<int> EditorModel::select_brush(const Camera& camera, const Eigen::MatrixX3d& current,
                                           double x, double y, double radius) const {
  std::vector<int> out;
  for (Eigen::Index i = 0; i < current.rows(); ++i) {
    const Eigen::Vector3d p = camera.project(current.row(i).transpose());
    if ((p.head<2>() - Eigen::Vector2d(x, y)).squaredNorm() <= radius * radius)
      out.push_back(static_cast<int>(i));
  }
  return out;
}

int EditorModel::pick(const Camera& camera, const Eigen::MatrixX3d& current, double x, double y,
                      double max_px) const {
  int best = -1;
  double best_depth = 2;
  for (const int i : select_brush(camera, current, x, y, max_px)) {
    const double depth = camera.project(current.row(i).transpose()).z();
    if (depth < best_depth) best = i, best_depth = depth;
  }
  return best;
}

bool EditorModel::assign(const std::vector<int>& ids, Role role) {
  bool changed = false, handles_changed = false;
  for (const int i : ids) {
    if (i < 0 || i >= point_count() || roles_[i] == role) continue;
    handles_changed |= roles_[i] == Role::Handle || role == Role::Handle;
    roles_[i] = role;
    changed = true;
  }
  if (handles_changed) transform_ = Affine::Identity();
  if (changed) ++groups_version_;
  return changed;
}

bool EditorModel::assign_all(const std::vector<Role>& roles) {
  if (static_cast<int>(roles.size()) != point_count()) return false;
  for (const Role r : {Role::Free, Role::Fixed, Role::Handle}) {
    std::vector<int> ids;
    for (int i = 0; i < point_count(); ++i)
      if (roles[i] == r) ids.push_back(i);
    assign(ids, r);
  }
  return true;
}

bool EditorModel::clear(Role role) {
  return assign(ids(role), Role::Free);
}

Eigen::MatrixX3d EditorModel::handle_targets() const {
  const std::vector<int> h = ids(Role::Handle);
  Eigen::MatrixX3d out(static_cast<Eigen::Index>(h.size()), 3);
  for (std::size_t k = 0; k < h.size(); ++k)
    out.row(static_cast<Eigen::Index>(k)) =
        (transform_.leftCols<3>() * rest_.row(h[k]).transpose() + transform_.col(3)).transpose();
  return out;
}

Eigen::Vector3d EditorModel::handle_centroid() const {
  const Eigen::MatrixX3d t = handle_targets();
  if (t.rows() == 0) return Eigen::Vector3d::Zero();
  return t.colwise().mean().transpose();
}

void EditorModel::drag(const Camera& camera, double dx, double dy) {
  const Eigen::Vector3d c = handle_centroid();
  const Eigen::Vector3d p = camera.project(c);
  const Eigen::Vector3d moved = camera.unproject(p.x() + dx, p.y() + dy, p.z());
  transform_.col(3) += moved - c;
}

void EditorModel::rotate(const Camera& camera, double degrees) {
  const Eigen::Vector3d c = handle_centroid();
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(degrees * std::numbers::pi / 180, camera.toward_eye()).toRotationMatrix();
  // x -> R (x - c) + c applied after the current transform.
  transform_.leftCols<3>() = R * transform_.leftCols<3>();
  transform_.col(3) = R * (transform_.col(3) - c) + c;
}

}  // namespace deform::view
