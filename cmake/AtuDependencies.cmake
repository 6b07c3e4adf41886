# Every dependency comes from a Debian 12 package (setup.sh installs them). libtorch may
# also be the official (CUDA) build, found through CMAKE_PREFIX_PATH.
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 2.1 REQUIRED)
find_package(spdlog 1.10 REQUIRED)
find_package(fmt REQUIRED)
find_package(assimp 5.2 REQUIRED)
find_package(nanoflann REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFMPEG REQUIRED IMPORTED_TARGET libavformat libavcodec libswscale libavutil)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
# libzip through pkg-config: its CMake config insists on the zip tools (another package).
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)

find_package(Torch REQUIRED)
if(Torch_VERSION VERSION_LESS 1.13)
  message(FATAL_ERROR "atu needs libtorch >= 1.13 (found ${Torch_VERSION})")
endif()
# TorchConfig puts its flags (ABI, -D defines) into TORCH_CXX_FLAGS as one string.
separate_arguments(ATU_TORCH_CXX_FLAGS UNIX_COMMAND "${TORCH_CXX_FLAGS}")
# Debian's libtorch parallelises with OpenMP, and at::parallel_for is inline: without
# -fopenmp in atu's own translation units, their parallel loops would silently run serially.
find_package(OpenMP REQUIRED)
add_library(atu_torch INTERFACE)
target_link_libraries(atu_torch INTERFACE OpenMP::OpenMP_CXX)
target_link_libraries(atu_torch INTERFACE ${TORCH_LIBRARIES})
target_include_directories(atu_torch SYSTEM INTERFACE ${TORCH_INCLUDE_DIRS})
target_compile_options(atu_torch INTERFACE ${ATU_TORCH_CXX_FLAGS})

if(ATU_BUILD_TESTS OR ATU_BUILD_BENCHMARKS)
  find_package(GTest REQUIRED)
endif()
if(ATU_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()
