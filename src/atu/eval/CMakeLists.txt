atu_layer(eval
  SOURCES landmark_benchmark.cpp registration_benchmark.cpp tracking_benchmark.cpp tracking_metrics.cpp
  DEPS atu_fit atu_generate atu_body atu_vision
  TORCH)
atu_layer_tests(eval SOURCES registration_benchmark_test.cpp tracking_benchmark_test.cpp tracking_metrics_test.cpp DEPS atu_body_testing TORCH)
