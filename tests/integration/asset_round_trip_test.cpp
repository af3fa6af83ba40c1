// End to end: polygon meshes and an OBJ's attributes survive a round trip through a real
// deformd. A quad grid and a tri/quad/pentagon prism are written as files (OBJ with texture
// coordinates, normals, groups, materials and smoothing groups; OFF; PLY), edited through
// `deformctl replay --out` and `deformctl deform --out`, and come back with their own polygons
// in their order, the solver's positions (against an in-process solve), handles at their
// targets, every OBJ line but v and vn byte-identical and vn the deformed polygons' normals.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "client/scenario.h"
#include "core/io/asset_test_util.h"
#include "deform/methods.h"
#include "io/asset.h"
#include "io/mesh_io.h"
#include "support/process.h"
#include "support/temp_dir.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using testing::PolygonMesh;

void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
  ASSERT_TRUE(f.good()) << path;
}

/// A scenario over `mesh_path`: `fixed` held, `handle` moved by `frames` (row-major 3x4 each).
std::string scenario_json(const std::string& mesh_path, int vertices, const std::vector<int>& fixed,
                          const std::vector<int>& handle,
                          const std::vector<std::array<double, 12>>& frames) {
  nlohmann::json j;
  j["name"] = "asset-round-trip";
  j["mesh"] = mesh_path;
  j["vertices"] = vertices;
  j["groups"] = nlohmann::json::array();
  if (!fixed.empty())
    j["groups"].push_back({{"name", "base"}, {"motion", "fixed"}, {"vertices", fixed}});
  j["groups"].push_back({{"name", "tip"}, {"motion", "moving"}, {"vertices", handle}});
  j["frames"] = nlohmann::json::array();
  for (const auto& m : frames) j["frames"].push_back({{"tip", m}});
  return j.dump();
}

/// [R | t] row-major.
std::array<double, 12> affine(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  std::array<double, 12> a{};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) a[4 * r + c] = R(r, c);
    a[4 * r + 3] = t[r];
  }
  return a;
}

/// The scenario's last frame solved in this process with core/ alone (a one-shot method:
/// the last frame's targets decide the result).
Eigen::MatrixX3d solve_in_process(const Scenario& s, const std::string& method) {
  auto mesh = load_scenario_mesh(s);
  EXPECT_TRUE(mesh.is_ok()) << mesh.status().to_string();
  const MethodSpec* spec = *find_method(method);
  MethodOptions options;
  for (const auto& o : spec->options) options[o.name] = o.default_value;
  auto model = prepare_model(method, *mesh, options);
  EXPECT_TRUE(model.is_ok()) << model.status().to_string();
  auto groups = GroupSet::create(s.groups, vertex_count(*mesh));
  EXPECT_TRUE(groups.is_ok()) << groups.status().to_string();
  auto deformer = (*model)->factorize(groups->constrained());
  EXPECT_TRUE(deformer.is_ok()) << deformer.status().to_string();
  const Eigen::MatrixX3d& rest = positions(*mesh);
  Eigen::MatrixX3d targets = groups->rest_targets(rest);
  for (int k = 0; k < static_cast<int>(s.frames.size()); ++k)
    EXPECT_TRUE(apply_frame(s, k, *groups, rest, targets).is_ok());
  Eigen::MatrixX3d X = rest;
  auto state = (*deformer)->make_state();
  auto r = (*deformer)->solve(targets, X, SolveOptions{}, *state);
  EXPECT_TRUE(r.is_ok()) << r.status().to_string();
  return X;
}

