// "No allocation per step": counts operator new calls (tests/support/counting_new.cpp replaces
// this executable's global allocation functions) across shape matching solves of 4 and 400
// substeps.
#include <gtest/gtest.h>

#include <string>

#include "mesh/primitives.h"
#include "shape_matching/shape_matching.h"
#include "support/counting_new.h"

namespace deform {
namespace {

TEST(ShapeMatchingAllocation, SubstepsAllocateNothing) {
  const Eigen::MatrixX3d P = icosphere(3).V;
  const std::vector<int> handles{0, 7, 100, 300};
  Eigen::MatrixX3d targets(4, 3);
  for (int k = 0; k < 4; ++k) targets.row(k) = P.row(handles[static_cast<std::size_t>(k)]);
  targets.col(0).array() += 0.2;
  for (Integrator i : {Integrator::ExplicitEuler, Integrator::SymplecticEuler,
                       Integrator::ImplicitEuler, Integrator::Rk4}) {
    for (MatchMode mode : {MatchMode::Rigid, MatchMode::Linear, MatchMode::Quadratic}) {
      for (int clusters : {1, 3}) {
        const std::string label = std::to_string(static_cast<int>(i)) + "/" +
                                  std::to_string(static_cast<int>(mode)) + "/" +
                                  std::to_string(clusters);
        ShapeMatchingOptions o;
        o.integrator = i;
        o.mode = mode;
        o.clusters = clusters;
        o.gravity = 9.81;
        o.ground_y = -0.9;
        auto model = make_shape_matching_model(P, Eigen::VectorXd::Ones(P.rows()), o);
        ASSERT_TRUE(model.is_ok());
        auto deformer = (*model)->factorize(handles);
        ASSERT_TRUE(deformer.is_ok());
        auto state = (*deformer)->make_state();
        Eigen::MatrixX3d X = P;
        auto solve = [&](double seconds) {
          SolveOptions so;
          so.drive.kind = Drive::Kind::Time;
          so.drive.parameter = seconds;
          const long before = deform::testing::allocation_count();
          EXPECT_TRUE((*deformer)->solve(targets, X, so, *state).is_ok()) << label;
          return deform::testing::allocation_count() - before;
        };
        solve(1.0 / 60);
        const long a4 = solve(1.0 / 60);      // 4 substeps
        const long a400 = solve(100.0 / 60);  // 400 substeps
        EXPECT_EQ(a400, a4) << label << ": allocations grow with the substeps";
        EXPECT_LE(a4, 1) << label << ": per-solve allocations (the report's energy list)";
      }
    }
  }
}

}  // namespace
}  // namespace deform
