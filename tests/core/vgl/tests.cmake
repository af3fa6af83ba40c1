# Tests for core/vgl: the volumetric graph (closedness, inside test, graph invariants) and the
# method's properties (rigid motions, rest pose, volume and folds on the shared armadillo-wave
# against plain Laplacian editing).
deform_add_test(deform_core_vgl_tests
  SOURCES
    core/vgl/inner_graph_test.cpp
    core/vgl/vgl_test.cpp
  LIBS deform_core deform_scenario
  LABELS core)

# The armadillo-wave measurement (three replays of 43k vertices): label "slow".
deform_add_test(deform_core_vgl_slow_tests
  SOURCES core/vgl/vgl_armadillo_slow_test.cpp
  LIBS deform_core deform_scenario
  LABELS slow)
