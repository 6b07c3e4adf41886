atu_layer(eval
  SOURCES landmark_benchmark.cpp
  DEPS atu_body atu_vision
  TORCH)
