#include "mesh/validate.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <new>
#include <string>
#include <tuple>
#include <type_traits>
#include <vector>

#include "common/index.h"
#include "mesh/disjoint_sets.h"

namespace deform {
namespace {

using detail::DisjointSets;
using detail::ScratchArray;

/// Bounding box diagonal of the finite rows of V (0 when there are none).
double finite_diagonal(const Eigen::MatrixX3d& V, IdOffenders& non_finite) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY);
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-INFINITY);
  bool any = false;
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    const double x = V(i, 0), y = V(i, 1), z = V(i, 2);
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
      non_finite.add(static_cast<int>(i));
      continue;
    }
    any = true;
    lo = lo.cwiseMin(Eigen::Vector3d(x, y, z));
    hi = hi.cwiseMax(Eigen::Vector3d(x, y, z));
  }
  return any ? (hi - lo).norm() : 0.0;
}

/// Groups items by a key in [0, n): returns offsets (size n + 1) and the items in key order
/// (stable). Linear time.
template <class Item, class KeyOf>
std::vector<Item> bucket_by(std::size_t n, const std::vector<Item>& items, KeyOf key,
                            std::vector<int>& offsets) {
  offsets.assign(n + 1, 0);
  for (const Item& it : items) ++offsets[key(it) + 1];
  for (std::size_t i = 0; i < n; ++i) offsets[i + 1] += offsets[i];
  std::vector<int> cursor(offsets.begin(), offsets.end() - 1);
  std::vector<Item> out(items.size());
  for (const Item& it : items) out[cursor[key(it)]++] = it;
  return out;
}

void add_flags(const std::vector<char>& flags, IdOffenders& out) {
  for (std::size_t i = 0; i < flags.size(); ++i)
    if (flags[i]) out.add(static_cast<int>(i));
}

std::string plural(int n, const char* one, const char* many) {
  return std::to_string(n) + " " + (n == 1 ? one : many);
}

std::string list_ids(const IdOffenders& o) {
  std::string s;
  for (std::size_t i = 0; i < o.first.size(); ++i)
    s += (i ? ", " : "") + std::to_string(o.first[i]);
  if (static_cast<int>(o.first.size()) < o.count) s += ", ...";
  return s;
}

std::string edge_str(const std::array<int, 2>& e) {
  std::string s(1, '(');
  s.append(std::to_string(e[0])).append(", ").append(std::to_string(e[1])).push_back(')');
  return s;
}

std::string list_edges(const EdgeOffenders& o) {
  std::string s;
  for (std::size_t i = 0; i < o.first.size(); ++i) s += (i ? ", " : "") + edge_str(o.first[i]);
  if (static_cast<int>(o.first.size()) < o.count) s += ", ...";
  return s;
}

std::string tri_str(const std::array<int, 3>& t) {
  std::string s(1, '(');
  s.append(std::to_string(t[0])).append(", ").append(std::to_string(t[1])).append(", ");
  s.append(std::to_string(t[2])).push_back(')');
  return s;
}

std::string list_tris(const TriangleOffenders& o) {
  std::string s;
  for (std::size_t i = 0; i < o.first.size(); ++i) s += (i ? ", " : "") + tri_str(o.first[i]);
  if (static_cast<int>(o.first.size()) < o.count) s += ", ...";
  return s;
}

/// One problem category: how to name it in check_deformable and summary().
struct Problem {
  int count;
  std::string primary;  // sentence about the first offender
  std::string noun;     // "degenerate face" / "degenerate faces" chosen by count
  std::string list;     // the first ids
};

