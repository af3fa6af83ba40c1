# Tests for core/linalg: the sparse solver, orderings, large vectors, the worker pool.
deform_add_test(deform_core_linalg_tests
  SOURCES
    core/linalg/huge_pages_test.cpp
    core/linalg/ordering_test.cpp
    core/linalg/sparse_cholesky_test.cpp
    core/linalg/worker_pool_test.cpp
  LIBS deform_core
  LABELS core)
