# Tests for core/transfer: the point grid against brute force; deformation transfer's exactness
# (rest pose, rigid motions, similarities, self-transfer, linear maps), its energy's minimum,
# handles, components, the correspondence phase on meshes with a known answer, refusals; the
# horse with identical connectivity, and the paper's horse -> camel transfer with markers, no
# camel triangle folding over in any gallop pose (seconds in all, most of it the correspondence
# phase, so it stays in the default run).
deform_add_test(deform_core_transfer_tests
  SOURCES
    core/transfer/point_grid_test.cpp
    core/transfer/transfer_test.cpp
    core/transfer/horse_camel_test.cpp
  LIBS deform_core
  LABELS core)
