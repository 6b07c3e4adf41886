atu_layer(io
  SOURCES bvh.cpp gltf_export.cpp gltf_playback.cpp image_io.cpp tinygltf_implementation.cpp mesh_export.cpp mesh_import.cpp npy.cpp video_io.cpp
  DEPS atu_core
  PRIVATE_DEPS assimp::assimp PkgConfig::FFMPEG PkgConfig::STB PkgConfig::LIBZIP)

atu_layer_tests(io SOURCES bvh_test.cpp gltf_export_test.cpp image_io_test.cpp mesh_io_test.cpp npy_test.cpp video_io_test.cpp)
