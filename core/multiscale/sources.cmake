# Multi-scale editing: decomposition into a smooth base and frame-encoded details, a registry
# method for the base's editing, reconstruction.
list(APPEND DEFORM_CORE_SOURCES
  multiscale/detail_frames.cpp
  multiscale/multiscale.cpp
)
