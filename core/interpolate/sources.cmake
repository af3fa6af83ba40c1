# As-rigid-as-possible shape interpolation between two poses (Alexa et al. 2000).
list(APPEND DEFORM_CORE_SOURCES
  interpolate/arap_interpolation.cpp
)
