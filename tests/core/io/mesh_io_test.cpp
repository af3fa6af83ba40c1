// Format names, file access, writers, and write -> read round trips for every format over the
// generated mesh assets.
#include "io/mesh_io.h"

#include <draco/compression/encode.h>
#include <draco/point_cloud/point_cloud.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "core/io/reader_test_util.h"
#include "mesh/primitives.h"
#include "support/temp_dir.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using testing::append_garbage;
using testing::garbage;
using testing::TempDir;

namespace fs = std::filesystem;

TEST(MeshFormat, NamesAndExtensions) {
  EXPECT_EQ(*mesh_format_from_name("obj"), MeshFormat::Obj);
  EXPECT_EQ(*mesh_format_from_name(".PLY"), MeshFormat::Ply);
  EXPECT_EQ(*mesh_format_from_name("Mesh"), MeshFormat::Medit);
  EXPECT_EQ(*mesh_format_from_name("drc"), MeshFormat::Draco);
  EXPECT_EQ(*mesh_format_from_name("off"), MeshFormat::Off);
  EXPECT_EQ(*mesh_format_from_name("stl"), MeshFormat::Stl);
  const auto bad = mesh_format_from_name("fbx");
  ASSERT_FALSE(bad.is_ok());
  EXPECT_EQ(bad.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(bad.status().message().find("obj, off, ply, stl, mesh, drc"), std::string::npos);
  for (MeshFormat f : {MeshFormat::Obj, MeshFormat::Off, MeshFormat::Ply, MeshFormat::Stl,
                       MeshFormat::Medit, MeshFormat::Draco})
    EXPECT_EQ(*mesh_format_from_name(mesh_format_name(f)), f);
  EXPECT_EQ(*mesh_format_from_path("/a/b.c/knight.OFF"), MeshFormat::Off);
  EXPECT_EQ(*mesh_format_from_path("bunny-tet.mesh"), MeshFormat::Medit);
  EXPECT_EQ(mesh_format_from_path("/a/b.c/README").status().code(), ErrorCode::InvalidArgument);
  EXPECT_EQ(mesh_format_from_path("x.").status().code(), ErrorCode::InvalidArgument);
  EXPECT_EQ(mesh_format_from_path("x.meshb").status().code(), ErrorCode::InvalidArgument);
}

TEST(MeshFile, MissingFileIsNotFound) {
  const auto r = read_mesh_file("/nonexistent/dir/knight.off");
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), ErrorCode::NotFound);
  EXPECT_NE(r.status().message().find("/nonexistent/dir/knight.off"), std::string::npos);
}

TEST(MeshFile, DirectoryAndUnknownExtension) {
  TempDir dir;
  fs::create_directories(dir.file("d.obj"));
  EXPECT_EQ(read_mesh_file(dir.file("d.obj")).status().code(), ErrorCode::InvalidArgument);
  EXPECT_EQ(read_mesh_file(dir.file("x.fbx")).status().code(), ErrorCode::InvalidArgument);
}

TEST(MeshFile, ReadErrorsNameThePath) {
  TempDir dir;
  std::ofstream(dir.file("bad.obj")) << "v 0 0 0\nf 1 2 3\n";
  const auto r = read_mesh_file(dir.file("bad.obj"));
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(r.status().message().find("bad.obj: line 2"), std::string::npos)
      << r.status().message();
}

TEST(MeshFile, WriteIsAtomicAndReplacesTheOldFile) {
  TempDir dir;
  const std::string path = dir.file("cube.ply");
  std::ofstream(path) << "old contents";
  ASSERT_TRUE(write_mesh_file(Mesh(cube_surface()), path).is_ok());
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"cube.ply"});  // no temporary left behind
  const auto r = read_mesh_file(path);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(std::get<TriangleMesh>(*r).V, cube_surface().V);
}

TEST(MeshFile, WriteErrors) {
  TempDir dir;
  EXPECT_EQ(write_mesh_file(Mesh(cube_surface()), dir.file("no/such/dir/cube.obj")).code(),
            ErrorCode::NotFound);
  EXPECT_EQ(write_mesh_file(Mesh(cube_surface()), dir.file("cube.fbx")).code(),
            ErrorCode::InvalidArgument);
  EXPECT_TRUE(dir.entries().empty());
}

