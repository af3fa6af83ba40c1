// OBJ reader: fixtures for each supported statement, and one test per malformed-file case
// asserting the error code and that the message names the line.
#include <gtest/gtest.h>

#include <string>

#include "core/io/reader_test_util.h"
#include "io/mesh_io.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using namespace deform::testing;  // the reader test helpers

TEST(ObjReader, TrianglesKeepFileOrder) {
  const auto r = obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\n");
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  const TriangleMesh& m = tri(r);
  ASSERT_EQ(m.vertex_count(), 4);
  ASSERT_EQ(m.face_count(), 2);
  EXPECT_EQ(m.V(3, 2), 1.0);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(0, 2, 3));
}

TEST(ObjReader, PolygonsAreFanTriangulated) {
  const auto r = obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0.5 1.5 0\nv 0 1 0\nf 1 2 3 4 5\n");
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  const TriangleMesh& m = tri(r);
  ASSERT_EQ(m.face_count(), 3);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(m.F.row(2), Eigen::RowVector3i(0, 3, 4));
}

TEST(ObjReader, NegativeIndicesAreRelativeToTheVerticesSoFar) {
  const auto r = obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 1 1 0\nf -3 -1 -2\n");
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  const TriangleMesh& m = tri(r);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(1, 3, 2));
}

TEST(ObjReader, TextureAndNormalReferencesAreIgnored) {
  const auto r =
      obj("mtllib a.mtl\no thing\ng group\ns 1\nusemtl red\n"
          "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
          "vt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\nvp 0.5\n"
          "f 1/1/1 2/2/1 3/3/1\nf 2//1 4//1 3//1\nf 1/1 2/2 4/3\nl 1 2\n# comment\n");
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  const TriangleMesh& m = tri(r);
  ASSERT_EQ(m.vertex_count(), 4);
  ASSERT_EQ(m.face_count(), 3);
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(1, 3, 2));
  EXPECT_EQ(m.F.row(2), Eigen::RowVector3i(0, 1, 3));
}

TEST(ObjReader, AcceptsCrlfTabsTrailingCommentsAndExtraVertexValues) {
  const auto r =
      obj("v\t0 0 0 1.0\r\nv 1 0 0 0.5 0.5 0.5\r\nv +0 1e0 -0 # top\r\nf 1 2 3 # face\r\n");
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(tri(r).V(2, 1), 1.0);
  EXPECT_EQ(tri(r).face_count(), 1);
}

TEST(ObjReader, ForwardReferencesResolveAtTheEnd) {
  const auto r = obj("f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n");
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(tri(r).face_count(), 1);
}

TEST(ObjReader, VerticesWithoutFacesAreAPointSet) {
  const auto r = obj("v 0 0 0\nv 1 0 0\n");
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(tri(r).vertex_count(), 2);
  EXPECT_EQ(tri(r).face_count(), 0);
}

TEST(ObjReader, DoublesRoundTripExactly) {
  const auto r = obj("v 0.1 -1.7976931348623157e308 4.9406564584124654e-324\nv 1e-400 0 0\n");
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(tri(r).V(0, 0), 0.1);
  EXPECT_EQ(tri(r).V(0, 1), -1.7976931348623157e308);
  EXPECT_EQ(tri(r).V(0, 2), 4.9406564584124654e-324);
  EXPECT_EQ(tri(r).V(1, 0), 0.0);  // underflow reads as zero
}

// --- malformed files -------------------------------------------------------------------------

TEST(ObjReaderErrors, IndexZero) {
  EXPECT_TRUE(fails_with(obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n"), ErrorCode::InvalidArgument,
                         {"line 4", "face 0", "index 0"}));
}

TEST(ObjReaderErrors, UnresolvableNegativeIndex) {
  EXPECT_TRUE(fails_with(obj("v 0 0 0\nv 1 0 0\nf -1 -2 -3\nv 0 1 0\n"), ErrorCode::InvalidArgument,
                         {"line 3", "-3", "only 2 vertices"}));
}

