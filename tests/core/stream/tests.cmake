# Tests for core/stream (the quantization grid and its checksum).
deform_add_test(deform_core_stream_tests
  SOURCES core/stream/quantization_test.cpp
  LIBS deform_core
  LABELS core)
