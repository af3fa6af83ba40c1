# Tests for core/laplacian: the operators, adjacency, mass matrices and the input checks.
deform_add_test(deform_core_laplacian_tests
  SOURCES
    core/laplacian/adjacency_test.cpp
    core/laplacian/cotan_laplacian_test.cpp
    core/laplacian/mass_matrix_test.cpp
    core/laplacian/mesh_checks_test.cpp
    core/laplacian/tet_laplacian_test.cpp
    core/laplacian/uniform_laplacian_test.cpp
  LIBS deform_core
  LABELS core)
