# Tests for core/: tests/core/X tests core/X, one executable per folder (deform_core_X_tests),
# one <unit>_test.cpp per core unit. Label "core"; the long replays are label "slow".
include(${CMAKE_CURRENT_SOURCE_DIR}/core/common/tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/core/mesh/tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/core/io/tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/core/stream/tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/core/laplacian/tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/core/linalg/tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/core/deform/tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/core/ffd/tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/core/arap2d/tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/core/multiscale/tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/core/vgl/tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/core/transfer/tests.cmake)
