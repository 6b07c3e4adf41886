cmake_minimum_required(VERSION 3.25)
project(atu VERSION 0.1.0 DESCRIPTION "Animate a static humanoid mesh from a text prompt" LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(ATU_BUILD_TESTS "Build the GoogleTest suites (run by ctest)" ON)
option(ATU_BUILD_BENCHMARKS "Build the Google Benchmark targets" ON)

# ccache makes re-builds after a clean clone cheap (CI, setup re-runs). Two settings make it
# hit at all: base_dir turns this checkout's absolute paths (-I, sources, the -include of the
# precompiled header) into relative ones, so a clone elsewhere computes the same keys; and
# ccache caches nothing that uses a precompiled header unless told pch_defines,time_macros
# (its manual, "Precompiled headers"): without them every torch translation unit was a miss.
find_program(ATU_CCACHE ccache)
if(ATU_CCACHE)
  set(ATU_CCACHE_LAUNCHER ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${CMAKE_SOURCE_DIR}
      CCACHE_SLOPPINESS=pch_defines,time_macros ${ATU_CCACHE})
  set(CMAKE_C_COMPILER_LAUNCHER ${ATU_CCACHE_LAUNCHER})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${ATU_CCACHE_LAUNCHER})
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(AtuDependencies)
include(AtuTargets)

# Where tests and benchmarks find data that is never committed: ../shared/data beside the
# checkout (CI has it; a user's machine may not) and Debian's packaged example data.
set(ATU_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Real data read in place by tests")
set(ATU_ASSIMP_MODELS_DIR "/usr/share/assimp/models" CACHE PATH "Debian assimp-testmodels folder")
set(ATU_OPENCV_DATA_DIR "/usr/share/doc/opencv-doc/examples/data" CACHE PATH "Debian opencv-doc example data")

if(ATU_BUILD_TESTS)
  enable_testing()
  include(GoogleTest)
endif()

add_subdirectory(src/atu)
