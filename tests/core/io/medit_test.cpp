// MEDIT .mesh reader: surface and volume files, skipped blocks, and malformed files.
#include <gtest/gtest.h>

#include <string>

#include "core/io/reader_test_util.h"
#include "io/mesh_io.h"

namespace deform {
namespace {

using namespace deform::testing;  // the reader test helpers

constexpr const char* kTet =
    "MeshVersionFormatted 1\n"
    "Dimension 3\n"
    "Vertices\n"
    "5\n"
    "0 0 0 1\n"
    "1 0 0 1\n"
    "0 1 0 1\n"
    "0 0 1 1\n"
    "1 1 1 2\n"
    "# a comment between blocks\n"
    "Edges\n"
    "2\n"
    "1 2 0\n"
    "2 3 0\n"
    "Triangles\n"
    "2\n"
    "1 3 2 0\n"
    "1 2 4 0\n"
    "Corners 1 5\n"
    "Tetrahedra\n"
    "2\n"
    "1 2 3 4 0\n"
    "2 3 4 5 7\n"
    "Ridges\n"
    "0\n"
    "End\n";

TEST(MeditReader, TetrahedraGiveATetMesh) {
  const auto r = medit(kTet);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  ASSERT_TRUE(is_volume(*r));
  const TetMesh& m = std::get<TetMesh>(*r);
  ASSERT_EQ(m.vertex_count(), 5);
  ASSERT_EQ(m.tet_count(), 2);
  EXPECT_EQ(m.T.row(1), Eigen::RowVector4i(1, 2, 3, 4));
  ASSERT_EQ(m.F.rows(), 2);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 2, 1));
  EXPECT_EQ(m.V.row(4), Eigen::RowVector3d(1, 1, 1));
}

TEST(MeditReader, TrianglesOnlyGiveATriangleMesh) {
  const auto r = medit(
      "MeshVersionFormatted 2 Dimension 3 Vertices 4 0 0 0 0 1 0 0 0 1 1 0 0 0 1 0 0\n"
      "Quadrilaterals 1 1 2 3 4 0\nTriangles 1\n1 2 3 5\n End");
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  ASSERT_FALSE(is_volume(*r));
  const TriangleMesh& m = std::get<TriangleMesh>(*r);
  ASSERT_EQ(m.face_count(), 3);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(m.F.row(2), Eigen::RowVector3i(0, 1, 2));
}

TEST(MeditReaderErrors, IndexOutOfRange) {
  std::string s = kTet;
  s.replace(s.find("2 3 4 5 7"), 9, "2 3 4 6 7");
  EXPECT_TRUE(
      fails_with(medit(s), ErrorCode::InvalidArgument, {"line 23", "tetrahedron 1", "vertex 6"}));
  s = kTet;
  s.replace(s.find("1 3 2 0"), 7, "0 3 2 0");
  EXPECT_TRUE(
      fails_with(medit(s), ErrorCode::InvalidArgument, {"line 17", "triangle 0", "vertex 0"}));
}

TEST(MeditReaderErrors, NanAndInf) {
  std::string s = kTet;
  s.replace(s.find("1 1 1 2"), 7, "1 nan 1 2");
  EXPECT_TRUE(
      fails_with(medit(s), ErrorCode::InvalidArgument, {"line 9", "vertex 4", "non-finite"}));
  s = kTet;
  s.replace(s.find("0 1 0 1"), 7, "0 1 -inf 1");
  EXPECT_TRUE(
      fails_with(medit(s), ErrorCode::InvalidArgument, {"line 7", "vertex 2", "non-finite"}));
}

TEST(MeditReaderErrors, Truncated) {
  const std::string s = kTet;
  EXPECT_TRUE(fails_with(medit(s.substr(0, s.find("0 0 1 1"))), ErrorCode::InvalidArgument,
                         {"expected 5 vertices", "got 3", "line 7"}));
  EXPECT_TRUE(fails_with(medit(s.substr(0, s.find("2 3 4 5 7"))), ErrorCode::InvalidArgument,
                         {"expected 2 tetrahedra", "got 1", "line 22"}));
  EXPECT_TRUE(fails_with(medit(s.substr(0, s.find("End"))), ErrorCode::InvalidArgument,
                         {"without End", "line 25"}));
}

TEST(MeditReaderErrors, CountsFarBeyondTheData) {
  EXPECT_TRUE(
      fails_with(medit("MeshVersionFormatted 1\nDimension 3\nVertices\n40000000\n0 0 0 0\n"),
                 ErrorCode::InvalidArgument, {"expected 40000000 vertices", "got 1"}));
  EXPECT_TRUE(
      fails_with(medit("MeshVersionFormatted 1\nDimension 3\nVertices\n4000000000\n0 0 0 0\n"),
                 ErrorCode::ResourceExhausted, {"line 4", "max_vertices"}));
}

TEST(MeditReaderErrors, ElementWithTooFewIds) {
  std::string s = kTet;
  s.replace(s.find("1 2 4 0"), 7, "1 2");
  EXPECT_TRUE(fails_with(medit(s), ErrorCode::InvalidArgument,
                         {"line 19", "expected 2 triangles", "'Corners'"}));
}

TEST(MeditReaderErrors, BadHeaderAndUnsupportedParts) {
  EXPECT_TRUE(fails_with(medit("Vertices 0\n"), ErrorCode::InvalidArgument,
                         {"line 1", "MeshVersionFormatted"}));
  EXPECT_TRUE(fails_with(medit("MeshVersionFormatted 1\nDimension 2\n"), ErrorCode::Unimplemented,
                         {"line 2", "Dimension 2"}));
  EXPECT_TRUE(fails_with(medit("MeshVersionFormatted 1\nDimension 3\nVertices 1 0 0 0 0\n"
                               "Hexahedra 1 1 1 1 1 1 1 1 1 0\nEnd\n"),
                         ErrorCode::Unimplemented, {"line 4", "Hexahedra"}));
  EXPECT_TRUE(fails_with(medit("MeshVersionFormatted 1\nDimension 3\nTriangles 0\nEnd\n"),
                         ErrorCode::InvalidArgument, {"line 3", "before the Vertices"}));
  EXPECT_TRUE(
      fails_with(medit("MeshVersionFormatted 1\nDimension 3\nVertices 1 0 0 0 0\n1.5\nEnd\n"),
                 ErrorCode::InvalidArgument, {"line 4", "'1.5'"}));
}

TEST(MeditReaderErrors, EmptyAndGarbage) {
  EXPECT_TRUE(fails_with(medit(""), ErrorCode::InvalidArgument, {"empty"}));
  EXPECT_TRUE(fails_with(medit("  \n # nothing\n"), ErrorCode::InvalidArgument, {"empty"}));
  EXPECT_TRUE(fails_with(medit(garbage("MeshVersionFormatted 1\n", 11, 2000)),
                         ErrorCode::InvalidArgument, {"line "}));
}

TEST(MeditReaderErrors, OverLongLine) {
  ReadLimits limits;
  limits.max_line_length = 40;
  EXPECT_TRUE(fails_with(medit("MeshVersionFormatted 1\n#" + std::string(80, '#') + "\n", limits),
                         ErrorCode::ResourceExhausted, {"line 2", "max_line_length"}));
}

TEST(MeditReaderErrors, TetLimit) {
  ReadLimits limits;
  limits.max_tets = 1;
  EXPECT_TRUE(
      fails_with(medit(kTet, limits), ErrorCode::ResourceExhausted, {"line 21", "max_tets"}));
}

}  // namespace
}  // namespace deform
