// Named vertex groups: how a user says which vertices are held (fixed) and which are dragged
// (handles), and how a group's target is given (an affine map of its rest positions, or
// explicit positions).
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"

namespace deform {

enum class GroupRole {
  Fixed,   ///< stays at its rest positions
  Handle,  ///< follows the targets the client sends
};

struct VertexGroup {
  std::string name;
  GroupRole role = GroupRole::Fixed;
  std::vector<int> vertices;  ///< vertex ids, in the mesh file's order
};

/// A row-major 3x4 affine map [R | t]; a target is R * rest + t (absolute, applied to the rest
/// positions, never to the previous frame).
using Affine = Eigen::Matrix<double, 3, 4, Eigen::RowMajor>;

/// A validated set of disjoint groups over a mesh of `vertex_count` vertices.
class GroupSet {
 public:
  /// Errors (all InvalidArgument, naming the group and the vertex): an empty or repeated group
  /// name, an empty group, a vertex id out of range, a vertex listed twice in one group or in
  /// two groups. A set with only fixed groups is allowed (it reproduces the rest mesh), and so
  /// is the empty set (no constrained point: the methods not driven by targets, and the
  /// free-form ones; the vertex-handle methods refuse it when they factorize).
  /// @param[in] implicit_fixed  vertices held at rest although in no group (a mesh's
  ///            unreferenced vertices); constrained unless a group lists them. Sorted.
  static Result<GroupSet> create(std::vector<VertexGroup> groups, int vertex_count,
                                 const std::vector<int>& implicit_fixed = {});

  const std::vector<VertexGroup>& groups() const { return groups_; }
  /// Ids of every constrained vertex, sorted ascending (the Deformer's constraint order).
  const std::vector<int>& constrained() const { return constrained_; }
  /// Index of the group with this name, or -1.
  int find(std::string_view name) const;

  /// Targets with every group at rest: #constrained x 3.
  Eigen::MatrixX3d rest_targets(const Eigen::MatrixX3d& rest) const;
  /// Sets the targets of group `g` to A * rest + t. Errors: InvalidArgument for a fixed group
  /// or a non-finite matrix.
  Status set_affine(int g, const Affine& A, const Eigen::MatrixX3d& rest,
                    Eigen::MatrixX3d& targets) const;
  /// Sets the targets of group `g` to explicit positions, #vertices-of-g x 3 in the group's
  /// vertex order. Errors: InvalidArgument for a fixed group, a wrong row count, non-finite
  /// values.
  Status set_positions(int g, const Eigen::MatrixX3d& P, Eigen::MatrixX3d& targets) const;
  /// Rows of `targets` that hold group g's vertices, in the group's vertex order.
  const std::vector<int>& rows(int g) const { return rows_[g]; }

 private:
  std::vector<VertexGroup> groups_;
  std::vector<int> constrained_;
  std::vector<std::vector<int>> rows_;
};

}  // namespace deform
