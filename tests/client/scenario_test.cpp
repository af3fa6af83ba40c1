// Recorded edit scenarios (client/scenario.h, ../shared/scenarios/README.md): a small scenario
// written by the test, parse errors, and every real scenario in ../shared when present.
#include "client/scenario.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "support/temp_dir.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

// A tetrahedron: 4 vertices, 4 faces.
constexpr const char* kTetObj =
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n";

// Two groups on the tetrahedron: vertex 0 fixed, vertices 3 and 1 dragged; two frames, the
// second with a comment (the README's examples carry them) and a rotation.
constexpr const char* kScenario = R"({
  "name": "tet-lift",
  "description": "lifts two corners",
  "mesh": "meshes/tet.obj",
  "vertices": 4,
  "groups": [
    {"name": "base", "motion": "fixed", "vertices": [0]},
    {"name": "tip", "motion": "moving", "vertices": [3, 1]}
  ],
  "frames": [
    {"tip": [1, 0, 0, 0.5,  0, 1, 0, 0,  0, 0, 1, 0.25]},
    // a quarter turn about z, then up
    {"tip": [0, -1, 0, 0,  1, 0, 0, 0,  0, 0, 1, 1]},
    {}
  ]
})";

// <tmp>/scenarios/<name>.json and <tmp>/meshes/tet.obj, as ../shared lays them out.
std::string write_layout(const TempDir& dir, const std::string& name, const std::string& json) {
  fs::create_directories(dir.file("scenarios"));
  fs::create_directories(dir.file("meshes"));
  std::ofstream(dir.file("meshes/tet.obj")) << kTetObj;
  const std::string path = dir.file("scenarios/" + name + ".json");
  std::ofstream(path) << json;
  return path;
}

TEST(Scenario, LoadsTheFieldsAndResolvesTheMeshAgainstTheGrandparentFolder) {
  TempDir dir("deform-scenario");
  auto s = load_scenario(write_layout(dir, "tet-lift", kScenario));
  ASSERT_TRUE(s.is_ok()) << s.status().to_string();
  EXPECT_EQ(s->name, "tet-lift");
  EXPECT_EQ(s->description, "lifts two corners");
  EXPECT_EQ(fs::path(s->mesh_path), fs::path(dir.file("meshes/tet.obj")).lexically_normal());
  EXPECT_EQ(s->vertices, 4);
  ASSERT_EQ(s->groups.size(), 2u);
  EXPECT_EQ(s->groups[0].name, "base");
  EXPECT_EQ(s->groups[0].role, GroupRole::Fixed);
  EXPECT_EQ(s->groups[0].vertices, std::vector<int>{0});
  EXPECT_EQ(s->groups[1].role, GroupRole::Handle);
  EXPECT_EQ(s->groups[1].vertices, (std::vector<int>{3, 1}));  // the file's order
  ASSERT_EQ(s->frames.size(), 3u);
  ASSERT_EQ(s->frames[0].moves.size(), 1u);
  EXPECT_EQ(s->frames[0].moves[0].first, 1);
  EXPECT_EQ(s->frames[0].moves[0].second(0, 3), 0.5);  // row-major: entry 3 is t0
  EXPECT_EQ(s->frames[0].moves[0].second(2, 3), 0.25);
  EXPECT_EQ(s->frames[1].moves[0].second(0, 1), -1);
  EXPECT_TRUE(s->frames[2].moves.empty());

  auto mesh = load_scenario_mesh(*s);
  ASSERT_TRUE(mesh.is_ok()) << mesh.status().to_string();
  EXPECT_EQ(vertex_count(*mesh), 4);
}

