atu_layer(render
  SOURCES camera.cpp interpolate.cpp interpolate_cpu.cpp project.cpp rasterize.cpp shade.cpp soft_silhouette.cpp vertex_normals.cpp
          soft_silhouette_cpu.cpp
  DEPS atu_geometry
  TORCH)

# The soft silhouette's 8-lane loops: one translation unit built for AVX2 and entered only on
# CPUs that have it (soft_silhouette_cpu.cpp checks at run time).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_sources(atu_render PRIVATE soft_silhouette_cpu_avx2.cpp)
  set_source_files_properties(soft_silhouette_cpu_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mno-fma"
                              SKIP_PRECOMPILE_HEADERS ON)
  target_compile_definitions(atu_render PRIVATE ATU_HAVE_AVX2_KERNELS)
endif()

atu_layer_tests(render SOURCES camera_test.cpp interpolate_test.cpp rasterize_test.cpp shade_test.cpp soft_silhouette_test.cpp vertex_normals_test.cpp TORCH)
atu_benchmark(differentiable_render_benchmark SOURCES differentiable_render_benchmark.cpp DEPS atu_render atu_body)

atu_benchmark(rasterize_benchmark SOURCES rasterize_benchmark.cpp DEPS atu_render atu_io)
