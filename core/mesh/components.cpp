#include "mesh/components.h"

#include <string>

#include "common/index.h"
#include "mesh/disjoint_sets.h"

namespace deform {
namespace {

using detail::DisjointSets;

template <class Elements>
Components components_of(int vertex_count, const Elements& E) {
  DisjointSets sets(static_cast<std::size_t>(vertex_count));
  for (Eigen::Index e = 0; e < E.rows(); ++e) {
    for (Eigen::Index k = 1; k < E.cols(); ++k) sets.unite(E(e, 0), E(e, k));
  }
  Components c;
  c.label.assign(to_size(vertex_count), -1);
  for (int v = 0; v < vertex_count; ++v) {
    const int root = sets.find(v);
    int& root_label = c.label[root];
    if (root_label < 0) root_label = c.count++;  // roots are the smallest id, so seen first
    c.label[v] = root_label;
  }
  return c;
}

template <class Elements>
std::vector<int> unreferenced_of(int vertex_count, const Elements& E) {
  std::vector<char> used(to_size(vertex_count), 0);
  for (Eigen::Index e = 0; e < E.rows(); ++e)
    for (Eigen::Index k = 0; k < E.cols(); ++k) used[E(e, k)] = 1;
  std::vector<int> out;
  for (int v = 0; v < vertex_count; ++v)
    if (!used[v]) out.push_back(v);
  return out;
}

}  // namespace

std::vector<int> unreferenced_vertices(int vertex_count, const Eigen::MatrixX3i& F) {
  return unreferenced_of(vertex_count, F);
}

std::vector<int> unreferenced_vertices(int vertex_count, const Eigen::MatrixX4i& T) {
  return unreferenced_of(vertex_count, T);
}

std::vector<int> Components::sizes() const {
  std::vector<int> s(to_size(count), 0);
  for (int l : label) ++s[l];
  return s;
}

Components connected_components(int vertex_count, const Eigen::MatrixX3i& F) {
  return components_of(vertex_count, F);
}

Components connected_components(int vertex_count, const Eigen::MatrixX4i& T) {
  return components_of(vertex_count, T);
}

Status check_constraints(const Components& components, const std::vector<int>& constrained) {
  const int n = static_cast<int>(components.label.size());
  if (constrained.empty()) return invalid_argument("no vertex is constrained");
  for (std::size_t i = 0; i < constrained.size(); ++i) {
    const int v = constrained[i];
    if (v < 0 || v >= n) {
      return invalid_argument("constrained vertex " + std::to_string(v) +
                              " is out of range (the mesh has " + std::to_string(n) + " vertices)");
    }
    if (i > 0 && v <= constrained[i - 1]) {
      return invalid_argument(v == constrained[i - 1]
                                  ? "vertex " + std::to_string(v) + " is constrained twice"
                                  : "constrained vertex ids are not sorted");
    }
  }
  if (static_cast<int>(constrained.size()) == n) {
    return invalid_argument("every vertex is constrained: nothing is left to solve for");
  }
  std::vector<char> has(to_size(components.count), 0);
  for (int v : constrained) has[components.label[v]] = 1;
  for (int c = 0; c < components.count; ++c) {
    if (has[c]) continue;
    int first = -1, size = 0;
    for (int v = 0; v < n; ++v) {
      if (components.label[v] != c) continue;
      if (first < 0) first = v;
      ++size;
    }
    return invalid_argument("connected component " + std::to_string(c) + " (" +
                            std::to_string(size) + (size == 1 ? " vertex" : " vertices") +
                            ", starting at vertex " + std::to_string(first) +
                            ") has no constrained vertex, so its position is undetermined; add "
                            "one of its vertices to a group");
  }
  return Status::ok();
}

}  // namespace deform