TEST(Scenario, AnAbsoluteMeshPathIsKept) {
  TempDir dir("deform-scenario");
  std::string json = kScenario;
  const std::string abs = dir.file("meshes/tet.obj");
  json.replace(json.find("meshes/tet.obj"), std::string("meshes/tet.obj").size(), abs);
  auto s = parse_scenario(json, "/somewhere/else");
  ASSERT_TRUE(s.is_ok()) << s.status().to_string();
  EXPECT_EQ(s->mesh_path, abs);
  auto rel = parse_scenario(kScenario, "/somewhere/else");
  ASSERT_TRUE(rel.is_ok());
  EXPECT_EQ(rel->mesh_path, "/somewhere/else/meshes/tet.obj");
}

TEST(Scenario, FramesMoveTheRestPositionsAndLaterFramesReplaceEarlierOnes) {
  TempDir dir("deform-scenario");
  auto s = load_scenario(write_layout(dir, "tet-lift", kScenario));
  ASSERT_TRUE(s.is_ok()) << s.status().to_string();
  auto mesh = load_scenario_mesh(*s);
  ASSERT_TRUE(mesh.is_ok()) << mesh.status().to_string();
  const Eigen::MatrixX3d rest = positions(*mesh);
  auto groups = GroupSet::create(s->groups, 4);
  ASSERT_TRUE(groups.is_ok()) << groups.status().to_string();
  EXPECT_EQ(groups->constrained(), (std::vector<int>{0, 1, 3}));
  Eigen::MatrixX3d targets = groups->rest_targets(rest);
  // Targets by hand, from the JSON above: rows are vertices 0, 1, 3.
  ASSERT_TRUE(apply_frame(*s, 0, *groups, rest, targets).is_ok());
  EXPECT_EQ(targets.row(0), Eigen::RowVector3d(0, 0, 0));
  EXPECT_EQ(targets.row(1), Eigen::RowVector3d(1.5, 0, 0.25));  // vertex 1 = (1, 0, 0)
  EXPECT_EQ(targets.row(2), Eigen::RowVector3d(0.5, 0, 1.25));  // vertex 3 = (0, 0, 1)
  ASSERT_TRUE(apply_frame(*s, 1, *groups, rest, targets).is_ok());
  EXPECT_EQ(targets.row(1), Eigen::RowVector3d(0, 1, 1));  // (1,0,0) turned to (0,1,0), up 1
  EXPECT_EQ(targets.row(2), Eigen::RowVector3d(0, 0, 2));
  // A frame that moves nothing keeps the last targets.
  const Eigen::MatrixX3d before = targets;
  ASSERT_TRUE(apply_frame(*s, 2, *groups, rest, targets).is_ok());
  EXPECT_EQ(targets, before);
  EXPECT_EQ(apply_frame(*s, 3, *groups, rest, targets).code(), ErrorCode::InvalidArgument);
  EXPECT_EQ(apply_frame(*s, -1, *groups, rest, targets).code(), ErrorCode::InvalidArgument);
  // A group set without the scenario's moving group.
  auto other = GroupSet::create({s->groups[0]}, 4);
  ASSERT_TRUE(other.is_ok());
  Eigen::MatrixX3d t1 = other->rest_targets(rest);
  EXPECT_EQ(apply_frame(*s, 0, *other, rest, t1).code(), ErrorCode::NotFound);
}