TEST(MeshWriter, RejectsBadMeshesAndOptions) {
  TriangleMesh m = cube_surface();
  m.F(3, 1) = 8;
  auto r = write_mesh(Mesh(m), MeshFormat::Obj);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(r.status().message().find("face 3"), std::string::npos);
  m = cube_surface();
  m.V(5, 0) = std::nan("");
  r = write_mesh(Mesh(m), MeshFormat::Ply);
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("vertex 5"), std::string::npos);
  WriteOptions o;
  o.precision = 0;
  EXPECT_EQ(write_mesh(Mesh(cube_surface()), MeshFormat::Obj, o).status().code(),
            ErrorCode::InvalidArgument);
  o = {};
  o.draco_position_bits = 31;
  EXPECT_EQ(write_mesh(Mesh(cube_surface()), MeshFormat::Draco, o).status().code(),
            ErrorCode::InvalidArgument);
}

TEST(MeshWriter, ObjTextIsPlain) {
  Eigen::MatrixX3d V(3, 3);
  V << 0.1, 2, -3e-20, 1, 0, 0, 0, 1, 0;
  Eigen::MatrixX3i F(1, 3);
  F << 0, 1, 2;
  const auto s = write_mesh(Mesh(TriangleMesh{V, F}), MeshFormat::Obj);
  ASSERT_TRUE(s.is_ok());
  EXPECT_NE(s->find("v 0.1 2 -3e-20\n"), std::string::npos) << *s;
  EXPECT_NE(s->find("f 1 2 3\n"), std::string::npos) << *s;
}

/// Writes `mesh` as `format`, reads it back, and checks V and F (exactly, or V within tol).
void expect_round_trip(const TriangleMesh& mesh, MeshFormat format, const WriteOptions& o,
                       double tol, const std::string& name) {
  SCOPED_TRACE(name + " as " + mesh_format_name(format));
  const auto bytes = write_mesh(Mesh(mesh), format, o);
  ASSERT_TRUE(bytes.is_ok()) << bytes.status().to_string();
  const auto r = read_mesh(*bytes, format);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  const TriangleMesh& back = std::get<TriangleMesh>(*r);
  ASSERT_EQ(back.vertex_count(), mesh.vertex_count());
  ASSERT_EQ(back.face_count(), mesh.face_count());
  EXPECT_EQ(back.F, mesh.F);
  if (tol == 0) {
    EXPECT_EQ(back.V, mesh.V);
  } else {
    EXPECT_LE((back.V - mesh.V).cwiseAbs().maxCoeff(), tol);
  }
}

/// Meshes with awkward doubles: the assets, moved off the origin and scaled by 1/3.
std::vector<testing::NamedMesh> round_trip_meshes() {
  std::vector<testing::NamedMesh> out = testing::mesh_assets();
  testing::NamedMesh odd = out[2];
  odd.name = "icosphere2_odd_doubles";
  odd.mesh.V = (odd.mesh.V / 3.0).array() + 1e5 / 7.0;
  out.push_back(odd);
  testing::NamedMesh loose = out[1];
  loose.name = "cube_with_unreferenced_vertices";
  loose.mesh.V.conservativeResize(10, 3);
  loose.mesh.V.row(8) << -0.5, 2.25, 1e-3;
  loose.mesh.V.row(9) << 3, 3, 3;
  out.push_back(loose);
  return out;
}

TEST(MeshRoundTrip, TextAndPlyFormatsAreExact) {
  for (const auto& a : round_trip_meshes()) {
    expect_round_trip(a.mesh, MeshFormat::Obj, {}, 0, a.name);
    expect_round_trip(a.mesh, MeshFormat::Off, {}, 0, a.name);
    expect_round_trip(a.mesh, MeshFormat::Ply, {}, 0, a.name);
    WriteOptions ascii;
    ascii.binary = false;
    expect_round_trip(a.mesh, MeshFormat::Ply, ascii, 0, a.name);
    expect_round_trip(a.mesh, MeshFormat::Medit, {}, 0, a.name);
  }
}

