atu_layer(io
  SOURCES image_io.cpp mesh_export.cpp mesh_import.cpp video_io.cpp
  DEPS atu_core
  PRIVATE_DEPS assimp::assimp PkgConfig::FFMPEG PkgConfig::STB)

atu_layer_tests(io SOURCES image_io_test.cpp mesh_io_test.cpp video_io_test.cpp)