/// Checks an OBJ written for `source`: the same line count, every line but v and vn equal, and
/// vn (the i-th naming vertex i, as in obj_asset_text) unit and equal to the area-weighted
/// normals of the polygons at the written positions (testing::vertex_normals: Newell's formula).
void expect_obj_asset(const std::string& source, const std::string& written, const PolygonList& P) {
  const auto before = testing::split_lines(source);
  const auto after = testing::split_lines(written);
  ASSERT_EQ(before.size(), after.size());
  auto back = read_mesh(written, MeshFormat::Obj);
  ASSERT_TRUE(back.is_ok()) << back.status().to_string();
  const Eigen::MatrixX3d expected = testing::vertex_normals(positions(*back), P);
  Eigen::Index vn = 0;
  for (std::size_t i = 0; i < before.size(); ++i) {
    const std::string_view kw = testing::keyword(before[i]);
    ASSERT_EQ(testing::keyword(after[i]), kw) << "line " << i + 1;
    if (kw == "v") continue;  // positions: checked by the callers against the solver
    if (kw != "vn") {
      EXPECT_EQ(after[i], before[i]) << "line " << i + 1;
      continue;
    }
    const std::vector<double> n = testing::numbers(after[i]);
    ASSERT_EQ(n.size(), 3u);
    const Eigen::Vector3d got(n[0], n[1], n[2]);
    EXPECT_NEAR(got.norm(), 1.0, 1e-12) << "vn " << vn;
    EXPECT_LT((got - expected.row(vn).transpose()).norm(), 1e-9) << "vn " << vn;
    ++vn;
  }
  // The test files have one vn per v, or (spot) none.
  if (vn > 0) {
    EXPECT_EQ(vn, expected.rows());
  }
}

int run_deformctl(const testing::Deformd& d, std::vector<std::string> args, std::string* out) {
  args.insert(args.begin(), {testing::binary_path("deformctl"), "--server", d.address()});
  return testing::run_command(args, out);
}

TEST(AssetRoundTrip, QuadGridObjKeepsItsLinesThroughReplayAndDeform) {
  testing::TempDir dir("asset-e2e");
  const int nx = 12, ny = 4;
  const PolygonMesh grid = testing::quad_grid(nx, ny);
  const std::string mesh_path = dir.path() + "/grid.obj";
  const std::string source = testing::obj_asset_text(grid);
  write_text(mesh_path, source);
  std::vector<int> fixed, handle;
  for (int j = 0; j <= ny; ++j) {
    fixed.push_back((nx + 1) * j);
    handle.push_back(nx + (nx + 1) * j);
  }
  // The far edge lifts and turns about y, over 5 frames.
  std::vector<std::array<double, 12>> frames;
  for (int k = 1; k <= 5; ++k) {
    const double a = 0.08 * k;
    const Eigen::Matrix3d R = Eigen::AngleAxisd(-a, Eigen::Vector3d::UnitY()).toRotationMatrix();
    frames.push_back(affine(R, Eigen::Vector3d(0, 0, 0.6 * k)));
  }
  const std::string scenario_path = dir.path() + "/grid.json";
  write_text(scenario_path,
             scenario_json(mesh_path, static_cast<int>(grid.V.rows()), fixed, handle, frames));
  auto scenario = load_scenario(scenario_path);
  ASSERT_TRUE(scenario.is_ok()) << scenario.status().to_string();
  const Eigen::MatrixX3d expected = solve_in_process(*scenario, "laplacian");
  // Rest positions as the file spells them (9 digits), which is what every solve starts from.
  auto file = read_mesh_file(mesh_path);
  ASSERT_TRUE(file.is_ok());
  const Eigen::MatrixX3d rest = positions(*file);
  auto targets = final_control_positions(*scenario, rest);
  ASSERT_TRUE(targets.is_ok());
  const double diag = bounding_box(rest).diagonal();

  testing::Deformd deformd;
  std::string output;
  const std::string replayed = dir.path() + "/replayed.obj", one_shot = dir.path() + "/once.obj";
  ASSERT_EQ(
      run_deformctl(deformd, {"replay", scenario_path, "--method", "laplacian", "--out", replayed},
                    &output),
      0)
      << output;
  ASSERT_EQ(
      run_deformctl(deformd, {"deform", scenario_path, "--method", "laplacian", "--out", one_shot},
                    &output),
      0)
      << output;

  // Streamed frames are on the session's grid (2^-14 of the diagonal); Deform answers doubles.
  const struct {
    const std::string* path;
    double tolerance;
  } outs[] = {{&replayed, std::ldexp(diag, -13)}, {&one_shot, 1e-9 * diag}};
  for (const auto& o : outs) {
    const std::string written = testing::read_file(*o.path);
    expect_obj_asset(source, written, grid.P);
    auto back = read_mesh_asset(written, MeshFormat::Obj);
    ASSERT_TRUE(back.is_ok()) << back.status().to_string();
    EXPECT_EQ(back->polygons.offsets, grid.P.offsets) << *o.path;
    EXPECT_EQ(back->polygons.ids, grid.P.ids) << *o.path;
    const Eigen::MatrixX3d& X = positions(back->mesh);
    EXPECT_LT((X - expected).cwiseAbs().maxCoeff(), o.tolerance) << *o.path;
    for (int v : fixed) EXPECT_LT((X.row(v) - rest.row(v)).norm(), o.tolerance) << v;
    for (int v : handle) EXPECT_LT((X.row(v) - targets->row(v)).norm(), o.tolerance) << v;
    // It did move: the far edge is well away from rest.
    EXPECT_GT((X.row(nx) - rest.row(nx)).norm(), 0.1 * diag);
  }
}

