# deform-view (client/viewer), when it is built: its GL-free parts, and sessions of the real
# binary (a window under Xvfb against a real deformd; headless screenshots).
deform_add_test(deform_viewer_model_tests
  SOURCES viewer/viewer_model_test.cpp
  LIBS deform_viewer_model
  LABELS client)
deform_add_test(deform_viewer_session_tests
  SOURCES viewer/viewer_session_test.cpp
  LIBS deform_viewer_model deform_process_support nlohmann_json::nlohmann_json
  LABELS integration)
# Screenshots the tests take are kept here.
target_compile_definitions(deform_viewer_session_tests
  PRIVATE DEFORM_TEST_ARTIFACTS_DIR="${CMAKE_BINARY_DIR}/test-artifacts")
add_dependencies(deform_viewer_session_tests deform-view deformd)
