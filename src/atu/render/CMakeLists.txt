atu_layer(render
  SOURCES camera.cpp interpolate.cpp interpolate_cpu.cpp project.cpp rasterize.cpp shade.cpp soft_silhouette.cpp
          soft_silhouette_cpu.cpp
  DEPS atu_geometry
  TORCH)

atu_layer_tests(render SOURCES camera_test.cpp interpolate_test.cpp rasterize_test.cpp shade_test.cpp soft_silhouette_test.cpp TORCH)
atu_benchmark(differentiable_render_benchmark SOURCES differentiable_render_benchmark.cpp DEPS atu_render atu_body)

atu_benchmark(rasterize_benchmark SOURCES rasterize_benchmark.cpp DEPS atu_render atu_io)