// The triangle-mesh problems that DeformableOptions::accept_editable lets through.
template <class Ids>
void surface_problems(const ValidationReport& r, std::vector<Problem>& out, Ids& ids) {
  if (!r.degenerate_faces.empty()) {
    const int first = r.degenerate_faces.first[0];
    const bool repeated =
        !r.repeated_vertex_faces.first.empty() && r.repeated_vertex_faces.first[0] == first;
    out.push_back({r.degenerate_faces.count,
                   "face " + std::to_string(first) + " is degenerate (" +
                       (repeated ? "repeated vertex id" : "zero area") + ")",
                   plural(r.degenerate_faces.count, "degenerate face", "degenerate faces"),
                   list_ids(r.degenerate_faces)});
  }
  ids(r.duplicate_faces, "face", "duplicates an earlier face (same vertices)", "duplicate face",
      "duplicate faces");
  if (!r.non_manifold_edges.empty())
    out.push_back(
        {r.non_manifold_edges.count,
         "edge " + edge_str(r.non_manifold_edges.first[0]) + " is non-manifold (more than 2 faces)",
         plural(r.non_manifold_edges.count, "non-manifold edge", "non-manifold edges"),
         list_edges(r.non_manifold_edges)});
  ids(r.non_manifold_vertices, "vertex", "is non-manifold (more than one fan of faces)",
      "non-manifold vertex", "non-manifold vertices");
}

std::vector<Problem> problems(const ValidationReport& r, const DeformableOptions& options = {}) {
  std::vector<Problem> out;
  auto ids = [&](const IdOffenders& o, const char* elem, const char* what, const char* one,
                 const char* many) {
    if (o.empty()) return;
    const int first = o.first.empty() ? -1 : o.first[0];
    out.push_back({o.count, std::string(elem) + " " + std::to_string(first) + " " + what,
                   plural(o.count, one, many), list_ids(o)});
  };
  ids(r.non_finite_vertices, "vertex", "has a non-finite coordinate", "non-finite vertex",
      "non-finite vertices");
  ids(r.invalid_faces, "face", "references a vertex id outside [0, #V)", "invalid face",
      "invalid faces");
  ids(r.invalid_tets, "tetrahedron", "references a vertex id outside [0, #V)",
      "invalid tetrahedron", "invalid tetrahedra");
  if (!options.accept_editable) surface_problems(r, out, ids);
  ids(r.degenerate_tets, "tetrahedron", "is degenerate (zero volume or repeated vertex id)",
      "degenerate tetrahedron", "degenerate tetrahedra");
  ids(r.inverted_tets, "tetrahedron", "is inverted (negative volume)", "inverted tetrahedron",
      "inverted tetrahedra");
  ids(r.duplicate_tets, "tetrahedron", "duplicates an earlier tetrahedron (same vertices)",
      "duplicate tetrahedron", "duplicate tetrahedra");
  if (!r.non_manifold_tet_faces.empty())
    out.push_back(
        {r.non_manifold_tet_faces.count,
         "triangle " + tri_str(r.non_manifold_tet_faces.first[0]) +
             " is shared by more than 2 tetrahedra",
         plural(r.non_manifold_tet_faces.count, "non-manifold triangle", "non-manifold triangles"),
         list_tris(r.non_manifold_tet_faces)});
  if (!options.allow_unreferenced) {
    ids(r.unreferenced_vertices, "vertex",
        r.is_volume ? "is unreferenced (in no tetrahedron)" : "is unreferenced (in no face)",
        "unreferenced vertex", "unreferenced vertices");
  }
  return out;
}

}  // namespace

void IdOffenders::add(int id) {
  ++count;
  if (static_cast<int>(first.size()) < kMaxListedOffenders) first.push_back(id);
}

void EdgeOffenders::add(int a, int b) {
  ++count;
  if (static_cast<int>(first.size()) < kMaxListedOffenders) first.push_back({a, b});
}

void TriangleOffenders::add(const std::array<int, 3>& t) {
  ++count;
  if (static_cast<int>(first.size()) < kMaxListedOffenders) first.push_back(t);
}

