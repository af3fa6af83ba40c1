# Compiler settings shared by every target: language level, warnings, ccache, sanitizers.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

# Release builds may target the build machine's CPU (AVX2/FMA speed up the local step and the
# sparse solves); off by default so that binaries and ccache entries stay portable.
option(DEFORM_NATIVE "Compile release builds with -march=native" OFF)
if(DEFORM_NATIVE)
  add_compile_options(-march=native)
endif()

# Warnings: applied per target through deform_warnings().
add_library(deform_warnings INTERFACE)
target_compile_options(deform_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-unused-parameter)
# GCC 12 reports false maybe-uninitialized warnings inside Eigen storage held in std::variant,
# and notes on how GCC 4.5 passed 32-byte vectors for every always-inline kernel helper taking
# one (they never cross a call; the pragmas in those files do not silence the notes).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(deform_warnings INTERFACE -Wno-maybe-uninitialized -Wno-psabi)
endif()
if(DEFORM_WERROR)
  target_compile_options(deform_warnings INTERFACE -Werror)
endif()

if(DEFORM_SANITIZE)
  # Debug information comes from the build type (the presets' -g1: line tables, enough for a
  # sanitizer's stack traces); a full -g here made every sanitized compile about 40% slower.
  add_compile_options(-fsanitize=${DEFORM_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${DEFORM_SANITIZE})
  # Lets code and tests adapt: the Draco sandbox cannot cap the address space of a sanitized
  # child (shadow memory), and memory-figure tests skip themselves.
  add_compile_definitions(DEFORM_SANITIZED=1)
endif()
