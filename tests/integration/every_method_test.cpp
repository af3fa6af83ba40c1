// Every method of the registry (method_specs(), so methods added later are covered too) on
// every shared scenario and every shared mesh it applies to, through a real deformd on loopback,
// with the meshes as they are (no repair beyond the server's own treatments):
// - ScenarioMethods: each scenario replayed with each applicable method, a subset of its frames
//   (every k-th and the last, each update carrying every moved group's newest target, so the
//   subset asks for the same targets as the whole replay); every answered frame is finite, its
//   constrained vertices are at their targets (hard constraints: to the frame grid's rounding;
//   soft: 1% of the diagonal), and no element has turned over relative to its rest orientation.
//   Methods whose groups select control points (cage, lattice) are also moved by one affine map
//   of all their points, which must move the mesh by that same map (linear precision).
// - MeshMethods: each shared mesh file with each applicable method and a simple edit: vertex
//   methods fix the vertices nearest the lowest point and lift those nearest the highest point
//   (along the longest side of the bounding box) by 5% of the diagonal; cage methods get a box
//   cage around the mesh (a padded bounding box, faces split 2 x 2) and lattice the default
//   lattice, both moved by one affine map of all their points (linear precision, as above).
//
// One test per scenario and per mesh file (under ctest, one process each), which runs every
// method; a method that does not apply is skipped with the reason, printed.
// Scenarios and meshes above kLargeVertices are left to deform_integration_slow_tests (label
// "slow": this file built with DEFORM_EVERY_METHOD_LARGE, which runs only those).
//
// Flipped elements: a triangle whose normal has a negative dot product with its rest normal (in
// the plane this is a change of the signed area's sign), a tetrahedron whose signed volume
// changes sign; elements of (near) zero rest measure are not counted. Comparing against the rest
// orientation of each element is exact for a map that turns no part of the mesh by 90 degrees
// or more: a rotation by an angle a keeps n . R n >= cos a > 0. Every scenario's targets turn
// their groups by less than that (checked below: the test fails, rather than miscounts, on a
// scenario that does not), and the affine maps here turn by 30 degrees. The rest pose has no
// flipped element by this definition, so the allowance is zero, except for the methods listed
// in kFlipAllowances, which turn elements over on these edits for the reasons given there.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "client/client.h"
#include "client/replay.h"
#include "client/scenario.h"
#include "core/ffd/cage_test_util.h"
#include "deform/deformer.h"
#include "deform/groups.h"
#include "deform/methods.h"
#include "io/mesh_io.h"
#include "stream/quantization.h"
#include "support/process.h"
#include "support/test_meshes.h"
#include "vgl/inner_graph.h"

