atu_layer(body
  SOURCES body_model.cpp body_model_data.cpp body_motion.cpp default_body.cpp joint_names.cpp joint_regressor.cpp makehuman.cpp
          model_spec.cpp point_maps.cpp pose_limits.cpp pose_presets.cpp pose_prior.cpp retarget.cpp rotation.cpp skinning_weights.cpp
  DEPS atu_geometry atu_io nlohmann_json::nlohmann_json
  PRIVATE_DEPS ZLIB::ZLIB
  TORCH)

atu_layer_tests(body SOURCES test_models.cpp body_test_util.cpp body_model_test.cpp default_body_test.cpp makehuman_test.cpp pose_limits_test.cpp pose_prior_test.cpp retarget_test.cpp rotation_test.cpp smpl_npz_test.cpp TORCH)

atu_benchmark(body_model_benchmark SOURCES body_model_benchmark.cpp DEPS atu_body)
