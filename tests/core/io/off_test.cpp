// OFF reader: header variants, polygons, comments, and malformed files.
#include <gtest/gtest.h>

#include <chrono>
#include <string>

#include "core/io/reader_test_util.h"
#include "io/mesh_io.h"

namespace deform {
namespace {

using namespace deform::testing;  // the reader test helpers

TEST(OffReader, PlainTriangles) {
  const auto r = off("OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 2 3\n");
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  ASSERT_EQ(tri(r).vertex_count(), 4);
  EXPECT_EQ(tri(r).F.row(1), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(tri(r).V(3, 2), 1.0);
}

TEST(OffReader, CountsOnTheHeaderLineAndComments) {
  const auto r =
      off("# leading comment\nOFF 3 1 3 # counts here\n\n# c\n0 0 0\n1 0 0 # v\n0 1 0\n3 2 1 0\n");
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(tri(r).F.row(0), Eigen::RowVector3i(2, 1, 0));
}

TEST(OffReader, ColoursAndNormalsAreIgnored) {
  const auto c = off(
      "COFF\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2 10 20 30\n");
  ASSERT_TRUE(c.is_ok()) << c.status().to_string();
  EXPECT_EQ(tri(c).V(1, 0), 1.0);
  EXPECT_EQ(tri(c).V(1, 1), 0.0);
  const auto n = off("NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n");
  ASSERT_TRUE(n.is_ok()) << n.status().to_string();
  EXPECT_EQ(tri(n).face_count(), 1);
  EXPECT_TRUE(off("STCNOFF\n3 1 0\n0 0 0 0 0 1 1 1 1 1 0 0\n1 0 0 0 0 1 1 1 1 1 0 0\n0 1 0 0 0 1 1 "
                  "1 1 1 0 0\n3 0 1 2\n")
                  .is_ok());
}

TEST(OffReader, PolygonsAreFanTriangulated) {
  const auto r = off("OFF\n5 1 0\n0 0 0\n1 0 0\n1 1 0\n0.5 1.5 0\n0 1 0\n5 0 1 2 3 4\n");
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  ASSERT_EQ(tri(r).face_count(), 3);
  EXPECT_EQ(tri(r).F.row(2), Eigen::RowVector3i(0, 3, 4));
}

TEST(OffReaderErrors, FaceIndexOutOfRange) {
  EXPECT_TRUE(fails_with(off("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n"),
                         ErrorCode::InvalidArgument, {"line 6", "face 0", "vertex 3"}));
  EXPECT_TRUE(fails_with(off("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n"),
                         ErrorCode::InvalidArgument, {"line 6", "vertex -1"}));
}

TEST(OffReaderErrors, NanAndInfCoordinates) {
  EXPECT_TRUE(fails_with(off("OFF\n3 0 0\n0 0 0\nNaN 0 0\n0 1 0\n"), ErrorCode::InvalidArgument,
                         {"line 4", "vertex 1", "non-finite"}));
  EXPECT_TRUE(fails_with(off("OFF\n3 0 0\n0 0 0\n1 0 0\n0 inf 0\n"), ErrorCode::InvalidArgument,
                         {"line 5", "vertex 2", "non-finite"}));
}

TEST(OffReaderErrors, TruncatedVertices) {
  EXPECT_TRUE(fails_with(off("OFF\n502 1000 0\n0 0 0\n1 0 0\n"), ErrorCode::InvalidArgument,
                         {"expected 502 vertices", "after 2", "line 4"}));
}

TEST(OffReaderErrors, TruncatedFaces) {
  EXPECT_TRUE(fails_with(off("OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
                         ErrorCode::InvalidArgument, {"expected 2 faces", "after 1", "line 6"}));
}

TEST(OffReaderErrors, HeaderCountsFarBeyondTheDataFailFast) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = off("OFF\n40000000 80000000 0\n0 0 0\n1 0 0\n0 1 0\n");
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_TRUE(fails_with(r, ErrorCode::InvalidArgument, {"expected 40000000 vertices", "after 3"}));
  EXPECT_LT(seconds, 0.1);
  EXPECT_TRUE(fails_with(off("OFF\n4000000000 1 0\n0 0 0\n"), ErrorCode::ResourceExhausted,
                         {"line 2", "max_vertices"}));
}

TEST(OffReaderErrors, FaceWithTwoVertices) {
  EXPECT_TRUE(fails_with(off("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n"),
                         ErrorCode::InvalidArgument, {"line 6", "face 0", "2 vertices"}));
}

TEST(OffReaderErrors, FaceListsFewerIndicesThanItDeclares) {
  EXPECT_TRUE(fails_with(off("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n"),
                         ErrorCode::InvalidArgument, {"line 6", "declares 4", "lists 3"}));
}

TEST(OffReaderErrors, HugeDeclaredPolygon) {
  EXPECT_TRUE(fails_with(off("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4000000000 0 1 2\n"),
                         ErrorCode::InvalidArgument, {"line 6", "4000000000"}));
}

TEST(OffReaderErrors, BadHeaders) {
  EXPECT_TRUE(fails_with(off("PLY\n3 1 0\n"), ErrorCode::InvalidArgument, {"line 1", "'PLY'"}));
  EXPECT_TRUE(
      fails_with(off("OFF\nthree 1 0\n"), ErrorCode::InvalidArgument, {"line 2", "'three'"}));
  EXPECT_TRUE(fails_with(off("4OFF\n3 1 0\n"), ErrorCode::Unimplemented, {"4OFF"}));
  EXPECT_TRUE(fails_with(off("OFF BINARY\n"), ErrorCode::Unimplemented, {"binary"}));
  EXPECT_TRUE(fails_with(off("OFF\n"), ErrorCode::InvalidArgument, {"counts"}));
}

TEST(OffReaderErrors, EmptyFileAndNoVertices) {
  EXPECT_TRUE(fails_with(off(""), ErrorCode::InvalidArgument, {"empty"}));
  EXPECT_TRUE(fails_with(off("   \n# only a comment\n"), ErrorCode::InvalidArgument, {"empty"}));
  EXPECT_TRUE(fails_with(off("OFF\n0 0 0\n"), ErrorCode::InvalidArgument, {"no vertices"}));
}

TEST(OffReaderErrors, OverLongLine) {
  ReadLimits limits;
  limits.max_line_length = 32;
  EXPECT_TRUE(fails_with(
      off("OFF\n3 1 0\n0 0 0\n1 0 0 " + std::string(64, '1') + "\n0 1 0\n3 0 1 2\n", limits),
      ErrorCode::ResourceExhausted, {"line 4", "max_line_length"}));
}

TEST(OffReaderErrors, BinaryGarbage) {
  EXPECT_TRUE(fails_with(off(garbage("OFF\n", 99, 2048)), ErrorCode::InvalidArgument, {"line "}));
}

}  // namespace
}  // namespace deform