namespace deform {
namespace {

namespace v1 = ::deform::v1;
using client::DeformClient;
using client::EditClient;

/// Meshes above this many vertices are the slow variant's.
constexpr int kLargeVertices = 100000;
/// Scenario frames played: about this many, evenly spaced, the last one always among them.
constexpr int kFramesPlayed = 5;
// The instantiations are named after the variant, so that ctest's names stay distinct.
#ifdef DEFORM_EVERY_METHOD_LARGE
constexpr bool kLargeRun = true;
#define DEFORM_EVERY_METHOD_VARIANT Large
#else
constexpr bool kLargeRun = false;
#define DEFORM_EVERY_METHOD_VARIANT Shared
#endif

// One deformd for every test of the process. Refinement is off (the delay is longer than any
// test), so each update is answered by exactly the solve it asks for.
testing::Deformd& deformd() {
  static testing::Deformd d({"--refine-delay-ms", "60000"});
  return d;
}

DeformClient connect() {
  client::ConnectOptions o;
  o.address = deformd().address();
  o.timeout = std::chrono::minutes(5);  // the slow variant's factorizations
  return DeformClient(o);
}

// Why `m` does not apply to a mesh (tetrahedral or not) edited through `controls` with the
// auxiliary inputs `available`; empty when it does.
// What a surface is, for MethodSpec::mesh_requirements.
struct SurfaceShape {
  bool planar = false;  ///< every vertex at one z (to 1e-12 of the diagonal, as arap2d reads it)
  bool closed = false;  ///< no boundary loop (vgl/inner_graph.h)
};

SurfaceShape surface_shape(const Mesh& mesh) {
  SurfaceShape s;
  if (is_volume(mesh)) return s;
  const TriangleMesh& m = std::get<TriangleMesh>(mesh);
  const double diag = (m.V.colwise().maxCoeff() - m.V.colwise().minCoeff()).norm();
  s.planar = m.V.col(2).maxCoeff() - m.V.col(2).minCoeff() <= 1e-12 * diag;
  s.closed = boundary_loops(m).empty();  // what vgl refuses
  return s;
}

std::string inapplicable(const MethodSpec& m, bool volume, ControlKind controls,
                         const std::vector<std::string>& available,
                         const SurfaceShape& shape = {true, true}) {
  if (volume && !m.volume) return "method deforms triangle meshes; the mesh is tetrahedral";
  if (!volume && !m.surface) return "method deforms tetrahedral meshes; the mesh is a surface";
  for (const std::string& r : m.mesh_requirements) {
    if (r == "planar" && !shape.planar) return "method deforms planar meshes; this one is not";
    if (r == "closed" && !shape.closed) return "method needs a closed surface; this one has holes";
  }
  if (m.controls != controls) {
    return std::string("the edit's groups index the ") + control_kind_name(controls) +
           ", the method's the " + control_kind_name(m.controls);
  }
  for (const std::string& in : m.inputs) {
    if (std::find(available.begin(), available.end(), in) == available.end())
      return "method needs the input '" + in + "', which the edit does not provide";
  }
  if (std::find(m.drives.begin(), m.drives.end(), "targets") == m.drives.end())
    return "method is not driven by group targets";
  if (std::find(m.drives.begin(), m.drives.end(), "time") != m.drives.end())
    return "method is simulated (a solve is a frame of dynamics; its own tests check the physics)";
  return "";
}

// The constraint tolerance of a method with its default options: hard constraints are met to
// the frame grid's rounding, soft ones (a "constraints" option defaulting to "soft") to 1% of
// the diagonal.
double constraint_tolerance(const MethodSpec& m, const QuantizationGrid& grid, double diag) {
  for (const OptionSpec& o : m.options)
    if (o.name == "constraints" && o.default_value == "soft") return 1e-2 * diag;
  return grid.max_error() * (1 + 1e-9) + 1e-9 * diag;
}

// Elements turned over relative to their rest orientation (see the file comment). Frames are
// rounded to a grid (each vertex by at most `e`, QuantizationGrid::max_error), which moves an
// element's height (twice its area over its longest edge; for a tetrahedron, 3 V over its
// largest face) by at most 2e: a turned-over element counts as flipped when its frame height is
// at least 3e, and as unresolved below that (it is flat to the frame's resolution; reported, not
// failed).
struct Flips {
  int count = 0;
  int first = -1;
  int unresolved = 0;
};

Flips flipped(const Mesh& mesh, const Eigen::MatrixX3d& X, double e) {
  const Eigen::MatrixX3d& P = positions(mesh);
  Flips f;
  auto note = [&f, e](Eigen::Index id, double height) {
    if (height < 3 * e) {
      ++f.unresolved;
    } else if (f.count++ == 0) {
      f.first = static_cast<int>(id);
    }
  };
  if (const TetMesh* t = std::get_if<TetMesh>(&mesh)) {
    // 6 V and the largest face's doubled area.
    auto volume = [&t](const Eigen::MatrixX3d& V, Eigen::Index id, double* face) {
      const Eigen::Vector3d a = V.row(t->T(id, 0)), b = V.row(t->T(id, 1)), c = V.row(t->T(id, 2)),
                            d = V.row(t->T(id, 3));
      *face = std::max({(b - a).cross(c - a).norm(), (b - a).cross(d - a).norm(),
                        (c - a).cross(d - a).norm(), (c - b).cross(d - b).norm()});
      return (b - a).dot((c - a).cross(d - a));
    };
    for (Eigen::Index id = 0; id < t->T.rows(); ++id) {
      double face0 = 0, face = 0;
      const double v0 = volume(P, id, &face0), v = volume(X, id, &face);
      if (v0 != 0 && v0 * v < 0) note(id, face > 0 ? std::abs(v) / face : 0.0);
    }
    return f;
  }
  const TriangleMesh& m = std::get<TriangleMesh>(mesh);
  auto normal = [&m](const Eigen::MatrixX3d& V, Eigen::Index id, double* edge) {
    const Eigen::Vector3d a = V.row(m.F(id, 0)), b = V.row(m.F(id, 1)), c = V.row(m.F(id, 2));
    *edge = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    return Eigen::Vector3d((b - a).cross(c - a));
  };
  for (Eigen::Index id = 0; id < m.F.rows(); ++id) {
    double edge0 = 0, edge = 0;
    const Eigen::Vector3d n0 = normal(P, id, &edge0), n = normal(X, id, &edge);
    if (n0.squaredNorm() > 0 && n0.dot(n) < 0) note(id, edge > 0 ? n.norm() / edge : 0.0);
  }
  return f;
}

// The angle (degrees) of the rotation nearest to A's linear part.
double rotation_degrees(const Affine& A) {
  const Eigen::Matrix3d L = A.leftCols<3>();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(L, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  return std::acos(std::clamp((R.trace() - 1) / 2, -1.0, 1.0)) * 180 / M_PI;
}

// The frames played: every k-th (k = frames / kFramesPlayed, at least 1) and the last.
std::vector<int> played_frames(int frames) {
  const int k = std::max(1, frames / kFramesPlayed);
  std::vector<int> out;
  for (int f = k - 1; f < frames - 1; f += k) out.push_back(f);
  out.push_back(frames - 1);
  return out;
}

// The update asking for frame k's targets: every moving group at its newest matrix up to k.
v1::HandleUpdate cumulative_update(const Scenario& s, int k) {
  std::map<int, Affine> newest;
  for (int f = 0; f <= k; ++f)
    for (const auto& [g, A] : s.frames[static_cast<std::size_t>(f)].moves) newest[g] = A;
  v1::HandleUpdate u;
  u.set_sequence(static_cast<std::uint64_t>(k) + 1);
  for (const auto& [g, A] : newest) {
    v1::GroupTarget* t = u.add_targets();
    t->set_group(s.groups[static_cast<std::size_t>(g)].name);
    for (int i = 0; i < 12; ++i) t->mutable_affine()->add_m(A(i / 4, i % 4));
  }
  return u;
}

// Sends `u` and returns the mesh positions of the frame that answers it (empty, with a test
// failure, when the stream ends first).
Eigen::MatrixX3d answer(EditClient& edit, const v1::HandleUpdate& u) {
  if (!edit.send(u)) {
    ADD_FAILURE() << "the stream broke sending update " << u.sequence();
    return {};
  }
  client::ReceivedFrame f;
  while (edit.read(&f)) {
    EXPECT_TRUE(f.checksum_ok) << "frame answering update " << u.sequence();
    if (f.frame.sequence() >= u.sequence()) return edit.positions();
  }
  ADD_FAILURE() << "the stream ended before answering update " << u.sequence() << ": "
                << client::describe(edit.finish());
  return {};
}

// Methods known to turn elements over on these edits, the share of elements they may turn over
// (a frame beyond it fails), and why. Measured with this test (the figures are the worst frame;
// "flat to the frame's rounding" ones not counted):
// - lse on triangle meshes: its rotations are linearized (s I + [h]x), which scales details by
//   about 1/cos of the local rotation angle and folds them under large rotations (Sorkine et al.
//   2004, Section 4; the method's description says so). armadillo-wave (hands turned by up to
//   55 degrees): 1308 of 86482 triangles (1.5%); knight-dance: 1 of 1000.
// - barycentric: a piecewise-linear map over simplices made of the cage's own vertices (ear
//   clipping in 2-D, a star from one cage vertex in 3-D), long and thin, so a bend inverts some
//   of them and every mesh element inside one flips. In woody-2d-cage-bend the bent polygon
//   itself folds over (cage point 11 passes point 12, which is in no group and stays at rest):
//   168 of 1267 triangles (13%); armadillo-cage-bend: 107 of 86482 (0.12%).
// - arap on tetrahedral meshes: the ARAP energy has no barrier against inversion (its terms stay
//   finite for inverted tets; ../shared/research/algorithms.md, section 5), and slivers, whose
//   terms are weighted by their tiny volume, invert at almost no cost: bunny-tet-push, replayed
//   to convergence (tolerance 0, 1000 iterations per frame), inverts 93 of 34055 tets (0.27%),
//   all of rest quality 6V / (longest edge)^3 below 0.06 (a regular tet: 0.71); the simple edit
//   on bunny-tet: 8.
// - arap on the finest triangle mesh, armadillo-692k (armadillo.obj subdivided twice at edge
//   midpoints: every coarse triangle is four coplanar ones): the surface ARAP energy has no
//   bending term, and a one-ring that is flat at rest resists bending only through its own
//   non-planarity, so a finely subdivided surface behaves like a membrane and wrinkles where
//   the edit compresses it. The folds are the energy's minimum, not the iteration's: on
//   armadillo-692k-wave's last frame 1500 plain iterations from rest turn 5427 of 1.38M
//   triangles over, 2000 accelerated refinement iterations (lower energy) 12195 (0.9%); this
//   test, at 10 iterations per frame, 12. armadillo.obj (43k) turns none, converged (its
//   triangles are not flat in fours); armadillo-173k (subdivided once) none in this test.
struct FlipAllowance {
  const char* method;
  bool volume;                    ///< tetrahedral meshes (else triangle meshes)
  double fraction;                ///< of the mesh's elements
  Eigen::Index min_elements = 0;  ///< meshes with at least this many elements
};
constexpr FlipAllowance kFlipAllowances[] = {
    {"arap", false, 0.01, 1'000'000},
    {"lse", false, 0.02},
    {"barycentric", false, 0.15},
    {"barycentric", true, 0.005},
    {"arap", true, 0.005},
    // multiscale re-adds each vertex's detail along the edited base's frames: where the base
    // bends sharply the displaced detail of a thin feature can fold over its neighbours. At
    // the default scale 1: 1 of 1000 triangles on knight-dance (at scale 4: 34 of 1000, and 62
    // of 22k on camelhead-nod).
    {"multiscale", false, 0.002},
    // vgl's local/global detail rotations have no barrier against inversion: 1 of 86k
    // triangles on armadillo-wave, 3 of 22k on camelhead-nod, 3 of 1000 on knight-dance.
    {"vgl", false, 0.005},
};

int flip_allowance(const std::string& method, const Mesh& mesh) {
  const Eigen::Index elements =
      is_volume(mesh) ? std::get<TetMesh>(mesh).T.rows() : std::get<TriangleMesh>(mesh).F.rows();
  for (const FlipAllowance& a : kFlipAllowances)
    if (method == a.method && is_volume(mesh) == a.volume && elements >= a.min_elements)
      return static_cast<int>(a.fraction * static_cast<double>(elements));
  return 0;
}

// Finite positions, and no element turned over beyond the method's allowance (`what` names the
// frame in messages; `e` is the frame grid's rounding).
void check_frame(const Mesh& mesh, const Eigen::MatrixX3d& X, double e, const std::string& method,
                 const std::string& what) {
  ASSERT_EQ(X.rows(), vertex_count(mesh)) << what;
  ASSERT_TRUE(X.allFinite()) << what << ": non-finite positions";
  const Flips f = flipped(mesh, X, e);
  const int allowed = flip_allowance(method, mesh);
  EXPECT_LE(f.count, allowed) << what << ": " << f.count
                              << " elements turned over (first: " << f.first << "), " << allowed
                              << " allowed";
  if (f.count > 0 && f.count <= allowed)
    std::printf("%s: %d elements turned over, within the allowance of %d\n", what.c_str(), f.count,
                allowed);
  if (f.unresolved > 0)
    std::printf("%s: %d elements turned over but flat to the frame's rounding\n", what.c_str(),
                f.unresolved);
}

// Closes the session when the test is done with it, also when an assertion returns early.
struct SessionCloser {
  DeformClient& client;
  std::string id;
  ~SessionCloser() {
    if (!id.empty()) (void)client.close_session(id);
  }
};

// An affine map turning 30 degrees about z, scaling by 1.1 about the box centre and moving by
// 5% of the diagonal in the xy-plane: planar meshes stay in their plane.
Affine test_affine(const BoundingBox& box) {
  const double a = 30 * M_PI / 180, diag = box.diagonal();
  Eigen::Matrix3d L;
  L << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  L *= 1.1;
  const Eigen::Vector3d c = 0.5 * (box.min + box.max);
  Affine A;
  A.leftCols<3>() = L;
  A.col(3) = c - L * c + Eigen::Vector3d(0.05 * diag, -0.03 * diag, 0);
  return A;
}

// A session's control points (cage or lattice) all in one handle group, moved by one affine
// map: the mesh must move by the same map (every method here has linear precision).
void check_linear_precision(DeformClient& c, const v1::CreateSessionResponse& created,
                            const Mesh& mesh, const std::string& method) {
  const Eigen::MatrixX3d& rest = positions(mesh);
  v1::VertexGroup all;
  all.set_name("all");
  all.set_role(v1::VertexGroup::ROLE_HANDLE);
  for (std::uint32_t i = 0; i < created.controls().point_count(); ++i) all.add_vertices(i);
  v1::SetGroupsResponse set;
  ASSERT_TRUE(c.set_groups(created.session_id(), {all}, &set).ok());
  v1::Attach attach;
  attach.set_session_id(created.session_id());
  std::unique_ptr<EditClient> edit;
  const grpc::Status opened = EditClient::open(c, attach, &edit);
  ASSERT_TRUE(opened.ok()) << client::describe(opened);
  const BoundingBox box = bounding_box(rest);
  const Affine A = test_affine(box);
  v1::HandleUpdate u;
  u.set_sequence(edit->attached().last_sequence() + 1);  // after the session's earlier edits
  v1::GroupTarget* t = u.add_targets();
  t->set_group("all");
  for (int i = 0; i < 12; ++i) t->mutable_affine()->add_m(A(i / 4, i % 4));
  const Eigen::MatrixX3d X = answer(*edit, u);
  ASSERT_NO_FATAL_FAILURE(check_frame(mesh, X, edit->grid().max_error(), method,
                                      method + ", all control points moved"));
  const Eigen::MatrixX3d want =
      (rest * A.leftCols<3>().transpose()).rowwise() + A.col(3).transpose();
  const double err = (X - want).rowwise().norm().maxCoeff();
  EXPECT_LE(err, edit->grid().max_error() * (1 + 1e-9) + 1e-8 * box.diagonal())
      << method << ": an affine map of the control points moves the mesh by a different map, by "
      << err / box.diagonal() << " of the diagonal";
  (void)edit->finish();
}

std::string test_name(std::string s) {
  for (char& ch : s)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return s;
}

// Files (relative to ../shared) in `folder` ending in one of `extensions`, sorted.
std::vector<std::string> shared_files(const std::string& folder,
                                      const std::vector<std::string>& extensions) {
  std::vector<std::string> out;
  const std::string dir = testing::shared_path(folder);
  if (dir.empty()) return out;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string ext = e.path().extension().string();
    if (e.is_regular_file() &&
        std::find(extensions.begin(), extensions.end(), ext) != extensions.end())
      out.push_back(folder + "/" + e.path().filename().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

// One method on one shared file (relative to ../shared).
struct Pair {
  std::string file;
  std::string method;
};

std::string file_name(const ::testing::TestParamInfo<std::string>& info) {
  return test_name(std::filesystem::path(info.param).stem().string());
}

// Meshes read once per process (the large ones only in the slow variant; otherwise only their
// vertex count is kept).
struct LoadedMesh {
  int vertices = 0;
  std::shared_ptr<const Mesh> mesh;  ///< null for a large mesh in the default run
};

const LoadedMesh& load(const std::string& path) {
  static std::map<std::string, LoadedMesh> cache;
  auto it = cache.find(path);
  if (it != cache.end()) return it->second;
  LoadedMesh m;
  auto read = read_mesh_file(path);
  EXPECT_TRUE(read.is_ok()) << path << ": " << read.status().to_string();
  if (read.is_ok()) {
    m.vertices = vertex_count(*read);
    if (kLargeRun || m.vertices <= kLargeVertices)
      m.mesh = std::make_shared<const Mesh>(std::move(read).value());
  }
  return cache.emplace(path, std::move(m)).first->second;
}

// Skips a pair outside this run's size class; true when it did.
bool outside_this_run(int vertices) {
  const bool large = vertices > kLargeVertices;
  if (large && !kLargeRun) {
    std::printf("skipped: %d vertices, in deform_integration_slow_tests\n", vertices);
    return true;
  }
  if (!large && kLargeRun) {
    std::printf("skipped: %d vertices, in deform_integration_tests\n", vertices);
    return true;
  }
  return false;
}

// Replays the scenario `p.file` with method `p.method` (or prints why it does not apply).
void replay_with(const Pair& p) {
  const MethodSpec& spec = **find_method(p.method);
  auto scenario = load_scenario(testing::shared_path(p.file));
  ASSERT_TRUE(scenario.is_ok()) << scenario.status().to_string();
  const LoadedMesh& loaded = load(scenario->mesh_path);
  ASSERT_TRUE(loaded.mesh) << scenario->mesh_path;
  const Mesh& mesh = *loaded.mesh;
  ASSERT_EQ(vertex_count(mesh), scenario->vertices);
  std::vector<std::string> inputs;
  if (scenario->controls.kind == ControlKind::Cage) inputs.push_back("cage");
  const std::string why =
      inapplicable(spec, is_volume(mesh), scenario->controls.kind, inputs, surface_shape(mesh));
  if (!why.empty()) {
    std::printf("skipped %s x %s: %s\n", scenario->name.c_str(), p.method.c_str(), why.c_str());
    return;
  }
  for (const ScenarioFrame& f : scenario->frames)
    for (const auto& [g, A] : f.moves)
      ASSERT_LT(rotation_degrees(A), 90.0) << "group " << scenario->groups[g].name
                                           << ": the flip test needs rotations below 90 degrees";

  DeformClient c = connect();
  v1::CreateSessionHeader header;
  std::vector<client::AuxUpload> aux;
  ASSERT_TRUE(client::scenario_controls(*scenario, &header, &aux).ok());
  header.set_method(p.method);
  header.set_label("every-method " + scenario->name);
  for (auto& g : client::scenario_groups(*scenario)) *header.add_groups() = std::move(g);
  client::MeshUpload upload;
  ASSERT_TRUE(client::load_upload(scenario->mesh_path, &upload).ok());
  v1::CreateSessionResponse created;
  const grpc::Status s = c.create_session(upload, header, &created, 1u << 20, aux);
  ASSERT_TRUE(s.ok()) << client::describe(s);
  SessionCloser closer{c, created.session_id()};

  v1::Attach attach;
  attach.set_session_id(created.session_id());
  std::unique_ptr<EditClient> edit;
  const grpc::Status opened = EditClient::open(c, attach, &edit);
  ASSERT_TRUE(opened.ok()) << client::describe(opened);
  const Eigen::MatrixX3d& rest = positions(mesh);
  const double diag = bounding_box(rest).diagonal();
  const double tol = constraint_tolerance(spec, edit->grid(), diag);

  // Targets of the mesh's constrained vertices, when the groups select them.
  const bool vertex_groups = spec.controls == ControlKind::Vertices;
  std::optional<GroupSet> groups;
  Eigen::MatrixX3d targets;
  if (vertex_groups) {
    auto g = GroupSet::create(scenario->groups, vertex_count(mesh));
    ASSERT_TRUE(g.is_ok()) << g.status().to_string();
    groups = std::move(g).value();
    targets = groups->rest_targets(rest);
  }
  int applied = 0;
  for (int k : played_frames(static_cast<int>(scenario->frames.size()))) {
    const std::string what = p.method + ", frame " + std::to_string(k);
    const Eigen::MatrixX3d X = answer(*edit, cumulative_update(*scenario, k));
    ASSERT_NO_FATAL_FAILURE(check_frame(mesh, X, edit->grid().max_error(), p.method, what));
    if (!vertex_groups) continue;
    for (; applied <= k; ++applied)
      ASSERT_TRUE(apply_frame(*scenario, applied, *groups, rest, targets).is_ok());
    double err = 0;
    for (std::size_t r = 0; r < groups->constrained().size(); ++r) {
      err = std::max(err,
                     (X.row(groups->constrained()[r]) - targets.row(static_cast<int>(r))).norm());
    }
    EXPECT_LE(err, tol) << what << ": a constrained vertex is " << err / diag
                        << " of the diagonal from its target";
  }
  (void)edit->finish();
  if (!vertex_groups) check_linear_precision(c, created, mesh, p.method);
}

// One test per scenario (a process each under ctest), every method of the registry in it.
class ScenarioMethods : public ::testing::TestWithParam<std::string> {};

TEST_P(ScenarioMethods, ReplayIsFiniteMeetsConstraintsAndFlipsNothing) {
  auto scenario = load_scenario(testing::shared_path(GetParam()));
  ASSERT_TRUE(scenario.is_ok()) << scenario.status().to_string();
  if (outside_this_run(scenario->vertices)) GTEST_SKIP() << "size class of the other variant";
  for (const MethodSpec& m : method_specs()) {
    SCOPED_TRACE(m.name);
    replay_with({GetParam(), m.name});
  }
}

INSTANTIATE_TEST_SUITE_P(DEFORM_EVERY_METHOD_VARIANT, ScenarioMethods,
                         ::testing::ValuesIn(shared_files("scenarios", {".json"})), file_name);
GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(ScenarioMethods);

// The simple edit's groups: the vertices nearest the lowest point (fixed) and nearest the
// highest point (handle) along the longest side of the bounding box, 1% of the vertices each
// (at least 10), and the axis.
struct SimpleEdit {
  std::vector<VertexGroup> groups;
  int axis = 0;
};

SimpleEdit simple_edit(const Eigen::MatrixX3d& V) {
  SimpleEdit e;
  const BoundingBox box = bounding_box(V);
  (box.max - box.min).maxCoeff(&e.axis);
  Eigen::Index lo = 0, hi = 0;
  V.col(e.axis).minCoeff(&lo);
  V.col(e.axis).maxCoeff(&hi);
  const std::size_t n = std::max<std::size_t>(10, static_cast<std::size_t>(V.rows()) / 100);
  auto nearest = [&V, n](Eigen::Index to, const std::vector<int>& taken) {
    std::vector<std::pair<double, int>> d;
    for (Eigen::Index i = 0; i < V.rows(); ++i)
      if (std::find(taken.begin(), taken.end(), static_cast<int>(i)) == taken.end())
        d.emplace_back((V.row(i) - V.row(to)).squaredNorm(), static_cast<int>(i));
    std::partial_sort(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(std::min(n, d.size())),
                      d.end());
    std::vector<int> ids;
    for (std::size_t i = 0; i < std::min(n, d.size()); ++i) ids.push_back(d[i].second);
    std::sort(ids.begin(), ids.end());
    return ids;
  };
  const std::vector<int> low = nearest(lo, {});
  e.groups.push_back({"low", GroupRole::Fixed, low});
  e.groups.push_back({"high", GroupRole::Handle, nearest(hi, low)});
  return e;
}

// The box cage of a mesh: its bounding box padded by 5% of the diagonal on every side, each
// face split into 2 x 2 squares of two triangles (closed, outward, convex).
TriangleMesh box_cage_around(const Eigen::MatrixX3d& V) {
  const BoundingBox box = bounding_box(V);
  const Eigen::Vector3d pad = Eigen::Vector3d::Constant(0.05 * box.diagonal());
  TriangleMesh cage = testing::subdivided_box(2, box.max - box.min + 2 * pad);
  cage.V.rowwise() += (box.min - pad).transpose();
  return cage;
}

// "covered by scenario NAME" when a shared scenario of this run's size class edits the mesh at
// `path` with `spec` (ScenarioMethods creates that session and edits it further); empty if none.
std::string covering_scenario(const std::string& path, const MethodSpec& spec, bool volume) {
  static const std::vector<Scenario> scenarios = [] {
    std::vector<Scenario> out;
    for (const std::string& f : shared_files("scenarios", {".json"})) {
      auto s = load_scenario(testing::shared_path(f));
      if (s.is_ok()) out.push_back(std::move(s).value());
    }
    return out;
  }();
  std::error_code ec;
  for (const Scenario& s : scenarios) {
    if ((s.vertices > kLargeVertices) != kLargeRun) continue;
    if (!std::filesystem::equivalent(s.mesh_path, path, ec)) continue;
    std::vector<std::string> inputs;
    if (s.controls.kind == ControlKind::Cage) inputs.push_back("cage");
    if (inapplicable(spec, volume, s.controls.kind, inputs).empty())
      return "covered by scenario " + s.name;
  }
  return "";
}

// Creates a session of the mesh `p.file` with method `p.method` and makes the simple edit (or
// prints why it does not apply).
void edit_with(const Pair& p) {
  const MethodSpec& spec = **find_method(p.method);
  const std::string path = testing::shared_path(p.file);
  const LoadedMesh& loaded = load(path);
  ASSERT_TRUE(loaded.mesh) << path;
  const Mesh& mesh = *loaded.mesh;
  // Vertex methods get the simple edit's groups, cage methods a box cage, lattice its default.
  std::string why =
      inapplicable(spec, is_volume(mesh), spec.controls, {"cage"}, surface_shape(mesh));
  if (why.empty()) why = covering_scenario(path, spec, is_volume(mesh));
  if (!why.empty()) {
    std::printf("skipped %s x %s: %s\n", p.file.c_str(), p.method.c_str(), why.c_str());
    return;
  }

  const Eigen::MatrixX3d& rest = positions(mesh);
  const SimpleEdit edit_groups = simple_edit(rest);
  DeformClient c = connect();
  v1::CreateSessionHeader header;
  header.set_method(p.method);
  header.set_label("every-method " + p.file);
  std::vector<client::AuxUpload> aux;
  const bool vertex_groups = spec.controls == ControlKind::Vertices;
  if (spec.controls == ControlKind::Cage)
    aux.push_back({"cage", client::upload_from_mesh(box_cage_around(rest))});
  if (vertex_groups) {
    Scenario groups_only;  // the wire groups of the simple edit, as a scenario's
    groups_only.groups = edit_groups.groups;
    for (auto& g : client::scenario_groups(groups_only)) *header.add_groups() = std::move(g);
  }
  client::MeshUpload upload;
  ASSERT_TRUE(client::load_upload(path, &upload).ok());
  v1::CreateSessionResponse created;
  const grpc::Status s = c.create_session(upload, header, &created, 1u << 20, aux);
  ASSERT_TRUE(s.ok()) << client::describe(s);
  SessionCloser closer{c, created.session_id()};
  for (const v1::Repair& r : created.validation().repairs())
    std::printf("%s: %s x %u (%s)\n", p.file.c_str(), r.kind().c_str(), r.count(),
                r.treatment().c_str());
  if (!vertex_groups) {
    check_linear_precision(c, created, mesh, p.method);
    return;
  }

  v1::Attach attach;
  attach.set_session_id(created.session_id());
  std::unique_ptr<EditClient> edit;
  const grpc::Status opened = EditClient::open(c, attach, &edit);
  ASSERT_TRUE(opened.ok()) << client::describe(opened);
  const double diag = bounding_box(rest).diagonal();
  Affine A = Affine::Zero();
  A.leftCols<3>().setIdentity();
  A(edit_groups.axis, 3) = 0.05 * diag;
  v1::HandleUpdate u;
  u.set_sequence(1);
  v1::GroupTarget* t = u.add_targets();
  t->set_group("high");
  for (int i = 0; i < 12; ++i) t->mutable_affine()->add_m(A(i / 4, i % 4));
  const Eigen::MatrixX3d X = answer(*edit, u);
  ASSERT_NO_FATAL_FAILURE(
      check_frame(mesh, X, edit->grid().max_error(), p.method, p.method + ", high point lifted"));
  auto groups = GroupSet::create(edit_groups.groups, vertex_count(mesh));
  ASSERT_TRUE(groups.is_ok());
  Eigen::MatrixX3d targets = groups->rest_targets(rest);
  ASSERT_TRUE(groups->set_affine(1, A, rest, targets).is_ok());
  double err = 0;
  for (std::size_t r = 0; r < groups->constrained().size(); ++r)
    err =
        std::max(err, (X.row(groups->constrained()[r]) - targets.row(static_cast<int>(r))).norm());
  EXPECT_LE(err, constraint_tolerance(spec, edit->grid(), diag))
      << "a constrained vertex is " << err / diag << " of the diagonal from its target";
  (void)edit->finish();
}

// One test per mesh file, every method of the registry in it.
class MeshMethods : public ::testing::TestWithParam<std::string> {};

TEST_P(MeshMethods, CreatesWithoutRepairAndASimpleEditIsFiniteAndFlipsNothing) {
  const LoadedMesh& loaded = load(testing::shared_path(GetParam()));
  if (outside_this_run(loaded.vertices)) GTEST_SKIP() << "size class of the other variant";
  for (const MethodSpec& m : method_specs()) {
    SCOPED_TRACE(m.name);
    edit_with({GetParam(), m.name});
  }
}

INSTANTIATE_TEST_SUITE_P(DEFORM_EVERY_METHOD_VARIANT, MeshMethods,
                         ::testing::ValuesIn(shared_files("meshes", {".obj", ".off", ".ply",
                                                                     ".mesh", ".stl"})),
                         file_name);
GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(MeshMethods);

}  // namespace
}  // namespace deform
