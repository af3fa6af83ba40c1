// Mesh assets: a file's polygons survive a read -> triangulate -> write round trip in order, an
// OBJ's every line but `v` and `vn` survives byte for byte, and the recomputed normals are the
// deformed polygons' (checked with Newell's formula, computed here independently).
#include "io/asset.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "core/io/asset_test_util.h"
#include "core/io/reader_test_util.h"
#include "io/mesh_io.h"
#include "support/temp_dir.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using testing::mixed_prism;
using testing::PolygonMesh;
using testing::quad_grid;

/// A smooth non-rigid motion of every vertex (seeded): a bend plus a random per-vertex wobble.
Eigen::MatrixX3d deformed(const Eigen::MatrixX3d& V, unsigned seed) {
  std::mt19937 rng{seed};
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  Eigen::MatrixX3d X = V;
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    X(i, 2) += 0.2 * V(i, 0) * V(i, 0) + u(rng);
    X(i, 0) += 0.1 * V(i, 1) + u(rng);
    X(i, 1) += u(rng);
  }
  return X;
}

bool same_polygons(const PolygonList& a, const PolygonList& b) {
  return a.offsets == b.offsets && a.ids == b.ids;
}

/// The fan triangulation of polygons, as the readers make it.
Eigen::MatrixX3i fan(const PolygonList& P) {
  std::vector<int> abc;
  for (std::size_t p = 0; p < P.size(); ++p)
    for (std::size_t k = P.offsets[p] + 1; k + 1 < P.offsets[p + 1]; ++k)
      abc.insert(abc.end(), {P.ids[P.offsets[p]], P.ids[k], P.ids[k + 1]});
  Eigen::MatrixX3i F(static_cast<Eigen::Index>(abc.size() / 3), 3);
  for (Eigen::Index t = 0; t < F.rows(); ++t)
    for (int c = 0; c < 3; ++c) F(t, c) = abc[static_cast<std::size_t>(3 * t + c)];
  return F;
}

struct Source {
  const char* name;
  MeshFormat format;
  std::string (*text)(const PolygonMesh&);
};

std::string obj_text(const PolygonMesh& m) {
  return testing::obj_asset_text(m);
}

const Source kSources[] = {{"obj", MeshFormat::Obj, obj_text},
                           {"off", MeshFormat::Off, testing::off_text},
                           {"ply", MeshFormat::Ply, testing::ply_text}};

TEST(MeshAsset, ReadsPolygonsAndTheirFanTriangulationInFileVertexOrder) {
  for (const PolygonMesh& m : {quad_grid(4, 3), mixed_prism()}) {
    for (const Source& src : kSources) {
      auto asset = read_mesh_asset(src.text(m), src.format);
      ASSERT_TRUE(asset.is_ok()) << src.name << ": " << asset.status().to_string();
      EXPECT_TRUE(same_polygons(asset->polygons, m.P)) << src.name;
      // The triangulation is read_mesh's, the fan of each polygon in order, over every vertex
      // of the file (the prism's stray vertex 5 included).
      const TriangleMesh& tm = std::get<TriangleMesh>(asset->mesh);
      auto plain = read_mesh(src.text(m), src.format);
      ASSERT_TRUE(plain.is_ok());
      EXPECT_EQ(tm.F, std::get<TriangleMesh>(*plain).F) << src.name;
      EXPECT_EQ(tm.F, fan(m.P)) << src.name;
      ASSERT_EQ(tm.V.rows(), m.V.rows()) << src.name;
      EXPECT_LT((tm.V - m.V).cwiseAbs().maxCoeff(), 1e-8) << src.name;
    }
  }
}

TEST(MeshAsset, PolygonsAndNewPositionsSurviveEveryPolygonFormatPair) {
  const MeshFormat outs[] = {MeshFormat::Obj, MeshFormat::Off, MeshFormat::Ply};
  for (const PolygonMesh& m : {quad_grid(5, 4), mixed_prism()}) {
    const Eigen::MatrixX3d X = deformed(m.V, 7);
    for (const Source& src : kSources) {
      auto asset = read_mesh_asset(src.text(m), src.format);
      ASSERT_TRUE(asset.is_ok()) << asset.status().to_string();
      for (MeshFormat out : outs) {
        for (bool binary : {true, false}) {
          WriteOptions o;
          o.binary = binary;
          auto bytes = write_mesh_asset(*asset, X, out, o);
          ASSERT_TRUE(bytes.is_ok()) << bytes.status().to_string();
          auto back = read_mesh_asset(*bytes, out);
          const std::string what = std::string(src.name) + " -> " + mesh_format_name(out);
          ASSERT_TRUE(back.is_ok()) << what << ": " << back.status().to_string();
          EXPECT_TRUE(same_polygons(back->polygons, m.P)) << what;
          // Precision 17: the shortest text that reads back as the same double.
          EXPECT_EQ(positions(back->mesh), X) << what;
        }
      }
    }
  }
}

