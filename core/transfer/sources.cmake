# Deformation transfer (Sumner & Popovic 2004): gradients, correspondence phase, transfer.
list(APPEND DEFORM_CORE_SOURCES
  transfer/point_grid.cpp
  transfer/triangle_frames.cpp
  transfer/correspondence.cpp
  transfer/transfer.cpp
)
