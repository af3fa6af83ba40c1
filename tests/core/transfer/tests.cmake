# Tests for core/transfer: the point grid against brute force; deformation transfer's exactness
# (rest pose, rigid motions, similarities, self-transfer), its energy's minimum, handles, the
# correspondence phase on meshes with a known answer, refusals; the horse with identical
# connectivity. The horse -> camel transfer with markers is the "slow" target.
deform_add_test(deform_core_transfer_tests
  SOURCES
    core/transfer/point_grid_test.cpp
    core/transfer/transfer_test.cpp
  LIBS deform_core
  LABELS core)
deform_add_test(deform_core_transfer_slow_tests
  SOURCES
    core/transfer/horse_camel_test.cpp
  LIBS deform_core
  LABELS slow)
