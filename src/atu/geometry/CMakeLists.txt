atu_layer(geometry
  SOURCES clean_mesh.cpp edge_topology.cpp normalize.cpp orient_faces.cpp primitives.cpp
          remove_degenerate_faces.cpp triangle_mesh.cpp weld_vertices.cpp
  DEPS atu_core)

atu_layer_tests(geometry SOURCES clean_mesh_test.cpp normalize_test.cpp)