TEST(MeshAsset, FormatsWithoutPolygonsGetTheTriangulation) {
  const PolygonMesh m = mixed_prism();
  auto asset = read_mesh_asset(testing::obj_asset_text(m), MeshFormat::Obj);
  ASSERT_TRUE(asset.is_ok());
  const Eigen::MatrixX3d X = deformed(m.V, 3);
  for (MeshFormat out : {MeshFormat::Medit, MeshFormat::Draco}) {
    WriteOptions o;
    o.draco_position_bits = 0;
    auto bytes = write_mesh_asset(*asset, X, out, o);
    ASSERT_TRUE(bytes.is_ok()) << bytes.status().to_string();
    auto back = read_mesh(*bytes, out);
    ASSERT_TRUE(back.is_ok()) << back.status().to_string();
    EXPECT_EQ(std::get<TriangleMesh>(*back).F, fan(m.P)) << mesh_format_name(out);
    EXPECT_EQ(positions(*back), X) << mesh_format_name(out);
  }
}

TEST(MeshAsset, ObjKeepsEveryLineButVAndVnAndRecomputesNormals) {
  for (const std::string eol : {"\n", "\r\n"}) {
    for (const PolygonMesh& m : {quad_grid(6, 5), mixed_prism()}) {
      const std::string text = testing::obj_asset_text(m, eol);
      auto asset = read_mesh_asset(text, MeshFormat::Obj);
      ASSERT_TRUE(asset.is_ok()) << asset.status().to_string();
      const Eigen::MatrixX3d X = deformed(m.V, 11);
      auto bytes = write_mesh_asset(*asset, X, MeshFormat::Obj);
      ASSERT_TRUE(bytes.is_ok()) << bytes.status().to_string();

      const auto before = testing::split_lines(text);
      const auto after = testing::split_lines(*bytes);
      ASSERT_EQ(before.size(), after.size());
      const Eigen::MatrixX3d expected = testing::vertex_normals(X, m.P);
      Eigen::Index v = 0, vn = 0;
      for (std::size_t i = 0; i < before.size(); ++i) {
        const std::string_view kw = testing::keyword(before[i]);
        ASSERT_EQ(testing::keyword(after[i]), kw) << "line " << i + 1;
        if (eol.size() == 2 && i + 1 < before.size()) {
          EXPECT_EQ(after[i].back(), '\r');
        }
        if (kw == "v") {
          // New x y z, then the vertex colours as they were.
          const std::vector<double> got = testing::numbers(after[i]);
          ASSERT_EQ(got.size(), 6u) << after[i];
          for (int k = 0; k < 3; ++k) EXPECT_EQ(got[k], X(v, k)) << "vertex " << v;
          EXPECT_EQ(after[i].substr(after[i].find(" 0.5 0.25 1")),
                    before[i].substr(before[i].find(" 0.5 0.25 1")));
          ++v;
        } else if (kw == "vn") {
          const std::vector<double> got = testing::numbers(after[i]);
          ASSERT_EQ(got.size(), 3u) << after[i];
          const Eigen::Vector3d n(got[0], got[1], got[2]);
          if (expected.row(vn).norm() == 0) {
            EXPECT_EQ(after[i], before[i]) << "a vn of a vertex in no face is kept";
          } else {
            EXPECT_NEAR(n.norm(), 1.0, 1e-12) << "vn " << vn;
            EXPECT_LT((n - expected.row(vn).transpose()).norm(), 1e-12) << "vn " << vn;
          }
          ++vn;
        } else {
          EXPECT_EQ(after[i], before[i]) << "line " << i + 1;
        }
      }
      EXPECT_EQ(v, m.V.rows());
      EXPECT_EQ(vn, m.V.rows());
    }
  }
}

