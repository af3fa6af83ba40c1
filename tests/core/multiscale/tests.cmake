# Tests for core/multiscale: the detail encoding, the decomposition and the method, with the
# detail figure on camelhead-nod; the armadillo-wave figure (43k vertices) is label "slow".
deform_add_test(deform_core_multiscale_tests
  SOURCES
    core/multiscale/detail_frames_test.cpp
    core/multiscale/multiscale_test.cpp
  LIBS deform_core deform_scenario
  LABELS core)

deform_add_test(deform_core_multiscale_slow_tests
  SOURCES
    core/multiscale/multiscale_slow_test.cpp
  LIBS deform_core deform_scenario
  LABELS slow)