TEST(AssetRoundTrip, MixedPolygonsComeBackInTheirFormatAndOrder) {
  testing::TempDir dir("asset-e2e-mixed");
  const PolygonMesh prism = testing::mixed_prism();
  const int n = static_cast<int>(prism.V.rows());
  // Four of the top ring turn and rise, the fifth (10) is solved for; the bottom ring is held;
  // vertex 5 is in no face (held at rest by the service) and must come back where it was, as
  // the 6th vertex.
  const std::vector<int> fixed = {0, 1, 2, 3, 4}, handle = {6, 7, 8, 9};
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const std::vector<std::array<double, 12>> frames = {affine(R, Eigen::Vector3d(0.1, 0, 0.4))};
  testing::Deformd deformd;
  const struct {
    const char* ext;
    std::string (*text)(const PolygonMesh&);
  } formats[] = {{"off", testing::off_text}, {"ply", testing::ply_text}};
  for (const auto& f : formats) {
    const std::string mesh_path = dir.path() + "/prism." + f.ext;
    write_text(mesh_path, f.text(prism));
    const std::string scenario_path = dir.path() + "/prism-" + f.ext + ".json";
    write_text(scenario_path, scenario_json(mesh_path, n, fixed, handle, frames));
    auto scenario = load_scenario(scenario_path);
    ASSERT_TRUE(scenario.is_ok());
    auto targets = final_control_positions(*scenario, prism.V);
    ASSERT_TRUE(targets.is_ok());
    const std::string replayed = dir.path() + "/out." + f.ext;
    const std::string as_obj = dir.path() + "/out-" + f.ext + ".obj";
    std::string output;
    for (const std::string& out : {replayed, as_obj}) {
      ASSERT_EQ(run_deformctl(deformd, {"replay", scenario_path, "--out", out}, &output), 0)
          << output;
      auto back = read_mesh_asset_file(out);
      ASSERT_TRUE(back.is_ok()) << back.status().to_string();
      EXPECT_EQ(back->polygons.offsets, prism.P.offsets) << out;
      EXPECT_EQ(back->polygons.ids, prism.P.ids) << out;
      const Eigen::MatrixX3d& X = positions(back->mesh);
      ASSERT_EQ(X.rows(), n);
      const double tol = std::ldexp(bounding_box(prism.V).diagonal(), -13);
      for (int v : handle) EXPECT_LT((X.row(v) - targets->row(v)).norm(), tol) << out;
      for (int v : fixed) EXPECT_LT((X.row(v) - prism.V.row(v)).norm(), tol) << out;
      EXPECT_LT((X.row(5) - prism.V.row(5)).norm(), tol) << out;
      EXPECT_GT((X.row(10) - prism.V.row(10)).norm(), 0.1) << out;
    }
  }
}

