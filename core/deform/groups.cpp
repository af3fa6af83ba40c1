#include "deform/groups.h"

#include <algorithm>
#include <cmath>
#include <unordered_set>

#include "common/index.h"

namespace deform {

Result<GroupSet> GroupSet::create(std::vector<VertexGroup> groups, int vertex_count,
                                  const std::vector<int>& implicit_fixed) {
  std::vector<int> owner(to_size(vertex_count), -1);
  std::unordered_set<std::string> names;
  std::size_t total = 0;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const VertexGroup& group = groups[g];
    if (group.name.empty()) return invalid_argument("group " + std::to_string(g) + " has no name");
    if (!names.insert(group.name).second) {
      return invalid_argument("group name '" + group.name + "' is used twice");
    }
    if (group.vertices.empty()) return invalid_argument("group '" + group.name + "' is empty");
    for (int v : group.vertices) {
      if (v < 0 || v >= vertex_count) {
        return invalid_argument("group '" + group.name + "': vertex " + std::to_string(v) +
                                " is out of range (the mesh has " + std::to_string(vertex_count) +
                                " vertices)");
      }
      int& o = owner[v];
      if (o == static_cast<int>(g)) {
        return invalid_argument("group '" + group.name + "': vertex " + std::to_string(v) +
                                " is listed twice");
      }
      if (o >= 0) {
        return invalid_argument("vertex " + std::to_string(v) + " is in both group '" +
                                groups[o].name + "' and group '" + group.name + "'");
      }
      o = static_cast<int>(g);
    }
    total += group.vertices.size();
  }

  for (int v : implicit_fixed) {
    if (v >= 0 && v < vertex_count && owner[v] < 0) {
      owner[v] = static_cast<int>(groups.size());  // no named group
      ++total;
    }
  }
  GroupSet set;
  set.constrained_.reserve(total);
  std::vector<int> row_of(to_size(vertex_count), -1);
  for (int v = 0; v < vertex_count; ++v) {
    if (owner[v] >= 0) {
      row_of[v] = static_cast<int>(set.constrained_.size());
      set.constrained_.push_back(v);
    }
  }
  set.rows_.resize(groups.size());
  for (std::size_t g = 0; g < groups.size(); ++g) {
    auto& rows = set.rows_[g];
    rows.reserve(groups[g].vertices.size());
    for (int v : groups[g].vertices) rows.push_back(row_of[v]);
  }
  set.groups_ = std::move(groups);
  return set;
}

int GroupSet::find(std::string_view name) const {
  for (std::size_t g = 0; g < groups_.size(); ++g) {
    if (groups_[g].name == name) return static_cast<int>(g);
  }
  return -1;
}

Eigen::MatrixX3d GroupSet::rest_targets(const Eigen::MatrixX3d& rest) const {
  Eigen::MatrixX3d t(static_cast<Eigen::Index>(constrained_.size()), 3);
  for (std::size_t r = 0; r < constrained_.size(); ++r) {
    t.row(static_cast<Eigen::Index>(r)) = rest.row(constrained_[r]);
  }
  return t;
}

Status GroupSet::set_affine(int g, const Affine& A, const Eigen::MatrixX3d& rest,
                            Eigen::MatrixX3d& targets) const {
  const VertexGroup& group = groups_[g];
  if (group.role == GroupRole::Fixed) {
    return invalid_argument("group '" + group.name + "' is fixed and cannot be moved");
  }
  if (!A.allFinite()) {
    return invalid_argument("group '" + group.name + "': the transform has non-finite entries");
  }
  const Eigen::Matrix3d R = A.leftCols<3>();
  const Eigen::Vector3d t = A.col(3);
  const auto& rows = rows_[g];
  // Finite entries can still overflow (1e308 * x + 1e308): check every target before writing
  // any, so that a refused transform changes nothing.
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Eigen::Vector3d p = rest.row(group.vertices[i]).transpose();
    if (!(R * p + t).allFinite()) {
      return invalid_argument("group '" + group.name + "': the transform takes vertex " +
                              std::to_string(group.vertices[i]) + " to a non-finite position");
    }
  }
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Eigen::Vector3d p = rest.row(group.vertices[i]).transpose();
    targets.row(rows[i]) = (R * p + t).transpose();
  }
  return Status::ok();
}

Status GroupSet::set_positions(int g, const Eigen::MatrixX3d& P, Eigen::MatrixX3d& targets) const {
  const VertexGroup& group = groups_[g];
  if (group.role == GroupRole::Fixed) {
    return invalid_argument("group '" + group.name + "' is fixed and cannot be moved");
  }
  const auto& rows = rows_[g];
  if (P.rows() != static_cast<Eigen::Index>(rows.size())) {
    return invalid_argument("group '" + group.name + "' has " + std::to_string(rows.size()) +
                            " vertices but " + std::to_string(P.rows()) + " positions were given");
  }
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    if (!P.row(i).allFinite()) {
      return invalid_argument("group '" + group.name + "': position " + std::to_string(i) +
                              " is not finite");
    }
  }
  for (std::size_t i = 0; i < rows.size(); ++i) {
    targets.row(rows[i]) = P.row(static_cast<Eigen::Index>(i));
  }
  return Status::ok();
}

}  // namespace deform
