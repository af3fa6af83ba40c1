# Tests for core/common.
deform_add_test(deform_core_common_tests
  SOURCES
    core/common/status_test.cpp
  LIBS deform_core
  LABELS core)
