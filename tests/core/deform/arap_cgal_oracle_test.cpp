// The CGAL oracle (../shared/reference/README.md): replaying a scenario with ARAP
// spokes-and-rims, warm-started frame to frame with up to 200 iterations at tolerance 1e-6 per
// frame like the reference, must reach an energy no higher than CGAL's (+1%), and positions
// within a few times CGAL's own "still moving" figure. Also checks that our energy of CGAL's
// positions is the energy the README quotes (same definition and normalization).
#include <gtest/gtest.h>

#include "core/deform/deform_test_util.h"
#include "core/deform/scenario_replay.h"

namespace deform {
namespace {

using namespace deform::testing;

struct Oracle {
  const char* scenario;
  const char* reference;
  double energy;  // README, normalized spokes-and-rims energy of the reference
  double moving;  // README, "still moving after 800 more iterations" (rms / bbox diagonal)
};

void check(const Oracle& o) {
  DEFORM_REQUIRE_SHARED(o.scenario);
  DEFORM_REQUIRE_SHARED(o.reference);
  const Replay r = replay_scenario(o.scenario, "arap", {{"energy", "spokes_and_rims"}}, 200, 1e-6);
  ASSERT_TRUE(r.error.empty()) << r.error;
  const Eigen::MatrixX3d ref = read_reference(o.reference, r.mesh.vertex_count());
  const double ref_energy = brute_force_energy(r.mesh, ref, true);
  const double rms = rms_over_diagonal(r.X, ref, r.mesh.V);
  std::cout << "[ oracle   ] " << o.scenario << ": our energy " << r.energy << ", CGAL's "
            << ref_energy << " (README " << o.energy << "), rms/diag " << rms << " (README moving "
            << o.moving << "), " << r.frames << " frames, " << r.iterations << " iterations, "
            << r.seconds << " s\n";
  EXPECT_NEAR(ref_energy, o.energy, 0.01 * o.energy)
      << "our energy of CGAL's positions differs from the README's";
  EXPECT_LE(r.energy, 1.01 * o.energy) << o.scenario;
  EXPECT_LT(rms, 4 * o.moving) << o.scenario;
}

TEST(CgalOracle, KnightDance) {
  check({"scenarios/knight-dance.json", "reference/knight-dance.cgal-spokes-rims.f64", 0.01626,
         7.2e-3});
}

TEST(CgalOracle, Woody2dDrag) {
  check({"scenarios/woody-2d-drag.json", "reference/woody-2d-drag.cgal-spokes-rims.f64", 0.02909,
         4.5e-4});
}

}  // namespace
}  // namespace deform