TEST(MeshRoundTrip, DracoKeepsOrderAndMeetsItsQuantizationBound) {
  for (const auto& a : round_trip_meshes()) {
    WriteOptions lossless;
    lossless.draco_position_bits = 0;
    expect_round_trip(a.mesh, MeshFormat::Draco, lossless, 0, a.name);
    for (int bits : {8, 11, 16}) {
      WriteOptions o;
      o.draco_position_bits = bits;
      const BoundingBox b = bounding_box(a.mesh.V);
      const double range = (b.max - b.min).maxCoeff();
      // Half a quantization step, plus float32 rounding of the input and of the output.
      const double tol =
          0.5 * range / ((1 << bits) - 1) + 1e-6 * b.max.cwiseAbs().maxCoeff() + 1e-12;
      expect_round_trip(a.mesh, MeshFormat::Draco, o, tol,
                        a.name + " bits " + std::to_string(bits));
    }
  }
}

TEST(MeshRoundTrip, TetMeshThroughMedit) {
  TetMesh t = tet_box(2, 3, 2, 1.0 / 3, 0.7, 2.1);
  const auto bytes = write_mesh(Mesh(t), MeshFormat::Medit);
  ASSERT_TRUE(bytes.is_ok()) << bytes.status().to_string();
  const auto r = read_mesh(*bytes, MeshFormat::Medit);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  ASSERT_TRUE(is_volume(*r));
  const TetMesh& back = std::get<TetMesh>(*r);
  EXPECT_EQ(back.V, t.V);
  EXPECT_EQ(back.T, t.T);
  EXPECT_EQ(back.F, t.F);
}

TEST(MeshRoundTrip, TetMeshSurfaceFormatsWriteItsBoundary) {
  TetMesh t = tet_box(2, 2, 2);
  const Eigen::MatrixX3i boundary = t.F;
  t.F.resize(0, 3);  // written formats fall back to the boundary of T
  const auto bytes = write_mesh(Mesh(t), MeshFormat::Obj);
  ASSERT_TRUE(bytes.is_ok()) << bytes.status().to_string();
  const auto r = read_mesh(*bytes, MeshFormat::Obj);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(std::get<TriangleMesh>(*r).V, t.V);
  EXPECT_EQ(std::get<TriangleMesh>(*r).F, boundary);
}

TEST(DracoReader, PointCloudIsAnError) {
  draco::PointCloud pc;
  pc.set_num_points(3);
  draco::GeometryAttribute ga;
  ga.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32, false, 12, 0);
  const int id = pc.AddAttribute(ga, true, 3);
  for (int i = 0; i < 3; ++i) {
    const float p[3] = {static_cast<float>(i), 0, 0};
    pc.attribute(id)->SetAttributeValue(draco::AttributeValueIndex(i), p);
  }
  draco::Encoder enc;
  draco::EncoderBuffer buf;
  ASSERT_TRUE(enc.EncodePointCloudToBuffer(pc, &buf).ok());
  const auto r = read_mesh(std::string_view(buf.data(), buf.size()), MeshFormat::Draco);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(r.status().message().find("point cloud"), std::string::npos) << r.status().message();
}

TEST(DracoReader, GarbageTruncationAndEmpty) {
  EXPECT_EQ(read_mesh("", MeshFormat::Draco).status().code(), ErrorCode::InvalidArgument);
  const std::string junk = garbage("", 17, 5000);
  EXPECT_EQ(read_mesh(junk, MeshFormat::Draco).status().code(), ErrorCode::InvalidArgument);
  const auto good = write_mesh(Mesh(icosphere(2)), MeshFormat::Draco);
  ASSERT_TRUE(good.is_ok());
  for (std::size_t n : {std::size_t{5}, std::size_t{20}, good->size() / 2, good->size() - 1}) {
    const auto r = read_mesh(std::string_view(good->data(), n), MeshFormat::Draco);
    ASSERT_FALSE(r.is_ok()) << "prefix of " << n << " bytes";
    EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument) << r.status().to_string();
  }
  // Corrupted bytes must fail cleanly or decode to a valid mesh, never crash.
  for (std::size_t i = 0; i < good->size(); i += 7) {
    std::string bad = *good;
    bad[i] = static_cast<char>(bad[i] ^ 0x5a);
    const auto r = read_mesh(bad, MeshFormat::Draco);
    if (r.is_ok()) {
      const TriangleMesh& m = std::get<TriangleMesh>(*r);
      EXPECT_TRUE((m.F.array() >= 0).all() && (m.F.array() < m.vertex_count()).all());
    }
  }
}

