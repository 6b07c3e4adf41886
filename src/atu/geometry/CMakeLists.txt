atu_layer(geometry
  SOURCES clean_mesh.cpp closest_point.cpp edge_topology.cpp figures.cpp normalize.cpp orient_faces.cpp point_index.cpp primitives.cpp subdivide.cpp
          remove_degenerate_faces.cpp self_intersection.cpp split_nonmanifold.cpp surface_nets.cpp triangle_mesh.cpp weld_vertices.cpp
  DEPS atu_core)

atu_layer_tests(geometry SOURCES clean_mesh_test.cpp closest_point_test.cpp figures_test.cpp normalize_test.cpp self_intersection_test.cpp split_nonmanifold_test.cpp surface_nets_test.cpp)