TEST(MeshAsset, NormalsSplitPerFaceOrAlongCreasesFollowTheirOwnFaces) {
  // A quad cube, flat shaded: one vn per face, named by its four corners. Each written vn must
  // be its (deformed) face's normal, not a blend with the neighbours.
  const std::string cube =
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
      "vn 0 0 -1\nvn 0 0 1\nvn 0 -1 0\nvn 1 0 0\nvn 0 1 0\nvn -1 0 0\n"
      "f 1//1 4//1 3//1 2//1\nf 5//2 6//2 7//2 8//2\nf 1//3 2//3 6//3 5//3\n"
      "f 2//4 3//4 7//4 6//4\nf 3//5 4//5 8//5 7//5\nf 4//6 1//6 5//6 8//6\n";
  auto asset = read_mesh_asset(cube, MeshFormat::Obj);
  ASSERT_TRUE(asset.is_ok()) << asset.status().to_string();
  const Eigen::MatrixX3d X = deformed(positions(asset->mesh), 5);
  const Eigen::MatrixX3d faces = testing::newell_normals(X, asset->polygons);
  const Eigen::MatrixX3d N = mesh_asset_normals(*asset, X);
  ASSERT_EQ(N.rows(), 6);
  for (Eigen::Index f = 0; f < 6; ++f)
    EXPECT_LT((N.row(f) - faces.row(f).normalized()).norm(), 1e-12) << "face " << f;

  // One normal shared by a quad and a triangle at an angle: each face counts once, by its area,
  // however many of its corners name it.
  const std::string shared =
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 2 1\nvn 0 0 1\n"
      "f 1//1 2//1 3//1 4//1\nf 4//1 3//1 5//1\n";
  auto two = read_mesh_asset(shared, MeshFormat::Obj);
  ASSERT_TRUE(two.is_ok());
  const Eigen::MatrixX3d T = positions(two->mesh);
  const Eigen::MatrixX3d both = testing::newell_normals(T, two->polygons);
  EXPECT_LT((mesh_asset_normals(*two, T).row(0) - (both.row(0) + both.row(1)).normalized()).norm(),
            1e-12);

  // Relative normal indices (-1 is the newest vn) name the same normals.
  const std::string relative =
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//-1 2//-1 3//-1 4//-1\n";
  auto rel = read_mesh_asset(relative, MeshFormat::Obj);
  ASSERT_TRUE(rel.is_ok());
  Eigen::MatrixX3d Y = positions(rel->mesh);
  Y(2, 2) = 0.5;
  const Eigen::MatrixX3d M = mesh_asset_normals(*rel, Y);
  EXPECT_LT((M.row(0) - testing::newell_normals(Y, rel->polygons).row(0).normalized()).norm(),
            1e-12);
}

