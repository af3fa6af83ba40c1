# Tests for client/: the scenario reader (deform_scenario, built in DEFORM_CORE_ONLY mode too).
deform_add_test(deform_client_scenario_tests
  SOURCES client/scenario_test.cpp
  LIBS deform_scenario nlohmann_json::nlohmann_json
  LABELS core)

# The client library (not in DEFORM_CORE_ONLY mode): the `deformctl metrics` summary, and which
# methods can replay a scenario.
if(TARGET deform_client)
  deform_add_test(deform_client_tests
    SOURCES client/metrics_text_test.cpp client/scenario_method_test.cpp
    LIBS deform_client
    LABELS client)
endif()
