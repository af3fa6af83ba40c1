# Free-form deformation: control structures (cages, lattices), their coordinate types and the
# one model they share (coordinates.h).
list(APPEND DEFORM_CORE_SOURCES
  ffd/coordinates.cpp
  ffd/inside.cpp
  ffd/cage.cpp
  ffd/mvc.cpp
  ffd/wachspress.cpp
  ffd/barycentric.cpp
  ffd/harmonic.cpp
  ffd/lattice.cpp
)
