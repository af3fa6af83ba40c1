# Volumetric graph Laplacian deformation (Zhou et al. 2005): the inner graph and the method.
list(APPEND DEFORM_CORE_SOURCES
  vgl/inner_graph.cpp
  vgl/vgl.cpp
)
