atu_layer(pipeline
  SOURCES animate.cpp export_stage.cpp input_mesh.cpp npz_tensor.cpp registration_stage.cpp stage_manifest.cpp tracking_stage.cpp view.cpp
  DEPS atu_eval atu_fit atu_render atu_io nlohmann_json::nlohmann_json
  TORCH)

atu_layer_tests(pipeline SOURCES animate_test.cpp input_mesh_test.cpp npz_tensor_test.cpp registration_stage_test.cpp tracking_stage_test.cpp stage_manifest_test.cpp view_test.cpp TORCH)
