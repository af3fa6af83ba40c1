// The detail figure on armadillo-wave (43k vertices, 60 frames; label "slow").
#include <gtest/gtest.h>

#include "core/multiscale/detail_change.h"

namespace deform {
namespace {

using namespace deform::testing;

TEST(MultiscaleSlow, KeepsDetailBetterThanLaplacianEditingOnArmadilloWave) {
  expect_keeps_detail_better("scenarios/armadillo-wave.json", {});
}

TEST(MultiscaleSlow, KeepsDetailBetterThanLaplacianEditingOnArmadilloWaveWithAnArapBase) {
  expect_keeps_detail_better("scenarios/armadillo-wave.json", {{"base", "arap"}});
}

TEST(MultiscaleSlow, DetailAtLargerScalesOnArmadilloWave) {
  print_detail_change("scenarios/armadillo-wave.json", {{"scale", "2"}});
  print_detail_change("scenarios/armadillo-wave.json", {{"scale", "4"}});
  print_detail_change("scenarios/armadillo-wave.json", {{"base", "arap"}, {"scale", "4"}});
}

}  // namespace
}  // namespace deform
