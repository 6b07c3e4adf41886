atu_layer(generate
  SOURCES builtin_clips.cpp command_generator.cpp mocap_reference.cpp prompt.cpp video_generator.cpp
  DEPS atu_body atu_render atu_io
  TORCH)

atu_layer_tests(generate SOURCES mocap_reference_test.cpp video_backends_test.cpp TORCH)