TEST(Scenario, AMissingFileIsNotFoundAndErrorsNameTheFile) {
  TempDir dir("deform-scenario");
  EXPECT_EQ(load_scenario(dir.file("scenarios/none.json")).status().code(), ErrorCode::NotFound);
  const std::string path = write_layout(dir, "broken", "{\"name\": 3}");
  const auto s = load_scenario(path);
  EXPECT_EQ(s.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(s.status().message().find(path), std::string::npos) << s.status().message();
}

TEST(Scenario, AVertexCountThatDiffersFromTheMeshIsRefused) {
  TempDir dir("deform-scenario");
  std::string json = kScenario;
  json.replace(json.find("\"vertices\": 4"), 13, "\"vertices\": 5");
  auto s = load_scenario(write_layout(dir, "tet-lift", json));
  ASSERT_TRUE(s.is_ok()) << s.status().to_string();
  const auto mesh = load_scenario_mesh(*s);
  EXPECT_EQ(mesh.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(mesh.status().message().find("declares 5 vertices"), std::string::npos)
      << mesh.status().message();
  // A mesh that is not there.
  fs::remove(dir.file("meshes/tet.obj"));
  EXPECT_FALSE(load_scenario_mesh(*s).is_ok());
}

struct Malformed {
  const char* what;
  std::string json;
  const char* message;  // expected in the error
};

std::string with(const std::string& from, const std::string& to) {
  std::string json = kScenario;
  const auto at = json.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return at == std::string::npos ? json : json.replace(at, from.size(), to);
}

TEST(Scenario, MalformedInputIsRefusedNamingTheField) {
  const std::vector<Malformed> cases = {
      {"not json", "{\"name\": ", "not valid JSON"},
      {"not an object", "[1, 2]", "top level must be an object"},
      {"no name", with("\"name\": \"tet-lift\",", ""), "missing field 'name'"},
      {"name a number", with("\"tet-lift\"", "7"), "field 'name' has the wrong type"},
      {"no mesh", with("\"mesh\": \"meshes/tet.obj\",", ""), "missing field 'mesh'"},
      {"groups a string", with("\"groups\": [", "\"groups\": \"none\", \"unused\": ["),
       "field 'groups' has the wrong type"},
      {"no groups", with("\"groups\"", "\"grupos\""), "missing field 'groups'"},
      {"group a string",
       with("{\"name\": \"base\", \"motion\": \"fixed\", \"vertices\": [0]}", "\"base\""),
       "groups[0] must be an object"},
      {"bad motion", with("\"motion\": \"moving\"", "\"motion\": \"dragged\""),
       "groups[1]: motion must be 'fixed' or 'moving', not 'dragged'"},
      {"no motion", with("\"motion\": \"fixed\", ", ""), "groups[0]: missing field 'motion'"},
      {"vertex a float", with("[3, 1]", "[3, 1.5]"), "groups[1]: vertex ids must be integers"},
      {"vertices a number", with("[3, 1]", "3"), "groups[1]: field 'vertices' has the wrong type"},
      {"no frames", with("\"frames\"", "\"frame\""), "missing field 'frames'"},
      {"frame an array", with("{}", "[]"), "frames[2] must be an object"},
      {"unknown group", with("{}", "{\"head\": [1,0,0,0, 0,1,0,0, 0,0,1,0]}"),
       "frames[2]: unknown group 'head'"},
      {"fixed group moved", with("{}", "{\"base\": [1,0,0,0, 0,1,0,0, 0,0,1,0]}"),
       "frames[2]: group 'base' is fixed"},
      {"11 entries", with("[1, 0, 0, 0.5,", "[0, 0, 0.5,"),
       "frames[0]: group 'tip' needs a 3x4 matrix of 12 numbers"},
      {"matrix not an array", with("{}", "{\"tip\": 1}"), "needs a 3x4 matrix"},
      {"entry a string", with("0, 0, 1, 0.25]", "0, 0, 1, \"x\"]"),
       "frames[0]: group 'tip' matrix entry 11 is not a number"},
  };
  for (const Malformed& c : cases) {
    const auto s = parse_scenario(c.json, "/base");
    EXPECT_EQ(s.status().code(), ErrorCode::InvalidArgument) << c.what;
    EXPECT_NE(s.status().message().find(c.message), std::string::npos)
        << c.what << ": " << s.status().message();
  }
}

// ../shared/scenarios: each parses, agrees with a plain JSON reading of the same file, and keeps
// the README's rules (groups disjoint, ids in range, 12 numbers a frame entry).
TEST(Scenario, EverySharedScenarioParsesAndAgreesWithTheJson) {
  DEFORM_REQUIRE_SHARED("scenarios");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(testing::shared_path("scenarios")))
    if (e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  if (files.empty()) GTEST_SKIP() << "no *.json in " << testing::shared_path("scenarios");
  RecordProperty("scenarios", static_cast<int>(files.size()));
  for (const fs::path& file : files) {
    SCOPED_TRACE(file.filename().string());
    auto s = load_scenario(file.string());
    ASSERT_TRUE(s.is_ok()) << s.status().to_string();
    const nlohmann::json doc =
        nlohmann::json::parse(testing::read_file(file.string()), nullptr, true, true);
    EXPECT_EQ(s->name, file.stem().string());
    EXPECT_EQ(s->name, doc["name"].get<std::string>());
    EXPECT_EQ(s->vertices, doc["vertices"].get<int>());
    EXPECT_EQ(
        fs::path(s->mesh_path),
        (file.parent_path().parent_path() / doc["mesh"].get<std::string>()).lexically_normal());
    EXPECT_TRUE(fs::exists(s->mesh_path)) << s->mesh_path;
    ASSERT_EQ(s->groups.size(), doc["groups"].size());
    // Controls scenarios index control points, the others mesh vertices.
    const int range = doc.contains("controls") ? doc["controls"]["points"].get<int>() : s->vertices;
    std::set<int> seen;
    std::size_t total = 0;
    for (std::size_t g = 0; g < s->groups.size(); ++g) {
      const auto& jg = doc["groups"][g];
      EXPECT_EQ(s->groups[g].name, jg["name"].get<std::string>());
      EXPECT_EQ(s->groups[g].role == GroupRole::Fixed, jg["motion"] == "fixed");
      EXPECT_EQ(s->groups[g].vertices, jg["vertices"].get<std::vector<int>>());
      for (int v : s->groups[g].vertices) {
        EXPECT_GE(v, 0);
        EXPECT_LT(v, range);
        seen.insert(v);
      }
      total += s->groups[g].vertices.size();
    }
    EXPECT_EQ(seen.size(), total) << "groups share a vertex";
    ASSERT_EQ(s->frames.size(), doc["frames"].size());
    std::size_t moves = 0, json_moves = 0;
    for (std::size_t k = 0; k < s->frames.size(); ++k) {
      moves += s->frames[k].moves.size();
      json_moves += doc["frames"][k].size();
      for (const auto& [g, A] : s->frames[k].moves) {
        const auto& m = doc["frames"][k][s->groups[static_cast<std::size_t>(g)].name];
        ASSERT_EQ(m.size(), 12u);
        for (int i = 0; i < 12; ++i)
          EXPECT_EQ(A(i / 4, i % 4), m[static_cast<std::size_t>(i)].get<double>());
      }
    }
    EXPECT_EQ(moves, json_moves);
    EXPECT_GT(moves, 0u);
    // Group sets build from the small meshes' scenarios (the checks of GroupSet::create).
    if (!doc.contains("controls")) {
      EXPECT_TRUE(GroupSet::create(s->groups, s->vertices).is_ok());
      EXPECT_EQ(s->controls.kind, ControlKind::Vertices);
      EXPECT_EQ(s->default_method(), "arap");
      continue;
    }
    // The controls as the JSON gives them; a cage's point count as its file has it.
    const auto& c = doc["controls"];
    EXPECT_EQ(s->controls.points, c["points"].get<int>());
    EXPECT_TRUE(GroupSet::create(s->groups, s->controls.points).is_ok());
    if (c["kind"] == "cage") {
      EXPECT_EQ(s->controls.kind, ControlKind::Cage);
      EXPECT_EQ(s->default_method(), "mvc");
      auto cage = load_scenario_cage(*s);
      ASSERT_TRUE(cage.is_ok()) << cage.status().to_string();
      EXPECT_EQ(cage->vertex_count(), s->controls.points);
    } else {
      EXPECT_EQ(s->controls.kind, ControlKind::Lattice);
      EXPECT_EQ(s->default_method(), "lattice");
      ASSERT_TRUE(s->controls.lattice.box.has_value());
      for (int a = 0; a < 3; ++a) {
        EXPECT_EQ(s->controls.lattice.degree[static_cast<std::size_t>(a)],
                  c["degree"][static_cast<std::size_t>(a)].get<int>());
        EXPECT_EQ((*s->controls.lattice.box)[0](a),
                  c["box_min"][static_cast<std::size_t>(a)].get<double>());
        EXPECT_EQ((*s->controls.lattice.box)[1](a),
                  c["box_max"][static_cast<std::size_t>(a)].get<double>());
      }
      const auto& d = s->controls.lattice.degree;
      EXPECT_EQ((d[0] + 1) * (d[1] + 1) * (d[2] + 1), s->controls.points);
    }
  }
}

TEST(Scenario, MalformedControlsAreRefusedNamingTheField) {
  auto with = [](const std::string& controls) {
    std::string json = kScenario;
    json.insert(json.find("\"groups\""), "\"controls\": " + controls + ",\n  ");
    return parse_scenario(json, "/base");
  };
  auto cage = with(R"({"kind": "cage", "mesh": "meshes/cage.obj", "points": 8})");
  ASSERT_TRUE(cage.is_ok()) << cage.status().to_string();
  EXPECT_EQ(cage->controls.kind, ControlKind::Cage);
  EXPECT_EQ(cage->controls.cage_path, "/base/meshes/cage.obj");
  EXPECT_EQ(cage->controls.points, 8);
  auto expect_error = [&](const std::string& controls, const std::string& needle) {
    auto s = with(controls);
    ASSERT_FALSE(s.is_ok()) << controls;
    EXPECT_EQ(s.status().code(), ErrorCode::InvalidArgument);
    EXPECT_NE(s.status().message().find(needle), std::string::npos) << s.status().message();
  };
  expect_error(R"({"kind": "sphere"})", "kind must be 'cage' or 'lattice'");
  expect_error(R"({"kind": "cage"})", "'mesh'");
  expect_error(R"({"kind": "lattice", "box_min": [0, 0, 0], "box_max": [1, 1, 1]})", "'degree'");
  expect_error(R"({"kind": "lattice", "box_min": [0, 0], "box_max": [1, 1, 1],
                  "degree": [1, 1, 1]})",
               "'box_min' needs 3 numbers");
  expect_error(R"({"kind": "lattice", "box_min": [0, 0, 0], "box_max": [1, 1, 1],
                  "degree": [1, 0.5, 1]})",
               "degree entries must be integers");
  expect_error(R"([1, 2])", "controls must be an object");
}