TEST(DracoReader, BooleanPositionsAreRejected) {
  // Found by fuzz_draco: a mesh whose POSITION attribute is DT_BOOL with byte values > 1.
  const unsigned char bytes[] = {
      0x44, 0x52, 0x41, 0x43, 0x4f, 0x02, 0x02, 0x01, 0x00, 0x00, 0x00, 0x04, 0x04, 0x01, 0x03,
      0x02, 0x00, 0x00, 0x03, 0x01, 0x00, 0x01, 0x02, 0x01, 0x03, 0x02, 0x01, 0x01, 0x00, 0x0b,
      0x03, 0x00, 0x00, 0x00, 0x04, 0x00, 0x00, 0x00, 0x44, 0x52, 0x41, 0x43, 0x4f, 0x02, 0x02,
      0x01, 0x00, 0x00, 0x00, 0x0c, 0x08, 0x02, 0x00, 0x01, 0x03, 0x00, 0x03, 0x01, 0x04, 0x05,
      0x07, 0x07, 0x01, 0x05, 0x06, 0x00, 0x04, 0x04, 0x01, 0x03, 0x02, 0x02, 0x00, 0x03, 0x01,
      0x03, 0x00, 0x04, 0x06, 0x00, 0x06, 0x02, 0x01, 0x00, 0x03};
  const auto r = read_mesh(std::string_view(reinterpret_cast<const char*>(bytes), sizeof bytes),
                           MeshFormat::Draco);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(r.status().message().find("data type"), std::string::npos) << r.status().message();
}

TEST(DracoReader, VertexLimit) {
  const auto good = write_mesh(Mesh(icosphere(1)), MeshFormat::Draco);
  ASSERT_TRUE(good.is_ok());
  ReadLimits limits;
  limits.max_vertices = 10;
  EXPECT_EQ(read_mesh(*good, MeshFormat::Draco, limits).status().code(),
            ErrorCode::ResourceExhausted);
}

TEST(ReadMesh, EmptyInputForEveryFormat) {
  for (MeshFormat f : {MeshFormat::Obj, MeshFormat::Off, MeshFormat::Ply, MeshFormat::Stl,
                       MeshFormat::Medit, MeshFormat::Draco}) {
    const auto r = read_mesh("", f);
    ASSERT_FALSE(r.is_ok()) << mesh_format_name(f);
    EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument);
    EXPECT_NE(r.status().message().find("empty"), std::string::npos) << r.status().message();
  }
}

TEST(ReadMesh, RandomBytesNeverCrashOrSucceedWithBadIds) {
  unsigned x = 2024;
  for (int trial = 0; trial < 200; ++trial) {
    std::string junk;
    append_garbage(junk, x, 1 + trial * 13);
    for (MeshFormat f : {MeshFormat::Obj, MeshFormat::Off, MeshFormat::Ply, MeshFormat::Stl,
                         MeshFormat::Medit, MeshFormat::Draco}) {
      const auto r = read_mesh(junk, f);
      if (!r.is_ok()) continue;
      const TriangleMesh& m = std::get<TriangleMesh>(*r);
      EXPECT_TRUE(m.F.size() == 0 ||
                  ((m.F.array() >= 0).all() && (m.F.array() < m.vertex_count()).all()));
      EXPECT_TRUE(m.V.allFinite());
    }
  }
}

}  // namespace
}  // namespace deform
