# Meshless deformation based on shape matching (Müller et al. 2005): clusters and the method.
list(APPEND DEFORM_CORE_SOURCES
  shape_matching/clusters.cpp
  shape_matching/shape_matching.cpp
)
