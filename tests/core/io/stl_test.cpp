// STL reader (ascii and binary, welding) and the binary STL writer.
#include <gtest/gtest.h>

#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>

#include "core/io/reader_test_util.h"
#include "io/mesh_io.h"
#include "mesh/primitives.h"

namespace deform {
namespace {

using namespace deform::testing;  // the reader test helpers

/// A binary STL of the given triangles (9 floats each), with `header` at the start.
std::string binary_stl(const std::vector<std::array<float, 9>>& tris, const std::string& header) {
  std::string s = header;
  s.resize(80, ' ');
  put<std::uint32_t>(s, static_cast<std::uint32_t>(tris.size()));
  for (const auto& t : tris) {
    for (int k = 0; k < 3; ++k) put<float>(s, 0.0f);
    for (float v : t) put<float>(s, v);
    put<std::uint16_t>(s, 0);
  }
  return s;
}

constexpr const char* kAsciiSquare =
    "solid square\n"
    "  facet normal 0 0 1\n"
    "    outer loop\n"
    "      vertex 0 0 0\n"
    "      vertex 1 0 0\n"
    "      vertex 1 1 0\n"
    "    endloop\n"
    "  endfacet\n"
    "  facet normal 0 0 1\n"
    "    outer loop\n"
    "      vertex 0 0 0\n"
    "      vertex 1 1 0\n"
    "      vertex -0 1 0\n"
    "    endloop\n"
    "  endfacet\n"
    "endsolid square\n";

TEST(StlReader, AsciiWeldsEqualPositionsInFirstOccurrenceOrder) {
  const auto r = stl(kAsciiSquare);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  const TriangleMesh& m = tri(r);
  ASSERT_EQ(m.vertex_count(), 4);
  ASSERT_EQ(m.face_count(), 2);
  EXPECT_EQ(m.V.row(2), Eigen::RowVector3d(1, 1, 0));
  EXPECT_EQ(m.V.row(3), Eigen::RowVector3d(0, 1, 0));  // -0 welds with 0 elsewhere
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(0, 2, 3));
}

TEST(StlReader, AsciiKeywordsAreCaseInsensitiveAndSolidsMayRepeat) {
  const std::string two = std::string(kAsciiSquare) +
                          "SOLID b\nFACET NORMAL 0 0 0\nOUTER LOOP\nVERTEX 5 5 5\nVERTEX 1 1 0\n"
                          "VERTEX 0 0 0\nENDLOOP\nENDFACET\nENDSOLID b\n";
  const auto r = stl(two);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(tri(r).vertex_count(), 5);
  EXPECT_EQ(tri(r).F.row(2), Eigen::RowVector3i(4, 2, 0));
}

TEST(StlReader, BinaryWelds) {
  const auto r =
      stl(binary_stl({{0, 0, 0, 1, 0, 0, 1, 1, 0}, {0, 0, 0, 1, 1, 0, 0, 1, 0}}, "binary"));
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  ASSERT_EQ(tri(r).vertex_count(), 4);
  EXPECT_EQ(tri(r).F.row(1), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(tri(r).V(3, 1), 1.0);
}

TEST(StlReader, BinaryWhoseHeaderStartsWithSolid) {
  const auto r = stl(binary_stl({{0, 0, 0, 1, 0, 0, 1, 1, 0}}, "solid exported by a CAD tool"));
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(tri(r).vertex_count(), 3);
  EXPECT_EQ(tri(r).face_count(), 1);
}

TEST(StlWriter, BinaryRoundTripKeepsTrianglesUpToFloatPrecision) {
  const TriangleMesh cube = cube_surface();
  const auto bytes = write_mesh(Mesh(cube), MeshFormat::Stl);
  ASSERT_TRUE(bytes.is_ok()) << bytes.status().to_string();
  EXPECT_EQ(bytes->size(), 84u + 50u * 12u);
  const auto r = stl(*bytes);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  const TriangleMesh& m = tri(r);
  ASSERT_EQ(m.vertex_count(), 8);
  ASSERT_EQ(m.face_count(), 12);
  for (int f = 0; f < 12; ++f)
    for (int k = 0; k < 3; ++k)
      EXPECT_EQ(m.V.row(m.F(f, k)), cube.V.row(cube.F(f, k))) << "face " << f;
}

TEST(StlReaderErrors, BinaryTruncated) {
  std::string s = binary_stl({{0, 0, 0, 1, 0, 0, 1, 1, 0}, {0, 0, 0, 1, 1, 0, 0, 1, 0}}, "x");
  s.resize(s.size() - 20);
  EXPECT_TRUE(fails_with(stl(s), ErrorCode::InvalidArgument,
                         {"declares 2 triangles", "ends in triangle 1", "byte offset 134"}));
}

TEST(StlReaderErrors, BinaryCountFarBeyondTheData) {
  std::string s(80, 'x');
  put<std::uint32_t>(s, 4'000'000'000u);
  s.append(100, '\0');
  EXPECT_TRUE(fails_with(stl(s), ErrorCode::InvalidArgument, {"declares 4000000000 triangles"}));
}

TEST(StlReaderErrors, BinaryNonFinite) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  EXPECT_TRUE(
      fails_with(stl(binary_stl({{0, 0, 0, 1, 0, 0, 1, 1, 0}, {0, 0, 0, 1, nan, 0, 0, 1, 0}}, "b")),
                 ErrorCode::InvalidArgument,
                 {"triangle 1", "corner 1", "byte offset " + std::to_string(84 + 50 + 24)}));
}

TEST(StlReaderErrors, AsciiNonFinite) {
  std::string s = kAsciiSquare;
  s.replace(s.find("vertex 1 1 0"), 12, "vertex 1 inf 0");
  EXPECT_TRUE(fails_with(stl(s), ErrorCode::InvalidArgument, {"line 6", "facet 0", "non-finite"}));
  s = kAsciiSquare;
  s.replace(s.find("vertex -0 1 0"), 13, "vertex nan 1 0");
  EXPECT_TRUE(fails_with(stl(s), ErrorCode::InvalidArgument, {"line 13", "facet 1", "non-finite"}));
}

TEST(StlReaderErrors, AsciiTruncated) {
  const std::string s(kAsciiSquare);
  EXPECT_TRUE(fails_with(stl(s.substr(0, s.find("endsolid"))), ErrorCode::InvalidArgument,
                         {"no endsolid", "line 15"}));
  EXPECT_TRUE(fails_with(stl(s.substr(0, s.rfind("      vertex 1 1 0\n"))),
                         ErrorCode::InvalidArgument, {"line 11", "no endsolid"}));
}

TEST(StlReaderErrors, AsciiFacetWithTwoVertices) {
  EXPECT_TRUE(fails_with(stl("solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                             "endloop\nendfacet\nendsolid a\n"),
                         ErrorCode::InvalidArgument, {"line 6", "facet 0", "2 vertices"}));
}

TEST(StlReaderErrors, AsciiStructure) {
  EXPECT_TRUE(fails_with(stl("solid a\nvertex 0 0 0\n"), ErrorCode::InvalidArgument,
                         {"line 2", "'vertex'"}));
  EXPECT_TRUE(fails_with(stl("solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0\n"),
                         ErrorCode::InvalidArgument, {"line 4", "3 coordinates"}));
}

TEST(StlReaderErrors, GarbageAndEmpty) {
  EXPECT_TRUE(fails_with(stl(""), ErrorCode::InvalidArgument, {"empty"}));
  EXPECT_TRUE(fails_with(stl("hello"), ErrorCode::InvalidArgument, {"too short"}));
  EXPECT_TRUE(fails_with(stl(garbage("", 5, 1000)), ErrorCode::InvalidArgument, {"byte offset"}));
}

TEST(StlReaderErrors, OverLongLine) {
  ReadLimits limits;
  limits.max_line_length = 50;
  EXPECT_TRUE(fails_with(stl("solid " + std::string(300, 'n') + "\n", limits),
                         ErrorCode::ResourceExhausted, {"line 1", "max_line_length"}));
}

TEST(StlReaderErrors, VertexLimit) {
  ReadLimits limits;
  limits.max_vertices = 3;
  EXPECT_TRUE(fails_with(stl(kAsciiSquare, limits), ErrorCode::ResourceExhausted,
                         {"line 13", "max_vertices"}));
}

}  // namespace
}  // namespace deform
