# Tests for core/arap2d: exactness (rest pose, rigid motions, similarities in step 1), refusals
# (non-planar meshes and targets, under-constrained components), a free component following, and
# the woody-2d-drag replay against the plain Laplacian (rigidity per triangle, no flips).
deform_add_test(deform_core_arap2d_tests
  SOURCES
    core/arap2d/arap2d_test.cpp
  LIBS deform_core deform_scenario
  LABELS core)
