# Registration with deformation energies (matching term + regularizer, non-rigid ICP).
list(APPEND DEFORM_CORE_SOURCES
  register/closest_point.cpp
  register/registration.cpp
)
