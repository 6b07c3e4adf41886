# Layers bottom to top (ARCHITECTURE.md); each folder's target links only the layers below.
add_subdirectory(core)
add_subdirectory(geometry)
add_subdirectory(io)
add_subdirectory(render)
add_subdirectory(body)
add_subdirectory(vision)
add_subdirectory(pipeline)
add_subdirectory(cli)
