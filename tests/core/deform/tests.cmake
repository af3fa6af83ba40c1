# Tests for core/deform: groups, constraint elimination, rotation fitting, the deformers and
# their registry. Fast (generated meshes plus the small real meshes); the long CGAL-oracle
# replays are in deform_core_deform_slow_tests (label "slow").
# support/counting_new.cpp (for deformer_allocation_test.cpp) replaces the global allocation
# functions of the whole executable.
deform_add_test(deform_core_deform_tests
  SOURCES
    core/deform/groups_test.cpp
    core/deform/constraint_split_test.cpp
    core/deform/rotation_fit_test.cpp
    core/deform/anderson_test.cpp
    core/deform/arap_test.cpp
    core/deform/arap_elements_test.cpp
    core/deform/laplacian_editing_test.cpp
    core/deform/lse_test.cpp
    core/deform/methods_test.cpp
    core/deform/free_components_test.cpp
    core/deform/arap_cgal_oracle_test.cpp
    core/deform/deformer_allocation_test.cpp
    support/counting_new.cpp
  LIBS deform_core deform_scenario
  LABELS core)

# The longer replays (camelhead-nod, 11k vertices, ~5000 iterations: ~10 s): scripts/test.sh
# leaves label "slow" out (-LE slow); run them with `scripts/test.sh --slow` or `ctest -L slow`.
deform_add_test(deform_core_deform_slow_tests
  SOURCES
    core/deform/arap_cgal_oracle_slow_test.cpp
  LIBS deform_core deform_scenario
  LABELS slow)
