// The editor's state without any GL or network: which points are fixed or handles, the handles'
// current transform, and the screen-space tools that change them (box and brush selection,
// picking, dragging in the view plane, rotating about the handles' centroid). The points are
// whatever the method's groups select: mesh vertices, or the points of a cage or lattice.
//
// The handle group moves rigidly: its targets are A * rest with one absolute 3x4 affine
// A = [R | t] (GroupTarget.affine on the wire: applied to the rest positions, never to the
// previous frame). Changing the set of handles resets A to the identity, so new handles start
// at rest.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "client/viewer/camera.h"
#include "deform/groups.h"

namespace deform::view {

enum class Role : std::uint8_t { Free, Fixed, Handle };

class EditorModel {
 public:
  EditorModel() = default;
  /// Starts over with `rest` (#P x 3) as the selectable points: no groups, identity transform.
  explicit EditorModel(Eigen::MatrixX3d rest);

  int point_count() const { return static_cast<int>(rest_.rows()); }
  const Eigen::MatrixX3d& rest() const { return rest_; }
  Role role(int id) const { return roles_[id]; }
  const std::vector<Role>& roles() const { return roles_; }
  /// Ids of the points with `role`, increasing.
  std::vector<int> ids(Role role) const;

  /// Points of `current` (#P x 3 positions as drawn) whose projection falls inside the pixel
  /// rectangle spanned by the two corners (either order). Selection goes through the mesh: points
  /// hidden behind the surface are taken too.
  std::vector<int> select_box(const Camera& camera, const Eigen::MatrixX3d& current, double x0,
                              double y0, double x1, double y1) const;
  /// Points projecting within `radius` pixels of (x, y) (through the mesh, as select_box).
  std::vector<int> select_brush(const Camera& camera, const Eigen::MatrixX3d& current, double x,
                                double y, double radius) const;
  /// The point nearest to the camera among those projecting within `max_px` of (x, y), or -1.
  int pick(const Camera& camera, const Eigen::MatrixX3d& current, double x, double y,
           double max_px) const;

  /// Gives `ids` the role (a point has one role; Free removes it from its group). Ids out of
  /// range are ignored. Returns whether any role changed; a changed handle set resets the
  /// transform to the identity.
  bool assign(const std::vector<int>& ids, Role role);
  /// Gives each point the role at its index (a saved or a scenario's selection). Returns
  /// false, changing nothing, when `roles` does not have point_count() entries.
  bool assign_all(const std::vector<Role>& roles);
  /// Makes every point of `role` free.
  bool clear(Role role);

  /// Translates the handles in the view plane so that their centroid moves by (dx, dy) pixels
  /// on the screen (x right, y down), at the centroid's depth.
  void drag(const Camera& camera, double dx, double dy);
  /// Rotates the handles by `degrees` about the view axis through their current centroid;
  /// positive turns counter-clockwise on the screen.
  void rotate(const Camera& camera, double degrees);
  /// Sets the transform directly (A = [R | t], absolute).
  void set_transform(const Affine& a) { transform_ = a; }
  const Affine& transform() const { return transform_; }

  /// The handles' targets, one row per id of ids(Role::Handle), in that order.
  Eigen::MatrixX3d handle_targets() const;
  /// Centroid of the handles' targets (zero when there is no handle).
  Eigen::Vector3d handle_centroid() const;
  /// Increases whenever a role changes: the groups on the server are then stale.
  std::uint64_t groups_version() const { return groups_version_; }

 private:
  Eigen::MatrixX3d rest_;
  std::vector<Role> roles_;
  Affine transform_ = Affine::Identity();
  std::uint64_t groups_version_ = 0;
};

}  // namespace deform::view
