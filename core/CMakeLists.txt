# deform_core: numerics and geometry. Depends on Eigen, CHOLMOD and (inside io/ only) Draco;
# never on gRPC, protobuf or spdlog.
set(DEFORM_CORE_SOURCES
  common/status.cpp
  common/kernel_isa.cpp
  mesh/mesh.cpp
  mesh/components.cpp
  mesh/primitives.cpp
  mesh/mesh_arrays.cpp
  deform/deformer.cpp
  deform/groups.cpp
)
# Each area lists its own sources (explicit lists, no globbing).
include(${CMAKE_CURRENT_SOURCE_DIR}/io/sources.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/stream/sources.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/deform/sources.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/ffd/sources.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/arap2d/sources.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/multiscale/sources.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/vgl/sources.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/shape_matching/sources.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/transfer/sources.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/interpolate/sources.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/register/sources.cmake)

# linalg/sparse_cholesky.cpp calls BLAS/LAPACK (dgemm, dpotrf, dtrsm) directly. Generic: the
# libblas.so.3 / liblapack.so.3 that CHOLMOD links too (Debian alternatives -> OpenBLAS), so that
# one BLAS (one thread pool) is loaded.
set(BLA_VENDOR Generic)
find_package(LAPACK REQUIRED)
add_library(deform_core STATIC ${DEFORM_CORE_SOURCES})
target_include_directories(deform_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(deform_core
  PUBLIC Eigen3::Eigen
  PRIVATE deform_warnings draco::draco CHOLMOD::CHOLMOD LAPACK::LAPACK BLAS::BLAS Threads::Threads)

# The multi-ISA kernels (common/kernel_isa.h): square roots without errno handling, so that the
# four-lane ones become one vector instruction (nothing here reads errno).
set_source_files_properties(deform/arap_kernels.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)
