list(APPEND DEFORM_CORE_SOURCES
  io/asset.cpp
  io/marker_pairs.cpp
  io/mesh_io.cpp
  io/obj_reader.cpp
  io/off_reader.cpp
  io/ply_reader.cpp
  io/stl_reader.cpp
  io/medit_reader.cpp
  io/draco_mesh.cpp
  io/writers.cpp
  mesh/validate.cpp
  mesh/repair.cpp
)
