atu_layer(body
  SOURCES body_model.cpp body_model_data.cpp body_motion.cpp default_body.cpp joint_names.cpp joint_regressor.cpp makehuman.cpp
          model_spec.cpp point_maps.cpp pose_limits.cpp pose_presets.cpp pose_prior.cpp retarget.cpp rotation.cpp skinning_weights.cpp
  DEPS atu_geometry atu_io nlohmann_json::nlohmann_json
  PRIVATE_DEPS ZLIB::ZLIB
  TORCH)

if(ATU_BUILD_TESTS)
  # Small models the tests write (the SMPL layout without SMPL's licence), for body's and
  # higher layers' tests.
  add_library(atu_body_testing STATIC test_models.cpp)
  target_link_libraries(atu_body_testing PUBLIC atu_body)
  target_compile_options(atu_body_testing PRIVATE ${ATU_WARNINGS})
  atu_use_torch_pch(atu_body_testing)
endif()

atu_layer_tests(body DEPS atu_body_testing SOURCES body_test_util.cpp body_model_test.cpp default_body_test.cpp makehuman_test.cpp pose_limits_test.cpp pose_prior_test.cpp retarget_test.cpp rotation_test.cpp smpl_npz_test.cpp TORCH)

atu_benchmark(body_model_benchmark SOURCES body_model_benchmark.cpp DEPS atu_body)
