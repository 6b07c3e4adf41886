# version.h: written when CMake configures and again at every build, with the revision then
# checked out (cmake/AtuVersion.cmake).
set(ATU_VERSION_ARGS -DATU_SOURCE_DIR=${CMAKE_SOURCE_DIR} -DPROJECT_VERSION=${PROJECT_VERSION}
  -DATU_VERSION_INPUT=${CMAKE_CURRENT_SOURCE_DIR}/version.h.in
  -DATU_VERSION_OUTPUT=${CMAKE_BINARY_DIR}/generated/atu/core/version.h)
execute_process(COMMAND ${CMAKE_COMMAND} ${ATU_VERSION_ARGS} -P ${CMAKE_SOURCE_DIR}/cmake/AtuVersion.cmake)
add_custom_target(atu_version
  COMMAND ${CMAKE_COMMAND} ${ATU_VERSION_ARGS} -P ${CMAKE_SOURCE_DIR}/cmake/AtuVersion.cmake
  BYPRODUCTS ${CMAKE_BINARY_DIR}/generated/atu/core/version.h
  COMMENT "Checking atu's revision")

atu_layer(core
  SOURCES atomic_file.cpp blas_threads.cpp digest.cpp error.cpp runtime.cpp log.cpp machine.cpp parallel.cpp paths.cpp progress.cpp timer.cpp
  DEPS Eigen3::Eigen fmt::fmt spdlog::spdlog Threads::Threads ${CMAKE_DL_LIBS})
add_dependencies(atu_core atu_version)  # every layer links core, so each sees the current header

if(ATU_BUILD_TESTS OR ATU_BUILD_BENCHMARKS)
  add_library(atu_testing STATIC testing.cpp)
  target_link_libraries(atu_testing PUBLIC atu_core GTest::gtest)
  target_compile_definitions(atu_testing PRIVATE
    ATU_SHARED_DATA_DIR="${ATU_SHARED_DATA_DIR}"
    ATU_ASSIMP_MODELS_DIR="${ATU_ASSIMP_MODELS_DIR}"
    ATU_OPENCV_DATA_DIR="${ATU_OPENCV_DATA_DIR}")
endif()

atu_layer_tests(core SOURCES atomic_file_test.cpp digest_test.cpp parallel_test.cpp error_test.cpp machine_test.cpp median_test.cpp)