namespace {

// Per-face flags of the first pass over F.
struct FaceFlags {
  explicit FaceFlags(int nf, int nv)
      : valid(nf, 0), good(nf, 0), degenerate(nf, 0), repeated(nf, 0), referenced(nv, 0) {}
  std::vector<char> valid;       // ids in range
  std::vector<char> good;        // valid and three distinct ids: the faces the edge pass sees
  std::vector<char> degenerate;  // valid, and a repeated id or (near-)zero area
  std::vector<char> repeated;    // valid with a repeated id
  std::vector<char> referenced;  // per vertex: in a valid face
};

// First pass over the faces: range check, repeated ids and zero area, which vertices are used,
// and their connected components (vertex_sets). xyz: V row-major.
FaceFlags scan_faces(const Eigen::MatrixX3i& F, int nv, ScratchArray<double>& xyz, double area_eps,
                     DisjointSets& vertex_sets, ValidationReport& r) {
  const int nf = static_cast<int>(F.rows());
  FaceFlags flags(nf, nv);
  for (int f = 0; f < nf; ++f) {
    const int a = F(f, 0), b = F(f, 1), c = F(f, 2);
    if (a < 0 || a >= nv || b < 0 || b >= nv || c < 0 || c >= nv) {
      r.invalid_faces.add(f);
      continue;
    }
    flags.valid[f] = 1;
    flags.referenced[a] = flags.referenced[b] = flags.referenced[c] = 1;
    vertex_sets.unite(a, b);
    vertex_sets.unite(b, c);
    if (a == b || b == c || a == c) {
      flags.degenerate[f] = flags.repeated[f] = 1;
      continue;
    }
    flags.good[f] = 1;
    const double* pa = &xyz[3 * static_cast<std::size_t>(a)];
    const double* pb = &xyz[3 * static_cast<std::size_t>(b)];
    const double* pc = &xyz[3 * static_cast<std::size_t>(c)];
    const double ux = pb[0] - pa[0], uy = pb[1] - pa[1], uz = pb[2] - pa[2];
    const double wx = pc[0] - pa[0], wy = pc[1] - pa[1], wz = pc[2] - pa[2];
    const double cx = uy * wz - uz * wy, cy = uz * wx - ux * wz, cz = ux * wy - uy * wx;
    const double area = 0.5 * std::sqrt(cx * cx + cy * cy + cz * cz);
    if (area <= area_eps) flags.degenerate[f] = 1;
  }
  return flags;
}

// A half-edge of a good face, in the bucket of its smaller vertex: half-edge k of face f runs
// F(f,k) -> F(f,k+1).
struct HalfEdge {
  int hi;              // larger vertex id (the smaller one is the bucket)
  int third;           // the face's third vertex
  std::uint32_t code;  // (3 f + k) << 1 | (1 when the half-edge starts at the smaller id)
  int corner() const { return static_cast<int>(code >> 1); }
  bool from_lo() const { return code & 1u; }
  /// Corner of this face at the smaller (lo) or the larger (hi) end of the edge.
  int corner_at(bool lo) const {
    const int c = corner();
    return lo == from_lo() ? c : 3 * (c / 3) + (c % 3 + 1) % 3;
  }
};

// Bucket offsets of the good faces' half-edges by their smaller vertex (a counting sort's
// first half): bucket v is edges[off[v] .. off[v+1]).
std::vector<int> half_edge_offsets(const Eigen::MatrixX3i& F, int nv,
                                   const std::vector<char>& good) {
  std::vector<int> off(to_size(nv) + 1, 0);
  for (int f = 0; f < static_cast<int>(F.rows()); ++f) {
    if (!good[f]) continue;
    for (int k = 0; k < 3; ++k) ++off[std::min(F(f, k), F(f, (k + 1) % 3)) + 1];
  }
  for (int v = 0; v < nv; ++v) off[v + 1] += off[v];
  return off;
}

// The counting sort's second half: each good face's half-edges into their buckets, in face
// order.
void fill_half_edges(const Eigen::MatrixX3i& F, const std::vector<char>& good,
                     const std::vector<int>& off, ScratchArray<HalfEdge>& edges) {
  std::vector<int> cursor(off.begin(), off.end() - 1);
  for (int f = 0; f < static_cast<int>(F.rows()); ++f) {
    if (!good[f]) continue;
    const int ids[3] = {F(f, 0), F(f, 1), F(f, 2)};
    for (int k = 0; k < 3; ++k) {
      const int a = ids[k], b = ids[(k + 1) % 3];
      const std::uint32_t code = static_cast<std::uint32_t>(3 * f + k) << 1 | (a < b ? 1u : 0u);
      edges[cursor[std::min(a, b)]++] = {std::max(a, b), ids[(k + 2) % 3], code};
    }
  }
}

// Sorts one bucket by the larger vertex, then by corner, so that the half-edges of one edge
// are adjacent and in face order. Buckets have the valence's size: insertion sort up to 16.
void sort_bucket(HalfEdge* b, HalfEdge* e) {
  auto by_hi = [](const HalfEdge& x, const HalfEdge& y) {
    return x.hi < y.hi || (x.hi == y.hi && x.code < y.code);
  };
  if (e - b <= 16) {
    for (HalfEdge* i = b + 1; i < e; ++i) {
      const HalfEdge x = *i;
      HalfEdge* j = i;
      for (; j > b && by_hi(x, *(j - 1)); --j) *j = *(j - 1);
      *j = x;
    }
  } else {
    std::sort(b, e, by_hi);
  }
}

// The edge pass: what each edge's faces say about the mesh. Boundary edges (one face) join
// boundary loops; interior edges join the corners of their faces at each end (fans) and show
// non-manifold edges, inconsistent orientation and duplicate faces.
struct EdgePass {
  EdgePass(int nv, int nf, ValidationReport& report)
      : r(report),
        corners(to_size(nf) * 3),
        boundary_sets(nv),
        on_boundary(nv, 0),
        duplicate(nf, 0) {}