TEST(MeshAsset, OneVnPerVWithoutReferencesGetsVertexNormals) {
  const PolygonMesh m = quad_grid(3, 3);
  std::string text;
  char b[120];
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    std::snprintf(b, sizeof b, "v %.17g %.17g %.17g\nvn 0 0 1\n", m.V(i, 0), m.V(i, 1), m.V(i, 2));
    text += b;
  }
  for (std::size_t p = 0; p < m.P.size(); ++p) {
    text += "f";
    for (std::size_t c = m.P.offsets[p]; c < m.P.offsets[p + 1]; ++c)
      text.append(" ").append(std::to_string(m.P.ids[c] + 1));
    text += "\n";
  }
  auto asset = read_mesh_asset(text, MeshFormat::Obj);
  ASSERT_TRUE(asset.is_ok()) << asset.status().to_string();
  const Eigen::MatrixX3d X = deformed(positions(asset->mesh), 2);
  const Eigen::MatrixX3d N = mesh_asset_normals(*asset, X);
  EXPECT_LT((N - testing::vertex_normals(X, m.P)).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(MeshAsset, RigidMotionRotatesTheNormals) {
  const PolygonMesh m = mixed_prism();
  auto asset = read_mesh_asset(testing::obj_asset_text(m), MeshFormat::Obj);
  ASSERT_TRUE(asset.is_ok());
  const Eigen::MatrixX3d X = deformed(m.V, 13);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.9, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  const Eigen::RowVector3d t(3, -1, 2);
  const Eigen::MatrixX3d Y = (X * R.transpose()).rowwise() + t;
  const Eigen::MatrixX3d N = mesh_asset_normals(*asset, X);
  const Eigen::MatrixX3d M = mesh_asset_normals(*asset, Y);
  ASSERT_EQ(N.rows(), M.rows());
  for (Eigen::Index j = 0; j < N.rows(); ++j) {
    if (j == 5) {  // the stray vertex's normal: no face, nothing to rotate
      EXPECT_EQ(N.row(j).norm(), 0.0);
      continue;
    }
    EXPECT_LT((M.row(j) - N.row(j) * R.transpose()).norm(), 1e-12) << "vn " << j;
  }
}

/// The bytes of `a` outside the given ranges equal those of `b` (same size), in order.
::testing::AssertionResult same_outside(const std::string& a, const std::string& b,
                                        const std::vector<std::array<SourceLayout::Range, 3>>& v) {
  if (a.size() != b.size()) return ::testing::AssertionFailure() << "sizes differ";
  std::vector<bool> inside(a.size(), false);
  for (const auto& r : v)
    for (const auto& x : r)
      for (std::size_t i = x.begin; i < x.end; ++i) inside[i] = true;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (!inside[i] && a[i] != b[i]) return ::testing::AssertionFailure() << "byte " << i;
  return ::testing::AssertionSuccess();
}

/// `text` with the given ranges cut out.
std::string without(const std::string& text,
                    const std::vector<std::array<SourceLayout::Range, 3>>& v) {
  std::vector<SourceLayout::Range> cuts;
  for (const auto& r : v) cuts.insert(cuts.end(), r.begin(), r.end());
  std::sort(cuts.begin(), cuts.end(), [](auto a, auto b) { return a.begin < b.begin; });
  std::string out;
  std::size_t at = 0;
  for (const auto& c : cuts) {
    out.append(text, at, c.begin - at);
    at = c.end;
  }
  return out.append(text, at, std::string::npos);
}

TEST(MeshAsset, OffAndAsciiPlyKeepEverythingButTheCoordinates) {
  const PolygonMesh m = mixed_prism();
  const Eigen::MatrixX3d X = deformed(m.V, 19);
  // COFF: colours after each vertex and after each face's ids, comments, CRLF line ends.
  std::string off = "COFF\r\n# a coloured prism\r\n" + std::to_string(m.V.rows()) + " " +
                    std::to_string(m.P.size()) + " 0\r\n";
  char b[160];
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    std::snprintf(b, sizeof b, "  %.17g\t%.17g %.17g 0.1 0.2 0.3 1\r\n", m.V(i, 0), m.V(i, 1),
                  m.V(i, 2));
    off += b;
  }
  off += testing::face_lines(m.P, " 255 0 0\r\n");
  // PLY: coordinates listed z, x, y among normals and colours, an extra element after faces.
  std::string ply = "ply\nformat ascii 1.0\ncomment made by a test\nelement vertex " +
                    std::to_string(m.V.rows()) +
                    "\nproperty float nx\nproperty double z\nproperty uchar red\n"
                    "property double x\nproperty double y\nelement face " +
                    std::to_string(m.P.size()) +
                    "\nproperty list uchar int vertex_indices\nproperty uchar flags\n"
                    "element note 1\nproperty int id\nend_header\n";
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    std::snprintf(b, sizeof b, "0.5 %.17g 200 %.17g %.17g\n", m.V(i, 2), m.V(i, 0), m.V(i, 1));
    ply += b;
  }
  ply += testing::face_lines(m.P, " 7\n") + "42\n";
  for (const auto& [text, format] : {std::pair{off, MeshFormat::Off}, {ply, MeshFormat::Ply}}) {
    auto asset = read_mesh_asset(text, format);
    ASSERT_TRUE(asset.is_ok()) << asset.status().to_string();
    auto bytes = write_mesh_asset(*asset, X, format);
    ASSERT_TRUE(bytes.is_ok()) << bytes.status().to_string();
    const auto before = testing::split_lines(text);
    const auto after = testing::split_lines(*bytes);
    ASSERT_EQ(before.size(), after.size());
    // Every line but the vertex lines is the same; vertex lines keep everything but x y z.
    auto back = read_mesh_asset(*bytes, format);
    ASSERT_TRUE(back.is_ok()) << back.status().to_string();
    EXPECT_EQ(positions(back->mesh), X) << mesh_format_name(format);
    EXPECT_TRUE(same_polygons(back->polygons, m.P));
    std::size_t changed = 0;
    for (std::size_t i = 0; i < before.size(); ++i) changed += before[i] != after[i];
    EXPECT_EQ(changed, static_cast<std::size_t>(m.V.rows())) << mesh_format_name(format);
    // Outside the coordinates nothing changed.
    EXPECT_EQ(without(text, asset->layout.v), without(*bytes, back->layout.v));
  }
}

