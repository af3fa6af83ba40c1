# Tests for core/shape_matching: physics against closed forms and independent fits (rigid
# motions, momenta, settling, free fall, convergence orders, stability, ground, handles, point
# clouds, clusters, mode exactness), and the cluster construction; the knight drag and the
# knight-dance and bunny-tet-push scenarios (10 simulated seconds) when ../shared is present.
deform_add_test(deform_core_shape_matching_tests
  SOURCES
    core/shape_matching/shape_matching_test.cpp
    core/shape_matching/clusters_test.cpp
  LIBS deform_core deform_scenario
  LABELS core)
# support/counting_new.cpp (for allocation_test.cpp) replaces the global allocation functions of
# the whole executable.
deform_add_test(deform_core_shape_matching_allocation_tests
  SOURCES
    core/shape_matching/allocation_test.cpp
    support/counting_new.cpp
  LIBS deform_core
  LABELS core)