TEST(ObjReaderErrors, FaceIndexOutOfRange) {
  EXPECT_TRUE(fails_with(obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n"),
                         ErrorCode::InvalidArgument,
                         {"line 5", "face 1", "vertex 9", "3 vertices"}));
}

TEST(ObjReaderErrors, NanCoordinate) {
  EXPECT_TRUE(fails_with(obj("v 0 0 0\nv nan 0 0\n"), ErrorCode::InvalidArgument,
                         {"line 2", "vertex 1", "non-finite"}));
}

TEST(ObjReaderErrors, InfCoordinate) {
  EXPECT_TRUE(fails_with(obj("v 0 0 0\nv 0 0 -inf\n"), ErrorCode::InvalidArgument,
                         {"line 2", "vertex 1", "non-finite"}));
  EXPECT_TRUE(fails_with(obj("v 0 1e999 0\n"), ErrorCode::InvalidArgument,
                         {"line 1", "vertex 0", "non-finite"}));
}

TEST(ObjReaderErrors, NotANumber) {
  EXPECT_TRUE(fails_with(obj("v 0 0 0\n\nv 0 1,5 0\n"), ErrorCode::InvalidArgument,
                         {"line 3", "vertex 1", "'1,5'"}));
}

TEST(ObjReaderErrors, TooFewCoordinates) {
  EXPECT_TRUE(fails_with(obj("v 0 0\n"), ErrorCode::InvalidArgument,
                         {"line 1", "vertex 0", "2 coordinates"}));
}

TEST(ObjReaderErrors, FaceWithTwoVertices) {
  EXPECT_TRUE(fails_with(obj("v 0 0 0\nv 1 0 0\nf 1 2\n"), ErrorCode::InvalidArgument,
                         {"line 3", "face 0", "2 vertices"}));
}

TEST(ObjReaderErrors, BadVertexReference) {
  EXPECT_TRUE(fails_with(obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x3\n"), ErrorCode::InvalidArgument,
                         {"line 4", "'x3'"}));
}

TEST(ObjReaderErrors, OverLongLine) {
  ReadLimits limits;
  limits.max_line_length = 64;
  const std::string text = "v 0 0 0\n# " + std::string(100, 'x') + "\nv 1 0 0\n";
  EXPECT_TRUE(fails_with(obj(text, limits), ErrorCode::ResourceExhausted,
                         {"line 2", "64", "max_line_length"}));
}

TEST(ObjReaderErrors, HugeFileWithoutNewlineFailsOnTheLineLimit) {
  ReadLimits limits;
  limits.max_line_length = 1000;
  const std::string text(10'000'000, '7');
  EXPECT_TRUE(fails_with(obj(text, limits), ErrorCode::ResourceExhausted, {"line 1"}));
}

TEST(ObjReaderErrors, VertexLimit) {
  ReadLimits limits;
  limits.max_vertices = 2;
  EXPECT_TRUE(fails_with(obj("v 0 0 0\nv 1 0 0\nv 0 1 0\n", limits), ErrorCode::ResourceExhausted,
                         {"line 3", "max_vertices"}));
}

TEST(ObjReaderErrors, FaceLimitCountsTriangles) {
  ReadLimits limits;
  limits.max_faces = 2;
  EXPECT_TRUE(fails_with(obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 2 0\nf 1 2 3 4 5\n", limits),
                         ErrorCode::ResourceExhausted, {"line 6", "max_faces"}));
}

TEST(ObjReaderErrors, EmptyAndCommentOnlyFiles) {
  EXPECT_TRUE(fails_with(obj(""), ErrorCode::InvalidArgument, {"empty"}));
  EXPECT_TRUE(fails_with(obj("# nothing\n\n"), ErrorCode::InvalidArgument, {"no vertices"}));
}

TEST(ObjReaderErrors, BinaryGarbage) {
  const auto r = obj(garbage("", 12345, 4096));
  // Random bytes have no valid "v" statement: either no vertices, or a bad statement.
  EXPECT_TRUE(fails_with(r, ErrorCode::InvalidArgument, {}));
}

}  // namespace
}  // namespace deform