TEST(MeshAsset, BinaryPlyKeepsItsEncodingFieldTypesAndOtherProperties) {
  const PolygonMesh m = mixed_prism();
  const Eigen::MatrixX3d X = deformed(m.V, 23);
  for (bool big : {false, true}) {
    // float32 y, float64 x and z, uchar colours between them, uint face counts, an extra
    // property after the face list.
    std::string ply = std::string("ply\nformat ") +
                      (big ? "binary_big_endian" : "binary_little_endian") +
                      " 1.0\nelement vertex " + std::to_string(m.V.rows()) +
                      "\nproperty double x\nproperty uchar red\nproperty float y\n"
                      "property double z\nproperty uchar alpha\nelement face " +
                      std::to_string(m.P.size()) +
                      "\nproperty list uint int vertex_indices\nproperty float quality\n"
                      "end_header\n";
    for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
      testing::put<double>(ply, m.V(i, 0), big);
      testing::put<std::uint8_t>(ply, static_cast<std::uint8_t>(10 + i), big);
      testing::put<float>(ply, static_cast<float>(m.V(i, 1)), big);
      testing::put<double>(ply, m.V(i, 2), big);
      testing::put<std::uint8_t>(ply, 255, big);
    }
    for (std::size_t p = 0; p < m.P.size(); ++p) {
      testing::put<std::uint32_t>(ply, static_cast<std::uint32_t>(m.P.corner_count(p)), big);
      for (std::size_t c = m.P.offsets[p]; c < m.P.offsets[p + 1]; ++c)
        testing::put<std::int32_t>(ply, m.P.ids[c], big);
      testing::put<float>(ply, 0.25f * static_cast<float>(p), big);
    }
    auto asset = read_mesh_asset(ply, MeshFormat::Ply);
    ASSERT_TRUE(asset.is_ok()) << asset.status().to_string();
    WriteOptions ascii;
    ascii.binary = false;  // ignored PLY to PLY: the file keeps its own encoding
    auto bytes = write_mesh_asset(*asset, X, MeshFormat::Ply, ascii);
    ASSERT_TRUE(bytes.is_ok()) << bytes.status().to_string();
    EXPECT_TRUE(same_outside(ply, *bytes, asset->layout.v)) << (big ? "big" : "little");
    auto back = read_mesh_asset(*bytes, MeshFormat::Ply);
    ASSERT_TRUE(back.is_ok()) << back.status().to_string();
    EXPECT_TRUE(same_polygons(back->polygons, m.P));
    const Eigen::MatrixX3d& Y = positions(back->mesh);
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
      EXPECT_EQ(Y(i, 0), X(i, 0));
      EXPECT_EQ(Y(i, 1), static_cast<double>(static_cast<float>(X(i, 1))));  // a float32 field
      EXPECT_EQ(Y(i, 2), X(i, 2));
    }
  }
  // Integer coordinates cannot hold new positions: the polygons are written in a new file.
  std::string ints =
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty int x\n"
      "property int y\nproperty int z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
  std::string binary_ints =
      "ply\nformat binary_little_endian 1.0\nelement vertex 4\n"
      "property int x\nproperty int y\nproperty int z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n";
  for (int v : {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}) testing::put<std::int32_t>(binary_ints, v);
  testing::put<std::uint8_t>(binary_ints, 4);
  for (int v : {0, 1, 2, 3}) testing::put<std::int32_t>(binary_ints, v);
  auto asset = read_mesh_asset(binary_ints, MeshFormat::Ply);
  ASSERT_TRUE(asset.is_ok()) << asset.status().to_string();
  EXPECT_TRUE(asset->layout.v.empty());
  const Eigen::MatrixX3d Z = deformed(positions(asset->mesh), 29);
  auto bytes = write_mesh_asset(*asset, Z, MeshFormat::Ply);
  ASSERT_TRUE(bytes.is_ok());
  auto back = read_mesh_asset(*bytes, MeshFormat::Ply);
  ASSERT_TRUE(back.is_ok());
  EXPECT_EQ(positions(back->mesh), Z);
  EXPECT_EQ(back->polygons.ids, asset->polygons.ids);
  // The same in ascii: an int property must not be given "0.25".
  auto text = read_mesh_asset(ints, MeshFormat::Ply);
  ASSERT_TRUE(text.is_ok());
  EXPECT_TRUE(text->layout.v.empty());
}