// A real asset: spot's texture coordinates (every corner `v/vt`) come back untouched from a
// one-shot Deform: the bottom fifth of the cow held, the top fifth lifted and turned.
TEST(AssetRoundTrip, SpotComesBackWithItsTextureCoordinates) {
  DEFORM_REQUIRE_SHARED("meshes/spot.obj");
  testing::TempDir dir("asset-e2e-spot");
  const std::string mesh_path = testing::shared_path("meshes/spot.obj");
  const std::string source = testing::read_file(mesh_path);
  auto asset = read_mesh_asset(source, MeshFormat::Obj);
  ASSERT_TRUE(asset.is_ok()) << asset.status().to_string();
  const Eigen::MatrixX3d& rest = positions(asset->mesh);
  const double lo = rest.col(1).minCoeff(), hi = rest.col(1).maxCoeff();
  std::vector<int> fixed, handle;
  for (int v = 0; v < rest.rows(); ++v) {
    if (rest(v, 1) < lo + 0.2 * (hi - lo)) fixed.push_back(v);
    if (rest(v, 1) > hi - 0.2 * (hi - lo)) handle.push_back(v);
  }
  ASSERT_FALSE(fixed.empty());
  ASSERT_FALSE(handle.empty());
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const std::string scenario_path = dir.path() + "/spot.json";
  write_text(scenario_path, scenario_json(mesh_path, static_cast<int>(rest.rows()), fixed, handle,
                                          {affine(R, Eigen::Vector3d(0, 0.2, 0))}));
  auto scenario = load_scenario(scenario_path);
  ASSERT_TRUE(scenario.is_ok()) << scenario.status().to_string();
  const Eigen::MatrixX3d expected = solve_in_process(*scenario, "laplacian");

  testing::Deformd deformd;
  const std::string out = dir.path() + "/spot-out.obj";
  std::string output;
  ASSERT_EQ(run_deformctl(deformd, {"deform", scenario_path, "--method", "laplacian", "--out", out},
                          &output),
            0)
      << output;
  const std::string written = testing::read_file(out);
  expect_obj_asset(source, written, asset->polygons);
  auto back = read_mesh(written, MeshFormat::Obj);
  ASSERT_TRUE(back.is_ok());
  const double diag = bounding_box(rest).diagonal();
  EXPECT_LT((positions(*back) - expected).cwiseAbs().maxCoeff(), 1e-9 * diag);
  EXPECT_GT((positions(*back) - rest).rowwise().norm().maxCoeff(), 0.05 * diag);
}

TEST(AssetRoundTrip, RigidMotionOfAllHandlesRotatesTheNormals) {
  testing::TempDir dir("asset-e2e-rigid");
  const PolygonMesh grid = testing::quad_grid(6, 5);
  const std::string mesh_path = dir.path() + "/grid.obj";
  const std::string source = testing::obj_asset_text(grid);
  write_text(mesh_path, source);
  // Every vertex but one interior one is a handle; the rigid motion is reproduced exactly by
  // ARAP (the free vertex converges onto it), so the normals turn by R.
  std::vector<int> handle;
  for (int v = 0; v < grid.V.rows(); ++v)
    if (v != 10) handle.push_back(v);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, 1, -0.4).normalized()).toRotationMatrix();
  const std::vector<std::array<double, 12>> frames = {affine(R, Eigen::Vector3d(2, -1, 5))};
  const std::string scenario_path = dir.path() + "/rigid.json";
  write_text(scenario_path,
             scenario_json(mesh_path, static_cast<int>(grid.V.rows()), {}, handle, frames));
  testing::Deformd deformd;
  const std::string out = dir.path() + "/rigid.obj";
  std::string output;
  ASSERT_EQ(run_deformctl(deformd,
                          {"deform", scenario_path, "--method", "arap", "--iterations", "500",
                           "--opt", "tolerance=0", "--out", out},
                          &output),
            0)
      << output;
  const std::string written = testing::read_file(out);
  expect_obj_asset(source, written, grid.P);
  auto rest = read_mesh_asset(source, MeshFormat::Obj);
  ASSERT_TRUE(rest.is_ok());
  const Eigen::MatrixX3d N0 = mesh_asset_normals(*rest, positions(rest->mesh));
  Eigen::Index vn = 0;
  for (std::string_view line : testing::split_lines(written)) {
    if (testing::keyword(line) != "vn") continue;
    const std::vector<double> n = testing::numbers(line);
    const Eigen::Vector3d want = R * N0.row(vn).transpose();
    EXPECT_LT((Eigen::Vector3d(n[0], n[1], n[2]) - want).norm(), 1e-6) << "vn " << vn;
    ++vn;
  }
  EXPECT_EQ(vn, grid.V.rows());
}

}  // namespace
}  // namespace deform
