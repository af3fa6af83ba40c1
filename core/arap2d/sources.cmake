# As-rigid-as-possible shape manipulation of planar meshes (Igarashi et al. 2005).
list(APPEND DEFORM_CORE_SOURCES
  arap2d/arap2d.cpp
)
