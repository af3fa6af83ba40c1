# Tests for core/interpolate: both poses reproduced, rigid pairs turned by the fraction of their
# angle (Eigen's AngleAxis as the oracle), one element against the closed form (Eigen's SVD),
# bent bars against linear interpolation, rotations past pi kept continuous, and real pairs
# (knight-dance through the surface ARAP, octopus-tet through the element ARAP, bunny-tet's frame
# time).
deform_add_test(deform_core_interpolate_tests
  SOURCES
    core/interpolate/arap_interpolation_test.cpp
  LIBS deform_core deform_scenario
  LABELS core)
