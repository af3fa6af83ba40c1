#include "mesh/repair.h"

#include <algorithm>
#include <array>

#include "mesh/triangle_shape.h"

namespace deform {
namespace {

constexpr const char* kDroppedDuplicate = "dropped (the first of each set kept)";
constexpr const char* kDroppedRepeated = "dropped (a face repeating a vertex has no area)";
constexpr const char* kWeightless =
    "kept with no cotangent weight (a vertex left with none gets uniform weights to its "
    "neighbours)";
constexpr const char* kKeptAsIs = "accepted as is (the methods sum per-face terms)";
constexpr const char* kUnreferenced = "kept at rest (never moved)";

Repair from_ids(const char* kind, const IdOffenders& o, const char* treatment) {
  return {kind, o.count, o.first, treatment};
}

Repair from_edges(const char* kind, const EdgeOffenders& o, const char* treatment) {
  Repair r{kind, o.count, {}, treatment};
  for (const auto& e : o.first) r.first.insert(r.first.end(), e.begin(), e.end());
  return r;
}

// Per face: 1 when it repeats a vertex id or has the vertex set of a lower face.
std::vector<char> dropped_faces(const Eigen::MatrixX3i& F) {
  std::vector<std::pair<std::array<int, 3>, int>> keys;
  std::vector<char> drop(static_cast<std::size_t>(F.rows()), 0);
  for (int f = 0; f < static_cast<int>(F.rows()); ++f) {
    std::array<int, 3> k{F(f, 0), F(f, 1), F(f, 2)};
    std::sort(k.begin(), k.end());
    if (k[0] == k[1] || k[1] == k[2]) {
      drop[f] = 1;
      continue;
    }
    keys.push_back({k, f});
  }
  std::sort(keys.begin(), keys.end());
  for (std::size_t i = 1; i < keys.size(); ++i)
    if (keys[i].first == keys[i - 1].first) drop[keys[i].second] = 1;
  return drop;
}

Eigen::MatrixX3i kept_faces(const Eigen::MatrixX3i& F, const std::vector<char>& drop) {
  const auto kept = std::count(drop.begin(), drop.end(), 0);
  Eigen::MatrixX3i out(kept, 3);
  Eigen::Index row = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    if (!drop[f]) out.row(row++) = F.row(f);
  return out;
}

// The kept faces that carry no cotangent weight, by their id after the drop.
IdOffenders weightless_faces(const TriangleMesh& mesh) {
  IdOffenders out;
  for (int f = 0; f < mesh.face_count(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    if (weightless_triangle(a, b, c)) out.add(f);
  }
  return out;
}

}  // namespace

std::string Repair::describe() const {
  std::string s = std::to_string(count) + " " + kind;
  for (std::size_t i = 0; i < first.size(); ++i) s += (i ? ", " : " (") + std::to_string(first[i]);
  if (!first.empty()) s += static_cast<int>(first.size()) < count ? ", ...)" : ")";
  return s + ": " + treatment;
}

std::vector<Repair> repair_for_editing(TriangleMesh& mesh, const ValidationReport& report) {
  std::vector<Repair> out;
  auto add = [&out](Repair r) {
    if (r.count > 0) out.push_back(std::move(r));
  };
  add(from_ids("duplicate_faces", report.duplicate_faces, kDroppedDuplicate));
  add(from_ids("repeated_vertex_faces", report.repeated_vertex_faces, kDroppedRepeated));
  // What is kept is described as it is after the drop (a duplicate also makes its edges
  // non-manifold): the kept faces are validated again.
  ValidationReport kept;
  const bool dropped = !report.duplicate_faces.empty() || !report.repeated_vertex_faces.empty();
  if (dropped) {
    mesh.F = kept_faces(mesh.F, dropped_faces(mesh.F));
    kept = validate_mesh(mesh);
  }
  const ValidationReport& now = dropped ? kept : report;
  add(from_ids("weightless_faces", weightless_faces(mesh), kWeightless));
  add(from_edges("non_manifold_edges", now.non_manifold_edges, kKeptAsIs));
  add(from_ids("non_manifold_vertices", now.non_manifold_vertices, kKeptAsIs));
  add(from_edges("inconsistently_oriented_edges", now.inconsistent_edges, kKeptAsIs));
  add(from_ids("unreferenced_vertices", report.unreferenced_vertices, kUnreferenced));
  return out;
}

std::vector<Repair> repair_for_editing(TetMesh& mesh, const ValidationReport& report) {
  (void)mesh;
  std::vector<Repair> out;
  if (!report.unreferenced_vertices.empty())
    out.push_back(from_ids("unreferenced_vertices", report.unreferenced_vertices, kUnreferenced));
  return out;
}

}  // namespace deform