  // The half-edges [run, end) of the edge (u, w), u < w.
  void edge(int u, const HalfEdge* run, const HalfEdge* end) {
    const int w = run->hi;
    const long n = end - run;
    if (n == 1) {
      ++r.boundary_edge_count;
      boundary_sets.unite(u, w);
      on_boundary[u] = on_boundary[w] = 1;
      return;
    }
    if (n > 2) r.non_manifold_edges.add(u, w);
    if (n == 2 && run->from_lo() == (run + 1)->from_lo()) {
      r.inconsistent_edges.add(u, w);
      inconsistent_vertices.push_back(u);
    }
    const int cu = run->corner_at(true), cw = run->corner_at(false);
    for (const HalfEdge* it = run + 1; it != end; ++it) {
      corners.unite(cu, it->corner_at(true));
      corners.unite(cw, it->corner_at(false));
    }
    // Faces with the same vertex set share all three edges; they are compared on the edge
    // joining their two smallest ids, where the third vertex is larger than w.
    if (n == 2) {
      if (run->third == (run + 1)->third && run->third > w)
        duplicate[std::max(run->corner(), (run + 1)->corner()) / 3] = 1;
    } else {
      thirds.clear();
      for (const HalfEdge* it = run; it != end; ++it)
        if (it->third > w) thirds.push_back({it->third, it->corner() / 3});
      std::sort(thirds.begin(), thirds.end());
      for (std::size_t i = 1; i < thirds.size(); ++i)
        if (thirds[i].first == thirds[i - 1].first) duplicate[thirds[i].second] = 1;
    }
  }

  // Every edge of bucket v (sorted in place first).
  void bucket(int v, HalfEdge* b, HalfEdge* e) {
    sort_bucket(b, e);
    for (HalfEdge* run = b; run != e;) {
      HalfEdge* end = run + 1;
      while (end != e && end->hi == run->hi) ++end;
      edge(v, run, end);
      run = end;
    }
  }

