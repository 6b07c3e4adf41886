add_executable(atu main.cpp animate_command.cpp body_command.cpp generate_command.cpp landmarks_command.cpp mesh_command.cpp motion_command.cpp prior_command.cpp register_command.cpp render_command.cpp track_command.cpp video_command.cpp)
target_link_libraries(atu PRIVATE atu_pipeline atu_eval atu_fit atu_generate atu_body CLI11::CLI11)
atu_use_torch_pch(atu)
target_compile_options(atu PRIVATE ${ATU_WARNINGS})
set_target_properties(atu PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

if(ATU_BUILD_TESTS)
  add_executable(atu_cli_test cli_test.cpp)
  target_link_libraries(atu_cli_test PRIVATE atu_testing atu_io atu_vision GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(atu_cli_test PRIVATE ATU_EXECUTABLE="$<TARGET_FILE:atu>" ATU_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(atu_cli_test atu)
  gtest_discover_tests(atu_cli_test TEST_PREFIX "cli/" DISCOVERY_TIMEOUT 120
    PROPERTIES LABELS cli ENVIRONMENT "ATU_TEST_TMPDIR=${CMAKE_BINARY_DIR}/test-tmp")
endif()
