# Tests for core/mesh: components, building meshes from arrays, validation (which also checks
# the real shared meshes, read with core/io).
deform_add_test(deform_core_mesh_tests
  SOURCES
    core/mesh/components_test.cpp
    core/mesh/mesh_arrays_test.cpp
    core/mesh/validate_test.cpp
    core/mesh/repair_test.cpp
  LIBS deform_core
  LABELS core)
