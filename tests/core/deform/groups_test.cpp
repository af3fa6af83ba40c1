#include "deform/groups.h"

#include <gtest/gtest.h>

#include "mesh/primitives.h"

namespace deform {
namespace {

TEST(GroupSet, ConstrainedVerticesAreSortedAndRowsMapBack) {
  const TriangleMesh m = grid(3, 3);
  auto set = GroupSet::create(
      {{"hand", GroupRole::Handle, {15, 2}}, {"feet", GroupRole::Fixed, {0, 1}}}, m.vertex_count());
  ASSERT_TRUE(set.is_ok()) << set.status().to_string();
  EXPECT_EQ(set->constrained(), (std::vector<int>{0, 1, 2, 15}));
  EXPECT_EQ(set->rows(0), (std::vector<int>{3, 2}));
  EXPECT_EQ(set->find("feet"), 1);
  EXPECT_EQ(set->find("nose"), -1);

  Eigen::MatrixX3d targets = set->rest_targets(m.V);
  Affine A = Affine::Zero();
  A.leftCols<3>().setIdentity();
  A(0, 3) = 2.0;  // translate by +2 in x
  ASSERT_TRUE(set->set_affine(0, A, m.V, targets).is_ok());
  EXPECT_DOUBLE_EQ(targets(3, 0), m.V(15, 0) + 2.0);
  EXPECT_DOUBLE_EQ(targets(2, 0), m.V(2, 0) + 2.0);
  EXPECT_DOUBLE_EQ(targets(0, 0), m.V(0, 0));  // fixed group untouched
  EXPECT_EQ(set->set_affine(1, A, m.V, targets).code(), ErrorCode::InvalidArgument);
}

TEST(GroupSet, AnOverflowingTransformIsRefusedAndChangesNothing) {
  const TriangleMesh m = grid(3, 3);  // vertices in [0, 1]^2: vertex 0 at the origin
  auto set = GroupSet::create({{"hand", GroupRole::Handle, {0, 15}}}, m.vertex_count());
  ASSERT_TRUE(set.is_ok());
  Eigen::MatrixX3d targets = set->rest_targets(m.V);
  const Eigen::MatrixX3d before = targets;
  Affine A = Affine::Zero();
  A(0, 0) = 1e308;
  A(0, 3) = 1e308;  // finite entries; vertex 0 stays finite (x = 0), vertex 15 overflows
  const Status s = set->set_affine(0, A, m.V, targets);
  ASSERT_EQ(s.code(), ErrorCode::InvalidArgument);
  EXPECT_NE(s.message().find("vertex 15 to a non-finite position"), std::string::npos)
      << s.message();
  EXPECT_EQ(targets, before);
}

TEST(GroupSet, RejectsOverlapsDuplicatesAndOutOfRange) {
  const int n = 10;
  // No group at all is an empty constraint set (for the methods that take one).
  auto none = GroupSet::create({}, n);
  ASSERT_TRUE(none.is_ok());
  EXPECT_TRUE(none->constrained().empty());
  EXPECT_FALSE(GroupSet::create({{"a", GroupRole::Fixed, {}}}, n).is_ok());
  EXPECT_FALSE(GroupSet::create({{"a", GroupRole::Fixed, {1, 1}}}, n).is_ok());
  EXPECT_FALSE(GroupSet::create({{"a", GroupRole::Fixed, {10}}}, n).is_ok());
  EXPECT_FALSE(GroupSet::create({{"a", GroupRole::Fixed, {-1}}}, n).is_ok());
  EXPECT_FALSE(
      GroupSet::create({{"a", GroupRole::Fixed, {1}}, {"a", GroupRole::Handle, {2}}}, n).is_ok());
  const auto overlap =
      GroupSet::create({{"a", GroupRole::Fixed, {1, 2}}, {"b", GroupRole::Handle, {2}}}, n);
  ASSERT_FALSE(overlap.is_ok());
  EXPECT_NE(overlap.status().message().find("vertex 2 is in both group 'a' and group 'b'"),
            std::string::npos);
}

TEST(GroupSet, ImplicitFixedVerticesAreConstrainedAtRest) {
  auto set = GroupSet::create({{"h", GroupRole::Handle, {4}}}, 10, {2, 4, 9});
  ASSERT_TRUE(set.is_ok());
  EXPECT_EQ(set->constrained(), (std::vector<int>{2, 4, 9}));  // 4 stays the handle's
  EXPECT_EQ(set->rows(0), (std::vector<int>{1}));
}

TEST(GroupSet, ExplicitPositionsNeedOneRowPerVertex) {
  auto set = GroupSet::create({{"h", GroupRole::Handle, {4, 7}}}, 10);
  ASSERT_TRUE(set.is_ok());
  Eigen::MatrixX3d targets = Eigen::MatrixX3d::Zero(2, 3);
  Eigen::MatrixX3d P(2, 3);
  P << 1, 2, 3, 4, 5, 6;
  ASSERT_TRUE(set->set_positions(0, P, targets).is_ok());
  EXPECT_EQ(targets(1, 2), 6.0);  // vertex 7 is row 1
  EXPECT_EQ(set->set_positions(0, Eigen::MatrixX3d::Zero(3, 3), targets).code(),
            ErrorCode::InvalidArgument);
  P(0, 0) = std::nan("");
  EXPECT_EQ(set->set_positions(0, P, targets).code(), ErrorCode::InvalidArgument);
}

}  // namespace
}  // namespace deform
