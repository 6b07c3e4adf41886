# Helpers that give every layer the same shape: one library per layer whose link list is the
# layering of ARCHITECTURE.md, one test executable per layer made of its *_test.cpp files,
# benchmarks from *_benchmark.cpp.

set(ATU_WARNINGS -Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers)

# atu_layer(<layer> SOURCES ... DEPS ... [TORCH])
#   Creates target atu_<layer>. TORCH links libtorch and precompiles <torch/torch.h> for the
#   layer so its few torch translation units compile quickly.
function(atu_layer layer)
  cmake_parse_arguments(ARG "TORCH" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  set(target atu_${layer})
  add_library(${target} STATIC ${ARG_SOURCES})
  target_include_directories(${target} PUBLIC ${CMAKE_SOURCE_DIR}/src ${CMAKE_BINARY_DIR}/generated)
  target_link_libraries(${target} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  target_compile_options(${target} PRIVATE ${ATU_WARNINGS})
  if(ARG_TORCH)
    target_link_libraries(${target} PUBLIC atu_torch)
    target_precompile_headers(${target} PRIVATE <torch/torch.h>)
  endif()
endfunction()

# atu_layer_tests(<layer> SOURCES ... [DEPS ...] [TORCH])
function(atu_layer_tests layer)
  if(NOT ATU_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "TORCH" "" "SOURCES;DEPS" ${ARGN})
  set(target atu_${layer}_test)
  add_executable(${target} ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE atu_${layer} atu_testing ${ARG_DEPS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_options(${target} PRIVATE ${ATU_WARNINGS})
  if(ARG_TORCH)
    target_precompile_headers(${target} PRIVATE <torch/torch.h>)
  endif()
  gtest_discover_tests(${target} TEST_PREFIX "${layer}/" DISCOVERY_TIMEOUT 120
    PROPERTIES LABELS ${layer} ENVIRONMENT "ATU_TEST_TMPDIR=${CMAKE_BINARY_DIR}/test-tmp")
endfunction()

# atu_benchmark(<name> SOURCES ... DEPS ...)
function(atu_benchmark name)
  if(NOT ATU_BUILD_BENCHMARKS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} atu_testing benchmark::benchmark)
  target_compile_options(${name} PRIVATE ${ATU_WARNINGS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endfunction()
