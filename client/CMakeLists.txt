# deform_scenario: recorded edits (JSON), shared by deformctl, tests and benchmarks. Built even
# in DEFORM_CORE_ONLY mode because the benchmarks replay scenarios.
add_library(deform_scenario STATIC scenario.cpp)
target_include_directories(deform_scenario PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(deform_scenario PUBLIC deform_core PRIVATE nlohmann_json::nlohmann_json deform_warnings)

if(DEFORM_CORE_ONLY)
  return()
endif()

# deform_client: the client library (DeformClient, EditClient, scenario replay).
add_library(deform_client STATIC client.cpp load.cpp metrics_text.cpp replay.cpp simulate.cpp)
target_include_directories(deform_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(deform_client
  PUBLIC deform_core deform_scenario deform_proto gRPC::grpc++ nlohmann_json::nlohmann_json
  PRIVATE deform_warnings)

add_executable(deformctl deformctl.cpp shape_commands.cpp edit_command.cpp global_options.cpp)
target_link_libraries(deformctl PRIVATE deform_client CLI11::CLI11 deform_warnings)

# The Python package (client/python): generated parts, assembled in build/python, which
# client/python/setup.py copies into the installed package (see client/python/README.md).
# The interpreter whose extension ABI the module is built for and the tests run with: Debian's,
# whatever python3 comes first on PATH (a pyenv shim has no python3-grpcio).
set(DEFORM_PYTHON /usr/bin/python3 CACHE FILEPATH "Python of the deformclient package and its tests")
find_program(DEFORM_GRPC_PYTHON_PLUGIN grpc_python_plugin)
if(DEFORM_GRPC_PYTHON_PLUGIN)
  set(DEFORM_PY_OUT ${CMAKE_BINARY_DIR}/python)
  file(MAKE_DIRECTORY ${DEFORM_PY_OUT}/deformclient ${CMAKE_BINARY_DIR}/python-health)
  # deform/v1 stubs, importable as deform.v1 (the import path protoc writes into them).
  add_custom_command(
    OUTPUT ${DEFORM_PY_OUT}/deform/v1/deform_pb2.py ${DEFORM_PY_OUT}/deform/v1/deform_pb2_grpc.py
    COMMAND protobuf::protoc --proto_path=${PROJECT_SOURCE_DIR}/proto --python_out=${DEFORM_PY_OUT}
            --grpc_python_out=${DEFORM_PY_OUT} --plugin=protoc-gen-grpc_python=${DEFORM_GRPC_PYTHON_PLUGIN}
            ${PROJECT_SOURCE_DIR}/proto/deform/v1/deform.proto
    DEPENDS ${PROJECT_SOURCE_DIR}/proto/deform/v1/deform.proto
    COMMENT "protoc (python) deform/v1/deform.proto")
  # grpc.health.v1 messages as deformclient._health_pb2: protoc would place them in grpc/health/v1,
  # inside grpcio's own `grpc` package, which a second folder cannot extend. The module imports
  # nothing else, so it can live anywhere.
  add_custom_command(
    OUTPUT ${DEFORM_PY_OUT}/deformclient/_health_pb2.py
    COMMAND protobuf::protoc --proto_path=${PROJECT_SOURCE_DIR}/proto
            --python_out=${CMAKE_BINARY_DIR}/python-health
            ${PROJECT_SOURCE_DIR}/proto/grpc/health/v1/health.proto
    COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_BINARY_DIR}/python-health/grpc/health/v1/health_pb2.py
            ${DEFORM_PY_OUT}/deformclient/_health_pb2.py
    DEPENDS ${PROJECT_SOURCE_DIR}/proto/grpc/health/v1/health.proto
    COMMENT "protoc (python) grpc/health/v1/health.proto")
  add_custom_target(deform_python_stubs ALL
    DEPENDS ${DEFORM_PY_OUT}/deform/v1/deform_pb2.py ${DEFORM_PY_OUT}/deform/v1/deform_pb2_grpc.py
            ${DEFORM_PY_OUT}/deformclient/_health_pb2.py)
endif()

# deformclient._codec: the frame decoder for Python (client/python/ext/codec_module.cpp), built
# for DEFORM_PYTHON (Debian's pybind11-dev and python3-dev). Not in sanitizer builds: an
# instrumented module cannot load into the uninstrumented interpreter (the sanitizer's runtime
# must come first), so the Python tests run in the default build only.
set(PYBIND11_FINDPYTHON ON)
set(Python_EXECUTABLE ${DEFORM_PYTHON})
find_package(pybind11 CONFIG QUIET)
if(pybind11_FOUND AND TARGET deform_python_stubs AND NOT DEFORM_SANITIZE)
  pybind11_add_module(deform_python_ext MODULE python/ext/codec_module.cpp)
  set_target_properties(deform_python_ext PROPERTIES OUTPUT_NAME _codec
    LIBRARY_OUTPUT_DIRECTORY ${DEFORM_PY_OUT}/deformclient)
  # deform_core is static (position-independent): only the codec's objects are pulled in, and
  # --as-needed keeps the solver's shared libraries (CHOLMOD, BLAS) out of the module's needs.
  target_link_libraries(deform_python_ext PRIVATE deform_core deform_warnings)
  target_link_options(deform_python_ext PRIVATE -Wl,--as-needed)
else()
  message(STATUS "deformclient._codec not built (needs pybind11-dev and grpc_python_plugin, "
                 "no DEFORM_SANITIZE)")
endif()

# deform-view, the interactive editor (client/viewer), where its GUI libraries are found.
add_subdirectory(viewer)
