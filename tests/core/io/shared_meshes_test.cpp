// The real meshes in ../shared/meshes load with their documented sizes and in file order
// (first and last vertex compared with the file's own text or bytes). Skipped when ../shared is
// absent.
#include <gtest/gtest.h>

#include <cctype>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <string>

#include "io/mesh_io.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

struct SharedMesh {
  const char* path;
  int vertices;
  int faces;  ///< triangles (surface) or tetrahedra (volume)
  bool volume;
};

// Sizes as documented in /work/shared/meshes/README.md and transfer/README.md.
const SharedMesh kShared[] = {
    {"meshes/knight.off", 502, 1000, false},
    {"meshes/max.obj", 5272, 10540, false},
    {"meshes/armadillo.obj", 43243, 86482, false},
    {"meshes/armadillo-173k.ply", 172966, 345928, false},
    {"meshes/armadillo-692k.ply", 691858, 1383712, false},
    {"meshes/bunny.obj", 35947, 69451, false},
    {"meshes/spot.obj", 2930, 5856, false},
    {"meshes/camelhead.off", 11381, 22704, false},
    {"meshes/cheburashka.off", 6669, 13334, false},
    {"meshes/fertility.off", 4494, 9000, false},
    {"meshes/3holes.off", 3596, 7200, false},
    {"meshes/fandisk.off", 7229, 14454, false},
    {"meshes/cow.off", 2762, 5520, false},
    {"meshes/homer.obj", 6002, 12000, false},
    {"meshes/woody-2d.obj", 694, 1267, false},
    {"meshes/alligator-2d.obj", 3208, 5981, false},
    {"meshes/bunny-tet.mesh", 5433, 34055, true},
    {"meshes/hand-tet.mesh", 7234, 29998, true},
    {"meshes/octopus-tet.mesh", 452, 1140, true},
    {"meshes/planexy.off", 25, 32, false},
    {"meshes/grid.off", 145, 256, false},
    {"meshes/transfer/horse_ref.obj", 8431, 16843, false},
    {"meshes/transfer/horse-01.obj", 8431, 16843, false},
    {"meshes/transfer/horse-04.obj", 8431, 16843, false},
    {"meshes/transfer/horse-07.obj", 8431, 16843, false},
    {"meshes/transfer/camel_ref.obj", 21887, 43814, false},
};

class SharedMeshTest : public ::testing::TestWithParam<SharedMesh> {};

TEST_P(SharedMeshTest, LoadsWithTheDocumentedSize) {
  const SharedMesh& s = GetParam();
  DEFORM_REQUIRE_SHARED(s.path);
  const auto r = read_mesh_file(testing::shared_path(s.path));
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  ASSERT_EQ(is_volume(*r), s.volume);
  EXPECT_EQ(vertex_count(*r), s.vertices);
  if (s.volume) {
    EXPECT_EQ(std::get<TetMesh>(*r).tet_count(), s.faces);
  } else {
    EXPECT_EQ(std::get<TriangleMesh>(*r).face_count(), s.faces);
  }
}

INSTANTIATE_TEST_SUITE_P(All, SharedMeshTest, ::testing::ValuesIn(kShared),
                         [](const ::testing::TestParamInfo<SharedMesh>& info) {
                           std::string n = info.param.path;
                           n = n.substr(n.find_last_of('/') + 1);
                           for (char& c : n)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return n;
                         });

/// The first three numbers of a text line.
Eigen::RowVector3d numbers(const std::string& line, int skip_tokens) {
  std::istringstream in(line);
  std::string tok;
  for (int i = 0; i < skip_tokens; ++i) in >> tok;
  Eigen::RowVector3d v;
  in >> v[0] >> v[1] >> v[2];
  return v;
}

/// First and last "v " lines of an OBJ text.
std::pair<Eigen::RowVector3d, Eigen::RowVector3d> obj_first_last(const std::string& text) {
  const std::size_t first = text.rfind("v ", 0) == 0 ? 0 : text.find("\nv ") + 1;
  const std::size_t last = text.rfind("\nv ") + 1;
  auto line_at = [&](std::size_t p) { return text.substr(p, text.find('\n', p) - p); };
  return {numbers(line_at(first), 1), numbers(line_at(last), 1)};
}

TEST(SharedMeshOrder, ObjFilesKeepTheirVertexOrder) {
  const std::vector<std::string> present =
      testing::present_shared({"meshes/armadillo.obj", "meshes/woody-2d.obj", "meshes/bunny.obj",
                               "meshes/transfer/horse_ref.obj", "meshes/transfer/camel_ref.obj"});
  if (present.empty()) GTEST_SKIP() << "none of the shared OBJ meshes is available";
  for (const std::string& path : present) {
    SCOPED_TRACE(path);
    const std::string text = testing::read_file(testing::shared_path(path));
    const auto r = read_mesh(text, MeshFormat::Obj);
    ASSERT_TRUE(r.is_ok()) << r.status().to_string();
    const TriangleMesh& m = std::get<TriangleMesh>(*r);
    const auto [first, last] = obj_first_last(text);
    EXPECT_EQ(m.V.row(0), first);
    EXPECT_EQ(m.V.row(m.vertex_count() - 1), last);
  }
}

