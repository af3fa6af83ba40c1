# Tests for core/ffd: the shared coordinates model, cages, and each coordinate type against its
# oracles (partition of unity, linear precision, interpolation, positivity, the independent mean
# value coordinates of ../shared/reference and, where installed, CGAL's 2-D coordinates).
deform_add_test(deform_core_ffd_tests
  SOURCES
    core/ffd/coordinates_test.cpp
    core/ffd/cage_test.cpp
    core/ffd/mvc_test.cpp
    core/ffd/wachspress_test.cpp
    core/ffd/lattice_test.cpp
    core/ffd/barycentric_test.cpp
    core/ffd/harmonic_test.cpp
  LIBS deform_core deform_scenario
  LABELS core)
