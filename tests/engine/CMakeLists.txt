add_subdirectory(core)
add_subdirectory(geometry)
add_subdirectory(camera)
add_subdirectory(io)
