#include "mesh/repair.h"

#include <gtest/gtest.h>

#include "mesh/primitives.h"

namespace deform {
namespace {

const Repair* find(const std::vector<Repair>& rs, const std::string& kind) {
  for (const Repair& r : rs)
    if (r.kind == kind) return &r;
  return nullptr;
}

TriangleMesh with_faces(TriangleMesh m, const std::vector<Eigen::RowVector3i>& faces) {
  for (const auto& f : faces) {
    m.F.conservativeResize(m.F.rows() + 1, 3);
    m.F.row(m.F.rows() - 1) = f;
  }
  return m;
}

TEST(Repair, DropsDuplicatesAndRepeatedIdsKeepingTheFirstInOrder) {
  const TriangleMesh g = grid(2, 2);  // 9 vertices, 8 faces
  // Face 8 duplicates face 1 (reversed), face 9 repeats a vertex, face 10 duplicates face 8.
  TriangleMesh m = with_faces(
      g, {{g.F(1, 2), g.F(1, 1), g.F(1, 0)}, {0, 0, 4}, {g.F(1, 1), g.F(1, 2), g.F(1, 0)}});
  const std::vector<Repair> rs = repair_for_editing(m, validate_mesh(m));
  EXPECT_EQ(m.F, g.F);  // the originals, in their order
  ASSERT_NE(find(rs, "duplicate_faces"), nullptr);
  EXPECT_EQ(find(rs, "duplicate_faces")->count, 2);
  EXPECT_EQ(find(rs, "duplicate_faces")->first, (std::vector<int>{8, 10}));
  ASSERT_NE(find(rs, "repeated_vertex_faces"), nullptr);
  EXPECT_EQ(find(rs, "repeated_vertex_faces")->first, (std::vector<int>{9}));
  // The duplicates made edges non-manifold in the upload; not once they are dropped.
  EXPECT_EQ(find(rs, "non_manifold_edges"), nullptr);
  EXPECT_EQ(find(rs, "weightless_faces"), nullptr);
  EXPECT_NE(find(rs, "duplicate_faces")->describe().find("2 duplicate_faces (8, 10): dropped"),
            std::string::npos)
      << find(rs, "duplicate_faces")->describe();
}

TEST(Repair, KeepsWeightlessNonManifoldAndFlippedFacesAndSaysSo) {
  TriangleMesh m = grid(2, 2);
  m.V.conservativeResize(11, 3);
  m.V.row(9) << 0.5, -1e-10, 0;  // a needle's apex under edge (0, 1)
  m.V.row(10) << 0.5, 0.5, 1.0;  // a fin on edge (0, 4)
  m.F.row(3) = Eigen::RowVector3i(m.F(3, 0), m.F(3, 2), m.F(3, 1));  // flipped
  m = with_faces(m, {{0, 9, 1}, {0, 4, 10}});
  const std::vector<Repair> rs = repair_for_editing(m, validate_mesh(m));
  EXPECT_EQ(m.face_count(), 10);  // nothing dropped
  ASSERT_NE(find(rs, "weightless_faces"), nullptr);
  EXPECT_EQ(find(rs, "weightless_faces")->first, (std::vector<int>{8}));
  ASSERT_NE(find(rs, "non_manifold_edges"), nullptr);
  EXPECT_EQ(find(rs, "non_manifold_edges")->first, (std::vector<int>{0, 4}));
  ASSERT_NE(find(rs, "inconsistently_oriented_edges"), nullptr);
  EXPECT_EQ(find(rs, "inconsistently_oriented_edges")->count, 3);
}

}  // namespace
}  // namespace deform
