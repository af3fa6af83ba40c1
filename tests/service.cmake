# Server, client and end-to-end tests (need gRPC).
add_library(deform_process_support STATIC support/process.cpp)
target_include_directories(deform_process_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(deform_process_support PUBLIC DEFORM_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
target_link_libraries(deform_process_support PRIVATE deform_warnings)

deform_add_test(deform_server_tests
  SOURCES
    server/service_test.cpp
    server/defects_test.cpp
    server/streaming_test.cpp
    server/security_test.cpp
    server/status_map_test.cpp
    server/snapshot_test.cpp
    server/solve_stage_test.cpp
    server/sim_clock_test.cpp
    server/simulation_test.cpp
    server/solver_threads_test.cpp
    server/call_boundary_test.cpp
    server/hardening_test.cpp
    server/auth_test.cpp
    server/metrics_endpoint_test.cpp
    server/snapshot_messages_test.cpp
    server/controls_test.cpp
    server/shape_sessions_test.cpp
    server/redis_store_test.cpp
    server/config_test.cpp
  LIBS deform_server deform_client deform_process_support CLI11::CLI11
  LABELS server)
add_dependencies(deform_server_tests deformd-decode)

deform_add_test(deform_integration_tests
  SOURCES integration/replay_test.cpp integration/asset_round_trip_test.cpp
          integration/every_method_test.cpp integration/deformctl_create_test.cpp
          integration/deformctl_simulate_test.cpp integration/deformd_config_test.cpp
          integration/deformctl_cli_test.cpp integration/shape_commands_test.cpp
          integration/redis_replicas_test.cpp
  LIBS deform_client deform_process_support
  LABELS integration)
# The end-to-end tests run the real binaries.
add_dependencies(deform_integration_tests deformd deformctl)
# every_method_test.cpp on the scenarios and meshes above 100k vertices (armadillo-173k and
# -692k; minutes): label "slow", run by `scripts/test.sh --slow`.
deform_add_test(deform_integration_slow_tests
  SOURCES integration/every_method_test.cpp
  LIBS deform_client deform_process_support
  LABELS slow)
target_compile_definitions(deform_integration_slow_tests PRIVATE DEFORM_EVERY_METHOD_LARGE)
add_dependencies(deform_integration_slow_tests deformd)

# Replicas behind nginx with sessions in Redis (scripts/cluster.sh): failover, rolling restart,
# Redis restart. Not in sanitizer builds: 33 sessions on three instrumented replicas outlast any
# sensible test deadline, and the client and server code they run is covered there already.
if(NOT DEFORM_SANITIZE)
  deform_add_test(deform_cluster_tests
    SOURCES integration/cluster_test.cpp
    LIBS deform_client deform_process_support
    LABELS cluster)
  target_compile_definitions(deform_cluster_tests PRIVATE DEFORM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(deform_cluster_tests deformd deformctl)
endif()

# The Python client as a user gets it: client/python installed offline (pip, the README's
# step) into build/python-install, then its tests (real deformd processes) run with only that
# folder on the path; test_client.py checks that the package and its extension come from it.
if(TARGET deform_python_stubs AND TARGET deform_python_ext AND EXISTS ${DEFORM_PYTHON})
  set(deform_py_install ${CMAKE_BINARY_DIR}/python-install)
  add_test(NAME python_client_install
    COMMAND ${DEFORM_PYTHON} -m pip install --quiet --no-index --no-deps --no-build-isolation
            --no-cache-dir --upgrade --target ${deform_py_install} ${PROJECT_SOURCE_DIR}/client/python)
  set_tests_properties(python_client_install PROPERTIES LABELS integration TIMEOUT 120
    FIXTURES_SETUP deform_python_installed ENVIRONMENT "DEFORM_BUILD_DIR=${CMAKE_BINARY_DIR}")
  add_test(NAME python_client COMMAND ${DEFORM_PYTHON} -m unittest -v test_client
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python_client PROPERTIES LABELS integration TIMEOUT 120
    FIXTURES_REQUIRED deform_python_installed
    ENVIRONMENT "PYTHONPATH=${deform_py_install};DEFORM_PYTHON_INSTALLED=${deform_py_install};DEFORMD=${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/deformd;DEFORM_SHARED_DIR=${DEFORM_SHARED_DIR}")
endif()

# Against real child processes: refusals on the headers (no message read) by a deformd whose
# memory is its own, and the Draco decoder's seccomp filter.
deform_add_test(deform_server_process_tests
  SOURCES server/early_auth_test.cpp server/draco_seccomp_test.cpp
  LIBS deform_server deform_client deform_process_support
  LABELS server)
# The Draco decoder with a forbidden system call once sandboxed (draco_seccomp_test.cpp).
add_executable(deformd-decode-seccomp-probe server/draco_seccomp_probe.cpp)
target_link_libraries(deformd-decode-seccomp-probe PRIVATE deform_server deform_warnings)
add_dependencies(deform_server_process_tests deformd deformd-decode deformd-decode-seccomp-probe)

# docker/Dockerfile's runtime stage against the built binaries (no Docker engine here): every
# copied file exists and every shared library they load comes from an installed package.
# Not in sanitizer builds: their binaries load the sanitizers' runtimes, which no image ships.
if(NOT DEFORM_SANITIZE)
  add_test(NAME docker_image_libraries
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/check_docker.py ${CMAKE_BINARY_DIR})
  set_tests_properties(docker_image_libraries PROPERTIES LABELS integration TIMEOUT 120)
endif()
