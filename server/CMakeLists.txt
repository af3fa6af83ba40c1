# deform_server: sessions, streams and the gRPC service; deformd: the server binary.
add_library(deform_server STATIC
  auth.cpp
  call_boundary.cpp
  config.cpp
  convert.cpp
  draco_sandbox.cpp
  edit_stream.cpp
  logging.cpp
  server.cpp
  service.cpp
  session.cpp
  sim_clock.cpp
  solve_stage.cpp
  solver_threads.cpp
  status_map.cpp
  thread_pool.cpp
  timer.cpp
  metrics.cpp
  request_validation.cpp
  snapshot.cpp
  redis_store.cpp
  replication.cpp
)
target_include_directories(deform_server PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(deform_server PUBLIC DEFORM_VERSION="${PROJECT_VERSION}")
# libseccomp: the system-call filter of the sandboxed Draco decoder (draco_sandbox.cpp).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SECCOMP REQUIRED IMPORTED_TARGET libseccomp)
# hiredis: the session store of replicas (deformd --redis, redis_store.cpp).
pkg_check_modules(HIREDIS REQUIRED IMPORTED_TARGET hiredis)
# OpenSSL: SHA-256 and CRYPTO_memcmp for the constant-time bearer token check (auth.cpp).
find_package(OpenSSL REQUIRED)
# toml++: deformd's --config file (config.cpp); CLI11: the flags and environment it complements.
find_package(tomlplusplus REQUIRED)
target_link_libraries(deform_server
  PUBLIC deform_core deform_proto gRPC::grpc++ spdlog::spdlog
  PRIVATE gRPC::grpc++_reflection prometheus-cpp::core deform_warnings Threads::Threads OpenSSL::Crypto PkgConfig::SECCOMP PkgConfig::HIREDIS
          CLI11::CLI11 tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)

add_executable(deformd main.cpp)
target_link_libraries(deformd PRIVATE deform_server deform_warnings)
# The sandboxed Draco decoder deformd runs for uploaded .drc data (see draco_sandbox.h).
add_executable(deformd-decode draco_decode_main.cpp)
target_link_libraries(deformd-decode PRIVATE deform_server deform_warnings)
add_dependencies(deformd deformd-decode)