  ValidationReport& r;
  DisjointSets corners;  // corners of one vertex joined across the interior edges of its faces
  DisjointSets boundary_sets;
  std::vector<char> on_boundary, duplicate;
  std::vector<int> inconsistent_vertices;
  std::vector<std::pair<int, int>> thirds;  // (third vertex, face) of one edge's faces
};

// Fans: the corners of a vertex in more than one corner set make it non-manifold.
void find_non_manifold_vertices(const Eigen::MatrixX3i& F, int nv, const std::vector<char>& good,
                                DisjointSets& corners, ValidationReport& r) {
  std::vector<int> fan(nv, -1);
  std::vector<char> nonmanifold(nv, 0);
  for (int f = 0; f < static_cast<int>(F.rows()); ++f) {
    if (!good[f]) continue;
    for (int k = 0; k < 3; ++k) {
      const int v = F(f, k);
      const int root = corners.find(3 * f + k);
      if (fan[v] < 0) {
        fan[v] = root;
      } else if (fan[v] != root) {
        nonmanifold[v] = 1;
      }
    }
  }
  add_flags(nonmanifold, r.non_manifold_vertices);
}

// The properties: unreferenced vertices, components, boundary loops, and how many components
// hold an inconsistently oriented edge.
void count_components(int nv, const FaceFlags& flags, DisjointSets& vertex_sets, EdgePass& edges,
                      ValidationReport& r) {
  for (int v = 0; v < nv; ++v) {
    if (!flags.referenced[v]) {
      r.unreferenced_vertices.add(v);
      continue;
    }
    if (vertex_sets.find(v) == v) ++r.component_count;
    if (edges.on_boundary[v] && edges.boundary_sets.find(v) == v) ++r.boundary_loop_count;
  }
  std::vector<int> bad_roots;
  for (int v : edges.inconsistent_vertices) bad_roots.push_back(vertex_sets.find(v));
  std::sort(bad_roots.begin(), bad_roots.end());
  r.inconsistently_oriented_components =
      static_cast<int>(std::unique(bad_roots.begin(), bad_roots.end()) - bad_roots.begin());
  r.consistently_oriented = r.inconsistent_edges.empty();
}

ValidationReport validate_surface(const TriangleMesh& mesh) {
  const Eigen::MatrixX3i& F = mesh.F;
  const int nv = static_cast<int>(mesh.V.rows()), nf = static_cast<int>(F.rows());
  ValidationReport r;
  r.vertex_count = nv;
  r.face_count = nf;
  const double diag = finite_diagonal(mesh.V, r.non_finite_vertices);
  const double area_eps = kDegenerateRelativeArea * diag * diag;
  // Row-major copy of V: one cache line per vertex instead of three for the random reads.
  ScratchArray<double> xyz(3 * to_size(nv));
  for (Eigen::Index i = 0; i < nv; ++i)
    for (int k = 0; k < 3; ++k) xyz[3 * i + k] = mesh.V(i, k);

  DisjointSets vertex_sets(nv);
  const FaceFlags flags = scan_faces(F, nv, xyz, area_eps, vertex_sets, r);
  add_flags(flags.degenerate, r.degenerate_faces);
  add_flags(flags.repeated, r.repeated_vertex_faces);

  // Edges of good faces, grouped by their smaller vertex (counting sort), each bucket then
  // sorted by the larger one.
  const std::vector<int> off = half_edge_offsets(F, nv, flags.good);
  ScratchArray<HalfEdge> edges(to_size(off[nv]));
  fill_half_edges(F, flags.good, off, edges);
  EdgePass pass(nv, nf, r);
  for (int v = 0; v < nv; ++v) {
    if (off[v + 1] == off[v]) continue;
    pass.bucket(v, edges.data() + off[v], edges.data() + off[v + 1]);
  }
  add_flags(pass.duplicate, r.duplicate_faces);

  find_non_manifold_vertices(F, nv, flags.good, pass.corners, r);
  count_components(nv, flags, vertex_sets, pass, r);
  return r;
}

ValidationReport validate_volume(const TetMesh& mesh) {
  ValidationReport r;
  r.is_volume = true;
  const Eigen::MatrixX3d& V = mesh.V;
  const Eigen::MatrixX4i& T = mesh.T;
  const int nv = static_cast<int>(V.rows());
  const int nt = static_cast<int>(T.rows());
  r.vertex_count = nv;
  r.tet_count = nt;
  r.face_count = static_cast<int>(mesh.F.rows());
  const double diag = finite_diagonal(V, r.non_finite_vertices);
  const double vol_eps = kDegenerateRelativeVolume * diag * diag * diag;

  for (int f = 0; f < r.face_count; ++f)
    for (int k = 0; k < 3; ++k)
      if (mesh.F(f, k) < 0 || mesh.F(f, k) >= nv) {
        r.invalid_faces.add(f);
        break;
      }

  std::vector<char> valid(nt, 0), good(nt, 0), degenerate(nt, 0), inverted(nt, 0);
  std::vector<char> referenced(nv, 0);
  DisjointSets vertex_sets(nv);
  for (int t = 0; t < nt; ++t) {
    int id[4];
    bool in_range = true;
    for (int k = 0; k < 4; ++k) {
      id[k] = T(t, k);
      in_range = in_range && id[k] >= 0 && id[k] < nv;
    }
    if (!in_range) {
      r.invalid_tets.add(t);
      continue;
    }
    valid[t] = 1;
    for (int k = 0; k < 4; ++k) referenced[id[k]] = 1;
    for (int k = 1; k < 4; ++k) vertex_sets.unite(id[0], id[k]);
    bool distinct = true;
    for (int i = 0; i < 4; ++i)
      for (int j = i + 1; j < 4; ++j) distinct = distinct && id[i] != id[j];
    if (!distinct) {
      degenerate[t] = 1;
      continue;
    }
    good[t] = 1;
    double e[3][3];  // edges from vertex 0
    for (int k = 0; k < 3; ++k)
      for (int c = 0; c < 3; ++c) e[k][c] = V(id[k + 1], c) - V(id[0], c);
    const double six_vol = e[0][0] * (e[1][1] * e[2][2] - e[1][2] * e[2][1]) -
                           e[0][1] * (e[1][0] * e[2][2] - e[1][2] * e[2][0]) +
                           e[0][2] * (e[1][0] * e[2][1] - e[1][1] * e[2][0]);
    const double vol = six_vol / 6.0;
    if (std::abs(vol) <= vol_eps) {
      degenerate[t] = 1;
    } else if (vol < 0) {
      inverted[t] = 1;
    }
  }
  add_flags(degenerate, r.degenerate_tets);
  add_flags(inverted, r.inverted_tets);

  // Duplicate tets.
  {
    struct Key {
      int v[4];
      int tet;
    };
    std::vector<Key> keys;
    keys.reserve(nt);
    for (int t = 0; t < nt; ++t) {
      if (!valid[t]) continue;
      Key k{{T(t, 0), T(t, 1), T(t, 2), T(t, 3)}, t};
      std::sort(k.v, k.v + 4);
      keys.push_back(k);
    }
    std::vector<int> off;
    std::vector<Key> sorted = bucket_by(
        nv, keys, [](const Key& k) { return k.v[0]; }, off);
    std::vector<char> dup(nt, 0);
    for (int v = 0; v < nv; ++v) {
      auto b = sorted.begin() + off[v], e = sorted.begin() + off[v + 1];
      if (e - b < 2) continue;
      std::sort(b, e, [](const Key& x, const Key& y) {
        return std::tie(x.v[1], x.v[2], x.v[3], x.tet) < std::tie(y.v[1], y.v[2], y.v[3], y.tet);
      });
      for (auto it = b + 1; it != e; ++it)
        if (it->v[1] == (it - 1)->v[1] && it->v[2] == (it - 1)->v[2] && it->v[3] == (it - 1)->v[3])
          dup[it->tet] = 1;
    }
    add_flags(dup, r.duplicate_tets);
  }

  // Triangles of good tets: boundary (one tet) and non-manifold (more than two).
  {
    struct Tri {
      int lo, mid, hi;
    };
    std::vector<Tri> tris;
    tris.reserve(to_size(nt) * 4);
    static constexpr int kFaces[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
    for (int t = 0; t < nt; ++t) {
      if (!good[t]) continue;
      for (const auto& fk : kFaces) {
        int s[3] = {T(t, fk[0]), T(t, fk[1]), T(t, fk[2])};
        std::sort(s, s + 3);
        tris.push_back({s[0], s[1], s[2]});
      }
    }
    std::vector<int> off;
    std::vector<Tri> sorted = bucket_by(
        nv, tris, [](const Tri& x) { return x.lo; }, off);
    tris.clear();
    tris.shrink_to_fit();
    for (int v = 0; v < nv; ++v) {
      auto b = sorted.begin() + off[v], e = sorted.begin() + off[v + 1];
      std::sort(b, e, [](const Tri& x, const Tri& y) {
        return x.mid < y.mid || (x.mid == y.mid && x.hi < y.hi);
      });
      for (auto run = b; run != e;) {
        auto end = run + 1;
        while (end != e && end->mid == run->mid && end->hi == run->hi) ++end;
        if (end - run == 1) ++r.boundary_face_count;
        if (end - run > 2) r.non_manifold_tet_faces.add({run->lo, run->mid, run->hi});
        run = end;
      }
    }
  }

  for (int v = 0; v < nv; ++v) {
    if (!referenced[v]) {
      r.unreferenced_vertices.add(v);
    } else if (vertex_sets.find(v) == v) {
      ++r.component_count;
    }
  }
  return r;
}

}  // namespace

ValidationReport validate_mesh(const TriangleMesh& mesh) {
  try {
    return validate_surface(mesh);
  } catch (const std::bad_alloc&) {
    ValidationReport r;
    r.incomplete = true;
    r.vertex_count = mesh.vertex_count();
    r.face_count = mesh.face_count();
    return r;
  }
}

ValidationReport validate_mesh(const TetMesh& mesh) {
  try {
    return validate_volume(mesh);
  } catch (const std::bad_alloc&) {
    ValidationReport r;
    r.is_volume = true;
    r.incomplete = true;
    r.vertex_count = mesh.vertex_count();
    r.tet_count = mesh.tet_count();
    r.face_count = static_cast<int>(mesh.F.rows());
    return r;
  }
}

bool ValidationReport::ok() const {
  return check_deformable(*this).is_ok();
}

std::string ValidationReport::summary() const {
  std::string s = plural(vertex_count, "vertex", "vertices");
  if (incomplete) return s + "; not validated (out of memory)";
  if (is_volume) {
    s += ", " + plural(tet_count, "tetrahedron", "tetrahedra") + ", " +
         plural(face_count, "surface face", "surface faces");
    s += "; " + plural(component_count, "component", "components");
    s += "; " + plural(boundary_face_count, "boundary triangle", "boundary triangles");
  } else {
    s += ", " + plural(face_count, "face", "faces");
    s += "; " + plural(component_count, "component", "components");
    if (boundary_edge_count == 0) {
      s += "; closed";
    } else {
      s += "; " + plural(boundary_loop_count, "boundary loop", "boundary loops") + " (" +
           plural(boundary_edge_count, "edge", "edges") + ")";
    }
    if (consistently_oriented) {
      s += "; consistently oriented";
    } else {
      s += "; not consistently oriented (" +
           plural(inconsistently_oriented_components, "component", "components") + ", " +
           plural(inconsistent_edges.count, "edge", "edges") + ": " +
           list_edges(inconsistent_edges) + ")";
    }
  }
  const std::vector<Problem> ps = problems(*this);
  if (ps.empty()) return s + "; no problems";
  s += "; problems:";
  for (std::size_t i = 0; i < ps.size(); ++i)
    s += (i ? ", " : " ") + ps[i].noun + " (" + ps[i].list + ")";
  return s;
}

Status check_deformable(const ValidationReport& report, const DeformableOptions& options) {
  if (report.incomplete)
    return resource_exhausted("out of memory validating a mesh of " +
                              std::to_string(report.vertex_count) + " vertices");
  const std::vector<Problem> ps = problems(report, options);
  if (ps.empty()) return {};
  std::string m = ps[0].primary + "; " + ps[0].noun + " in all: " + ps[0].list;
  for (std::size_t i = 1; i < ps.size(); ++i) m += (i == 1 ? "; also: " : ", ") + ps[i].noun;
  return invalid_argument(m);
}

}  // namespace deform