// The declared vertex counts against the meshes themselves (the small meshes only: the 173k and
// 692k armadillos take seconds to read).
TEST(Scenario, SharedScenarioMeshesHaveTheDeclaredVertexCount) {
  DEFORM_REQUIRE_SHARED("scenarios");
  int checked = 0;
  std::string not_read;
  for (const auto& e : fs::directory_iterator(testing::shared_path("scenarios"))) {
    if (e.path().extension() != ".json") continue;
    auto s = load_scenario(e.path().string());
    ASSERT_TRUE(s.is_ok()) << s.status().to_string();
    std::error_code ec;
    const auto size = fs::file_size(s->mesh_path, ec);
    EXPECT_FALSE(ec) << s->mesh_path << ": " << ec.message();
    if (ec || size > (3u << 20)) {
      not_read += " " + e.path().filename().string();
      continue;
    }
    auto mesh = load_scenario_mesh(*s);
    ASSERT_TRUE(mesh.is_ok()) << e.path().filename() << ": " << mesh.status().to_string();
    EXPECT_EQ(vertex_count(*mesh), s->vertices) << e.path().filename();
    ++checked;
  }
  if (checked == 0) GTEST_SKIP() << "no scenario with a mesh under 3 MiB in ../shared";
  RecordProperty("checked", checked);
  RecordProperty("not_read", not_read);
}

}  // namespace
}  // namespace deform
