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

# CGAL's 2-D mean value and Wachspress coordinates as an oracle (CGAL 5.5,
# Barycentric_coordinates_2, header-only), built only where CGAL is installed (as
# bench/CMakeLists.txt finds it). CGAL_NO_PRECONDITIONS: CGAL asks for strictly convex polygons
# for Wachspress; the shared woody cage has points along its sides (cgal_oracle_test.cpp).
set(CGAL_DO_NOT_WARN_ABOUT_CMAKE_BUILD_TYPE TRUE)
find_package(CGAL QUIET)
if(CGAL_FOUND)
  deform_add_test(deform_core_ffd_cgal_tests
    SOURCES core/ffd/cgal_oracle_test.cpp
    LIBS deform_core CGAL::CGAL
    LABELS core)
  target_compile_definitions(deform_core_ffd_cgal_tests PRIVATE CGAL_NO_PRECONDITIONS)
endif()