TEST(SharedMeshOrder, ArmadilloObjFirstFacesMatchTheFile) {
  DEFORM_REQUIRE_SHARED("meshes/armadillo.obj");
  const auto r = read_mesh_file(testing::shared_path("meshes/armadillo.obj"));
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  const TriangleMesh& m = std::get<TriangleMesh>(*r);
  EXPECT_EQ(m.V.row(0), Eigen::RowVector3d(-0.35444599999999998, 0.351858, 0.21984200000000001));
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(39369, 38991, 38543));  // "f 39370 38992 38544"
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(39369, 38543, 39370));
}

TEST(SharedMeshOrder, KnightOffKeepsItsVertexOrder) {
  DEFORM_REQUIRE_SHARED("meshes/knight.off");
  const std::string text = testing::read_file(testing::shared_path("meshes/knight.off"));
  const auto r = read_mesh(text, MeshFormat::Off);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  const TriangleMesh& m = std::get<TriangleMesh>(*r);
  std::istringstream in(text);
  std::string line;
  std::vector<std::string> lines;
  while (std::getline(in, line)) lines.push_back(line);
  // OFF, counts, then 502 vertex lines, then faces.
  EXPECT_EQ(m.V.row(0), numbers(lines[2], 0));
  EXPECT_EQ(m.V.row(501), numbers(lines[503], 0));
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(401, 434, 290));  // "3 401 434 290"
}

TEST(SharedMeshOrder, BinaryPlyKeepsItsVertexOrder) {
  const std::vector<std::string> present =
      testing::present_shared({"meshes/armadillo-173k.ply", "meshes/armadillo-692k.ply"});
  if (present.empty()) GTEST_SKIP() << "none of the shared binary PLY meshes is available";
  for (const std::string& path : present) {
    SCOPED_TRACE(path);
    const std::string bytes = testing::read_file(testing::shared_path(path));
    const auto r = read_mesh(bytes, MeshFormat::Ply);
    ASSERT_TRUE(r.is_ok()) << r.status().to_string();
    const TriangleMesh& m = std::get<TriangleMesh>(*r);
    // The header declares float x, y, z first: read them straight from the bytes.
    const std::size_t data = bytes.find("end_header\n") + 11;
    auto vertex = [&](std::size_t i) {
      float f[3];
      std::memcpy(f, bytes.data() + data + 12 * i, 12);
      return Eigen::RowVector3d(f[0], f[1], f[2]);
    };
    EXPECT_EQ(m.V.row(0), vertex(0));
    EXPECT_EQ(m.V.row(m.vertex_count() - 1),
              vertex(static_cast<std::size_t>(m.vertex_count() - 1)));
    // Both files are midpoint splits of armadillo.obj: the original vertices come first.
    EXPECT_EQ(m.V.row(0),
              Eigen::RowVector3d(-0.3544459939002991, 0.351857990026474, 0.21984200179576874));
    EXPECT_EQ(m.F(0, 0), 39369);
  }
}

TEST(SharedMeshOrder, BunnyTetKeepsItsOrderAndSurface) {
  DEFORM_REQUIRE_SHARED("meshes/bunny-tet.mesh");
  const auto r = read_mesh_file(testing::shared_path("meshes/bunny-tet.mesh"));
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  const TetMesh& m = std::get<TetMesh>(*r);
  EXPECT_EQ(m.V.row(0), Eigen::RowVector3d(-0.0260146, 0.112578, 0.0363871));
  EXPECT_EQ(m.V.row(5432),
            Eigen::RowVector3d(-0.00637233085942337, 0.0575242542565398, -0.012149983880591));
  EXPECT_EQ(m.F.rows(), 6966);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(2784, 2497, 2027));        // "2785 2498 2028 0"
  EXPECT_EQ(m.T.row(0), Eigen::RowVector4i(2926, 2982, 2981, 2888));  // "2927 2983 2982 2889 0"
}

TEST(SharedMeshRead, TheArmadillosRead) {
  // Each read's time is recorded as a test property (gtest's XML output), not a pass condition.
  const std::vector<std::string> present = testing::present_shared(
      {"meshes/armadillo.obj", "meshes/armadillo-173k.ply", "meshes/armadillo-692k.ply"});
  if (present.empty()) GTEST_SKIP() << "none of the shared armadillo meshes is available";
  for (const std::string& path : present) {
    SCOPED_TRACE(path);
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = read_mesh_file(testing::shared_path(path));
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_TRUE(r.is_ok()) << r.status().to_string();
    RecordProperty(path + "_ms", std::to_string(ms));
  }
}

}  // namespace
}  // namespace deform
