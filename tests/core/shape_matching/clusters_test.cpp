// core/shape_matching/clusters: coverage, counts, the overlap's effect, determinism.
#include "shape_matching/clusters.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "mesh/primitives.h"

namespace deform {
namespace {

// How many clusters hold each point.
std::vector<int> multiplicity(const std::vector<std::vector<int>>& clusters, Eigen::Index n) {
  std::vector<int> k(static_cast<std::size_t>(n), 0);
  for (const auto& c : clusters)
    for (int i : c) ++k[static_cast<std::size_t>(i)];
  return k;
}

TEST(OverlappingClusters, CoverEveryPointAndGrowWithTheOverlap) {
  const Eigen::MatrixX3d P = torus(24, 8, 2.0, 0.5).V;
  const Eigen::VectorXd m = Eigen::VectorXd::Ones(P.rows());
  std::size_t previous_members = 0;
  for (double overlap : {0.0, 0.2, 0.5, 1.0}) {
    auto c = overlapping_clusters(P, m, 6, overlap);
    ASSERT_TRUE(c.is_ok());
    EXPECT_LE(c->size(), 6u);
    EXPECT_GE(c->size(), 2u);
    const std::vector<int> k = multiplicity(*c, P.rows());
    EXPECT_GE(*std::min_element(k.begin(), k.end()), 1) << overlap;
    if (overlap == 0) {
      EXPECT_EQ(*std::max_element(k.begin(), k.end()), 1);  // a partition
    }
    std::size_t members = 0;
    for (const auto& cl : *c) {
      EXPECT_TRUE(std::is_sorted(cl.begin(), cl.end()));
      members += cl.size();
    }
    EXPECT_GE(members, previous_members) << overlap;
    if (overlap > 0) {
      EXPECT_GT(members, static_cast<std::size_t>(P.rows())) << overlap;
    }
    previous_members = members;
  }
}

TEST(OverlappingClusters, OneClusterHoldsEverythingAndResultsAreDeterministic) {
  const Eigen::MatrixX3d P = icosphere(2).V;
  const Eigen::VectorXd m = Eigen::VectorXd::Ones(P.rows());
  auto one = overlapping_clusters(P, m, 1, 0.3);
  ASSERT_TRUE(one.is_ok());
  ASSERT_EQ(one->size(), 1u);
  EXPECT_EQ(static_cast<Eigen::Index>((*one)[0].size()), P.rows());
  auto a = overlapping_clusters(P, m, 8, 0.3), b = overlapping_clusters(P, m, 8, 0.3);
  ASSERT_TRUE(a.is_ok() && b.is_ok());
  EXPECT_EQ(*a, *b);
  // More clusters than distinct points: at most one per point.
  Eigen::MatrixX3d same = Eigen::MatrixX3d::Zero(5, 3);
  auto c = overlapping_clusters(same, Eigen::VectorXd::Ones(5), 4, 0.3);
  ASSERT_TRUE(c.is_ok());
  EXPECT_EQ(c->size(), 1u);
}

TEST(OverlappingClusters, RefusesBadArguments) {
  const Eigen::MatrixX3d P = icosphere(1).V;
  const Eigen::VectorXd m = Eigen::VectorXd::Ones(P.rows());
  EXPECT_FALSE(overlapping_clusters(P, m, 0, 0.3).is_ok());
  EXPECT_FALSE(overlapping_clusters(P, m, 2, -1).is_ok());
  EXPECT_FALSE(overlapping_clusters(P, Eigen::VectorXd::Ones(3), 2, 0.3).is_ok());
}

}  // namespace
}  // namespace deform
