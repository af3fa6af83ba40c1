# Tests for core/io (mesh readers and writers, their text scanning, the Draco frame codec).
# Draco is linked for the point-cloud fixture in mesh_io_test.cpp.
deform_add_test(deform_core_io_tests
  SOURCES
    core/io/asset_test.cpp
    core/io/obj_test.cpp
    core/io/off_test.cpp
    core/io/ply_test.cpp
    core/io/stl_test.cpp
    core/io/medit_test.cpp
    core/io/marker_pairs_test.cpp
    core/io/mesh_io_test.cpp
    core/io/shared_meshes_test.cpp
    core/io/text_scanner_test.cpp
    core/io/frame_codec_test.cpp
  LIBS deform_core draco::draco
  LABELS core)
