atu_layer(generate
  SOURCES mocap_reference.cpp prompt.cpp
  DEPS atu_body atu_render atu_io
  TORCH)

atu_layer_tests(generate SOURCES mocap_reference_test.cpp TORCH)
