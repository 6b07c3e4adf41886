atu_layer(render
  SOURCES camera.cpp rasterize.cpp shade.cpp
  DEPS atu_geometry)

atu_layer_tests(render SOURCES camera_test.cpp rasterize_test.cpp shade_test.cpp)

atu_benchmark(rasterize_benchmark SOURCES rasterize_benchmark.cpp DEPS atu_render atu_io)
