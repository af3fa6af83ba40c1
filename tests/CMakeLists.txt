include(GoogleTest)
# Path to ../shared (real meshes, scenarios, reference answers); tests that need it skip
# themselves when it is absent.
get_filename_component(deform_shared_guess "${PROJECT_SOURCE_DIR}/../shared" ABSOLUTE)
if(NOT EXISTS "${deform_shared_guess}/scenarios" AND EXISTS "/work/shared/scenarios")
  set(deform_shared_guess "/work/shared")
endif()
set(DEFORM_SHARED_DIR "${deform_shared_guess}" CACHE PATH "Shared test data (meshes, scenarios)")

# deform_add_test(NAME SOURCES... LIBS ...): one GoogleTest executable, its tests registered
# with CTest one by one.
function(deform_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} deform_test_support GTest::gtest GTest::gtest_main deform_warnings)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${T_LABELS}")
endfunction()

add_library(deform_test_support STATIC support/test_meshes.cpp)
target_include_directories(deform_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(deform_test_support PUBLIC DEFORM_SHARED_DIR="${DEFORM_SHARED_DIR}")
target_link_libraries(deform_test_support PUBLIC deform_core GTest::gtest PRIVATE deform_warnings)

include(${CMAKE_CURRENT_SOURCE_DIR}/core/tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/client/tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/fuzz/regression.cmake)
if(NOT DEFORM_CORE_ONLY)
  include(${CMAKE_CURRENT_SOURCE_DIR}/service.cmake)
  if(TARGET deform-view)
    include(${CMAKE_CURRENT_SOURCE_DIR}/viewer/tests.cmake)
  endif()
endif()
