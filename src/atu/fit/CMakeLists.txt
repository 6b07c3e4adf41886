atu_layer(fit
  SOURCES binding.cpp registration.cpp
  DEPS atu_body atu_render atu_vision
  TORCH)

atu_layer_tests(fit SOURCES binding_test.cpp TORCH)
