# deform_scenario: recorded edits (JSON), shared by deformctl, tests and benchmarks. Built even
# in DEFORM_CORE_ONLY mode because the benchmarks replay scenarios.
add_library(deform_scenario STATIC scenario.cpp)
target_include_directories(deform_scenario PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(deform_scenario PUBLIC deform_core PRIVATE nlohmann_json::nlohmann_json deform_warnings)

if(DEFORM_CORE_ONLY)
  return()
endif()

# deform_client: the client library (DeformClient, EditClient, scenario replay).
add_library(deform_client STATIC client.cpp load.cpp metrics_text.cpp replay.cpp)
target_include_directories(deform_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(deform_client
  PUBLIC deform_core deform_scenario deform_proto gRPC::grpc++ nlohmann_json::nlohmann_json
  PRIVATE deform_warnings)

add_executable(deformctl deformctl.cpp shape_commands.cpp)
target_link_libraries(deformctl PRIVATE deform_client CLI11::CLI11 deform_warnings)

# Python stubs for client/python (deformclient), generated into build/python.
find_program(DEFORM_GRPC_PYTHON_PLUGIN grpc_python_plugin)
if(DEFORM_GRPC_PYTHON_PLUGIN)
  set(DEFORM_PY_OUT ${CMAKE_BINARY_DIR}/python)
  file(MAKE_DIRECTORY ${DEFORM_PY_OUT})
  add_custom_command(
    OUTPUT ${DEFORM_PY_OUT}/deform/v1/deform_pb2.py ${DEFORM_PY_OUT}/deform/v1/deform_pb2_grpc.py
    COMMAND protobuf::protoc --proto_path=${PROJECT_SOURCE_DIR}/proto --python_out=${DEFORM_PY_OUT}
            --grpc_python_out=${DEFORM_PY_OUT} --plugin=protoc-gen-grpc_python=${DEFORM_GRPC_PYTHON_PLUGIN}
            ${PROJECT_SOURCE_DIR}/proto/deform/v1/deform.proto
    DEPENDS ${PROJECT_SOURCE_DIR}/proto/deform/v1/deform.proto
    COMMENT "protoc (python) deform/v1/deform.proto")
  add_custom_target(deform_python_stubs ALL
    DEPENDS ${DEFORM_PY_OUT}/deform/v1/deform_pb2.py ${DEFORM_PY_OUT}/deform/v1/deform_pb2_grpc.py)
endif()