TEST(MeshAsset, ErrorsNameWhatIsWrong) {
  const PolygonMesh m = quad_grid(2, 2);
  auto asset = read_mesh_asset(testing::obj_asset_text(m), MeshFormat::Obj);
  ASSERT_TRUE(asset.is_ok());
  auto wrong_rows = write_mesh_asset(*asset, Eigen::MatrixX3d::Zero(3, 3), MeshFormat::Obj);
  ASSERT_FALSE(wrong_rows.is_ok());
  EXPECT_EQ(wrong_rows.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(wrong_rows.status().message().find("9 vertices"), std::string::npos);
  Eigen::MatrixX3d X = m.V;
  X(4, 1) = std::nan("");
  auto non_finite = write_mesh_asset(*asset, X, MeshFormat::Off);
  ASSERT_FALSE(non_finite.is_ok());
  EXPECT_NE(non_finite.status().message().find("vertex 4"), std::string::npos);
  // A malformed file fails as read_mesh fails.
  auto bad = read_mesh_asset("v 0 0 0\nf 1 2 3\n", MeshFormat::Obj);
  ASSERT_FALSE(bad.is_ok());
  EXPECT_EQ(bad.status().code(), ErrorCode::InvalidArgument);
}

TEST(MeshAsset, FileRoundTripThroughPaths) {
  testing::TempDir dir("asset");
  const PolygonMesh m = mixed_prism();
  const std::string in = dir.path() + "/in.obj", out = dir.path() + "/out.obj";
  {
    std::FILE* f = std::fopen(in.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    const std::string text = testing::obj_asset_text(m);
    std::fwrite(text.data(), 1, text.size(), f);
    std::fclose(f);
  }
  auto asset = read_mesh_asset_file(in);
  ASSERT_TRUE(asset.is_ok()) << asset.status().to_string();
  ASSERT_TRUE(write_mesh_asset_file(*asset, deformed(m.V, 1), out).is_ok());
  auto back = read_mesh_asset_file(out);
  ASSERT_TRUE(back.is_ok());
  EXPECT_TRUE(same_polygons(back->polygons, m.P));
  auto missing = read_mesh_asset_file(dir.path() + "/none.obj");
  ASSERT_FALSE(missing.is_ok());
  EXPECT_EQ(missing.status().code(), ErrorCode::NotFound);
}

// A real asset: spot (Keenan Crane's cow) has texture coordinates on every corner. After a
// deformation every `vt` and `f` line is the file's own, and the positions are the new ones.
TEST(MeshAsset, SpotKeepsItsTextureCoordinates) {
  DEFORM_REQUIRE_SHARED("meshes/spot.obj");
  const std::string text = testing::read_file(testing::shared_path("meshes/spot.obj"));
  auto asset = read_mesh_asset(text, MeshFormat::Obj);
  ASSERT_TRUE(asset.is_ok()) << asset.status().to_string();
  EXPECT_EQ(asset->polygons.size(), 5856u);
  const Eigen::MatrixX3d X = deformed(positions(asset->mesh), 17);
  auto bytes = write_mesh_asset(*asset, X, MeshFormat::Obj);
  ASSERT_TRUE(bytes.is_ok());
  const auto before = testing::split_lines(text);
  const auto after = testing::split_lines(*bytes);
  ASSERT_EQ(before.size(), after.size());
  std::size_t vt = 0, kept = 0;
  for (std::size_t i = 0; i < before.size(); ++i) {
    if (testing::keyword(before[i]) == "v") continue;
    vt += testing::keyword(before[i]) == "vt";
    kept += after[i] == before[i];
    EXPECT_EQ(after[i], before[i]) << "line " << i + 1;
  }
  EXPECT_EQ(vt, 3225u);
  EXPECT_EQ(kept, before.size() - 2930);
  auto back = read_mesh(*bytes, MeshFormat::Obj);
  ASSERT_TRUE(back.is_ok());
  EXPECT_EQ(positions(*back), X);
  EXPECT_EQ(std::get<TriangleMesh>(*back).F, std::get<TriangleMesh>(asset->mesh).F);
}

}  // namespace
}  // namespace deform
