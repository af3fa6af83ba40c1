// The long CGAL-oracle replays (label "slow"; see arap_cgal_oracle_test.cpp for the method).
#include <gtest/gtest.h>

#include "core/deform/deform_test_util.h"
#include "core/deform/scenario_replay.h"

namespace deform {
namespace {

using namespace deform::testing;

TEST(CgalOracleSlow, CamelheadNod) {
  DEFORM_REQUIRE_SHARED("scenarios/camelhead-nod.json");
  const Replay r = replay_scenario("scenarios/camelhead-nod.json", "arap",
                                   {{"energy", "spokes_and_rims"}}, 200, 1e-6);
  ASSERT_TRUE(r.error.empty()) << r.error;
  const Eigen::MatrixX3d ref =
      read_reference("reference/camelhead-nod.cgal-spokes-rims.f64", r.mesh.vertex_count());
  const double ref_energy = brute_force_energy(r.mesh, ref, true);
  const double rms = rms_over_diagonal(r.X, ref, r.mesh.V);
  std::cout << "[ oracle   ] camelhead-nod: our energy " << r.energy << ", CGAL's " << ref_energy
            << ", rms/diag " << rms << ", " << r.iterations << " iterations, " << r.seconds
            << " s\n";
  EXPECT_NEAR(ref_energy, 0.000826, 0.01 * 0.000826);
  EXPECT_LE(r.energy, 1.01 * 0.000826);
  EXPECT_LT(rms, 4 * 2.9e-4);
}

// No bunny-ears test: ../shared/reference/bunny-ears.cgal-spokes-rims.f64 is the rest mesh (max
// difference 5.5e-5, float noise; energy 4.9e-9): CGAL's preprocessing failed on bunny.obj,
// whose unreferenced vertices leave components without a control vertex, and deform() then
// silently did nothing, so it is not an oracle (the README does not list it either).

}  // namespace
}  // namespace deform
