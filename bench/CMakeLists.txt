# Google Benchmark executables (build/bin). They read ../shared (scenarios and meshes) and skip a
# benchmark whose data is absent.
get_filename_component(deform_bench_shared "${PROJECT_SOURCE_DIR}/../shared" ABSOLUTE)
if(NOT EXISTS "${deform_bench_shared}/scenarios" AND EXISTS "/work/shared/scenarios")
  set(deform_bench_shared "/work/shared")
endif()

# bench_cholesky_fair.cpp calls CHOLMOD directly (BM_CholeskyFair).
add_executable(deform_bench_core bench_core.cpp bench_cholesky_fair.cpp)
target_include_directories(deform_bench_core PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(deform_bench_core PRIVATE DEFORM_SHARED_DIR="${deform_bench_shared}")
target_link_libraries(deform_bench_core PRIVATE deform_core deform_scenario benchmark::benchmark deform_warnings
  CHOLMOD::CHOLMOD ${CMAKE_DL_LIBS})

# Free-form deformation: cage validation and the cage coordinates' weights (bench_ffd.cpp).
add_executable(deform_bench_ffd bench_ffd.cpp)
target_include_directories(deform_bench_ffd PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(deform_bench_ffd PRIVATE DEFORM_SHARED_DIR="${deform_bench_shared}")
target_link_libraries(deform_bench_ffd PRIVATE deform_core deform_scenario benchmark::benchmark
  deform_warnings)

# arap2d on the planar scenarios: the per-frame solve and the precompute (bench_arap2d.cpp).
add_executable(deform_bench_arap2d bench_arap2d.cpp)
target_include_directories(deform_bench_arap2d PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(deform_bench_arap2d PRIVATE DEFORM_SHARED_DIR="${deform_bench_shared}")
target_link_libraries(deform_bench_arap2d PRIVATE deform_core deform_scenario benchmark::benchmark
  deform_warnings)

# shape_matching frames per integrator on the shared meshes (bench_shape_matching.cpp).
add_executable(deform_bench_shape_matching bench_shape_matching.cpp)
target_include_directories(deform_bench_shape_matching PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(deform_bench_shape_matching PRIVATE
  DEFORM_SHARED_DIR="${deform_bench_shared}")
target_link_libraries(deform_bench_shape_matching PRIVATE deform_core deform_scenario
  benchmark::benchmark deform_warnings)

# The shape-to-shape methods: transfer, interpolate, register, each with a same-run baseline
# (bench_shape.cpp).
add_executable(deform_bench_shape bench_shape.cpp)
target_include_directories(deform_bench_shape PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(deform_bench_shape PRIVATE DEFORM_SHARED_DIR="${deform_bench_shared}")
target_link_libraries(deform_bench_shape PRIVATE deform_core deform_scenario benchmark::benchmark
  deform_warnings)

# Optional peer benchmark: CGAL's Surface_mesh_deformation against our ARAP in the same process
# run (bench_cgal.cpp, bench/README.md). Built only when CGAL is installed (Debian:
# `apt-get install libcgal-dev`; not in scripts/install-deps.sh). CGAL is header-only: the cost
# is this one translation unit, which is slow to compile (~1 min); without CGAL nothing changes.
option(DEFORM_BUILD_PEER_BENCH "Build deform_bench_peer (CGAL peer benchmark) when CGAL is found" ON)
if(DEFORM_BUILD_PEER_BENCH)
  set(CGAL_DO_NOT_WARN_ABOUT_CMAKE_BUILD_TYPE TRUE)
  find_package(CGAL QUIET)
  if(CGAL_FOUND)
    # A second find_package(CGAL) in one configure (tests/core/ffd/tests.cmake finds it first)
    # returns before adding CGAL's module directory to the path.
    list(APPEND CMAKE_MODULE_PATH ${CGAL_MODULES_DIR})
    include(CGAL_Eigen3_support)
  endif()
  if(CGAL_FOUND AND TARGET CGAL::Eigen3_support)
    message(STATUS "CGAL ${CGAL_VERSION} found: building deform_bench_peer")
    add_executable(deform_bench_peer bench_cgal.cpp)
    target_include_directories(deform_bench_peer PRIVATE ${PROJECT_SOURCE_DIR})
    target_compile_definitions(deform_bench_peer PRIVATE DEFORM_SHARED_DIR="${deform_bench_shared}")
    # CGAL::CGAL as CGAL users get it (its interface adds -frounding-math); its headers live in
    # a system directory, so -Werror does not see their warnings.
    target_link_libraries(deform_bench_peer PRIVATE deform_core deform_scenario
      benchmark::benchmark deform_warnings CGAL::CGAL CGAL::Eigen3_support)
  endif()
endif()
