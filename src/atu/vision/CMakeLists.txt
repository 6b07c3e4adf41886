atu_layer(vision
  SOURCES model_files.cpp tflite_interpreter.cpp tflite_model.cpp
  DEPS atu_render atu_io
  TORCH)

atu_layer_tests(vision SOURCES tflite_test.cpp TORCH)
