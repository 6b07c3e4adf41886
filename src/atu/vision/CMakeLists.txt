atu_layer(vision
  SOURCES blazepose.cpp landmark_joints.cpp landmark_smoother.cpp left_right_swaps.cpp mirror_average.cpp model_files.cpp multiview_landmarks.cpp tflite_interpreter.cpp tflite_model.cpp triangulate.cpp
  DEPS atu_render atu_io
  TORCH)

atu_layer_tests(vision SOURCES blazepose_test.cpp left_right_swaps_test.cpp mirror_average_test.cpp tflite_test.cpp triangulate_test.cpp DEPS atu_body TORCH)
atu_benchmark(blazepose_benchmark SOURCES blazepose_benchmark.cpp DEPS atu_vision)
