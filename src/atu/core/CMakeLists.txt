configure_file(version.h.in ${CMAKE_BINARY_DIR}/generated/atu/core/version.h @ONLY)

atu_layer(core
  SOURCES atomic_file.cpp blas_threads.cpp digest.cpp error.cpp runtime.cpp log.cpp machine.cpp parallel.cpp paths.cpp progress.cpp timer.cpp
  DEPS Eigen3::Eigen fmt::fmt spdlog::spdlog Threads::Threads ${CMAKE_DL_LIBS})

if(ATU_BUILD_TESTS OR ATU_BUILD_BENCHMARKS)
  add_library(atu_testing STATIC testing.cpp)
  target_link_libraries(atu_testing PUBLIC atu_core GTest::gtest)
  target_compile_definitions(atu_testing PRIVATE
    ATU_SHARED_DATA_DIR="${ATU_SHARED_DATA_DIR}"
    ATU_ASSIMP_MODELS_DIR="${ATU_ASSIMP_MODELS_DIR}"
    ATU_OPENCV_DATA_DIR="${ATU_OPENCV_DATA_DIR}")
endif()

atu_layer_tests(core SOURCES atomic_file_test.cpp digest_test.cpp parallel_test.cpp error_test.cpp machine_test.cpp median_test.cpp)
