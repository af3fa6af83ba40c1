# Tests for core/register: closest points against brute force and dense sampling; registration
# to rigid copies (every regularizer, pairs and closest points), Tikhonov's closed forms, the
# total never increasing at a fixed weight, point to plane, the registry entry, and a held-out
# pair (the knight and its danced, split and smoothed pose).
deform_add_test(deform_core_register_tests
  SOURCES
    core/register/closest_point_test.cpp
    core/register/registration_test.cpp
  LIBS deform_core deform_scenario
  LABELS core)

# The 43k-vertex timing (armadillo): label "slow", out of scripts/test.sh's default run.
deform_add_test(deform_core_register_slow_tests
  SOURCES
    core/register/registration_slow_test.cpp
  LIBS deform_core
  LABELS slow)
