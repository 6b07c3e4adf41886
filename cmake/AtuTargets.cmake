# Helpers that give every layer the same shape: one library per layer whose link list is the
# layering of ARCHITECTURE.md, one test executable per layer made of its *_test.cpp files,
# benchmarks from *_benchmark.cpp.

set(ATU_WARNINGS -Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers)

# <torch/torch.h> precompiled twice, not once per target: each copy is a minute of compile and
# 545 MB, and sixteen of them were near a quarter of a clean build's CPU time (986 of about
# 4200 s). GCC refuses a header precompiled with -fPIC in a -fPIE compile, so the static
# libraries reuse one (PIC) and the executables the other (PIE). Both hosts take the flags and
# definitions most targets have (spdlog's, fmt's, Eigen's include); -Winvalid-pch reports a
# target whose flags stop matching.
file(CONFIGURE OUTPUT ${CMAKE_BINARY_DIR}/generated/torch_pch_host.cpp
     CONTENT "// Compiled only to host the shared precompiled <torch/torch.h>.\n")
foreach(kind library executable)
  set(host atu_torch_pch_${kind})
  add_library(${host} OBJECT ${CMAKE_BINARY_DIR}/generated/torch_pch_host.cpp)
  target_link_libraries(${host} PRIVATE atu_torch Eigen3::Eigen fmt::fmt spdlog::spdlog)
  target_compile_options(${host} PRIVATE ${ATU_WARNINGS})
  target_precompile_headers(${host} PRIVATE <torch/torch.h>)
endforeach()
set_target_properties(atu_torch_pch_executable PROPERTIES POSITION_INDEPENDENT_CODE OFF)
target_compile_options(atu_torch_pch_executable PRIVATE -fPIE)

# atu_use_torch_pch(<target>): compile <target> with the shared <torch/torch.h> of its kind.
function(atu_use_torch_pch target)
  get_target_property(type ${target} TYPE)
  if(type STREQUAL "EXECUTABLE")
    target_precompile_headers(${target} REUSE_FROM atu_torch_pch_executable)
  else()
    target_precompile_headers(${target} REUSE_FROM atu_torch_pch_library)
  endif()
endfunction()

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
    atu_use_torch_pch(${target})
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
    atu_use_torch_pch(${target})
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
